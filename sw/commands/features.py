"""``heliovision features IMAGE``: Harris features of any image, from the model or the RTL."""

from heliovision.hdl.model.harris import DEFAULT_THRESHOLD
from heliovision.sw.backend import BACKENDS

NAME = "features"
HELP = "detect Harris features (x, y, strength) in an image file"


def add_arguments(parser):
    parser.add_argument("image", help="image file (input rules: docs/cli.md; colour is converted to gray)")
    parser.add_argument("--threshold", type=int, default=DEFAULT_THRESHOLD,
                        help=f"minimum strength code, 0..8191 (docs/harris.md; default {DEFAULT_THRESHOLD}: R ≥ 1,024)")
    parser.add_argument("--no-nms", action="store_true", help="paper mode: no non-maximum suppression")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="golden model (default) or the RTL under a simulator")


def detector_size(width, height):
    """Raise :class:`~heliovision.sw.cli.CommandError` unless the detector takes a ``width`` × ``height`` frame.

    Called on the image header, before decoding (``heliovision.sw.imageio.load``).
    """
    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model.harris import BORDER
    from heliovision.sw.cli import CommandError

    lo = 2 * BORDER + 1
    if not (lo <= width <= MAX_WIDTH and lo <= height <= MAX_HEIGHT):
        raise CommandError(f"image is {width}x{height}; the detector takes {lo}..{MAX_WIDTH} x {lo}..{MAX_HEIGHT}")


def run(args):
    from heliovision.hdl.model import harris
    from heliovision.sw.cli import CommandError
    from heliovision.sw.imageio import load_gray

    if not 0 <= args.threshold <= harris.STRENGTH_MAX:
        raise CommandError(f"--threshold must be 0..{harris.STRENGTH_MAX}")
    img = load_gray(args.image, detector_size)
    h, w = img.shape
    nms = not args.no_nms
    simulation = None
    if args.backend == "model":
        feats, overflow = harris.features(img, args.threshold, nms), 0
    else:
        from heliovision.hdl.sim.capture import harris_features
        from heliovision.sw.backend import run_rtl, simulation_report

        cap = run_rtl(args.backend, "harris", [img], threshold=args.threshold, nms=nms)
        feats, overflow, simulation = harris_features(cap)[0], cap.counters["overflow"], simulation_report(cap)
    features = [{"x": int(f["x"]), "y": int(f["y"]), "strength": int(f["strength"])} for f in feats]
    result = {"width": w, "height": h, "backend": args.backend, "threshold": args.threshold, "nms": nms,
              "overflow": overflow, "count": len(features), "features": features}
    if simulation:
        result["simulation"] = simulation
    return result


def text(result):
    lines = [f"{result['count']} features in {result['width']}x{result['height']} "
             f"({result['backend']}, threshold {result['threshold']}, overflow {result['overflow']})",
             f"{'x':>5} {'y':>5} {'strength':>8}"]
    lines += [f"{f['x']:5d} {f['y']:5d} {f['strength']:8d}" for f in result["features"]]
    return "\n".join(lines)
