"""Sub-pixel refinement and ambiguity test of template matches (spec: ``docs/matcher.md``).

The correlator reports, with each match, its SSD, the SSDs of its four neighbours and the best SSD
outside its 3×3 neighbourhood; the ratio of best to second best rejects repeated texture.

Model. Near the match, ``h(n) = (SSD(n) − noise_ssd)**q`` is taken to be a quadratic form
``(n − t)ᵀ G (n − t)`` of the integer offset ``n`` from the match, with ``t`` the true sub-pixel
offset and ``G = [[a, b], [b, c]]`` positive definite. The power ``q`` makes the profile
``|s|**(2/q)`` sharper than a parabola, as SSDs of images with sharp edges are. The plus-shaped
stencil fixes ``a``, ``c`` and ``g = G t`` but not the cross term ``b``. Setting ``b = 0``
(separable fits, whether parabolic or equiangular) leaves each row's minimum displaced by
``(b/a)·t_y`` from the true one wherever the structure is oblique, as at a tilted corner. That is
the largest error on the textured test scenes. The only extra evidence without diagonal SSDs is the
depth of the minimum: at the true offset the SSD is the noise floor, so ``h(0) = gᵀ G⁻¹ g``. That
one equation has two roots in ``b`` and none if the shape is slightly off, and it is ill-conditioned
where ``g_x·g_y ≈ 0``. So ``b`` is inferred, not solved for. With ``κ = b / √(a·c)``, the prior is
``κ ~ N(0, CROSS_SIGMA²)`` and the likelihood ``log(h(0) / gᵀ G(κ)⁻¹ g) ~ N(0, DEPTH_SIGMA²)``.
The estimate is the posterior mean of ``t`` over a grid of ``κ``.

Calibration (:data:`SHAPE_POWER`, :data:`CROSS_SIGMA`, :data:`DEPTH_SIGMA`), measured once and fixed
here, not fitted to the test. The data are 240 textured scenes, seeds 1000…1239. Each frame is the
central 240 × 320 of ``tb.images.make("texture", 320, 400, seed)``, moved by
``numpy.random.default_rng(seed).uniform(-8, 8, 2)`` with cubic interpolation (``_shifted_pair``
in ``tb/test_matcher.py``), then matched at its Harris features by the correlator model. From the
full SSD surfaces, the diagonal SSDs give each feature's cross term,
``b = (h(−1,−1) + h(1,1) − h(−1,1) − h(1,−1)) / 8``. Of the 194,000 unambiguous features with
``|t| ≤ 0.5``:

- ``q = 1.2`` makes the depth residual ``log(h(0) / gᵀ G⁻¹ g)`` unbiased: its median is −0.02,
  against +0.29 at q = 1.1 and −0.33 at q = 1.3.
- ``CROSS_SIGMA`` is the spread of κ (1.4826 × median absolute deviation): 0.27.
- ``DEPTH_SIGMA`` is the same spread of the depth residual: 0.31.
"""

import numpy as np

from hdl.model.matcher import SSD_NONE

SHAPE_POWER = 1.2       # q: (SSD − floor)**q is modelled as quadratic in the offset
CROSS_SIGMA = 0.27      # prior spread of κ = b / √(a·c), the normalised cross term
DEPTH_SIGMA = 0.31      # spread of log(measured depth / modelled depth) of the minimum

# |κ| < 1 keeps G positive definite; 0.95 leaves room for the 1/det without blowing up
_KAPPA = np.linspace(-0.95, 0.95, 77)[:, None]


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


def refine(pairs, max_ratio=0.8, noise_ssd=0.0):
    """Sub-pixel match positions and a validity mask for correlator pairs.

    Parameters
    ----------
    pairs : numpy.ndarray
        Correlator output, :data:`hdl.model.matcher.PAIR_DTYPE`.
    max_ratio : float
        A match is ambiguous unless its SSD is below ``max_ratio`` times the second best.
    noise_ssd : float
        Expected SSD at the true displacement. It is about ``64 · 2σ²`` for sensor noise of
        standard deviation σ in both frames, and 0 for noise-free frames. The fit reads the
        cross term from the depth of the minimum above this floor. Leaving it at 0 for noisy
        frames biases that depth: at σ = 2 the error is worse than equiangular fits, and with the
        right floor it is better.

    Returns
    -------
    x2, y2 : numpy.ndarray
        Float positions in frame k+1. They are the integer match where it cannot be refined.
    valid : numpy.ndarray
        False for ambiguous matches and for matches missing a neighbour or lying on a flat
        stretch of either axis.
    """
    h = {k: np.maximum(pairs[k].astype(np.float64) - noise_ssd, 0.0) ** SHAPE_POWER
         for k in ("left", "ssd", "right", "up", "down")}
    h0 = h["ssd"]
    a, c = (h["left"] + h["right"]) / 2 - h0, (h["up"] + h["down"]) / 2 - h0
    gx, gy = (h["left"] - h["right"]) / 4, (h["up"] - h["down"]) / 4
    missing = np.zeros(len(pairs), bool)
    for k in ("left", "right", "up", "down"):
        missing |= pairs[k] == SSD_NONE
    ok = ~missing & (a > 0) & (c > 0)
    a, c = np.where(ok, a, 1.0), np.where(ok, c, 1.0)          # placeholders; masked below

    b = _KAPPA * np.sqrt(a * c)                                 # (κ, pair)
    det = a * c - b * b
    tx, ty = (c * gx - b * gy) / det, (a * gy - b * gx) / det
    depth = gx * tx + gy * ty                                   # gᵀ G⁻¹ g, ≥ 0 for |κ| < 1
    with np.errstate(divide="ignore", invalid="ignore"):
        resid = np.log(h0) - np.log(depth)
    # A minimum at or below the noise floor, or a zero gradient, says nothing about κ: the
    # posterior is then the prior
    informative = (h0 > 0) & (depth > 0).all(axis=0)
    cost = (_KAPPA / CROSS_SIGMA) ** 2 + np.where(informative, resid / DEPTH_SIGMA, 0.0) ** 2
    w = np.exp(-0.5 * (cost - cost.min(axis=0)))
    w /= w.sum(axis=0)
    # Clamp each hypothesis before averaging: a hypothesis putting the minimum beyond the
    # neighbour contradicts the correlator's choice of this position
    dx = (w * np.clip(tx, -0.5, 0.5)).sum(axis=0)
    dy = (w * np.clip(ty, -0.5, 0.5)).sum(axis=0)

    x2 = pairs["x2"] + np.where(ok, dx, 0.0)
    y2 = pairs["y2"] + np.where(ok, dy, 0.0)
    distinct = pairs["ssd"] < max_ratio * pairs["second"].astype(np.float64)
    return x2, y2, distinct & ok
