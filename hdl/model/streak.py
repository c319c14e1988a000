"""Golden model of ``heliovision.hdl.streak`` (spec: ``docs/streak.md``)."""

import numpy as np

from heliovision.sw.components import streaks_from_mask


def streaks(mask, received=None, classes=8):
    """Streak records of one ``(H, W)`` class-mask frame, in output order (row, last, class).

    A run of class k is recorded when its end was seen: its last pixel is at the end of a line
    and was received, or the pixel after it in the same line was received and lacks bit k. With
    ``received`` (pixels received of a frame that ended early, default all) later runs are lost.
    """
    mask = np.asarray(mask)
    H, W = mask.shape
    n = H * W if received is None else received
    flat = mask.reshape(-1).astype(np.int64)
    idx = np.arange(H * W)
    flat = np.where(idx < n, flat, 0)
    parts = []
    for k in range(classes):
        rec = streaks_from_mask(((flat >> k) & 1).reshape(H, W), k)
        end = rec["row"].astype(np.int64) * W + rec["last"]
        seen = (end < n - 1) | ((end == n - 1) & (rec["last"] == W - 1))
        parts.append(rec[seen])
    out = np.concatenate(parts)
    return out[np.lexsort((out["class"], out["last"], out["row"]))]


def mask_from_streaks(records, height, width):
    """uint8 class mask painted from streak records (the inverse of :func:`streaks` for a
    complete frame)."""
    mask = np.zeros((height, width), np.uint8)
    for c, y, a, b in zip(records["class"], records["row"], records["first"], records["last"]):
        mask[y, a:b + 1] |= np.uint8(1 << int(c))
    return mask
