"""Golden model of ``heliovision.hdl.streak`` (spec: ``docs/streak.md``)."""

import numpy as np

#: The streak record (``docs/streak.md``): the hardware's ``StreakLayout`` as software reads it.
STREAK_DTYPE = np.dtype([("class", "u1"), ("row", "u2"), ("first", "u2"), ("last", "u2")])


def streaks_from_mask(mask, cls=0):
    """Streak records of a binary mask, row by row (what the streak finder emits for one class)."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {mask.shape}")
    padded = np.zeros((mask.shape[0], mask.shape[1] + 2), np.int8)
    padded[:, 1:-1] = mask
    rows, cols = np.nonzero(np.diff(padded, axis=1))
    # Edges alternate rise/fall within each row, so pairs of consecutive edges are runs.
    out = np.zeros(len(rows) // 2, STREAK_DTYPE)
    out["class"] = cls
    out["row"] = rows[0::2]
    out["first"] = cols[0::2]
    out["last"] = cols[1::2] - 1
    return out


def streaks(mask, received=None, classes=8):
    """Streak records of one ``(H, W)`` class-mask frame, in output order (row, last, class).

    A run of class k is recorded when its end was seen: its last pixel is at the end of a line
    and was received, or the pixel after it in the same line was received and lacks bit k. With
    ``received`` (pixels received of a frame that ended early, default all) later runs are lost.
    """
    mask = np.asarray(mask)
    H, W = mask.shape
    n = H * W if received is None else received
    flat = mask.reshape(-1)
    if flat.dtype.kind not in "ui":
        flat = flat.astype(np.int64)
    if n < H * W:
        flat = flat.copy()
        flat[max(n, 0):] = 0
    parts = [np.zeros(0, STREAK_DTYPE)]
    present = int(np.bitwise_or.reduce(flat)) if len(flat) else 0
    for k in range(classes):
        if not present >> k & 1:
            continue                    # no pixel of class k: no run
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
