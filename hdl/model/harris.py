"""Golden model of ``heliovision.hdl.harris`` (spec: ``docs/harris.md``). Every constant is a bit-level rule.

The arithmetic is that of the spec, on whole images: 3×3 windows are shifted slices of a frame (of
the part where they lie in it, or padded with zeros as the window generator's borders,
``docs/window.md``), the sums separable, in exact integers as narrow as the spec's widths allow.
"""

import numpy as np

from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
from heliovision.hdl.model.window import inside_mask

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
#: The largest strength code the datapath gives (R < 2^31: exponent 23, mantissa 255).
CODE_MAX = (31 - MANTISSA_BITS) << MANTISSA_BITS | ((1 << MANTISSA_BITS) - 1)
#: Candidate histogram (docs/harris.md, "Strength histogram"): bin b counts the candidates whose
#: response has bit length b + 1 (2^b ≤ R < 2^(b+1)): one octave of R a bin over the whole range, the
#: linear codes below 512 included (bit length of the code) and then code >> 8 plus 7.
HIST_BINS = (CODE_MAX >> MANTISSA_BITS) + MANTISSA_BITS                 # 31: R < 2^31
HIST_BITS = (MAX_WIDTH * MAX_HEIGHT).bit_length()           # 20
#: Width of a published bin's frame number (completed frames modulo 256; docs/harris.md).
HIST_FRAME_BITS = 8


def _pad(a):
    """``a`` with one row and column of zeros around it (a 3×3 window's view of the border)."""
    out = np.zeros((a.shape[0] + 2, a.shape[1] + 2), a.dtype)
    out[1:-1, 1:-1] = a
    return out


def _box3(a):
    """Sum of every 3×3 window of ``a`` (zero outside), exact in ``a``'s integer type."""
    return _box3_inside(_pad(a))


def _box3_inside(a):
    """Sum of every 3×3 window that lies in ``a``: ``(H − 2, W − 2)``, the window centred on
    ``a[y + 1, x + 1]`` at ``[y, x]``; exact in ``a``'s integer type."""
    rows = a[:-2] + a[1:-1] + a[2:]
    return rows[:, :-2] + rows[:, 1:-1] + rows[:, 2:]


def gradients(frame):
    """Eqs. (1) and (2) where the 3×3 window lies in the frame: ``(gv, gh)``, int16 arrays of the
    interior ``(H − 2, W − 2)`` (pixel ``(x, y)`` at ``[y − 1, x − 1]``; ``|g| ≤ 3 · 255``).

    ``gv`` is the right column of the window minus its left column, ``gh`` the top row minus the
    bottom row.
    """
    f = np.asarray(frame).astype(np.int16)
    cols = f[:-2] + f[1:-1] + f[2:]            # vertical 3-sums, (H − 2, W)
    rows = f[:, :-2] + f[:, 1:-1] + f[:, 2:]   # horizontal 3-sums, (H, W − 2)
    return cols[:, 2:] - cols[:, :-2], rows[:-2] - rows[2:]


def _interior_products(frame):
    """The reduced gradient products ``(pxx, pyy, pxy)`` of the interior ``(H − 2, W − 2)``: int16,
    ``|p| ≤ 192² >> 4 = 2,304`` (the product itself, up to 192², in int32)."""
    gv, gh = gradients(frame)
    gv >>= GRAD_SHIFT
    gh >>= GRAD_SHIFT
    return tuple((np.multiply(p, q, dtype=np.int32) >> PROD_SHIFT).astype(np.int16)
                 for p, q in ((gv, gv), (gh, gh), (gv, gh)))


def products(frame, received=None):
    """Per-pixel reduced gradient products ``(pxx, pyy, pxy, valid)`` of a uint8 frame (0 where not
    valid: the window leaves the frame or was not all received)."""
    frame = np.asarray(frame)
    valid = inside_mask(*frame.shape[:2], 3, received)
    out = []
    for p in _interior_products(frame):
        full = np.zeros(frame.shape[:2], np.int32)
        full[1:-1, 1:-1] = p
        out.append(full if received is None else full * valid)
    return (*out, valid)


def response(frame, received=None):
    """Per-pixel Harris strength (13-bit, 0 where not defined) and the mask where it is defined.

    Computed where the sum window lies in the frame, ``[2:-2, 2:-2]``, from the products of the
    whole interior: where the strength is defined all nine products of its block are valid, so
    products not received need no masking there.
    """
    frame = np.asarray(frame)
    h, w = frame.shape[:2]
    # Sums ≤ 20,736 in magnitude fit int16; int32 holds det and trace², below 2³¹ (the spec's widths).
    sxx, syy, sxy = ((_box3_inside(p) >> SUM_SHIFT).astype(np.int32) for p in _interior_products(frame))
    r = sxx * syy
    r -= sxy * sxy
    trace = sxx + syy
    trace *= trace
    trace >>= K_SHIFT
    r -= trace
    strength = np.zeros((h, w), np.int32)
    strength[2:-2, 2:-2] = strength_code(r)
    if received is None:            # all nine products lie in the frame: a 5×5 window, [2:-2, 2:-2]
        return strength, inside_mask(h, w, 5)
    # ... and were all received.
    defined = inside_mask(h, w, 3) & (_box3(inside_mask(h, w, 3, received).astype(np.int8)) == 9)
    strength[~defined] = 0
    return strength, defined


