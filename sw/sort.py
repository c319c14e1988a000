"""Standard-deviation outlier rejection technique (SORT) of §V.C. The spec is
``docs/kalman_sort.md``."""

from collections import deque

import numpy as np


class OutlierGate:
    """Range test of a dot's newest location against its last ``window`` locations.

    A location is an outlier when, in x or in y, it is farther from the mean of the window than
    ``max(n_sigma · std, min_band)``. The lower limit keeps the band from collapsing when the
    platform hardly moves (§V.C). The window holds the measured locations, outliers included, so
    that a location confirmed by enough frames widens the band and is accepted (§VI.E).

    Parameters
    ----------
    window : int
        Locations kept (20 in the paper).
    n_sigma : float
        Band half-width in standard deviations (3 in the paper).
    min_band : float
        Lower limit of the band half-width in pixels.
    """

    def __init__(self, window=20, n_sigma=3.0, min_band=10.0):
        if window < 2 or not n_sigma > 0 or not min_band > 0:
            raise ValueError("need window >= 2, n_sigma > 0 and min_band > 0")
        self.n_sigma, self.min_band = float(n_sigma), float(min_band)
        self._locations = deque(maxlen=int(window))

    def __len__(self):
        return len(self._locations)

    def band(self):
        """``(mean, half_width)`` per axis of the current window, or None when it is empty."""
        if not self._locations:
            return None
        pts = np.asarray(self._locations)
        return pts.mean(axis=0), np.maximum(self.n_sigma * pts.std(axis=0), self.min_band)

    def is_outlier(self, z):
        """Whether location ``z = (x, y)`` falls outside the band (never with an empty window)."""
        band = self.band()
        if band is None:
            return False
        mean, half = band
        return bool(np.any(np.abs(np.asarray(z, dtype=float) - mean) > half))

    def push(self, z):
        """Add a location to the window (the oldest leaves when it is full)."""
        self._locations.append(np.asarray(z, dtype=float).copy())
