"""``heliovision calibrate IMAGES... --board COLSxROWS``: fit the radial correction α1..α3."""

import json
import re

from heliovision.sw.calibration import BoardNotFound, calibrate, find_corners
from heliovision.sw.cli import CommandError
from heliovision.sw.imageio import load_gray

#: Smallest image side taken: OpenCV's corner finder derives its threshold block from the image
#: size and fails an assertion below about 15 pixels; no board fits in so few anyway.
MIN_SIDE = 32
NAME = "calibrate"
HELP = "fit the radial distortion correction (Eq. 7) from checkerboard photos"


def add_arguments(parser):
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="photos of the checkerboard")
    parser.add_argument("--board", required=True, metavar="COLSxROWS",
                        help="inner corners per row and per column, e.g. 9x6 for a board of 10x7 squares")
    parser.add_argument("--out", default="calib.json", help="calibration file to write (default calib.json)")


def parse_board(text):
    """``(cols, rows)`` of a ``COLSxROWS`` string."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or min(int(m[1]), int(m[2])) < 3:        # OpenCV's corner finders need 3 or more
        raise CommandError(f"--board must be COLSxROWS inner corners, both >= 3, got {text!r}")
    return int(m[1]), int(m[2])


def run(args):
    board = parse_board(args.board)
    views, used, skipped, size = [], [], [], None
    for path in args.images:

        def same_size(w, h, path=path, size=size):      # checked on the header, before decoding
            if min(w, h) < MIN_SIDE:
                raise CommandError(f"{path} is {w}x{h}; calibrate takes images of at least {MIN_SIDE} x {MIN_SIDE}")
            if size is not None and (w, h) != size:
                raise CommandError(f"{path} is {w}x{h}, the others {size[0]}x{size[1]}: "
                                   "calibrate images of one camera mode")

        # The same loader as features and segment: EXIF orientation applied, 16-bit by the high byte.
        image = load_gray(path, same_size)
        size = (image.shape[1], image.shape[0])
        try:
            views.append(find_corners(image, board))
            used.append(path)
        except BoardNotFound:
            skipped.append(path)
    if not views:
        raise CommandError(f"no {board[0]}x{board[1]} checkerboard found in any image")
    try:
        cal = calibrate(views, board, size)
    except ValueError as exc:
        raise CommandError(f"calibration failed: {exc}") from None
    result = {
        **cal.model.to_dict(),
        "board": list(board),
        "residual_before_px": cal.residual_before_px,
        "residual_after_px": cal.residual_after_px,
        "corners": cal.corners,
        "images_used": used,
        "images_skipped": skipped,
    }
    try:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
    except OSError as exc:
        raise CommandError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    return {**result, "out": args.out}


def text(result):
    a1, a2, a3 = result["alpha"]
    w, h = result["image_size"]
    lines = [
        f"alpha = ({a1:.6g}, {a2:.6g}, {a3:.6g}) for {w}x{h} images",
        f"corner residual RMS {result['residual_before_px']:.3f} px before, "
        f"{result['residual_after_px']:.3f} px after correction",
        f"{len(result['images_used'])} image(s) used, {result['corners']} corners; wrote {result['out']}",
    ]
    lines += [f"no board found in {p}" for p in result["images_skipped"]]
    return "\n".join(lines)
