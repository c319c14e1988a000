"""Per-dot Kalman filter of §V.D: state (x, y), H = I, the scalar update of Eq. (14) and the
prediction of Eqs. (15)–(16). The spec is ``docs/kalman_sort.md``."""

from collections import deque

import numpy as np

# Eq. (15) differences the estimate with the one four frames earlier.
VELOCITY_LAG = 4


class DotFilter:
    """Kalman filter of one dot's image position; x and y are filtered independently (Eq. 14).

    Parameters
    ----------
    q : float
        Process noise variance added per prediction (pixels²); covers the error of the
        constant-velocity guess of Eq. (15).
    p0 : float
        Variance of the first estimate, taken from the first measurement (pixels²).

    Attributes
    ----------
    t : numpy.ndarray or None
        Current estimate ``(x, y)``; None until the first measurement.
    p : numpy.ndarray
        Diagonal of the estimate covariance ``(p11, p22)``.
    """

    def __init__(self, q=4.0, p0=16.0):
        if not (q >= 0 and p0 > 0):
            raise ValueError(f"need q >= 0 and p0 > 0, got q={q}, p0={p0}")
        self.q, self.p0 = float(q), float(p0)
        self.t = None
        self.p = np.full(2, self.p0)
        self._history = deque(maxlen=VELOCITY_LAG + 1)

    def reset(self):
        """Forget the estimate and its history (the dot is lost; the next measurement restarts it)."""
        self.t = None
        self.p = np.full(2, self.p0)
        self._history.clear()

    def restart(self, points):
        """Start again on a track of consecutive locations (oldest first): the estimate is the newest,
        and they are the history Eq. (15) takes its velocity from."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.reset()
        self.t = points[-1].copy()
        for pt in points[-(VELOCITY_LAG + 1):-1]:
            self._history.append(pt.copy())

    @property
    def initialised(self):
        """Whether the filter has an estimate."""
        return self.t is not None

    def velocity(self):
        """Eq. (15): ``(t_j - t_{j-4}) / 4`` from the estimates; with fewer than five estimates, the
        difference over the frames available (zero with one)."""
        if len(self._history) < 2:
            return np.zeros(2)
        return (self._history[-1] - self._history[0]) / (len(self._history) - 1)

    def predict(self, delta):
        """Prediction step: move the estimate by ``delta`` (Eq. 16) and grow its variance by q."""
        if self.t is None:
            return
        self.t = self.t + np.asarray(delta, dtype=float)
        self.p = self.p + self.q

    def update(self, z, r):
        """Scalar update of Eq. (14) with measurement ``z = (x, y)`` of variance ``r`` (pixels²).

        The first measurement initialises the estimate.
        """
        z = np.asarray(z, dtype=float)
        if self.t is None:
            self.t, self.p = z.copy(), np.full(2, self.p0)
            return
        s = self.p + r
        k = self.p / s
        self.t = self.t + k * (z - self.t)
        self.p = self.p - k * self.p

    def commit(self):
        """End the frame: remember the estimate for Eq. (15)."""
        if self.t is not None:
            self._history.append(self.t.copy())
