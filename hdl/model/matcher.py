"""Golden model of the template-matching correlator (spec: ``docs/matcher.md``).

For each Harris feature (x, y) of frame k: the 8×8 template of frame k at columns x−4…x+3 and rows
y−4…y+3, compared by sum of squared differences with every 8×8 window of a 64×32 search area of
frame k+1 centred at the feature moved by its search offset (the pair's (dx, dy) and a linear part
(p, q) applied about the frame's centre; 0 unless the processor guides the search); the window with
the smallest SSD is the match.
"""

import numpy as np

T = 8                   # template size
T_OFF = 4               # the feature is template pixel (4, 4): columns x-4..x+3, rows y-4..y+3
SW, SH = 64, 32         # search area: 16 words of 4 pixels by 32 rows (one 2 KB block RAM)
NU, NV = SW - T + 1, SH - T + 1      # 57 × 25 template positions
SSD_BITS = 22           # 64 · 255² < 2²²
SSD_NONE = (1 << SSD_BITS) - 1       # "no such position" (neighbour outside the search area)
#: The default sensor's correlator: groups of 4 lanes, enough for the paper's 2,636 features per frame
#: at 30 fps and 100 MHz (``docs/matcher.md``, "Organisations").
GROUPS = 3

PAIR_DTYPE = np.dtype([
    ("x", np.uint16), ("y", np.uint16), ("x2", np.uint16), ("y2", np.uint16),
    ("ssd", np.uint32), ("second", np.uint32),
    ("left", np.uint32), ("right", np.uint32), ("up", np.uint32), ("down", np.uint32),
    ("up_left", np.uint32), ("up_right", np.uint32), ("down_left", np.uint32), ("down_right", np.uint32),
])
#: Bits of the search offset (dx, dy), two's complement: one more than a feature's x (10) and y (9),
#: so every search area of any frame the correlator takes (at most 1024 × 512) is reachable.
OFFSET_X_BITS, OFFSET_Y_BITS = 11, 10
OFFSET_X_RANGE = (-(1 << (OFFSET_X_BITS - 1)), (1 << (OFFSET_X_BITS - 1)) - 1)      # -1024 … 1023
OFFSET_Y_RANGE = (-(1 << (OFFSET_Y_BITS - 1)), (1 << (OFFSET_Y_BITS - 1)) - 1)      # -512 … 511
#: The offset's linear part (p, q): two's complement in units of 2^-LINEAR_FRAC, −1 … 1 − 2^-15. A
#: feature at (x, y) is moved by (p·u − q·v, q·u + p·v) on top of (dx, dy), (u, v) its position from
#: the frame's centre (width / 2, height / 2): a turn and scale change about the centre.
LINEAR_BITS, LINEAR_FRAC = 16, 15
LINEAR_RANGE = (-(1 << (LINEAR_BITS - 1)), (1 << (LINEAR_BITS - 1)) - 1)            # -32768 … 32767
#: The neighbours of the match in the record, as (du, dv) offsets in the search area.
NEIGHBOURS = {"left": (-1, 0), "right": (1, 0), "up": (0, -1), "down": (0, 1),
              "up_left": (-1, -1), "up_right": (1, -1), "down_left": (-1, 1), "down_right": (1, 1)}


def feature_offset(x, y, width, height, offset=(0, 0)):
    """Each feature's search offset: the pair's ``offset`` (dx, dy) or (dx, dy, p, q) plus its linear
    part applied to the feature's position from the centre, each sum rounded half up
    (``⌊(p·u − q·v + 2^14) / 2^15⌋``: an arithmetic shift)."""
    dx, dy, p, q = check_offset(offset)
    u = np.asarray(x, np.int64) - (width >> 1)
    v = np.asarray(y, np.int64) - (height >> 1)
    half = 1 << (LINEAR_FRAC - 1)
    return dx + ((p * u - q * v + half) >> LINEAR_FRAC), dy + ((q * u + p * v + half) >> LINEAR_FRAC)


