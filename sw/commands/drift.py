"""``heliovision drift SOURCE...``: the camera's motion, frame pair by frame pair, from the sensor."""

import os

from heliovision.hdl.model.harris import DEFAULT_THRESHOLD
from heliovision.sw.backend import BACKENDS
from heliovision.sw.budget import PAPER_FEATURES

NAME = "drift"
HELP = "estimate the camera's drift (scale, rotation, translation) over a video or a sequence of images"

CSV_COLUMNS = ("k", "valid", "reason", "scale", "rotation_deg", "tx", "ty", "dx", "dy", "features", "matches",
               "used", "inliers", "rms_px", "acc_rotation_deg", "acc_scale", "acc_scale_path", "acc_dx", "acc_dy",
               "search_dx", "search_dy", "search_p", "search_q")


def add_source_arguments(parser, features=0):
    """The arguments ``drift`` and ``track`` share: sources, sensor settings, outputs, progress;
    ``features`` is the default feature budget (0: a fixed threshold)."""
    parser.add_argument("sources", metavar="SOURCE", nargs="+",
                        help="a video file OpenCV can read, a directory or a glob of images, or image files "
                             "(in name order)")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="the sensor's golden model (default) or its RTL under a simulator")
    parser.add_argument("--threshold", type=int, default=DEFAULT_THRESHOLD,
                        help=f"Harris minimum strength code (docs/harris.md; default {DEFAULT_THRESHOLD}: R ≥ 1,024), "
                             "the first frame's when --features steers it")
    parser.add_argument("--features", type=int, default=features, metavar="N",
                        help=f"feature budget: steer the threshold frame by frame to about N features, 0: a fixed "
                             f"threshold (default {features}; the paper's correlator matches {PAPER_FEATURES} a frame "
                             "at 640x480, 30 fps)")
    parser.add_argument("--csv", metavar="OUT.csv", help="write one line per frame (pair) as CSV")
    parser.add_argument("--plot", metavar="OUT.png", help="draw the run as a PNG")
    parser.add_argument("--packets", metavar="OUT.bin", help="write the autopilot packets (docs/autopilot_link.md)")
    parser.add_argument("--quiet", action="store_true", help="no progress line on stderr")


def add_arguments(parser):
    # The budget by default: a fixed threshold finds nothing on soft footage, and thousands of features
    # more than the correlator can match in a frame on sharp ground.
    add_source_arguments(parser, PAPER_FEATURES)
    parser.add_argument("--ransac-threshold", type=float, default=1.0, metavar="PX",
                        help="RANSAC inlier distance in pixels (default: 1)")
    parser.add_argument("--max-ratio", type=float, default=0.8,
                        help="a match is ambiguous unless ssd < RATIO * second (default 0.8)")
    parser.add_argument("--guided", action="store_true",
                        help="guided search: centre each pair's search areas on the features moved by the last "
                             "valid pair's motion (tracks motion beyond the search area's +-12 rows, +-28 columns)")


def check_output(path, suffix, what):
    """Refuse an output path before the run: wrong suffix, missing folder, or a directory."""
    from heliovision.sw.cli import CommandError

    if path is None:
        return
    if suffix and not path.lower().endswith(suffix):
        raise CommandError(f"cannot write {what} {path}: the name must end in {suffix}")
    folder = os.path.dirname(path) or "."
    if not os.path.isdir(folder):
        raise CommandError(f"cannot write {what} {path}: folder {folder} does not exist")
    if os.path.isdir(path):
        raise CommandError(f"cannot write {what} {path}: it is a directory")


def write_file(path, data, what):
    from heliovision.sw.cli import CommandError

    try:
        with open(path, "wb" if isinstance(data, bytes) else "w") as f:
            f.write(data)
    except OSError as exc:
        raise CommandError(f"cannot write {what} {path}: {exc.strerror or exc}") from None


def load_frames(args):
    """The frames of ``args.sources`` after the checks every sequence command needs."""
    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model import harris, matcher
    from heliovision.sw import sensor
    from heliovision.sw.cli import CommandError

    if not 0 <= args.threshold <= harris.STRENGTH_MAX:
        raise CommandError(f"--threshold must be 0..{harris.STRENGTH_MAX}")
    if not 0 <= args.features <= 1 << 20:
        raise CommandError("--features must be 0 (off) .. 1048576")
    frames = sensor.read_frames(args.sources)
    if len(frames) < 2:
        raise CommandError(f"{len(frames)} frame(s): a sequence needs at least two")
    h, w = frames[0].shape[:2]
    if not (matcher.SW <= w <= MAX_WIDTH and matcher.SH <= h <= MAX_HEIGHT):
        raise CommandError(f"frames are {w}x{h}; the sensor takes {matcher.SW}..{MAX_WIDTH} x "
                           f"{matcher.SH}..{MAX_HEIGHT}")
    return frames


def run_loop(args, frames, settings, label, config=None):
    """Run the sensor and the processor loop over ``frames`` with a progress line: the results."""
    from heliovision.sw import processor, sensor
    from heliovision.sw.budget import FeatureBudget
    from heliovision.sw.cli import CommandError
    from heliovision.sw.progress import Progress

    config = config or sensor.Config(threshold=args.threshold)
    budget = FeatureBudget(args.features, config.threshold) if args.features else None
    bar = Progress(label, len(frames), args.quiet)
    results = []
    try:
        for r in processor.process(frames, config, settings, backend=args.backend, budget=budget):
            results.append(r)
            bar.update()
    except ValueError as exc:       # e.g. a backend the sensor does not run yet
        raise CommandError(str(exc)) from None
    finally:
        bar.close()
    return results


