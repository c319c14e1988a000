"""Sub-pixel refinement and ambiguity test of template matches (spec: ``docs/matcher.md``).

The correlator reports, with each match, its SSD, the SSDs of its eight neighbours and the best SSD
outside its 3×3 neighbourhood. The ratio of best to second best rejects repeated texture.

Model. Near the match, the SSD surface is taken to be a quadratic in the integer offset
``n = (u, v)`` from the match: ``S(n) ≈ s + (n − t)ᵀ G (n − t)``, with ``t`` the true sub-pixel
offset and ``G = [[a, b], [b, c]]`` positive definite. Central differences over the 3×3
neighbourhood give every term::

    a = (S(−1, 0) + S(1, 0)) / 2 − S(0, 0)        c = (S(0, −1) + S(0, 1)) / 2 − S(0, 0)
    b = (S(−1, −1) + S(1, 1) − S(1, −1) − S(−1, 1)) / 8
    G t = ((S(−1, 0) − S(1, 0)) / 4, (S(0, −1) − S(0, 1)) / 4)

Then ``t = G⁻¹ (G t)``, the Newton step from the match to the minimum of the quadratic.

Why the cross term. Separable fits, parabolic or equiangular, assume ``b = 0``. Wherever the
structure is oblique, as at a tilted corner, each row's minimum then lies ``(b/a)·t_v`` from the
true one. That is the largest error of separable fits. The diagonal SSDs measure ``b``, so the fit
does not have to guess it.

Why no noise floor. Only differences of SSDs enter. A constant added to all nine SSDs therefore
changes nothing, and a common scale changes nothing either. Such a constant can be sensor noise
(about ``64 · 2σ²`` for noise σ in both frames) or interpolation residue. A sharper profile
``(S − floor)**q`` with ``q > 1`` fits sharp texture better but needs the floor, and it does not
fit smooth images.

Measurements, all on development scenes separate from the tests. The data are seeds 1000…1029.
Each frame is the central 240 × 320 of ``tb.images.make("texture", 320, 400, seed)``, moved by
``numpy.random.default_rng(seed).uniform(-8, 8, 2)`` with cubic interpolation (``_shifted_pair``
in ``tb/test_matcher.py``), then matched at its Harris features by the correlator model. Noise is
Gaussian, rounded and clipped to 0…255. Figures are median errors in px for separable equiangular
fits, for this fit, and for this fit on ``S**1.2``:

- sharp frames: 0.102, 0.070 and 0.055;
- sharp frames with noise σ = 2 added to both: 0.117, 0.087 and 0.075;
- scenes blurred with σ = 1 before moving: 0.185, 0.057 and 0.095.

On frames of independent random pixels (``images.make("noise", …)``) the SSD surface is a cone.
There, equiangular fits do better: 0.083 px against 0.135 px over 36 fractional shifts in each
of seeds 1000 and 1001. This is the one case measured where they win.

The power is left at 1 because that is the one setting that needs no floor and has no constant to
tune to the optics.
The clip of the offset to ±0.5 px is the only other choice. With ±1 px instead, every median above
changes by less than 0.001 px.
"""

import numpy as np

from heliovision.hdl.model.matcher import NEIGHBOURS, SSD_NONE

MAX_OFFSET = 0.5    # px per axis: bounds the step where G is nearly singular (an edge, not a corner)


def equiangular_offset(left, centre, right):
    """Sub-pixel offset of a minimum from its value and its two neighbours on one axis.

    Two lines of equal and opposite slope through the three points meet at
    ``(left − right) / (2·max(left − centre, right − centre))``. Nothing in this module calls it:
    :func:`refine` uses both axes at once. It is kept as the one-axis baseline that the tests
    compare against.

    Parameters
    ----------
    left, centre, right : array_like
        SSDs at offsets −1, 0 and +1 along the axis. :data:`SSD_NONE` marks a missing neighbour.

    Returns
    -------
    numpy.ndarray
        Offsets in −0.5…0.5. NaN where a neighbour is missing or the centre is not strictly below
        the higher neighbour.
    """
    l, c, r = (np.asarray(v, np.float64) for v in (left, centre, right))
    rise = np.maximum(l - c, r - c)
    with np.errstate(divide="ignore", invalid="ignore"):
        off = (l - r) / (2 * rise)
    bad = (np.asarray(left) == SSD_NONE) | (np.asarray(right) == SSD_NONE) | ~(rise > 0)
    return np.where(bad, np.nan, np.clip(off, -0.5, 0.5))


def refine(pairs, max_ratio=0.8):
    """Sub-pixel match positions and a validity mask for correlator pairs.

    The fit is the 2-D quadratic of the module docstring. It takes the match and its eight
    neighbours, and needs no noise floor.

    Parameters
    ----------
    pairs : numpy.ndarray
        Correlator output, :data:`heliovision.hdl.model.matcher.PAIR_DTYPE`.
    max_ratio : float
        A match is ambiguous unless its SSD is below ``max_ratio`` times the second best.

    Returns
    -------
    x2, y2 : numpy.ndarray
        Float positions in frame k+1. They are the integer match where it cannot be refined.
    valid : numpy.ndarray
        True where the match is not ambiguous, all eight neighbours are in the search area, and
        the quadratic through them has a minimum.
    """
    s = {k: pairs[k].astype(np.float64) for k in ("ssd", *NEIGHBOURS)}
    a = (s["left"] + s["right"]) / 2 - s["ssd"]
    c = (s["up"] + s["down"]) / 2 - s["ssd"]
    b = (s["up_left"] + s["down_right"] - s["up_right"] - s["down_left"]) / 8
    gx, gy = (s["left"] - s["right"]) / 4, (s["up"] - s["down"]) / 4
    det = a * c - b * b
    present = np.logical_and.reduce([pairs[k] != SSD_NONE for k in NEIGHBOURS])
    # a, c ≥ 0 because the match is the smallest SSD, so det > 0 makes G positive definite:
    # a flat axis or a saddle has no minimum to refine to
    ok = present & (det > 0)
    det = np.where(ok, det, 1.0)                                # placeholder; masked below
    dx = np.clip((c * gx - b * gy) / det, -MAX_OFFSET, MAX_OFFSET)
    dy = np.clip((a * gy - b * gx) / det, -MAX_OFFSET, MAX_OFFSET)

    x2 = pairs["x2"] + np.where(ok, dx, 0.0)
    y2 = pairs["y2"] + np.where(ok, dy, 0.0)
    distinct = pairs["ssd"] < max_ratio * pairs["second"].astype(np.float64)
    return x2, y2, distinct & ok
