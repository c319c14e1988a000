"""Two-dot target tracker (Fig. 4): radial correction, SORT, per-dot Kalman filters, and the target
similarity against a reference pair. The spec is ``docs/kalman_sort.md``."""

from dataclasses import dataclass

import numpy as np

from heliovision.sw.kalman import DotFilter
from heliovision.sw.similarity import Similarity, two_point_similarity
from heliovision.sw.sort import OutlierGate

DOTS = ("red", "cyan")

# Dot status in a frame.
INLIER, OUTLIER, MISSING = "inlier", "outlier", "missing"

#: Frames both dots may be untrusted (missing or outliers) before the target is lost: 0.5 s at 30 fps.
COAST_FRAMES = 15
#: Frames one dot may be untrusted while the other is an inlier before that dot is lost: 5 s at 30 fps.
DOT_COAST_FRAMES = 150
#: Pixels beyond the image edge a measurement may lie: measurement noise of a centre on the edge.
BOUND_MARGIN = 2.0


@dataclass(frozen=True)
class TargetEstimate:
    """One frame of the tracker.

    Attributes
    ----------
    positions : dict
        Dot name -> filtered ``(x, y)`` or None before the dot was first seen.
    status : dict
        Dot name -> ``"inlier"``, ``"outlier"`` or ``"missing"``.
    valid : bool
        Whether ``similarity`` is defined.
    reason : str
        ``"ok"`` or why not.
    similarity : Similarity or None
        Maps the reference pair to the current pair: ``scale`` (relative size, i.e. inverse
        altitude ratio), ``theta`` (heading change), ``tx, ty``.
    center : tuple or None
        Midpoint of the two dots (the position for the controller).
    coasting : dict
        Dot name -> consecutive frames the dot has not been an inlier (0 when it is one).
    lost : dict
        Dot name -> whether the dot has no estimate in this frame: never acquired, or dropped after a
        coasting limit.
    rejected : dict
        Dot name -> whether a measurement was given but refused as outside the image (it then counts
        as missing).
    """

    positions: dict
    status: dict
    valid: bool
    reason: str
    similarity: Similarity | None
    center: tuple | None
    coasting: dict = None
    lost: dict = None
    rejected: dict = None


def target_similarity(reference, current):
    """Exact similarity taking the reference dot pair to the current pair.

    Parameters
    ----------
    reference, current : array_like, shape (2, 2)
        ``[[x_red, y_red], [x_cyan, y_cyan]]``.

    Returns
    -------
    Similarity or None
        None when the two dots of either pair coincide.
    """
    ref, cur = np.asarray(reference, dtype=float), np.asarray(current, dtype=float)
    if ref.shape != (2, 2) or cur.shape != (2, 2):
        raise ValueError("reference and current must be 2x2 arrays of dot positions")
    rz, cz = ref[:, 0] + 1j * ref[:, 1], cur[:, 0] + 1j * cur[:, 1]
    a, b = two_point_similarity(rz[0], rz[1], cz[0], cz[1])
    if not np.isfinite(a) or abs(a) == 0:
        return None
    return Similarity.from_complex(complex(a), complex(b))


