"""``heliovision sensor SOURCE...``: the whole sensor on a sequence of frames, model or RTL."""

import os

from heliovision.hdl.model.harris import DEFAULT_THRESHOLD
from heliovision.sw.backend import BACKENDS

NAME = "sensor"
HELP = "run the whole sensor on frames (images, a directory, a glob or a video): what the processor reads"


def add_arguments(parser):
    from heliovision.hdl.regs import TAP_SOURCES

    parser.add_argument("sources", metavar="SOURCE", nargs="+",
                        help="image files, directories, globs or videos, in order (input rules: docs/cli.md)")
    parser.add_argument("--threshold", type=int, default=DEFAULT_THRESHOLD,
                        help=f"Harris minimum strength code (docs/harris.md; default {DEFAULT_THRESHOLD}: R ≥ 1,024)")
    parser.add_argument("--classes", metavar="FILE",
                        help="colour classes JSON (default: the paper's red and cyan, sw/data/classes.json)")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="golden model (default) or the integrated RTL under a simulator")
    parser.add_argument("--groups", type=int, default=4, help="RTL: correlator groups (default 4)")
    parser.add_argument("--lanes", type=int, choices=(4, 8, 16), default=4, help="RTL: lanes per group (default 4)")
    parser.add_argument("--fps", type=float, default=30.0,
                        help="RTL: camera frame rate at 100 MHz (default 30; 0: frames back to back)")
    parser.add_argument("--frames", type=int, metavar="N", help="use only the first N frames")
    parser.add_argument("--tap", choices=TAP_SOURCES, help="collect this internal image from the tap port")
    parser.add_argument("--out", metavar="DIR", help="with --tap: write tap_<image>_<k>.png per frame into DIR")


def sensor_size(width, height):
    """Raise :class:`~heliovision.sw.cli.CommandError` unless the sensor takes ``width`` × ``height`` frames."""
    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model import matcher
    from heliovision.sw.cli import CommandError

    if not (matcher.SW <= width <= MAX_WIDTH and matcher.SH <= height <= MAX_HEIGHT):
        raise CommandError(f"frames are {width}x{height}; the sensor takes {matcher.SW}..{MAX_WIDTH} x "
                           f"{matcher.SH}..{MAX_HEIGHT}")


def run(args):
    from heliovision.hdl.model import harris
    from heliovision.sw import sensor
    from heliovision.sw.cli import CommandError

    if not 0 <= args.threshold <= harris.STRENGTH_MAX:
        raise CommandError(f"--threshold must be 0..{harris.STRENGTH_MAX}")
    if args.groups < 1:
        raise CommandError("--groups must be at least 1")
    if args.fps < 0:
        raise CommandError("--fps must be 0 or more")
    if args.frames is not None and args.frames < 1:
        raise CommandError("--frames must be at least 1")
    if (args.out is None) != (args.tap is None):
        raise CommandError("--tap and --out go together")
    if args.out and not os.path.isdir(args.out):
        raise CommandError(f"--out {args.out}: no such directory")
    config = sensor.Config(args.threshold)
    if args.classes:
        from heliovision.sw.classes import read_classes

        _, config.table, config.enable = read_classes(args.classes)
    frames = sensor.read_frames(args.sources, args.frames or sensor.MAX_FRAMES)
    sensor_size(frames[0].shape[1], frames[0].shape[0])
    result = sensor.run(frames, config, args.backend, args.groups, args.lanes,
                        tap=args.tap, fps=args.fps)
    out = {"width": frames[0].shape[1], "height": frames[0].shape[0], "backend": args.backend,
           "threshold": args.threshold, "frames": [_frame(f) for f in result.frames]}
    if args.tap:
        out["tap"] = {"image": args.tap, "files": _write_tap(args.out, args.tap, result.tap)}
    if result.simulation:
        out["simulation"] = result.simulation
    return out


def _frame(f):
    from heliovision.sw.commands.match import json_pairs

    matches = json_pairs(f.matches)
    streaks = [{k: int(s[k]) for k in s.dtype.names} for s in f.streaks]
    out = {"k": f.k, "match_count": len(matches), "skipped": int(f.skipped), "streak_count": len(streaks),
           "matches": matches, "streaks": streaks}
    if f.features is not None:
        out["feature_count"] = len(f.features)
    if f.counters:
        out["counters"] = dict(f.counters)
    return out


def _write_tap(folder, image, frames):
    import cv2

    from heliovision.sw.cli import CommandError

    files = []
    for k, data in enumerate(frames):
        path = os.path.join(folder, f"tap_{image}_{k}.png")
        if data.ndim == 3:
            data = data[..., ::-1]                  # HSV as the PNG's three channels, H first
        ok, png = cv2.imencode(".png", data)
        try:
            if not ok:
                raise OSError("PNG encoding failed")
            with open(path, "wb") as fh:
                fh.write(png.tobytes())
        except OSError as exc:
            raise CommandError(f"cannot write {path}: {exc}") from None
        files.append(path)
    return files


def text(result):
    lines = [f"{len(result['frames'])} frames of {result['width']}x{result['height']} ({result['backend']}, "
             f"threshold {result['threshold']})",
             f"{'frame':>5} {'features':>8} {'matches':>7} {'skipped':>7} {'streaks':>7}"]
    for f in result["frames"]:
        feats = f.get("feature_count", "-")             # the processor does not read features
        lines.append(f"{f['k']:5d} {feats!s:>8} {f['match_count']:7d} {f['skipped']:7d} {f['streak_count']:7d}")
    if "tap" in result:
        lines.append(f"tap {result['tap']['image']}: {len(result['tap']['files'])} images written")
    return "\n".join(lines)
