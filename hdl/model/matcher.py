"""Golden model of the template-matching correlator (spec: ``docs/matcher.md``).

For each Harris feature (x, y) of frame k: the 8×8 template of frame k at columns x−4…x+3 and rows
y−4…y+3, compared by sum of squared differences with every 8×8 window of a 64×32 search area of
frame k+1 centred at (x + dx, y + dy) (the pair's search offset, 0 unless the processor guides the
search); the window with the smallest SSD is the match.
"""

import numpy as np

T = 8                   # template size
T_OFF = 4               # the feature is template pixel (4, 4): columns x-4..x+3, rows y-4..y+3
SW, SH = 64, 32         # search area: 16 words of 4 pixels by 32 rows (one 2 KB block RAM)
NU, NV = SW - T + 1, SH - T + 1      # 57 × 25 template positions
SSD_BITS = 22           # 64 · 255² < 2²²
SSD_NONE = (1 << SSD_BITS) - 1       # "no such position" (neighbour outside the search area)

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
#: The neighbours of the match in the record, as (du, dv) offsets in the search area.
NEIGHBOURS = {"left": (-1, 0), "right": (1, 0), "up": (0, -1), "down": (0, 1),
              "up_left": (-1, -1), "up_right": (1, -1), "down_left": (-1, 1), "down_right": (1, 1)}


