"""``heliovision similarity PAIRS.csv``: drift similarity from a CSV of correspondences."""

import csv
import math

import numpy as np

from heliovision.sw.cli import CommandError
from heliovision.sw.similarity import estimate_similarity

NAME = "similarity"
HELP = "estimate the similarity (scale, rotation, translation) from a CSV of point correspondences"
COLUMNS = ("x", "y", "x2", "y2")
#: Largest coordinate magnitude and ``--threshold`` accepted, pixels: far beyond any frame, and small
#: enough that squared distances stay finite (1e300 overflowed the estimator into numpy warnings).
MAX_COORD = 1e7


def add_arguments(parser):
    parser.add_argument("pairs", metavar="PAIRS.csv",
                        help="correspondences, columns x,y (frame k) and x2,y2 (frame k+1); header optional")
    parser.add_argument("--threshold", type=float, default=3.0, metavar="PX",
                        help="inlier distance in pixels (default 3)")
    parser.add_argument("--iterations", type=int, default=500, metavar="N",
                        help="maximum RANSAC hypotheses (default 500)")
    parser.add_argument("--fixed", action="store_true",
                        help="draw exactly N hypotheses, no adaptive stop (the paper's variant)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def read_pairs(path):
    """``(src, dst)`` arrays from a correspondence CSV; a first line naming x, y, x2, y2 (any
    order) is a header."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:     # a BOM is not part of a name
            rows = [(n, r) for n, r in enumerate(csv.reader(f), 1) if any(c.strip() for c in r)]
    except OSError as exc:
        raise CommandError(f"cannot read {path}: {exc.strerror}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise CommandError(f"{path} is not a CSV text file: {exc}") from None
    for line, row in rows[:1]:
        if len(row) == 1 and any(sep in row[0] for sep in ";\t"):
            raise CommandError(f"{path}:{line}: columns must be separated by commas, got {row[0]!r}")
    order = list(range(4))
    # A first line with no number at all is a header; one mixing numbers and text is a bad data row.
    if rows and not any(_numeric([c]) for c in rows[0][1] if c.strip()):
        names = [c.strip().lower() for c in rows[0][1]]
        if sorted(names) != sorted(COLUMNS):
            raise CommandError(f"{path}: header must name the columns {', '.join(COLUMNS)}, got {rows[0][1]}")
        order = [names.index(c) for c in COLUMNS]
        rows = rows[1:]
    data = np.empty((len(rows), 4))
    for k, (line, row) in enumerate(rows):
        if len(row) != 4 or not _numeric(row):
            raise CommandError(f"{path}:{line}: expected four numbers x,y,x2,y2, got {','.join(row)!r}")
        data[k] = [float(row[i]) for i in order]
        if not np.isfinite(data[k]).all():
            raise CommandError(f"{path}:{line}: NaN or infinite number in {','.join(row)!r}")
        if np.abs(data[k]).max() > MAX_COORD:
            raise CommandError(f"{path}:{line}: coordinates must be within ±{MAX_COORD:g} px, got {','.join(row)!r}")
    return data[:, :2], data[:, 2:]


def _numeric(row):
    try:
        [float(c) for c in row]
    except ValueError:
        return False
    return True


def run(args):
    # "inf" and "nan" parse as floats: refuse them here, where the flag's name is known, instead of
    # letting the estimator call them degenerate samples or overflow.
    if not (math.isfinite(args.threshold) and 0 < args.threshold <= MAX_COORD):
        raise CommandError(f"--threshold must be a number of pixels in (0, {MAX_COORD:g}], got {args.threshold}")
    src, dst = read_pairs(args.pairs)
    try:
        r = estimate_similarity(src, dst, threshold=args.threshold, iterations=args.iterations,
                                adaptive=not args.fixed, seed=args.seed)
    except ValueError as exc:                   # the estimator validates every parameter
        raise CommandError(str(exc).replace("threshold", "--threshold", 1)) from None
    s = r.similarity
    return {
        "valid": r.valid,
        "reason": r.reason,
        "scale": s.scale if s else None,
        "rotation_deg": s.rotation_deg if s else None,
        "tx": s.tx if s else None,
        "ty": s.ty if s else None,
        "inliers": r.inlier_count,
        "matches": r.matches,
        "rms_px": r.rms_px if r.valid else None,
        "iterations": r.iterations,
    }


def text(result):
    head = f"{result['inliers']} of {result['matches']} correspondences agree"
    if not result["valid"]:
        return f"no similarity: {result['reason']} ({head})"
    return (
        f"scale {result['scale']:.5f}, rotation {result['rotation_deg']:+.3f} deg, "
        f"translation ({result['tx']:+.2f}, {result['ty']:+.2f}) px\n"
        f"{head}, residual RMS {result['rms_px']:.3f} px, {result['iterations']} hypotheses"
    )
