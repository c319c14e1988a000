"""Sub-pixel refinement and ambiguity test of template matches (spec: ``docs/matcher.md``).

The correlator reports, with each match, its SSD, the SSDs of its four neighbours and the best SSD
outside its 3×3 neighbourhood. On each axis, two lines of equal and opposite slope through the
minimum and its neighbours (equiangular fit; more accurate than a parabola on SSDs of images with
sharp edges) place the minimum between pixels; the ratio of best to second-best SSD rejects
repeated texture.
"""

import numpy as np

from hdl.model.matcher import SSD_NONE


def equiangular_offset(left, centre, right):
    """Sub-pixel offset of a minimum from its value and its two neighbours on one axis, −0.5…0.5.

    The offset where two lines of slopes ±k through the three points meet,
    ``(left − right) / (2·max(left − centre, right − centre))``. NaN where a neighbour is missing
    (:data:`SSD_NONE`) or the centre is not strictly below the higher neighbour.
    """
    l, c, r = (np.asarray(v, np.float64) for v in (left, centre, right))
    rise = np.maximum(l - c, r - c)
    with np.errstate(divide="ignore", invalid="ignore"):
        off = (l - r) / (2 * rise)
    bad = (np.asarray(left) == SSD_NONE) | (np.asarray(right) == SSD_NONE) | ~(rise > 0)
    return np.where(bad, np.nan, np.clip(off, -0.5, 0.5))


def refine(pairs, max_ratio=0.8):
    """Sub-pixel match positions and a validity mask for correlator pairs (``PAIR_DTYPE``).

    Returns ``(x2, y2, valid)``: ``x2``/``y2`` are float positions in frame k+1 (the integer match
    where an axis cannot be refined); ``valid`` is false for ambiguous matches, whose best SSD is not
    below ``max_ratio`` times the second best, and for matches that cannot be refined on either axis.
    """
    dx = equiangular_offset(pairs["left"], pairs["ssd"], pairs["right"])
    dy = equiangular_offset(pairs["up"], pairs["ssd"], pairs["down"])
    x2 = pairs["x2"] + np.nan_to_num(dx)
    y2 = pairs["y2"] + np.nan_to_num(dy)
    second = pairs["second"].astype(np.float64)
    distinct = pairs["ssd"] < max_ratio * second
    return x2, y2, distinct & ~np.isnan(dx) & ~np.isnan(dy)
