"""``heliovision segment IMAGE``: the colour pipeline (HSV, classes, streaks) on one image."""


from heliovision.sw.backend import BACKENDS
from heliovision.sw.classes import DEFAULT_CLASSES, read_classes

NAME = "segment"
HELP = "run the colour pipeline on an image and print its streak records"


def add_arguments(parser):
    parser.add_argument("image", metavar="IMAGE",
                        help="image file (input rules: docs/cli.md; a grey image is taken as R = G = B)")
    parser.add_argument("--classes", metavar="FILE", default=str(DEFAULT_CLASSES),
                        help="colour classes JSON (default: the paper's red and cyan, sw/data/classes.json)")
    parser.add_argument("--mask", metavar="OUT.png",
                        help="write the class mask (bit k = class k) as an 8-bit PNG; the name must end in .png")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="golden model (default) or the RTL on a simulator")


def mask_target(path):
    """Check a ``--mask`` path before the pipeline runs: a ``.png`` file whose folder exists.

    The mask is a bit field (bit k = class k): a lossy format (JPEG, WebP) changes bits, and
    OpenCV picks the format by the extension, so only ``.png`` is accepted.
    """
    import os

    from heliovision.sw.cli import CommandError

    if not path.lower().endswith(".png"):
        raise CommandError(f"--mask {path}: the mask is written as PNG; give a file name ending in .png")
    if os.path.isdir(path):
        raise CommandError(f"--mask {path} is a directory")
    folder = os.path.dirname(path) or "."
    if not os.path.isdir(folder):
        raise CommandError(f"cannot write mask {path}: folder {folder} does not exist")


def write_mask(path, mask):
    """Write a uint8 mask as PNG bytes (encoded here, so the extension cannot pick another codec)."""
    import cv2

    from heliovision.sw.cli import CommandError

    ok, png = cv2.imencode(".png", mask)
    if not ok:
        raise CommandError(f"cannot write mask {path}: PNG encoding failed")
    try:
        with open(path, "wb") as f:
            f.write(png.tobytes())
    except OSError as exc:
        raise CommandError(f"cannot write mask {path}: {exc.strerror or exc}") from None


def _rtl(backend, rgb, table, enable):
    """Records ``(N, 4)``, the RTL's ``overflow`` and the simulation figures."""
    import numpy as np

    from heliovision.sw.backend import run_rtl, simulation_report
    from heliovision.sw.cli import CommandError

    cap = run_rtl(backend, "colour_pipeline", [rgb], table, enable)
    got = cap.records["o"]
    records = np.stack([got[k] for k in ("cls", "row", "first", "last")], -1).reshape(-1, 4)
    if cap.counters["count"] != len(records):
        raise CommandError(f"{backend}: {len(records)} records came out, the core counted "
                           f"{cap.counters['count']}")
    return records, cap.counters["overflow"], simulation_report(cap)


def run(args):
    import numpy as np

    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model.colour_class import classify
    from heliovision.hdl.model.hsv import rgb2hsv
    from heliovision.hdl.model.streak import mask_from_streaks, streaks
    from heliovision.sw.cli import CommandError
    from heliovision.sw.imageio import load_rgb

    def pipeline_size(w, h):            # checked on the header, before decoding
        if not (2 <= w <= MAX_WIDTH and 1 <= h <= MAX_HEIGHT):
            raise CommandError(f"image {w}x{h} outside the pipeline's 2..{MAX_WIDTH} x 1..{MAX_HEIGHT}")

    names, table, enable = read_classes(args.classes)
    if args.mask:
        mask_target(args.mask)
    rgb = load_rgb(args.image, pipeline_size)
    h, w = rgb.shape[:2]
    if args.backend == "model":
        rec = streaks(classify(rgb2hsv(rgb), table, enable))
        records = np.stack([rec[f].astype(np.int64) for f in ("class", "row", "first", "last")], -1)
        overflow, simulation = 0, None
    else:
        records, overflow, simulation = _rtl(args.backend, rgb, table, enable)
    mask_path = None
    if args.mask:
        from heliovision.sw.components import STREAK_DTYPE

        structured = np.zeros(len(records), STREAK_DTYPE)
        for j, f in enumerate(("class", "row", "first", "last")):
            structured[f] = records[:, j]
        write_mask(args.mask, mask_from_streaks(structured, h, w))
        mask_path = args.mask
    per_class = np.bincount(records[:, 0], minlength=len(names))[:len(names)] if len(records) else \
        np.zeros(len(names), np.int64)
    return {
        "backend": args.backend,
        "image": args.image,
        "width": w,
        "height": h,
        "classes": names,
        "streaks": [{"class": int(c), "row": int(y), "first": int(a), "last": int(b)}
                    for c, y, a, b in records],
        "count": len(records),
        "per_class": [int(n) for n in per_class],
        "overflow": int(overflow),
        "mask": mask_path,
        **({"simulation": simulation} if simulation else {}),
    }


def text(result):
    lines = [f"{result['count']} streaks in {result['width']}x{result['height']} ({result['backend']}): "
             + ", ".join(f"{n} {c}" for n, c in zip(result["per_class"], result["classes"]))]
    if result["overflow"]:
        lines.append(f"warning: {result['overflow']} records lost to the streak FIFO overflowing")
    lines += [f"{s['class']} {result['classes'][s['class']]:>8s} row {s['row']:4d}  "
              f"{s['first']:4d}..{s['last']:4d}" for s in result["streaks"]]
    if result["mask"]:
        lines.append(f"class mask written to {result['mask']}")
    return "\n".join(lines)
