"""Golden model of ``heliovision.hdl.colour_class`` (spec: ``docs/colour_class.md``)."""

import reprlib

import numpy as np

MAX_CLASSES = 8
#: Column order of a threshold table row.
FIELDS = ("h_lo", "h_hi", "s_lo", "s_hi", "v_lo", "v_hi")


def threshold_table(classes):
    """``(8, 6)`` int array and the 8-bit enable mask from a list of up to 8 class dicts.

    Parameters
    ----------
    classes : sequence of dict
        Each dict has ``"h"``, ``"s"`` and ``"v"``, each exactly two integers ``[lo, hi]``
        (inclusive bounds, 0..255; ``bool`` is not an integer here). Other keys are ignored.

    Returns
    -------
    table : numpy.ndarray
        ``(8, 6)`` int64 rows in :data:`FIELDS` order; unused rows are zero.
    enable : int
        Bit k set for each given class k.

    Raises
    ------
    ValueError
        More than :data:`MAX_CLASSES` classes, or a class whose h, s or v is not two integers in
        0..255; the message names the class and the channel.
    """
    if len(classes) > MAX_CLASSES:
        raise ValueError(f"at most {MAX_CLASSES} classes, got {len(classes)}")
    table = np.zeros((MAX_CLASSES, 6), np.int64)
    for k, c in enumerate(classes):
        if not isinstance(c, dict):
            raise ValueError(f"class {k}: expected an object with h, s and v, got {type(c).__name__}")
        row = []
        for ch in "hsv":
            bounds = c.get(ch)
            # Each channel on its own: flattening h+s+v and counting 6 values let [a, b, c], [d, e], [f]
            # through as h a..b, s c..d, v e..f.
            if not (isinstance(bounds, (list, tuple)) and len(bounds) == 2
                    and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 0 <= v <= 255
                            for v in bounds)):
                raise ValueError(f"class {k}: {ch} must be [lo, hi], two integers in 0..255, "
                                 f"got {reprlib.repr(bounds)}")
            row += [int(v) for v in bounds]
        table[k] = row
    return table, (1 << len(classes)) - 1


def in_class(hsv, row):
    """Boolean map of one class: S and V within ``[lo, hi]``; H within ``[lo, hi]`` when
    ``lo <= hi``, else ``H >= lo or H <= hi`` (the range wraps through 0)."""
    h, s, v = (np.asarray(hsv)[..., c].astype(np.int64) for c in range(3))
    h_lo, h_hi, s_lo, s_hi, v_lo, v_hi = (int(x) for x in row)
    hue = ((h >= h_lo) & (h <= h_hi)) if h_lo <= h_hi else ((h >= h_lo) | (h <= h_hi))
    return hue & (s >= s_lo) & (s <= s_hi) & (v >= v_lo) & (v <= v_hi)


def channel_tables(table, enable):
    """Per channel H, S, V a 256-entry uint8 table: bit k of entry x set when class k is enabled and
    x passes its bounds on that channel (:func:`in_class` on the 256 values of one channel)."""
    x = np.arange(256)
    out = np.zeros((3, 256), np.uint8)
    for k in range(MAX_CLASSES):
        if enable >> k & 1:
            h_lo, h_hi, s_lo, s_hi, v_lo, v_hi = (int(b) for b in table[k])
            hue = ((x >= h_lo) & (x <= h_hi)) if h_lo <= h_hi else ((x >= h_lo) | (x <= h_hi))
            for c, ok in enumerate((hue, (x >= s_lo) & (x <= s_hi), (x >= v_lo) & (x <= v_hi))):
                out[c] |= ok.astype(np.uint8) << k
    return out


def classify(hsv, table, enable):
    """uint8 class mask of ``(..., 3)`` HSV pixels (0..255): bit k set when class k is enabled and matches.

    A class is the AND of one condition per channel, so the mask is the AND of three table look-ups
    (:func:`channel_tables`).
    """
    hsv = np.asarray(hsv)
    if hsv.dtype != np.uint8:
        if hsv.size and (hsv.min() < 0 or hsv.max() > 255):
            raise ValueError("HSV pixels must lie in 0..255")
        hsv = hsv.astype(np.uint8)
    import cv2

    lut = channel_tables(table, enable)
    if hsv.size == 0:
        return np.zeros(hsv.shape[:-1], np.uint8)
    # cv2.LUT maps each channel through its own table; the mask is the AND of the three.
    image = np.ascontiguousarray(hsv if hsv.ndim == 3 else hsv.reshape(-1, 1, 3))
    h, s, v = cv2.split(cv2.LUT(image, np.ascontiguousarray(lut.T[None])))
    return cv2.bitwise_and(cv2.bitwise_and(h, s), v).reshape(hsv.shape[:-1])