def search_origin(x, y, width, height, offset=(0, 0)):
    """Top-left corner of the search area of a feature: centred at (x + dx, y + dy) for the search
    ``offset`` (dx, dy), clamped into the frame, and its column rounded down to a multiple of 4 so
    that each row is 16 whole SRAM words."""
    dx, dy = check_offset(offset)
    sx = np.clip(np.asarray(x, np.int64) + dx - SW // 2, 0, width - SW) // 4 * 4
    sy = np.clip(np.asarray(y, np.int64) + dy - SH // 2, 0, height - SH)
    return sx, sy


def check_offset(offset):
    """The search offset ``(dx, dy)`` as two ints; ``ValueError`` outside :data:`OFFSET_X_RANGE`,
    :data:`OFFSET_Y_RANGE` (what the register's fields hold)."""
    dx, dy = (int(v) for v in offset)
    if not (OFFSET_X_RANGE[0] <= dx <= OFFSET_X_RANGE[1] and OFFSET_Y_RANGE[0] <= dy <= OFFSET_Y_RANGE[1]):
        raise ValueError(f"search offset ({dx}, {dy}) outside {OFFSET_X_RANGE} x {OFFSET_Y_RANGE}")
    return dx, dy


def clamp_offset(dx, dy):
    """The nearest search offset the register holds (each component clamped into its range)."""
    return (int(np.clip(dx, *OFFSET_X_RANGE)), int(np.clip(dy, *OFFSET_Y_RANGE)))


def template_fits(x, y, width, height):
    """Whether the 8×8 template of a feature lies in the frame (others are skipped and counted)."""
    x, y = np.asarray(x, np.int64), np.asarray(y, np.int64)
    return (x >= T_OFF) & (x + T - T_OFF <= width) & (y >= T_OFF) & (y + T - T_OFF <= height)


def window_squares(frame):
    """``Σ b²`` over every 8×8 window of a frame, by its top-left corner: ``(H − 7, W − 7)`` float64,
    exact (``cv2.sqrBoxFilter`` in float64: integer sums far below 2⁵³)."""
    import cv2

    sums = cv2.sqrBoxFilter(np.asarray(frame, np.uint8), cv2.CV_64F, (T, T), anchor=(0, 0), normalize=False,
                            borderType=cv2.BORDER_CONSTANT)
    return sums[:1 - T, :1 - T]


def _surfaces(frame_a, frame_b, x, y, squares, offset):
    """:func:`ssd_surfaces` as exact integers in float32 (``squares``: :func:`window_squares` of B,
    as float32)."""
    import cv2

    a, b = np.asarray(frame_a), np.asarray(frame_b)
    h, w = a.shape
    sx, sy = search_origin(x, y, w, h, offset)
    rows, cols = np.arange(T)[:, None], np.arange(T)[None, :]
    tmpl = a[(y - T_OFF)[:, None, None] + rows, (x - T_OFF)[:, None, None] + cols].astype(np.float32)
    kernels = -2 * tmpl                                   # filter2D computes Σ kernel·s + delta
    deltas = (tmpl * tmpl).sum(axis=(1, 2)).tolist()      # Σ t²
    bf = b.astype(np.float32)
    out = np.empty((len(x), SH, SW), np.float32)
    for k, (sxk, syk, dk) in enumerate(zip(sx.tolist(), sy.tolist(), deltas)):
        cv2.filter2D(bf[syk:syk + SH, sxk:sxk + SW], cv2.CV_32F, kernels[k], dst=out[k], anchor=(0, 0),
                     delta=dk, borderType=cv2.BORDER_CONSTANT)
    return out[:, :NV, :NU] + np.lib.stride_tricks.sliding_window_view(squares, (NV, NU))[sy, sx], sx, sy


def ssd_surfaces(frame_a, frame_b, x, y, offset=(0, 0)):
    """SSD of every template position: ``(N, NV, NU)`` int32 for features that fit (the caller checks),
    with the search origins ``(sx, sy)`` (:func:`search_origin` for the search ``offset``).

    ``SSD = Σ t² − 2 Σ t·s + Σ s²``, each term exact: ``Σ s²`` from :func:`window_squares` of frame
    B, ``Σ t² − 2 Σ t·s`` per feature by ``cv2.filter2D`` in float32 (kernel ``−2t``, ``delta`` Σ t²).
    Every product, partial sum and result is an integer of magnitude below ``2 · 64 · 255² < 2²⁴``,
    so float32 holds them exactly in any order of summation; OpenCV filters with kernels this small
    directly (the DFT is for kernels of about 11 × 11 and more). ``tb/test_matcher.py`` checks the
    surfaces against the spec's sum on random frames.
    """
    x, y = np.asarray(x, np.int64), np.asarray(y, np.int64)
    ssd, sx, sy = _surfaces(frame_a, frame_b, x, y, window_squares(frame_b).astype(np.float32), offset)
    return ssd.astype(np.int32), sx, sy


def match(frame_a, frame_b, features, chunk=1024, offset=(0, 0)):
    """Pairs of the features of ``frame_a`` (structured, fields ``x``, ``y``) in ``frame_b``, each
    searched in the area :func:`search_origin` gives for the pair's search ``offset`` (dx, dy).

    Returns ``(pairs, skipped)``: a :data:`PAIR_DTYPE` array in feature order and the number of
    features whose template does not fit. Ties go to the first position in raster order of the
    search area; ``second`` is the best SSD outside the 3×3 neighbourhood of the match; the eight
    neighbours' SSDs (:data:`NEIGHBOURS`) are :data:`SSD_NONE` where they fall outside the search area.
    """
    h, w = np.shape(frame_a)
    offset = check_offset(offset)
    x, y = np.asarray(features["x"], np.int64), np.asarray(features["y"], np.int64)
    fits = template_fits(x, y, w, h)
    x, y = x[fits], y[fits]
    out = np.zeros(len(x), PAIR_DTYPE)
    squares = window_squares(frame_b).astype(np.float32)
    for lo in range(0, len(x), chunk):
        xs, ys = x[lo:lo + chunk], y[lo:lo + chunk]
        ssd, sx, sy = _surfaces(frame_a, frame_b, xs, ys, squares, offset)
        n = len(xs)
        k = np.arange(n)
        best = ssd.reshape(n, -1).argmin(axis=1)        # argmin returns the first of equal minima
        v, u = np.divmod(best, NU)
        o = out[lo:lo + chunk]
        o["x"], o["y"] = xs, ys
        o["x2"], o["y2"] = sx + u + T_OFF, sy + v + T_OFF
        o["ssd"] = ssd[k, v, u]
        for name, (du, dv) in NEIGHBOURS.items():
            inside = (u + du >= 0) & (u + du < NU) & (v + dv >= 0) & (v + dv < NV)
            o[name] = np.where(inside, ssd[k, np.clip(v + dv, 0, NV - 1), np.clip(u + du, 0, NU - 1)], SSD_NONE)
        for dv in (-1, 0, 1):                           # blank the 3×3 neighbourhood for `second`
            for du in (-1, 0, 1):
                ssd[k, np.clip(v + dv, 0, NV - 1), np.clip(u + du, 0, NU - 1)] = SSD_NONE
        o["second"] = ssd.reshape(n, -1).min(axis=1)
    return out, int((~fits).sum())
