"""Golden model of ``heliovision.hdl.rank`` (spec: ``docs/rank.md``)."""

import numpy as np

from heliovision.hdl.model.window import windows

N = 5
RANK_BITS = 5          # 0..24


def rank(frame, received=None, n=N):
    """Rank transform: per pixel, how many of the other n×n pixels are darker than the centre.

    Returns a uint8 image; pixels whose window is not inside (``heliovision.hdl.model.window.windows``) are 0.
    """
    taps, inside = windows(frame, n, received)
    h = n // 2
    centre = taps[..., h, h][..., None, None]
    counts = (taps < centre).sum(axis=(-2, -1))
    return np.where(inside, counts, 0).astype(np.uint8)