def strength_code(r):
    """The 13-bit strength of responses ``r``: monotonic over the whole range of R (``docs/harris.md``).

    ``R ≤ 0`` gives 0; ``R < 512`` is itself; above, with ``n`` the bit length of R, the code is
    ``(n − 8) · 256`` plus the 8 bits after R's leading one (a floating-point code, exponent and
    mantissa, so that ``code(a) ≤ code(b)`` whenever ``a ≤ b``). Read from the bits of R as a
    float64, which holds every integer below 2⁵³ exactly (the datapath's responses are below 2³¹):
    its exponent field is ``n − 1 + 1023`` and its mantissa's first 8 bits are those after the
    leading one, so the word shifted right by 52 − 8 is ``(n + 1022) · 256`` plus those bits.
    """
    r = np.asarray(r)
    code = r.astype(np.float64).view(np.int64)
    code >>= 52 - MANTISSA_BITS                         # sign, exponent field and 8 bits after the one
    code -= (1022 + MANTISSA_BITS) << MANTISSA_BITS
    np.copyto(code, np.maximum(r, 0), where=r < 2 << MANTISSA_BITS)
    return code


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
    Undefined responses are 0 and take part in the comparison as such. (Candidates lie ``BORDER``
    from the edge, so all their neighbours are pixels of the frame: they are compared there only.)
    """
    strength = np.asarray(strength)
    h, w = strength.shape
    ok = np.zeros((h, w), bool)
    ok[BORDER:h - BORDER, BORDER:w - BORDER] = True
    ok &= strength >= max(threshold, 1)
    if nms:
        flat = strength.ravel()
        idx = np.flatnonzero(ok)
        s = flat[idx]
        keep = np.ones(len(idx), bool)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy or dx:
                    n = flat[idx + (dy * w + dx)]
                    # earlier in raster order: the row above, or the left one
                    keep &= (s > n) if dy < 0 or (dy == 0 and dx < 0) else (s >= n)
        ok.ravel()[idx[~keep]] = False
    return ok


def features(frame, threshold=DEFAULT_THRESHOLD, nms=True, received=None):
    """Features of a frame in raster order: a structured array with ``x``, ``y``, ``strength``."""
    strength, _ = response(frame, received)
    return _feature_array(strength, suppress(strength, threshold, nms))


def _feature_array(strength, mask):
    ys, xs = np.divmod(np.flatnonzero(mask), strength.shape[1])
    out = np.zeros(len(xs), dtype=[("x", np.uint16), ("y", np.uint16), ("strength", np.uint16)])
    out["x"], out["y"], out["strength"] = xs, ys, strength[ys, xs]
    return out


def hist_bin(code):
    """The histogram bin of strength codes ``code`` ≥ 1: ``floor(log2 R)`` of the responses they code,
    the code's bit length − 1 below 512, else ``(code >> 8) + 7``."""
    code = np.asarray(code, np.int64)
    low = np.frexp(np.maximum(code, 1).astype(np.float64))[1] - 1      # exact: bit length − 1
    return np.where(code < 2 << MANTISSA_BITS, low, (code >> MANTISSA_BITS) + MANTISSA_BITS - 1)


def hist_floor(b):
    """The smallest strength code of bin ``b``: ``strength_code(2^b)`` (a threshold at a bin edge)."""
    return int(strength_code(1 << int(b)))


def strength_histogram(strength, nms=True):
    """The candidate histogram of a strength image: bin ``k`` counts the candidates (the features at
    threshold 1: ``BORDER`` from the edge, strength ≥ 1, a 3×3 maximum with ``nms``) whose code
    is in bin ``k`` (:func:`hist_bin`); ``HIST_BINS`` int64 counts."""
    strength = np.asarray(strength)
    return _bins(strength, suppress(strength, 1, nms))


def _bins(strength, candidates):
    return np.bincount(hist_bin(strength[candidates]), minlength=HIST_BINS).astype(np.int64)


def histogram(frame, nms=True, received=None):
    """The candidate histogram of a frame (``docs/harris.md``, "Strength histogram"): what the
    detector publishes at the frame's end, whatever its threshold; ``received`` as :func:`response`
    (a frame cut short by a framing error counts the candidates of the pixels that arrived)."""
    return strength_histogram(response(frame, received)[0], nms)


def features_and_histogram(frame, threshold=DEFAULT_THRESHOLD, nms=True, received=None):
    """:func:`features` and :func:`histogram` of a frame from one response image: the features are
    the candidates at or above the threshold (suppression does not depend on it)."""
    strength, _ = response(frame, received)
    candidates = suppress(strength, 1, nms)
    return _feature_array(strength, candidates & (strength >= max(threshold, 1))), _bins(strength, candidates)


def count_at_least(hist, b):
    """The candidates a histogram says have strength ≥ ``hist_floor(b)``, exactly: bins ``b`` up."""
    return int(np.sum(np.asarray(hist)[b:]))
