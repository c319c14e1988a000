"""``heliovision match FRAME_A FRAME_B``: Harris features of A correlated into B, model or RTL."""

import numpy as np

from heliovision.hdl.model.harris import DEFAULT_THRESHOLD
from heliovision.sw.backend import BACKENDS

NAME = "match"
HELP = "match the Harris features of one frame into the next (template-matching correlator)"
QUALITY = ("ssd", "second", "left", "right", "up", "down")


def add_arguments(parser):
    parser.add_argument("frame_a", metavar="FRAME_A", help="frame k (features are detected here)")
    parser.add_argument("frame_b", metavar="FRAME_B", help="frame k+1, same size")
    parser.add_argument("--threshold", type=int, default=DEFAULT_THRESHOLD,
                        help=f"Harris minimum strength code (docs/harris.md; default {DEFAULT_THRESHOLD}: R ≥ 1,024)")
    parser.add_argument("--backend", choices=BACKENDS, default="model",
                        help="golden models (default) or the RTL of Harris and the correlator "
                             "under a simulator")
    parser.add_argument("--groups", type=int, default=4, help="RTL: processing-element groups (default 4)")
    parser.add_argument("--lanes", type=int, choices=(4, 8, 16), default=16,
                        help="RTL: template positions per group and cycle (default 16)")


def run(args):
    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model import harris, matcher
    from heliovision.sw.cli import CommandError
    from heliovision.sw.imageio import load_gray

    if not 0 <= args.threshold <= harris.STRENGTH_MAX:
        raise CommandError(f"--threshold must be 0..{harris.STRENGTH_MAX}")
    if args.groups < 1:
        raise CommandError("--groups must be at least 1")

    def correlator_size(w, h):          # checked on each header, before decoding
        if not (matcher.SW <= w <= MAX_WIDTH and matcher.SH <= h <= MAX_HEIGHT):
            raise CommandError(f"frames are {w}x{h}; the correlator takes {matcher.SW}..{MAX_WIDTH} x "
                               f"{matcher.SH}..{MAX_HEIGHT}")

    a, b = load_gray(args.frame_a, correlator_size), load_gray(args.frame_b, correlator_size)
    if a.shape != b.shape:
        raise CommandError(f"the frames differ in size: {a.shape[1]}x{a.shape[0]} and "
                           f"{b.shape[1]}x{b.shape[0]}")
    h, w = a.shape
    simulation = None
    if args.backend == "model":
        feats = harris.features(a, args.threshold)
        found, skipped = matcher.match(a, b, feats)
        pairs = [{k: int(p[k]) for k in matcher.PAIR_DTYPE.names} for p in found]
        n_features, overflow = len(feats), 0
    else:
        from heliovision.hdl.sim.capture import harris_features
        from heliovision.sw.backend import run_rtl, simulation_report

        detected = run_rtl(args.backend, "harris", [a], threshold=args.threshold)
        feats = harris_features(detected)[0]
        xy = np.stack([feats["x"], feats["y"]], -1).astype(np.int64)
        cap = run_rtl(args.backend, "matcher", [a, b], [xy, np.zeros((0, 2), np.int64)], groups=args.groups,
                      lanes=args.lanes)
        got = cap.records["matches"]
        pairs = [{k: int(got[k][j]) for k in matcher.PAIR_DTYPE.names} for j in range(len(got["x"]))]
        skipped, n_features = cap.counters["skipped"], len(xy)
        overflow = detected.counters["overflow"] + cap.counters["overflow"]
        simulation = {"harris": simulation_report(detected), "matcher": simulation_report(cap)}
    pairs = json_pairs(np.array([tuple(p[k] for k in matcher.PAIR_DTYPE.names) for p in pairs], matcher.PAIR_DTYPE))
    result = {"width": w, "height": h, "backend": args.backend, "threshold": args.threshold,
              "feature_count": n_features, "skipped": skipped, "overflow": overflow, "count": len(pairs),
              "pairs": pairs}
    if simulation:
        result["simulation"] = simulation
    return result


def json_pairs(pairs):
    """Match records (``PAIR_DTYPE``) as JSON objects, with their sub-pixel refinement (``sw/subpixel.py``)."""
    from heliovision.sw.subpixel import refine

    x2, y2, ok = refine(pairs)
    return [{**{k: int(p[k]) for k in pairs.dtype.names}, "x2_refined": round(float(fx), 4),
             "y2_refined": round(float(fy), 4), "refined": bool(r)} for p, fx, fy, r in zip(pairs, x2, y2, ok)]


def text(result):
    lines = [f"{result['count']} matches of {result['feature_count']} features in "
             f"{result['width']}x{result['height']} "
             f"({result['backend']}; skipped {result['skipped']}, overflow {result['overflow']})",
             f"{'x':>5} {'y':>5} {'x2':>5} {'y2':>5} " + " ".join(f"{k:>8}" for k in QUALITY)
             + f" {'x2_sub':>8} {'y2_sub':>8} ok"]
    for p in result["pairs"]:
        lines.append(f"{p['x']:5d} {p['y']:5d} {p['x2']:5d} {p['y2']:5d} "
                     + " ".join(f"{p[k]:8d}" for k in QUALITY)
                     + f" {p['x2_refined']:8.2f} {p['y2_refined']:8.2f} {'yes' if p['refined'] else 'no'}")
    return "\n".join(lines)
