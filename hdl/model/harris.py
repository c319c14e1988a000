"""Golden model of ``heliovision.hdl.harris`` (spec: ``docs/harris.md``). Every constant is a bit-level rule."""

import numpy as np

from heliovision.hdl.model.window import windows

GRAD_SHIFT = 2        # 11-bit Prewitt gradients → 9-bit, so that squares fit 16 bits
PROD_SHIFT = 4        # 16-bit products → 12-bit (the paper's reduction)
SUM_SHIFT = 0         # 3×3 sums of 12-bit products stay exact (15 bits): see docs/harris.md
K_SHIFT = 4           # Harris k = 1/16
STRENGTH_BITS = 13
STRENGTH_MAX = (1 << STRENGTH_BITS) - 1
MANTISSA_BITS = 8     # strength code: exact below 2^9, then 8 bits after the leading one (docs/harris.md)
#: The threshold that selects what the linear strength ``R >> 10`` of earlier versions did at its
#: lowest threshold 1 (R ≥ 1,024): the commands' default.
DEFAULT_THRESHOLD = 768
BORDER = 3            # features need gradient (1) + sum (1) + non-maximum-suppression (1) windows


def gradients(taps):
    """Eqs. (1) and (2) on ``(..., 3, 3)`` windows ``taps[r][c] = I(x-1+c, y-1+r)``: ``(gv, gh)``."""
    t = taps.astype(np.int64)
    gv = (t[..., :, 2] - t[..., :, 0]).sum(-1)      # right column minus left column
    gh = (t[..., 0, :] - t[..., 2, :]).sum(-1)      # top row minus bottom row
    return gv, gh


def products(frame, received=None):
    """Per-pixel reduced gradient products ``(pxx, pyy, pxy, valid)`` of a uint8 frame."""
    taps, inside = windows(frame, 3, received)
    gv, gh = gradients(taps)
    gv, gh = gv >> GRAD_SHIFT, gh >> GRAD_SHIFT
    pxx, pyy, pxy = (gv * gv) >> PROD_SHIFT, (gh * gh) >> PROD_SHIFT, (gv * gh) >> PROD_SHIFT
    return pxx * inside, pyy * inside, pxy * inside, inside


def response(frame, received=None):
    """Per-pixel Harris strength (13-bit, 0 where not defined) and the mask where it is defined."""
    pxx, pyy, pxy, valid = products(frame, received)
    stacked = np.stack([pxx, pyy, pxy, valid.astype(np.int64)], axis=-1)
    taps, inside = windows(stacked, 3)
    sxx, syy, sxy = (taps[..., k].sum(axis=(2, 3)) >> SUM_SHIFT for k in range(3))
    defined = inside & taps[..., 3].all(axis=(2, 3)).astype(bool)   # all nine products defined
    det = sxx * syy - sxy * sxy
    trace = sxx + syy
    r = det - ((trace * trace) >> K_SHIFT)
    return np.where(defined, strength_code(r), 0), defined


def strength_code(r):
    """The 13-bit strength of responses ``r``: monotonic over the whole range of R (``docs/harris.md``).

    ``R ≤ 0`` gives 0; ``R < 512`` is itself; above, with ``n`` the bit length of R, the code is
    ``(n − 8) · 256`` plus the 8 bits after R's leading one (a floating-point code, exponent and
    mantissa, so that ``code(a) ≤ code(b)`` whenever ``a ≤ b``).
    """
    r = np.maximum(np.asarray(r, np.int64), 0)
    n = np.zeros_like(r)
    for k in range(40):
        n = np.where(r >> k > 0, k + 1, n)
    lead = MANTISSA_BITS + 1
    high = ((n - MANTISSA_BITS) << MANTISSA_BITS) | ((r >> np.maximum(n - lead, 0)) & ((1 << MANTISSA_BITS) - 1))
    return np.where(n <= lead, r, high)


def response_floor(code):
    """The smallest response whose strength is ``code`` (the inverse of :func:`strength_code`)."""
    code = np.asarray(code, np.int64)
    e, mantissa = code >> MANTISSA_BITS, code & ((1 << MANTISSA_BITS) - 1)
    return np.where(code < 2 << MANTISSA_BITS, code,
                    ((1 << MANTISSA_BITS) + mantissa) << np.maximum(e - 1, 0))


def suppress(strength, threshold, nms=True):
    """Feature mask: strength ≥ threshold (0 counts as 1), a 3×3 maximum, ``BORDER`` from the edge.

    A feature is strictly greater than its neighbours that come earlier in raster order and at least
    equal to those that come later, so of a plateau exactly the first pixel in raster order wins.
    Undefined responses are 0 and take part in the comparison as such.
    """
    h, w = strength.shape
    taps, _ = windows(strength, 3)
    ys, xs = np.mgrid[0:h, 0:w]
    ok = (xs >= BORDER) & (xs < w - BORDER) & (ys >= BORDER) & (ys < h - BORDER)
    ok &= strength >= max(threshold, 1)
    if nms:
        c = strength[..., None, None]
        earlier = np.zeros((3, 3), bool)
        earlier[0, :] = True
        earlier[1, 0] = True
        later = ~earlier
        later[1, 1] = False
        ok &= (c > taps)[..., earlier].all(-1) & (c >= taps)[..., later].all(-1)
    return ok


def features(frame, threshold=DEFAULT_THRESHOLD, nms=True, received=None):
    """Features of a frame in raster order: a structured array with ``x``, ``y``, ``strength``."""
    strength, _ = response(frame, received)
    ys, xs = np.nonzero(suppress(strength, threshold, nms))
    out = np.zeros(len(xs), dtype=[("x", np.uint16), ("y", np.uint16), ("strength", np.uint16)])
    out["x"], out["y"], out["strength"] = xs, ys, strength[ys, xs]
    return out

