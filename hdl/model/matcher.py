"""Golden model of the template-matching correlator (spec: ``docs/matcher.md``).

For each Harris feature (x, y) of frame k: the 8×8 template of frame k at columns x−4…x+3 and rows
y−4…y+3, compared by sum of squared differences with every 8×8 window of a 64×32 search area of
frame k+1; the window with the smallest SSD is the match.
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
#: The neighbours of the match in the record, as (du, dv) offsets in the search area.
NEIGHBOURS = {"left": (-1, 0), "right": (1, 0), "up": (0, -1), "down": (0, 1),
              "up_left": (-1, -1), "up_right": (1, -1), "down_left": (-1, 1), "down_right": (1, 1)}


def search_origin(x, y, width, height):
    """Top-left corner of the search area of a feature: centred, clamped into the frame, and its
    column rounded down to a multiple of 4 so that each row is 16 whole SRAM words."""
    sx = np.clip(np.asarray(x, np.int64) - SW // 2, 0, width - SW) // 4 * 4
    sy = np.clip(np.asarray(y, np.int64) - SH // 2, 0, height - SH)
    return sx, sy


def template_fits(x, y, width, height):
    """Whether the 8×8 template of a feature lies in the frame (others are skipped and counted)."""
    x, y = np.asarray(x, np.int64), np.asarray(y, np.int64)
    return (x >= T_OFF) & (x + T - T_OFF <= width) & (y >= T_OFF) & (y + T - T_OFF <= height)


def ssd_surfaces(frame_a, frame_b, x, y):
    """SSD of every template position: ``(N, NV, NU)`` for features that fit (the caller checks)."""
    a, b = np.asarray(frame_a, np.int32), np.asarray(frame_b, np.int32)
    h, w = a.shape
    sx, sy = search_origin(x, y, w, h)
    rows, cols = np.arange(T)[:, None], np.arange(T)[None, :]
    tmpl = a[(y - T_OFF)[:, None, None] + rows, (x - T_OFF)[:, None, None] + cols]          # (N, 8, 8)
    area = b[sy[:, None, None] + np.arange(SH)[:, None], sx[:, None, None] + np.arange(SW)[None, :]]
    ssd = np.zeros((len(x), NV, NU), np.int32)      # < 2²² always
    for r in range(T):                              # one template pixel at a time, all positions
        for c in range(T):
            d = area[:, r:r + NV, c:c + NU] - tmpl[:, r, c, None, None]
            ssd += d * d
    return ssd, sx, sy


def match(frame_a, frame_b, features, chunk=256):
    """Pairs of the features of ``frame_a`` (structured, fields ``x``, ``y``) in ``frame_b``.

    Returns ``(pairs, skipped)``: a :data:`PAIR_DTYPE` array in feature order and the number of
    features whose template does not fit. Ties go to the first position in raster order of the
    search area; ``second`` is the best SSD outside the 3×3 neighbourhood of the match; the eight
    neighbours' SSDs (:data:`NEIGHBOURS`) are :data:`SSD_NONE` where they fall outside the search area.
    """
    h, w = np.shape(frame_a)
    x, y = np.asarray(features["x"], np.int64), np.asarray(features["y"], np.int64)
    fits = template_fits(x, y, w, h)
    x, y = x[fits], y[fits]
    out = np.zeros(len(x), PAIR_DTYPE)
    for lo in range(0, len(x), chunk):
        xs, ys = x[lo:lo + chunk], y[lo:lo + chunk]
        ssd, sx, sy = ssd_surfaces(frame_a, frame_b, xs, ys)
        n = len(xs)
        flat = ssd.reshape(n, -1)
        best = flat.argmin(axis=1)                    # argmin returns the first of equal minima
        v, u = np.divmod(best, NU)
        k = np.arange(n)
        padded = np.pad(ssd, ((0, 0), (1, 1), (1, 1)), constant_values=SSD_NONE)
        near = (np.abs(np.arange(NV)[None, :, None] - v[:, None, None]) <= 1) & \
               (np.abs(np.arange(NU)[None, None, :] - u[:, None, None]) <= 1)
        o = out[lo:lo + chunk]
        o["x"], o["y"] = xs, ys
        o["x2"], o["y2"] = sx + u + T_OFF, sy + v + T_OFF
        o["ssd"] = flat[k, best]
        o["second"] = np.where(near, SSD_NONE, ssd).reshape(n, -1).min(axis=1)
        for name, (du, dv) in NEIGHBOURS.items():
            o[name] = padded[k, v + 1 + dv, u + 1 + du]
    return out, int((~fits).sum())
