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


def rgb2hsv(rgb):
    """``(..., 3)`` uint8 RGB → ``(..., 3)`` uint8 HSV (H 0..255 over the full circle), as the RTL."""
    rgb = np.asarray(rgb)
    if rgb.shape[-1:] != (3,) or rgb.dtype != np.uint8:
        raise ValueError(f"expected uint8 array of shape (..., 3), got {rgb.dtype} {rgb.shape}")
    x = rgb.astype(np.int64)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    v = x.max(axis=-1)
    d = v - x.min(axis=-1)
    s = (d * SAT_TABLE[v] + (1 << (SHIFT - 1))) >> SHIFT
    # Arithmetic shift floors; the result lies in -43..255, so modulo 256 is the wrap through red.
    h = ((hue_numerator(r, g, b, v, d) * HUE_TABLE[d] + (1 << (SHIFT - 1))) >> SHIFT) & 255
    return np.stack([h, s, v], axis=-1).astype(np.uint8)
