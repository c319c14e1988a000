"""The processor-side loop: per frame, the sensor's results in, drift and target estimates and the
autopilot's packets out (Fig. 1, §IV.C, §V). Spec: ``docs/processor.md``.

::

    from heliovision.sw import processor, sensor
    frames = sensor.read_frames(["flight.mp4"])
    run = sensor.run(frames)
    loop = processor.Processor(width, height)
    for frame in run.frames:
        out = loop.step(frame)          # out.drift, out.accumulated, out.target, out.packets

Drift: :mod:`heliovision.sw.drift` (match gating, RANSAC similarity, accumulation). Target: the
streaks' connected components (:mod:`heliovision.sw.components`); per target class the largest
component that does not touch the image border is the dot (a dot cut by the border has no true
centre: counted missing until it is whole); its centroid is the measurement; the tracker
(:mod:`heliovision.sw.target`) undistorts it with the calibration, gates it by SORT and filters it;
the target similarity is measured against the reference pair, by default the first frame in which
both dots are inliers. Packets: a ``TYPE_DRIFT`` packet for each frame after the first, then a
``TYPE_TARGET`` packet, sequence numbers counting up from 0 (``docs/autopilot_link.md``).
"""

import dataclasses

import numpy as np

from heliovision.sw import autopilot_link
from heliovision.sw import drift as _drift
from heliovision.sw.components import connected_components
from heliovision.sw.target import DOTS, INLIER, TargetTracker


@dataclasses.dataclass(frozen=True)
class Settings:
    """Parameters of the loop.

    Attributes
    ----------
    drift : heliovision.sw.drift.Settings
        Gating and RANSAC.
    classes : tuple of int
        Colour classes of the red and the cyan dot (the classes file's order; default 0 and 1).
    min_mass : int
        Components with fewer pixels are noise, never a dot.
    undistort : heliovision.sw.undistort.RadialModel or None
        Calibration (``heliovision calibrate``); None: no correction.
    reference : array_like or None
        Reference dot pair ``[[x_red, y_red], [x_cyan, y_cyan]]`` (undistorted); None: the filtered pair
        of the first frame in which both dots are inliers (that frame reports "no reference pair").
    target : bool
        Run the target path (False: drift only, and no target packets).
    r_inlier : float
        Variance of a dot's measured centre (pixels²): a blob's centroid is good to a few tenths of a
        pixel (measured on rendered dots, ``tb/test_processor.py``), so 1 px² lets the filter follow
        a turning dot; the tracker's own default (4) assumes a 2 px error.
    guided : bool
        Guided search: after each valid pair, set the correlator's search offset for the next pair
        to that pair's motion (:func:`heliovision.sw.drift.guide_offset`: each feature's search area
        centred where the pair's similarity moves it), so that motion beyond the search area's ±12
        rows and ±28 columns is tracked once one pair was found, also at the sides of a turn.
    """

    drift: _drift.Settings = dataclasses.field(default_factory=_drift.Settings)
    classes: tuple = (0, 1)
    min_mass: int = 12
    undistort: object = None
    reference: object = None
    target: bool = True
    r_inlier: float = 1.0
    guided: bool = False


@dataclasses.dataclass(frozen=True)
class Dot:
    """The measurement of one dot in one frame: its component's centroid, mass and bounding box."""

    x: float
    y: float
    mass: int
    box: tuple          # (col_min, row_min, col_max, row_max)


@dataclasses.dataclass(frozen=True)
class FrameResult:
    """What the loop produced for one frame.

    Attributes
    ----------
    k : int
        Frame index.
    drift : heliovision.sw.drift.PairResult or None
        The pair ``k-1 → k`` (None for the first frame).
    accumulated : dict
        :meth:`heliovision.sw.drift.Accumulator.to_dict` after this frame.
    dots : dict
        Dot name -> :class:`Dot` measured in this frame, or None.
    target : heliovision.sw.target.TargetEstimate or None
        The tracker's estimate (None when the target path is off).
    packets : bytes
        The autopilot packets of this frame, framed.
    """

    k: int
    drift: object
    accumulated: dict
    dots: dict
    target: object
    packets: bytes


