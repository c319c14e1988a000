"""``heliovision segment IMAGE``: the colour pipeline (HSV, classes, streaks) on one image."""

import json
import pathlib

from heliovision.sw.backend import BACKENDS

NAME = "segment"
HELP = "run the colour pipeline on an image and print its streak records"
DEFAULT_CLASSES = pathlib.Path(__file__).resolve().parent.parent / "data" / "classes.json"


def add_arguments(parser):
    parser.add_argument("image", metavar="IMAGE",
                        help="image file (input rules: docs/cli.md; a grey image is taken as R = G = B)")
    parser.add_argument("--classes", metavar="FILE", default=str(DEFAULT_CLASSES),
                        help="colour classes JSON (default: the paper's red and cyan, sw/data/classes.json)")
    parser.add_argument("--mask", metavar="OUT.png",
                        help="write the class mask (bit k = class k) as an 8-bit PNG; the name must end in .png")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="golden model (default) or the RTL on a simulator")


#: Keys a classes file may hold, at the top and per class; anything else is refused (a typo such as
#: "hue" must not be silently ignored).
TOP_KEYS = {"classes"}
CLASS_KEYS = {"name", "h", "s", "v"}
#: Largest classes file read: eight classes fit in well under 1 KiB.
MAX_CLASSES_BYTES = 1 << 20


def _no_duplicates(pairs):
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate key {dup[0]!r}")
    return dict(pairs)


def read_classes(path):
    """``(names, table, enable)`` from a classes file (format in ``docs/cli.md``).

    Parameters
    ----------
    path : str
        JSON file, UTF-8 (a byte-order mark is allowed, as in the similarity CSV).

    Returns
    -------
    names : list of str
        Class names, index = class number.
    table, enable
        As :func:`heliovision.hdl.model.colour_class.threshold_table`.

    Raises
    ------
    heliovision.sw.cli.CommandError
        Unreadable, not JSON, nested too deeply, duplicate or unknown keys, no non-empty
        ``classes`` list, more than 8 classes, a class whose ``h``, ``s`` or ``v`` is not two
        integers in 0..255, a ``name`` that is not a string.
    """
    from heliovision.hdl.model.colour_class import threshold_table
    from heliovision.sw.cli import CommandError

    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_CLASSES_BYTES + 1)
    except OSError as exc:
        raise CommandError(f"cannot read classes file {path}: {exc.strerror or exc}") from None
    if len(raw) > MAX_CLASSES_BYTES:
        raise CommandError(f"classes file {path} is larger than {MAX_CLASSES_BYTES >> 20} MiB")
    try:
        doc = json.loads(raw.decode("utf-8-sig"), object_pairs_hook=_no_duplicates,
                         parse_constant=lambda c: c)     # NaN / Infinity stay strings: refused below
    except UnicodeDecodeError as exc:
        raise CommandError(f"classes file {path} is not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    except json.JSONDecodeError as exc:
        raise CommandError(f"classes file {path} is not JSON: {exc}") from None
    except RecursionError:
        raise CommandError(f"classes file {path} is not JSON of the expected shape: nested too deeply") from None
    except ValueError as exc:
        raise CommandError(f"classes file {path}: {exc}") from None
    classes = doc.get("classes") if isinstance(doc, dict) else None
    if not isinstance(classes, list) or not classes:
        raise CommandError(f"{path}: expected an object with a non-empty list \"classes\"")
    if set(doc) - TOP_KEYS:
        raise CommandError(f"{path}: unknown key(s) {', '.join(sorted(set(doc) - TOP_KEYS))}; only \"classes\"")
    for k, c in enumerate(classes):
        if not isinstance(c, dict) or any(ch not in c for ch in "hsv"):
            raise CommandError(f"{path}: class {k} needs \"h\", \"s\" and \"v\" ranges [lo, hi]")
        if set(c) - CLASS_KEYS:
            raise CommandError(f"{path}: class {k}: unknown key(s) {', '.join(sorted(set(c) - CLASS_KEYS))}; "
                               "a class has name, h, s, v")
        if "name" in c and not (isinstance(c["name"], str) and c["name"].strip()):
            raise CommandError(f"{path}: class {k}: name must be a non-empty string")
    try:
        table, enable = threshold_table(classes)
    except (ValueError, TypeError) as exc:
        raise CommandError(f"{path}: {exc}") from None
    return [c.get("name", f"class{k}") for k, c in enumerate(classes)], table, enable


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