class TargetTracker:
    """Tracks the red and cyan dots of the target frame by frame.

    Parameters
    ----------
    reference : array_like, shape (2, 2), optional
        Reference dot positions ``[[x_red, y_red], [x_cyan, y_cyan]]`` (undistorted) that the
        target similarity is measured against; None reports no similarity.
    undistort : RadialModel, optional
        Radial correction applied to the measurements first (§V.B).
    q : float
        Process noise of the dot filters (pixels² per frame).
    r_inlier, r_outlier : float
        Measurement variance (pixels²) for an accepted location and for one SORT calls an outlier;
        the large value makes the filter trust the outlier little without dropping the track.
    window, n_sigma, min_band :
        SORT parameters, see :class:`heliovision.sw.sort.OutlierGate`.
    borrow : {"frame", "eq16"}
        How a dot that is missing or an outlier moves when the other dot is trusted. ``"eq16"``: by
        the other dot's Eq. (15) velocity at frame j-1, as the paper. ``"frame"`` (default): by the
        other dot's estimated displacement over the current frame, which keeps the dots' offset
        fixed; Eq. (15) lags about 2.5 frames, so under acceleration the paper's rule drifts.
    """

    def __init__(self, reference=None, undistort=None, q=4.0, r_inlier=4.0, r_outlier=1e4,
                 window=20, n_sigma=3.0, min_band=10.0, borrow="frame", image_size=(640, 480),
                 coast_frames=COAST_FRAMES, dot_coast_frames=DOT_COAST_FRAMES):
        if borrow not in ("frame", "eq16"):
            raise ValueError(f"borrow must be 'frame' or 'eq16', got {borrow!r}")
        if image_size is not None and not (len(image_size) == 2 and all(v > 0 for v in image_size)):
            raise ValueError(f"image_size must be (width, height) > 0 or None, got {image_size!r}")
        if coast_frames < 0 or dot_coast_frames < 0:
            raise ValueError("coasting limits must be >= 0")
        self.borrow = borrow
        self.reference = None if reference is None else np.asarray(reference, dtype=float)
        if self.reference is not None and self.reference.shape != (2, 2):
            raise ValueError("reference must be a 2x2 array of dot positions")
        self.undistort = undistort
        self.image_size = None if image_size is None else (float(image_size[0]), float(image_size[1]))
        self.coast_frames, self.dot_coast_frames = int(coast_frames), int(dot_coast_frames)
        self.r = {INLIER: float(r_inlier), OUTLIER: float(r_outlier)}
        self.filters = {d: DotFilter(q=q) for d in DOTS}
        self.gates = {d: OutlierGate(window, n_sigma, min_band) for d in DOTS}
        self.coasting = dict.fromkeys(DOTS, 0)
        self._dropped = dict.fromkeys(DOTS, False)     # lost by a coasting limit, not yet seen again
        self._both = 0                                  # consecutive frames with neither dot an inlier

    def _inside(self, z):
        """Whether a raw measurement lies in the image (pixel centres -0.5 .. W-0.5, plus a margin)."""
        if self.image_size is None:
            return True
        lo = -0.5 - BOUND_MARGIN
        return bool(lo <= z[0] <= self.image_size[0] - 0.5 + BOUND_MARGIN
                    and lo <= z[1] <= self.image_size[1] - 0.5 + BOUND_MARGIN)

    def step(self, red=None, cyan=None):
        """Process one frame's dot centres (None where a dot was not detected), in image pixels.

        A centre outside the image (``image_size``) cannot be a detection and counts as missing, with
        ``rejected`` set: a finite but absurd value (1e6, 1e308) must not drag the estimate. A dot
        untrusted (missing or outlier) for more than ``dot_coast_frames`` frames while the other is an
        inlier, or both untrusted for more than ``coast_frames``, is lost: its filter and SORT window
        are reset and the next measurement starts it again.

        Returns
        -------
        TargetEstimate
        """
        meas, rejected = {}, dict.fromkeys(DOTS, False)
        for name, z in zip(DOTS, (red, cyan), strict=True):
            if z is not None:
                z = np.asarray(z, dtype=float)
                if z.shape != (2,) or not np.all(np.isfinite(z)):
                    raise ValueError(f"{name} must be a finite (x, y) pair or None, got {z!r}")
                if not self._inside(z):
                    rejected[name], z = True, None
                elif self.undistort is not None:
                    z = self.undistort.undistort(z[None])[0]
            meas[name] = z
        velocity = {d: self.filters[d].velocity() for d in DOTS}
        status = {d: MISSING if meas[d] is None else OUTLIER if self._outlier(d, meas[d], velocity[d]) else INLIER
                  for d in DOTS}
        before = {d: self.filters[d].t for d in DOTS}
        # Trusted dots first, so that an untrusted one can borrow their motion in this frame.
        for d in sorted(DOTS, key=lambda d: status[d] != INLIER):
            other = DOTS[1 - DOTS.index(d)]
            f = self.filters[d]
            if status[d] == INLIER or status[other] != INLIER:
                delta = velocity[d]
            elif self.borrow == "eq16" or before[other] is None:
                delta = velocity[other]  # Eq. (16)
            else:
                delta = self.filters[other].t - before[other]
            f.predict(delta)
            if meas[d] is not None:
                f.update(meas[d], self.r[status[d]])
            track = None
            if f.initialised:
                track = self.gates[d].push(meas[d] if meas[d] is not None else f.t, status[d] == OUTLIER, f.t)
            if track is not None:
                # SORT established a new track from agreeing outliers: the filter restarts on it, since
                # its estimate and Eq. (15) history belong to the place the dot has left.
                f.restart(track)
            f.commit()
        self._coast(status)
        return self._estimate(status, rejected)

    def _outlier(self, d, z, velocity):
        """SORT's range test (§V.C), except that a location within ``min_band`` of the filter's own
        prediction is no outlier: the window's mean lags a moving dot, and at a turn the range test
        alone flags correct locations for frames on end."""
        if not self.gates[d].is_outlier(z):
            return False
        t = self.filters[d].t
        return t is None or bool(np.any(np.abs(z - (t + velocity)) > self.gates[d].min_band))

    def _coast(self, status):
        for d in DOTS:
            self.coasting[d] = 0 if status[d] == INLIER else self.coasting[d] + 1
        self._both = self._both + 1 if all(status[d] != INLIER for d in DOTS) else 0
        for d in DOTS:
            if self.filters[d].initialised and (self.coasting[d] > self.dot_coast_frames
                                                or self._both > self.coast_frames):
                self.filters[d].reset()
                self.gates[d].clear()
                self._dropped[d] = True
            elif self.filters[d].initialised:
                self._dropped[d] = False

    def _estimate(self, status, rejected):
        pos = {d: None if self.filters[d].t is None else tuple(float(v) for v in self.filters[d].t)
               for d in DOTS}
        extra = {"coasting": dict(self.coasting), "lost": {d: pos[d] is None for d in DOTS},
                 "rejected": rejected}
        if pos["red"] is None or pos["cyan"] is None:
            lost = [d for d in DOTS if self._dropped[d]]
            reason = f"lost: {' and '.join(lost)} untrusted beyond the coasting limit" if lost \
                else "dot not yet acquired"
            return TargetEstimate(pos, status, False, reason, None, None, **extra)
        center = tuple((np.add(pos["red"], pos["cyan"]) / 2).tolist())
        if self.reference is None:
            return TargetEstimate(pos, status, False, "no reference pair", None, center, **extra)
        sim = target_similarity(self.reference, [pos["red"], pos["cyan"]])
        if sim is None:
            return TargetEstimate(pos, status, False, "dots coincide", None, center, **extra)
        return TargetEstimate(pos, status, True, "ok", sim, center, **extra)
