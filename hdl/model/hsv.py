"""Golden model of ``heliovision.hdl.hsv`` (spec: ``docs/hsv.md``)."""

import numpy as np

#: Fraction bits of the two reciprocal tables.
SHIFT = 12


def _round_div(num, den):
    """``num / den`` rounded to nearest, ties up (non-negative integers)."""
    return (2 * num + den) // (2 * den)


def reciprocal_tables():
    """``(sat, hue)`` ROM contents: ``sat[v] = round(255·2¹²/v)``, ``hue[d] = round(256·2¹²/(6d))``.

    Entry 0 of each is 0: a black pixel has saturation 0 and a grey one hue 0.
    """
    k = np.arange(1, 256, dtype=np.int64)
    sat = np.zeros(256, np.int64)
    hue = np.zeros(256, np.int64)
    sat[1:] = _round_div(255 << SHIFT, k)
    hue[1:] = _round_div(256 << SHIFT, 6 * k)
    return sat, hue


SAT_TABLE, HUE_TABLE = reciprocal_tables()


def hue_numerator(r, g, b, v, d):
    """Signed sextant numerator: ``g−b`` (R max), ``b−r+2d`` (G max), ``r−g+4d`` (B max); ties
    prefer R, then G."""
    return np.where(v == r, g - b, np.where(v == g, b - r + 2 * d, r - g + 4 * d))


def _check(rgb):
    rgb = np.asarray(rgb)
    if rgb.shape[-1:] != (3,) or rgb.dtype != np.uint8:
        raise ValueError(f"expected uint8 array of shape (..., 3), got {rgb.dtype} {rgb.shape}")
    return rgb


def rgb2hsv_arithmetic(rgb):
    """The datapath of ``docs/hsv.md`` step by step: ``(..., 3)`` uint8 RGB → uint8 HSV.

    int32 holds every product (``d · SAT[V] < 2²⁸``, ``|n · HUE[d]| < 2²⁸``).
    """
    rgb = _check(rgb)
    r, g, b = (rgb[..., c].astype(np.int32) for c in range(3))
    v = np.maximum(np.maximum(r, g), b)
    d = v - np.minimum(np.minimum(r, g), b)
    out = np.empty(rgb.shape, np.uint8)
    half = 1 << (SHIFT - 1)
    out[..., 1] = (d * _SAT32[v] + half) >> SHIFT
    out[..., 2] = v
    # Arithmetic shift floors; the result lies in -43..255, so its low byte is the wrap through red.
    out[..., 0] = ((hue_numerator(r, g, b, v, d) * _HUE32[d] + half) >> SHIFT) & 255
    return out


def rgb2hsv(rgb):
    """``(..., 3)`` uint8 RGB → ``(..., 3)`` uint8 HSV (H 0..255 over the full circle), as the RTL.

    Computed by OpenCV's ``COLOR_RGB2HSV_FULL``, whose 8-bit path uses the same reciprocal tables and
    rounding: ``tb/test_hsv.py`` checks it equal to :func:`rgb2hsv_arithmetic` on every one of the
    2²⁴ colours, so it is this datapath, about thirty times faster.
    """
    import cv2

    rgb = _check(rgb)
    if rgb.size == 0:
        return rgb.copy()
    flat = np.ascontiguousarray(rgb.reshape(-1, 1, 3) if rgb.ndim != 3 else rgb)
    return cv2.cvtColor(flat, cv2.COLOR_RGB2HSV_FULL).reshape(rgb.shape)


_SAT32, _HUE32 = SAT_TABLE.astype(np.int32), HUE_TABLE.astype(np.int32)
