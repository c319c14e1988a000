"""Independent references from OpenCV that the colour models are checked against."""

import cv2
import numpy as np

from heliovision.hdl.model.streak import streaks_from_mask
from tb.stimulus import TEST_CLASSES


def in_range(hsv, c):
    """The mask of one class from ``cv2.inRange``; a wrapping hue range is two ranges."""
    (h0, h1), (s0, s1), (v0, v1) = c["h"], c["s"], c["v"]
    spans = [(h0, h1)] if h0 <= h1 else [(h0, 255), (0, h1)]
    return np.any([cv2.inRange(hsv, np.array([a, s0, v0], np.uint8), np.array([b, s1, v1], np.uint8))
                   for a, b in spans], axis=0)


def opencv_streaks(rgb, classes=TEST_CLASSES):
    """The independent check: run-length encoding of ``cv2.inRange`` masks of OpenCV's HSV."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    recs = np.concatenate([streaks_from_mask(in_range(hsv, c), k) for k, c in enumerate(classes)])
    return recs[np.lexsort((recs["class"], recs["last"], recs["row"]))]