def _round(v, n=6):
    return None if v is None else round(float(v), n)


def pair_rows(results, width, height):
    """Per frame pair, the JSON row (``docs/cli.md``)."""
    rows = []
    for r in results:
        if r.drift is None:
            continue
        row = r.drift.to_dict(width, height)
        row = {k: _round(v) if isinstance(v, float) else v for k, v in row.items()}
        row["accumulated"] = {k: _round(v) if isinstance(v, float) else v for k, v in r.accumulated.items()
                              if k != "pose"}
        rows.append(row)
    return rows


def run(args):
    from heliovision.sw import drift, processor
    from heliovision.sw.cli import CommandError

    if not args.ransac_threshold > 0 or args.ransac_threshold > 1e3:
        raise CommandError("--ransac-threshold must be a number in (0, 1000]")
    if not 0 < args.max_ratio <= 1:
        raise CommandError("--max-ratio must be in (0, 1]")
    check_output(args.csv, ".csv", "CSV")
    check_output(args.plot, ".png", "plot")
    check_output(args.packets, "", "packets")
    frames = load_frames(args)
    h, w = frames[0].shape[:2]
    settings = processor.Settings(drift=drift.Settings(max_ratio=args.max_ratio, threshold=args.ransac_threshold),
                                  target=False, guided=args.guided)
    results = run_loop(args, frames, settings, NAME)
    rows = pair_rows(results, w, h)
    final = results[-1].accumulated
    out = {"width": w, "height": h, "frames": len(frames), "backend": args.backend, "guided": args.guided,
           "valid_pairs": final["valid_pairs"], "invalid_pairs": final["invalid_pairs"],
           "accumulated": {k: v for k, v in final.items() if k != "pose"}, "pose": final["pose"], "pairs": rows}
    from heliovision.sw.plots import drift_figure

    return write_outputs(args, out, results, csv_text(rows), lambda path: drift_figure(rows, path, title=f"{NAME}: "
                                                                                       f"{' '.join(args.sources)}"))


def write_outputs(args, out, results, csv, plot):
    """Write ``--csv`` (the text ``csv``), ``--plot`` (by ``plot(path)``) and ``--packets``; name them in ``out``."""
    if args.csv:
        write_file(args.csv, csv, "CSV")
        out["csv"] = args.csv
    if args.plot:
        plot(args.plot)
        out["plot"] = args.plot
    if args.packets:
        write_file(args.packets, b"".join(r.packets for r in results), "packets")
        out["packets"] = args.packets
    return out


def csv_text(rows):
    """The pair rows as CSV with a header line (:data:`CSV_COLUMNS`)."""
    lines = [",".join(CSV_COLUMNS)]
    for r in rows:
        a = r["accumulated"]
        values = [r["k"], int(r["valid"]), '"' + r["reason"].replace('"', "'") + '"', r["scale"], r["rotation_deg"],
                  r["tx"], r["ty"], r["dx"], r["dy"], r["features"], r["matches"], r["used"], r["inliers"],
                  r["rms_px"], a["rotation_deg"], a["scale"], a["scale_path"], a["dx"], a["dy"], *r["search_offset"]]
        lines.append(",".join("" if v is None else str(v) for v in values))
    return "\n".join(lines) + "\n"


def text(result):
    lines = [f"{result['frames']} frames of {result['width']}x{result['height']} ({result['backend']}"
             f"{', guided search' if result.get('guided') else ''}): "
             f"{result['valid_pairs']} valid pairs, {result['invalid_pairs']} invalid",
             f"{'k':>5} {'scale':>8} {'rot deg':>8} {'dx':>8} {'dy':>8} {'feat':>5} {'match':>5} {'used':>5} "
             f"{'inl':>5}  accumulated rot/scale/dx/dy"]
    for r in result["pairs"]:
        a = r["accumulated"]
        acc = f"{a['rotation_deg']:9.3f} {a['scale']:7.4f} {a['dx']:8.2f} {a['dy']:8.2f}"
        if r["valid"]:
            lines.append(f"{r['k']:5d} {r['scale']:8.5f} {r['rotation_deg']:8.4f} {r['dx']:8.3f} {r['dy']:8.3f} "
                         f"{r['features']:5d} {r['matches']:5d} {r['used']:5d} {r['inliers']:5d}  {acc}")
        else:
            lines.append(f"{r['k']:5d} invalid: {r['reason']}  {acc}")
    a = result["accumulated"]
    lines.append(f"accumulated: rotation {a['rotation_deg']:.3f} deg, scale x{a['scale']:.5f} "
                 f"(path {a['scale_path']:.4f}), translation ({a['dx']:.2f}, {a['dy']:.2f}) px "
                 f"(path {a['distance']:.2f} px)")
    for key in ("csv", "plot", "packets"):
        if key in result:
            lines.append(f"wrote {result[key]}")
    return "\n".join(lines)