def find_dots(streaks, width, height, classes=(0, 1), min_mass=12):
    """The target's dots in one frame's streak records: per class of ``classes`` (red, cyan), the
    largest component that does not touch the image border, or None.

    Returns
    -------
    dict
        ``{"red": Dot or None, "cyan": Dot or None}``.
    """
    comps = connected_components(streaks, min_mass=min_mass) if len(streaks) else []
    out = {}
    for name, cls in zip(DOTS, classes, strict=True):
        whole = [c for c in comps if c.cls == cls and c.col_min > 0 and c.row_min > 0
                 and c.col_max < width - 1 and c.row_max < height - 1]
        best = max(whole, key=lambda c: c.mass, default=None)
        out[name] = None if best is None else Dot(float(best.centroid[0]), float(best.centroid[1]), int(best.mass),
                                                  (best.col_min, best.row_min, best.col_max, best.row_max))
    return out


class Processor:
    """The per-frame loop over one camera's frames (one instance per sequence).

    Parameters
    ----------
    width, height : int
        Frame size.
    settings : Settings, optional
    """

    def __init__(self, width, height, settings=None):
        self.width, self.height = int(width), int(height)
        self.settings = settings or Settings()
        self.accumulator = _drift.Accumulator(self.width, self.height)
        ref = self.settings.reference
        self.tracker = TargetTracker(reference=ref, undistort=self.settings.undistort,
                                     image_size=(self.width, self.height), r_inlier=self.settings.r_inlier)
        self._auto_reference = ref is None
        self._sequence = 0
        self._started = False
        #: The search offset (dx, dy, p, q) the processor sets for the next pair: 0 unless guided,
        #: then the motion of the last valid pair (kept over invalid pairs).
        self.search_offset = (0, 0, 0, 0)

    def _packet(self, report):
        data = autopilot_link.encode(report, self._sequence)
        self._sequence += 1
        return data

    def step(self, frame):
        """Process one :class:`heliovision.hdl.model.sensor.Frame`; returns a :class:`FrameResult`."""
        packets = b""
        pair = None
        if self._started:
            # The features of frame k-1, as the processor knows them: every one the correlator took
            # gave a pair or was skipped (template outside the frame); an RTL run reports no list.
            features = len(frame.matches) + int(frame.skipped)
            pair = _drift.estimate_pair(frame.k, frame.matches, features, self.width, self.height,
                                        self.settings.drift, frame.search_offset)
            self.accumulator.add(pair.similarity if pair.valid else None)
            if self.settings.guided and pair.valid:
                self.search_offset = _drift.guide_offset(pair.similarity, self.width, self.height)
            packets += self._packet(drift_report(pair))
        self._started = True
        dots, target = dict.fromkeys(DOTS), None
        if self.settings.target:
            dots = find_dots(frame.streaks, self.width, self.height, self.settings.classes, self.settings.min_mass)
            target = self.tracker.step(*[None if dots[d] is None else (dots[d].x, dots[d].y) for d in DOTS])
            if self._auto_reference and self.tracker.reference is None and \
                    all(target.status[d] == INLIER for d in DOTS):
                # From the next frame on, the target similarity is measured against this pair.
                self.tracker.reference = np.array([target.positions[d] for d in DOTS])
            packets += self._packet(autopilot_link.TargetReport.from_estimate(target))
        return FrameResult(frame.k, pair, self.accumulator.to_dict(), dots, target, packets)


def drift_report(pair):
    """The :class:`heliovision.sw.autopilot_link.DriftReport` of a :class:`heliovision.sw.drift.PairResult`."""
    s = pair.similarity
    numbers = (s.scale, s.theta, s.tx, s.ty) if pair.valid else (0.0,) * 4
    return autopilot_link.DriftReport(pair.valid, *numbers, min(pair.inliers, 0xFFFF),
                                      min(pair.gates["ok"], 0xFFFF))


