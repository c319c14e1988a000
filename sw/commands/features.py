"""``heliovision features IMAGE``: Harris features of any image, from the model or the RTL."""

import cv2
import numpy as np

from heliovision.sw.backend import BACKENDS

NAME = "features"
HELP = "detect Harris features (x, y, strength) in an image file"


def add_arguments(parser):
    parser.add_argument("image", help="image file (any format OpenCV reads; colour is converted to gray)")
    parser.add_argument("--threshold", type=int, default=1, help="minimum strength, 0..8191 (default: 1)")
    parser.add_argument("--no-nms", action="store_true", help="paper mode: no non-maximum suppression")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="golden model (default) or the RTL under a simulator")


def load_gray(path):
    """An image file as 8-bit gray through the sensor's RGB → gray conversion."""
    from heliovision.hdl.model.rgb2gray import rgb2gray
    from heliovision.sw.cli import read_image

    img = read_image(path, cv2.IMREAD_UNCHANGED)
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / max(1, int(img.max())))
    if img.ndim == 3:
        img = rgb2gray(cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB))
    return img


def run(args):
    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model import harris
    from heliovision.sw.cli import CommandError

    if not 0 <= args.threshold <= harris.STRENGTH_MAX:
        raise CommandError(f"--threshold must be 0..{harris.STRENGTH_MAX}")
    img = load_gray(args.image)
    h, w = img.shape
    lo = 2 * harris.BORDER + 1
    if not (lo <= w <= MAX_WIDTH and lo <= h <= MAX_HEIGHT):
        raise CommandError(f"image is {w}x{h}; the detector takes {lo}..{MAX_WIDTH} x {lo}..{MAX_HEIGHT}")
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
