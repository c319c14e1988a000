"""``heliovision track SOURCE...``: the two-dot target, frame by frame, from the sensor's streaks."""

from heliovision.sw.commands.drift import add_source_arguments

NAME = "track"
HELP = "track the two-dot target (red and cyan) over a video or a sequence of images"

CSV_COLUMNS = ("k", "valid", "reason", "scale", "rotation_deg", "tx", "ty",
               *(f"{d}_{f}" for d in ("red", "cyan")
                 for f in ("raw_x", "raw_y", "x", "y", "status", "predicted", "lost")))


def add_arguments(parser):
    add_source_arguments(parser)
    parser.add_argument("--classes", metavar="FILE",
                        help="colour classes (segment's format); the dots are the classes named red and "
                             "cyan, or else classes 0 and 1 (default: the paper's red and cyan)")
    parser.add_argument("--calibration", metavar="FILE",
                        help="radial correction from heliovision calibrate (default: none)")
    parser.add_argument("--min-mass", type=int, default=12,
                        help="pixels a component needs to be a dot (default 12)")


def sensor_config(args):
    """The sensor's configuration and the dots' class numbers from ``--classes``."""
    import json

    from heliovision.sw import sensor
    from heliovision.sw.commands.segment import DEFAULT_CLASSES, read_classes

    path = args.classes or str(DEFAULT_CLASSES)
    names, _, _ = read_classes(path)            # every check of the format, with its messages
    with open(path, encoding="utf-8-sig") as f:
        classes = json.load(f)["classes"]
    dots = tuple(names.index(n) if n in names else i for i, n in enumerate(("red", "cyan")))
    if any(d >= len(classes) for d in dots):
        from heliovision.sw.cli import CommandError

        raise CommandError(f"{path}: the target needs two classes (red and cyan), the file has {len(classes)}")
    return sensor.Config(threshold=args.threshold, classes=classes), dots


def load_calibration(path, width, height):
    from heliovision.sw.cli import CommandError
    from heliovision.sw.undistort import RadialModel

    try:
        model = RadialModel.load(path)
    except OSError as exc:
        raise CommandError(f"cannot read calibration {path}: {exc.strerror or exc}") from None
    except (ValueError, UnicodeDecodeError) as exc:     # json.JSONDecodeError is a ValueError
        raise CommandError(f"{path}: not a calibration file: {exc}") from None
    if (model.width, model.height) != (width, height):
        raise CommandError(f"{path}: calibration of {model.width}x{model.height} images, frames are "
                           f"{width}x{height}")
    return model


def frame_rows(results):
    """Per frame, the JSON row (``docs/cli.md``): the target, rounded."""
    from heliovision.sw.processor import target_dict

    def rounded(v):
        if isinstance(v, float):
            return round(v, 4)
        if isinstance(v, dict):
            return {k: rounded(x) for k, x in v.items()}
        if isinstance(v, list):
            return [rounded(x) for x in v]
        return v

    return [{"k": r.k, **rounded(target_dict(r.target, r.dots))} for r in results]


def run(args):
    from heliovision.sw import processor
    from heliovision.sw.cli import CommandError
    from heliovision.sw.commands.drift import check_output, load_frames, run_loop, write_outputs

    if args.min_mass < 1:
        raise CommandError("--min-mass must be at least 1")
    check_output(args.csv, ".csv", "CSV")
    check_output(args.plot, ".png", "plot")
    check_output(args.packets, "", "packets")
    config, dots = sensor_config(args)
    frames = load_frames(args)
    h, w = frames[0].shape[:2]
    undistort = load_calibration(args.calibration, w, h) if args.calibration else None
    settings = processor.Settings(classes=dots, min_mass=args.min_mass, undistort=undistort)
    results = run_loop(args, frames, settings, NAME, config)
    rows = frame_rows(results)
    out = {"width": w, "height": h, "frames": len(frames), "backend": args.backend,
           "calibration": args.calibration, "classes": list(dots),
           "valid_frames": sum(r["valid"] for r in rows), "per_frame": rows}
    from heliovision.sw.plots import track_figure

    return write_outputs(args, out, results, csv_text(rows),
                         lambda path: track_figure(rows, path, title=f"{NAME}: {' '.join(args.sources)}"))


def csv_text(rows):
    lines = [",".join(CSV_COLUMNS)]
    for r in rows:
        values = [r["k"], int(r["valid"]), '"' + r["reason"] + '"', r["scale"], r["rotation_deg"], r["tx"], r["ty"]]
        for d in ("red", "cyan"):
            dot = r[d]
            raw, est = dot["raw"] or (None, None), dot["filtered"] or (None, None)
            values += [*raw, *est, dot["status"], int(dot["predicted"]), int(dot["lost"])]
        lines.append(",".join("" if v is None else str(v) for v in values))
    return "\n".join(lines) + "\n"


def text(result):
    def xy(p):
        return "        -       " if p is None else f"{p[0]:8.2f},{p[1]:7.2f}"

    lines = [f"{result['frames']} frames of {result['width']}x{result['height']} ({result['backend']}): "
             f"target valid in {result['valid_frames']}",
             f"{'k':>5} {'red raw':>16} {'red filtered':>16} {'':8} {'cyan raw':>16} {'cyan filtered':>16} "
             f"{'':8} target"]
    for r in result["per_frame"]:
        cells = [f"{r['k']:5d}"]
        for d in ("red", "cyan"):
            dot = r[d]
            cells += [xy(dot["raw"]), xy(dot["filtered"]), f"{'lost' if dot['lost'] else dot['status']:8s}"]
        cells.append(f"s {r['scale']:.4f} rot {r['rotation_deg']:.2f}" if r["valid"] else r["reason"])
        lines.append(" ".join(cells))
    for key in ("csv", "plot", "packets"):
        if key in result:
            lines.append(f"wrote {result[key]}")
    return "\n".join(lines)