def target_dict(estimate, dots):
    """JSON-ready fields of a frame's target (``docs/cli.md``, ``heliovision track``)."""
    if estimate is None:
        return None
    sim = estimate.similarity
    out = {"valid": estimate.valid, "reason": estimate.reason,
           "scale": None if sim is None else sim.scale,
           "rotation_deg": None if sim is None else sim.rotation_deg,
           "tx": None if sim is None else sim.tx, "ty": None if sim is None else sim.ty,
           "center": None if estimate.center is None else list(estimate.center)}
    for d in DOTS:
        m = dots.get(d)
        out[d] = {"raw": None if m is None else [m.x, m.y], "mass": None if m is None else m.mass,
                  "filtered": None if estimate.positions[d] is None else list(estimate.positions[d]),
                  "status": estimate.status[d], "predicted": estimate.status[d] != INLIER,
                  "lost": estimate.lost[d], "rejected": estimate.rejected[d], "coasting": estimate.coasting[d]}
    return out


def process(frames, config=None, settings=None, backend="model", chunk=16, budget=None):
    """The sensor and the loop over a sequence of RGB frames, one :class:`FrameResult` at a time.

    The sensor runs on chunks of ``chunk`` frames, so that results come while the sequence is long,
    and ``frames`` may be a generator (the frames need not all be in memory): the model as a
    :class:`heliovision.sw.sensor.ModelStream`, which keeps the previous frame's gray image and
    features for the next pair; an RTL backend as a :func:`heliovision.sw.sensor.run` of each chunk
    with the last frame of the chunk before.

    Parameters
    ----------
    frames : iterable of numpy.ndarray
        RGB frames ``(H, W, 3)`` uint8, all of one size.
    config : heliovision.sw.sensor.Config, optional
    settings : Settings, optional
    backend : str
        The sensor's backend (``"model"``, ``"icarus"``, ``"verilator"``).
    budget : heliovision.sw.budget.FeatureBudget, optional
        Choose each frame's Harris threshold from the previous frame's candidate histogram, or its
        feature count where the sensor reports no histogram or ``budget.histogram`` is False (the
        frames then go to the sensor one at a time; an RTL backend sees each pair at the later
        frame's threshold, the model at the thresholds each frame had).

    With ``settings.guided`` the frames also go to the sensor one at a time, each pair with the
    search offset the loop set after the pair before it, as a processor that writes SEARCH_OFFSET and
    SEARCH_LINEAR after reading pair (k−2, k−1) has them used for pair (k−1, k) (``docs/sensor.md``).

    Yields
    ------
    FrameResult
    """
    from heliovision.sw import sensor

    loop, previous, base, batch = None, None, 0, []
    config = config or sensor.Config()
    guided = settings is not None and settings.guided
    if budget is not None:
        budget.threshold = config.threshold
    stepwise = budget is not None or guided           # each frame's configuration follows the last
    if stepwise:
        chunk = 1
    # The model keeps the previous frame's state between chunks; an RTL run starts from the
    # previous frame again (its results for it are dropped).
    stream = sensor.ModelStream() if backend == "model" else None

    def flush():
        nonlocal previous, base
        cfg = config
        if budget is not None:
            cfg = dataclasses.replace(cfg, threshold=budget.threshold)
        if guided:
            cfg = dataclasses.replace(cfg, search_offset=loop.search_offset)
        if stream is not None:
            out = [stream.step(rgb, cfg) for rgb in batch]
        else:
            given = ([previous] if previous is not None else []) + batch
            out = sensor.run(given, cfg, backend=backend).frames[len(given) - len(batch):]
        if budget is not None:
            # The count and, when the sensor reports it (the model, or registers HARRIS_HIST_k as
            # read), the candidate histogram of the frame: one frame then suffices to settle.
            last = out[-1]
            budget.update(len(last.features) if last.features is not None
                          else last.counters.get("HARRIS_FRAME_FEATURES", budget.target),
                          last.histogram if budget.histogram else None)
        results = []
        for f in out:
            f = dataclasses.replace(f, k=base)
            base += 1
            results.append(loop.step(f))
        previous = batch[-1]
        batch.clear()
        return results

    for rgb in frames:
        rgb = np.asarray(rgb)
        if loop is None:
            loop = Processor(rgb.shape[1], rgb.shape[0], settings)
        batch.append(rgb)
        if len(batch) >= chunk:
            yield from flush()
    if batch:
        yield from flush()
