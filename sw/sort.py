"""Standard-deviation outlier rejection technique (SORT) of §V.C. The spec is
``docs/kalman_sort.md``."""

from collections import deque

import numpy as np


class OutlierGate:
    """Range test of a dot's newest location against its last ``window`` locations.

    A location is an outlier when, in x or in y, it is farther from the mean of the window than
    ``max(n_sigma · std, min_band)``. The lower limit keeps the band from collapsing when the
    platform hardly moves (§V.C). An outlier never enters the window: in its frame the window takes
    the filter's estimate instead, so the band follows the track, and glitches, however often they
    recur, do not widen it (clipped to the band's edge they did: a glitch every 2nd–5th frame grew
    the band until it accepted them). When ``confirm`` outliers in a row agree with each other (all
    within ``min_band`` of a straight path through them at constant speed) the dot has really moved, and
    they replace the window: a jump is first rejected, then accepted (§VI.E), and a dot first seen
    moving fast is acquired.

    Parameters
    ----------
    window : int
        Locations kept (20 in the paper).
    n_sigma : float
        Band half-width in standard deviations (3 in the paper).
    min_band : float
        Lower limit of the band half-width in pixels.
    confirm : int
        Consecutive agreeing outliers that establish a new location.
    """

    def __init__(self, window=20, n_sigma=3.0, min_band=10.0, confirm=3):
        if window < 2 or not n_sigma > 0 or not min_band > 0 or confirm < 1:
            raise ValueError("need window >= 2, n_sigma > 0, min_band > 0 and confirm >= 1")
        self.n_sigma, self.min_band, self.confirm = float(n_sigma), float(min_band), int(confirm)
        self._locations = deque(maxlen=int(window))
        self._pending = []                  # consecutive outliers, oldest first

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

    def clear(self):
        """Forget every location (a lost dot starts again with an open gate)."""
        self._locations.clear()
        self._pending.clear()

    def push(self, z, outlier=False, estimate=None):
        """Record a frame: an inlier location as it is; for an outlier, the filter's ``estimate``
        (default: nothing) instead, and ``confirm`` agreeing outliers in a row replace the window.

        Returns the agreeing outliers, oldest first, when they did (the dot has a new track, and the
        caller restarts its filter on it), else None."""
        z = np.asarray(z, dtype=float).copy()
        if not outlier or not self._locations:
            self._locations.append(z)
            self._pending.clear()
            return None
        if estimate is not None:
            self._locations.append(np.asarray(estimate, dtype=float).copy())
        self._pending.append(z)
        pts = np.asarray(self._pending[-self.confirm:])
        if len(pts) == self.confirm and self._agree(pts):
            self._locations.clear()
            self._locations.extend(pts)
            self._pending.clear()
            return pts
        return None

    def _agree(self, pts):
        """Whether consecutive outliers are one dot: within ``min_band`` of a straight path at constant
        speed through them (from three on; of their mean for fewer), so that a dot moving faster than
        ``min_band`` a frame is established too."""
        if len(pts) < 3:
            return bool(np.all(np.abs(pts - pts.mean(axis=0)) <= self.min_band))
        t = np.arange(len(pts)) - (len(pts) - 1) / 2
        slope = (t[:, None] * (pts - pts.mean(axis=0))).sum(axis=0) / (t**2).sum()
        return bool(np.all(np.abs(pts - pts.mean(axis=0) - t[:, None] * slope) <= self.min_band))