def search_origin(x, y, width, height, offset=(0, 0)):
    """Top-left corner of the search area of a feature: centred at the feature moved by its offset
    (:func:`feature_offset` of the pair's search ``offset``), clamped into the frame, and its column
    rounded down to a multiple of 4 so that each row is 16 whole SRAM words."""
    fx, fy = feature_offset(x, y, width, height, offset)
    sx = np.clip(np.asarray(x, np.int64) + fx - SW // 2, 0, width - SW) // 4 * 4
    sy = np.clip(np.asarray(y, np.int64) + fy - SH // 2, 0, height - SH)
    return sx, sy


def check_offset(offset):
    """The search offset ``(dx, dy)`` or ``(dx, dy, p, q)`` as four ints (p = q = 0 if not given);
    ``ValueError`` outside :data:`OFFSET_X_RANGE`, :data:`OFFSET_Y_RANGE`, :data:`LINEAR_RANGE` (what
    the registers' fields hold)."""
    if len(offset) not in (2, 4):
        raise ValueError(f"search offset {tuple(offset)}: (dx, dy) or (dx, dy, p, q)")
    dx, dy, p, q = (*(int(v) for v in offset), 0, 0)[:4]
    if not (OFFSET_X_RANGE[0] <= dx <= OFFSET_X_RANGE[1] and OFFSET_Y_RANGE[0] <= dy <= OFFSET_Y_RANGE[1]):
        raise ValueError(f"search offset ({dx}, {dy}) outside {OFFSET_X_RANGE} x {OFFSET_Y_RANGE}")
    if not all(LINEAR_RANGE[0] <= c <= LINEAR_RANGE[1] for c in (p, q)):
        raise ValueError(f"search offset's linear part ({p}, {q}) outside {LINEAR_RANGE}")
    return dx, dy, p, q


def clamp_offset(dx, dy, p=0, q=0):
    """The nearest search offset (dx, dy, p, q) the registers hold (each component clamped into its range)."""
    return (int(np.clip(dx, *OFFSET_X_RANGE)), int(np.clip(dy, *OFFSET_Y_RANGE)),
            int(np.clip(p, *LINEAR_RANGE)), int(np.clip(q, *LINEAR_RANGE)))


def template_fits(x, y, width, height):
    """Whether the 8×8 template of a feature lies in the frame (others are skipped and counted)."""
    x, y = np.asarray(x, np.int64), np.asarray(y, np.int64)
    return (x >= T_OFF) & (x + T - T_OFF <= width) & (y >= T_OFF) & (y + T - T_OFF <= height)


def window_squares(frame):
    """``Σ b²`` over every 8×8 window of a frame, by its top-left corner: ``(H − 7, W − 7)`` float32,
    exact (``cv2.sqrBoxFilter``: integer sums below 64 · 255² < 2²², exact in float32 in any order)."""
    import cv2

    sums = cv2.sqrBoxFilter(np.asarray(frame, np.uint8), cv2.CV_32F, (T, T), anchor=(0, 0), normalize=False,
                            borderType=cv2.BORDER_CONSTANT)
    return sums[:1 - T, :1 - T]


def _templates(frame_a, x, y):
    """The 8×8 templates of features ``(x, y)`` of frame A: ``(N, 8, 8)`` float32."""
    windows = np.lib.stride_tricks.sliding_window_view(np.asarray(frame_a), (T, T))
    return windows[y - T_OFF, x - T_OFF].astype(np.float32)


def _partial_surfaces(tmpl, frame_b, sx, sy, squares):
    """``Σ s² − 2 Σ t·s`` of every template position: ``(N, NV, NU)`` float32, exact integers.

    ``frame_b`` is frame B as float32, ``squares`` its :func:`window_squares`, ``(sx, sy)`` the
    search origins. The term ``Σ t²`` of the SSD is left out: a constant per feature, it changes
    no order among a feature's positions, and :func:`match` adds it to the few values it reports.
    """
    import cv2

    kernels = -2 * tmpl                                   # filter2D computes Σ kernel·s
    corr = np.empty((len(tmpl), SH, SW), np.float32)
    # One call per feature, its arguments (src, ddepth, kernel, dst, anchor, delta, borderType) given
    # by position: parsing keywords costs about a tenth of a call this small.
    filter2d, depth, anchor, border = cv2.filter2D, cv2.CV_32F, (0, 0), cv2.BORDER_CONSTANT
    for sxk, syk, kernel, dst in zip(sx.tolist(), sy.tolist(), kernels, corr):
        filter2d(frame_b[syk:syk + SH, sxk:sxk + SW], depth, kernel, dst, anchor, 0, border)
    partial = np.lib.stride_tricks.sliding_window_view(squares, (NV, NU))[sy, sx]
    partial += corr[:, :NV, :NU]
    return partial


def _template_squares(tmpl):
    """``Σ t²`` of each template: ``(N,)`` int64."""
    return (tmpl * tmpl).sum(axis=(1, 2)).astype(np.int64)


def ssd_surfaces(frame_a, frame_b, x, y, offset=(0, 0)):
    """SSD of every template position: ``(N, NV, NU)`` int32 for features that fit (the caller checks),
    with the search origins ``(sx, sy)`` (:func:`search_origin` for the search ``offset``).

    ``SSD = Σ t² − 2 Σ t·s + Σ s²``, each term exact: ``Σ s²`` from :func:`window_squares` of frame
    B, ``Σ t·s`` per feature by ``cv2.filter2D`` in float32 (kernel ``−2t``), ``Σ t²`` per template.
    Every product, partial sum and result is an integer of magnitude below ``2 · 64 · 255² < 2²⁴``,
    so float32 holds them exactly in any order of summation; OpenCV filters with kernels this small
    directly (the DFT is for kernels of about 11 × 11 and more). ``tb/test_matcher.py`` checks the
    surfaces against the spec's sum on random frames.
    """
    x, y = np.asarray(x, np.int64), np.asarray(y, np.int64)
    h, w = np.shape(frame_a)
    sx, sy = search_origin(x, y, w, h, offset)
    tmpl = _templates(frame_a, x, y)
    partial = _partial_surfaces(tmpl, np.asarray(frame_b, np.float32), sx, sy, window_squares(frame_b))
    return (partial.astype(np.int32) + _template_squares(tmpl).astype(np.int32)[:, None, None]), sx, sy


def match(frame_a, frame_b, features, chunk=1024, offset=(0, 0)):
    """Pairs of the features of ``frame_a`` (structured, fields ``x``, ``y``) in ``frame_b``, each
    searched in the area :func:`search_origin` gives for the pair's search ``offset`` (dx, dy).

    Returns ``(pairs, skipped)``: a :data:`PAIR_DTYPE` array in feature order and the number of
    features whose template does not fit. Ties go to the first position in raster order of the
    search area; ``second`` is the best SSD outside the 3×3 neighbourhood of the match; the eight
    neighbours' SSDs (:data:`NEIGHBOURS`) are :data:`SSD_NONE` where they fall outside the search area.
    The surfaces are :func:`ssd_surfaces` less each feature's ``Σ t²`` (see :func:`_partial_surfaces`).
    """
    h, w = np.shape(frame_a)
    offset = check_offset(offset)
    x, y = np.asarray(features["x"], np.int64), np.asarray(features["y"], np.int64)
    fits = template_fits(x, y, w, h)
    x, y = x[fits], y[fits]
    out = np.zeros(len(x), PAIR_DTYPE)
    bf = np.asarray(frame_b, np.float32)
    squares = window_squares(frame_b)
    for lo in range(0, len(x), chunk):
        xs, ys = x[lo:lo + chunk], y[lo:lo + chunk]
        sx, sy = search_origin(xs, ys, w, h, offset)
        tmpl = _templates(frame_a, xs, ys)
        o = out[lo:lo + chunk]
        o["x"], o["y"] = xs, ys
        _record(o, _partial_surfaces(tmpl, bf, sx, sy, squares), _template_squares(tmpl), sx, sy)
    return out, int((~fits).sum())


def _record(o, partial, t2, sx, sy):
    """Fill the match fields of pair records ``o`` from the features' partial surfaces (``Σ s² − 2 Σ t·s``,
    overwritten), their ``Σ t²`` and search origins."""
    n = len(partial)
    k = np.arange(n)
    flat = partial.reshape(n, -1)
    best = flat.argmin(axis=1)                          # argmin returns the first of equal minima
    v, u = np.divmod(best, NU)
    o["x2"], o["y2"] = sx + u + T_OFF, sy + v + T_OFF
    o["ssd"] = flat[k, best].astype(np.int64) + t2
    # Neighbour rows and columns clamped into the surface, and whether they were inside it.
    rows = {dv: (np.clip(v + dv, 0, NV - 1), (v + dv >= 0) & (v + dv < NV)) for dv in (-1, 0, 1)}
    cols = {du: (np.clip(u + du, 0, NU - 1), (u + du >= 0) & (u + du < NU)) for du in (-1, 0, 1)}
    for name, (du, dv) in NEIGHBOURS.items():
        (r, r_in), (c, c_in) = rows[dv], cols[du]
        o[name] = np.where(r_in & c_in, partial[k, r, c].astype(np.int64) + t2, SSD_NONE)
    for r, _ in rows.values():                          # blank the 3×3 neighbourhood for `second`
        for c, _ in cols.values():
            partial[k, r, c] = np.inf
    o["second"] = flat.min(axis=1).astype(np.int64) + t2
