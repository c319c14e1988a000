"""Golden model of ``heliovision.hdl.rgb2gray`` (spec: ``docs/rgb2gray.md``)."""

import numpy as np

#: BT.601 luma weights scaled by 256 (0.299, 0.587, 0.114 → 76.5, 150.3, 29.2), summing to 256.
WEIGHTS = (77, 150, 29)


def rgb2gray(rgb):
    """Convert an ``(..., 3)`` uint8 RGB array to uint8 luma, exactly as the RTL does.

    The sum is at most ``255 · 256 + 128 = 65,408``, so it is exact in uint16.
    """
    rgb = np.asarray(rgb)
    if rgb.shape[-1:] != (3,) or rgb.dtype != np.uint8:
        raise ValueError(f"expected uint8 array of shape (..., 3), got {rgb.dtype} {rgb.shape}")
    acc = np.full(rgb.shape[:-1], 128, np.uint16)
    for k, w in enumerate(WEIGHTS):
        acc += rgb[..., k] * np.uint16(w)
    return (acc >> 8).astype(np.uint8)
