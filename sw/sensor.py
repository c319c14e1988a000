"""The whole sensor on a sequence of frames: per frame, what the processor reads (``docs/sensor.md``).

This is the API the drift and target software builds on::

    from heliovision.sw import sensor
    frames = sensor.read_frames(["flight.mp4"])          # or image files, a directory, a glob
    for result in sensor.run(frames, sensor.Config()).frames:
        result.matches, result.streaks, result.counters

``backend="model"`` runs the golden model (``heliovision.hdl.model.sensor``); ``"icarus"`` and
``"verilator"`` simulate the integrated RTL and return what a processor read through its bus.
"""

import dataclasses
import glob
import os

import numpy as np

from heliovision.hdl.model import matcher
from heliovision.hdl.model import sensor as model
from heliovision.hdl.model.harris import DEFAULT_THRESHOLD

#: Video containers handed to OpenCV's ``VideoCapture``; anything else is read as an image.
VIDEO_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")
#: Frames read from one source at most, so that a mistaken path cannot fill the memory.
MAX_FRAMES = 100_000


@dataclasses.dataclass
class Config:
    """The sensor's configuration: Harris ``threshold``, the colour classes, as ``classes`` (class
    dicts as in a classes file, ``docs/cli.md``) or as a threshold ``table`` and ``enable`` mask
    (:func:`heliovision.sw.classes.read_classes`; neither: the paper's red and cyan), and the
    correlator's ``search_offset`` (dx, dy) or (dx, dy, p, q) (registers SEARCH_OFFSET and
    SEARCH_LINEAR, ``docs/matcher.md``)."""

    threshold: int = DEFAULT_THRESHOLD
    classes: list = None
    table: np.ndarray = None
    enable: int = None
    search_offset: tuple = (0, 0)

    def model_config(self):
        from heliovision.hdl.model.colour_class import threshold_table
        from heliovision.sw.classes import DEFAULT_CLASSES, read_classes

        if self.table is not None:
            table, enable = np.asarray(self.table), int(self.enable)
        elif self.classes is not None:
            table, enable = threshold_table(self.classes)
        else:
            _, table, enable = read_classes(str(DEFAULT_CLASSES))
        return model.Config(self.threshold, table, enable, matcher.check_offset(self.search_offset))


@dataclasses.dataclass
class Run:
    """The result of :func:`run`.

    Attributes
    ----------
    frames : list of :class:`heliovision.hdl.model.sensor.Frame`
        One per input frame: the matches of pair (k−1, k), the streaks of frame k, and ``counters``
        (the status registers; from an RTL backend, as the processor read them after frame k's
        streaks; ``features`` is then ``None``, the processor does not read feature positions).
    backend : str
    tap : list of numpy.ndarray
        The frames of the image tap (``tap=`` of :func:`run`), ``(H, W)`` or ``(H, W, 3)`` for HSV.
    simulation : dict or None
        Cycles, seconds and protocol violations of an RTL run.
    """

    frames: list
    backend: str
    tap: list = dataclasses.field(default_factory=list)
    simulation: dict = None


def _expand(source):
    if os.path.isdir(source):
        return sorted(os.path.join(source, n) for n in os.listdir(source)
                      if not n.startswith(".") and os.path.isfile(os.path.join(source, n)))
    if any(c in source for c in "*?["):
        return sorted(glob.glob(source))
    return [source]


def read_frames(sources, limit=MAX_FRAMES):
    """RGB frames ``(H, W, 3)`` uint8 from image files, directories, globs and videos, in order.

    Raises :class:`heliovision.sw.cli.CommandError` for a source that names nothing, an unreadable
    image or video, or frames of different sizes.
    """
    from heliovision.sw.cli import CommandError
    from heliovision.sw.imageio import load_rgb

    frames = []
    for source in sources:
        paths = _expand(source)
        if not paths:
            raise CommandError(f"{source}: no such file, or a directory or glob with no files")
        for path in paths:
            if path.lower().endswith(VIDEO_SUFFIXES):
                frames += _video(path, limit - len(frames))
            else:
                frames.append(load_rgb(path))
            if frames and frames[-1].shape != frames[0].shape:
                h, w = frames[-1].shape[:2]
                raise CommandError(f"{path}: frame of {w}x{h}, but the first frame is "
                                   f"{frames[0].shape[1]}x{frames[0].shape[0]}")
            if len(frames) >= limit:
                return frames[:limit]
    return frames


def _video(path, limit):
    import cv2

    from heliovision.sw.cli import CommandError

    if not os.path.isfile(path):
        raise CommandError(f"{path}: no such file")
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise CommandError(f"cannot read video {path}")
    frames = []
    try:
        while len(frames) < limit:
            ok, bgr = capture.read()
            if not ok:
                break
            frames.append(np.ascontiguousarray(bgr[..., ::-1]))
    finally:
        capture.release()
    if not frames:
        raise CommandError(f"video {path} has no frame OpenCV can decode")
    return frames


#: The system clock the frame rate is counted in (the paper's 100 MHz).
CLOCK_HZ = 100_000_000


def run(frames, config=None, backend="model", groups=matcher.GROUPS, lanes=4, tap=None, fps=30.0, **params):
    """The sensor on ``frames`` (a sequence of equal-size RGB arrays): a :class:`Run`; frames that
    are not uint8 ``(H, W, 3)`` of one shape, an unknown backend or tap image raise ``ValueError``.

    Parameters
    ----------
    frames : sequence of numpy.ndarray
        ``(H, W, 3)`` uint8 frames, all of one size.
    config : Config, or a list of one per frame (model only: the configuration each frame is
        admitted with, as a processor that changes it between frames sets it; entry k's
        ``search_offset`` is the one of pair (k−1, k), :class:`heliovision.hdl.model.sensor.Config`)
    backend : {"model", "icarus", "verilator"}
    groups, lanes : int
        Correlator organisation of the RTL (the model's results do not depend on it).
    tap : str, optional
        An image of :data:`heliovision.hdl.regs.TAP_SOURCES` to collect from the tap port.
    fps : float
        RTL: the camera's frame rate at :data:`CLOCK_HZ`; a frame starts no sooner than a frame
        period after the previous one (0: as soon as the sensor takes it). A correlator slower than
        the frames skips pairs (counted in STORE_SKIPPED; those frames have no matches).
    params
        Further :class:`heliovision.hdl.sim.harness.SensorRun` parameters (FIFO depths).
    """
    from heliovision.hdl.regs import TAP_SOURCES
    from heliovision.sw.backend import BACKENDS

    config = config or Config()
    frames = [np.asarray(f) for f in frames]
    if not frames:
        raise ValueError("no frames")
    bad = [k for k, f in enumerate(frames) if not _is_frame(f, frames[0].shape)]
    if bad:
        raise ValueError(_bad_frame(bad[0], frames[bad[0]], frames[0].shape))
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: one of {', '.join(BACKENDS)}")
    if tap is not None and tap not in TAP_SOURCES:
        raise ValueError(f"tap {tap!r}: one of {', '.join(TAP_SOURCES)}")
    if isinstance(config, (list, tuple)):
        if backend != "model" or len(config) != len(frames):
            raise ValueError("one configuration per frame needs the model backend and one per frame")
        cfgs = [c.model_config() for c in config]
        return Run(model.run(frames, cfgs), backend, [model.tap_image(f, c, tap) for f, c in zip(frames, cfgs)]
                   if tap else [])
    if backend == "model":
        cfg = config.model_config()
        return Run(model.run(frames, cfg), backend, [model.tap_image(f, cfg, tap) for f in frames] if tap else [])
    from heliovision.sw.backend import run_rtl, simulation_report

    frame_cycles = round(CLOCK_HZ / fps) if fps else 0
    cap = run_rtl(backend, "sensor", frames, writes(config, tap), groups=groups, lanes=lanes,
                  frame_cycles=frame_cycles, **params)
    h, w = frames[0].shape[:2]
    results = served(cap.records["reads"], len(frames), w, h)
    for f in results:               # written before the first frame: every pair was matched with it
        f.search_offset = matcher.check_offset(config.search_offset)
    return Run(results, backend,
               tap_frames(cap.records["tap"], w, h, tap) if tap else [], simulation_report(cap))


def _is_frame(frame, shape):
    return frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.shape == shape


def _bad_frame(k, frame, shape):
    return (f"frame {k}: {frame.dtype} {frame.shape}; frames must be uint8 (H, W, 3), all of the first "
            f"frame's shape {shape}")


class ModelStream:
    """The model backend of :func:`run` fed one frame at a time: :meth:`step` returns the frame's
    :class:`heliovision.hdl.model.sensor.Frame`. The previous frame's gray image and features are
    kept for the pair, where a :func:`run` of each new frame together with the previous one would
    put the previous one through every model again."""

    def __init__(self):
        self._stream, self._shape = model.Stream(), None

    def step(self, rgb, config=None):
        """The next frame ``rgb`` with ``config`` (a :class:`Config`; its ``search_offset`` is the
        one of the pair the frame closes); ``ValueError`` as :func:`run` for a frame that is not
        uint8 ``(H, W, 3)`` of the first frame's shape."""
        rgb = np.asarray(rgb)
        if self._shape is None:
            self._shape = rgb.shape
        if not _is_frame(rgb, self._shape):
            raise ValueError(_bad_frame(self._stream.k, rgb, self._shape))
        return self._stream.step(rgb, (config or Config()).model_config())


def writes(config, tap=None):
    """The processor's configuration writes for ``config``: ``(register, value)`` pairs."""
    from heliovision.hdl.regs import IRQ_CAUSES, TAP_SOURCES

    cfg = config.model_config()
    out = [("THRESHOLD", cfg.threshold)]
    for k, (hl, hh, sl, sh, vl, vh) in enumerate(np.asarray(cfg.table).tolist()):
        out += [(f"CLASS{k}_HS", hl | hh << 8 | sl << 16 | sh << 24), (f"CLASS{k}_V", vl | vh << 8)]
    out += [("CLASS_ENABLE", cfg.enable), ("TAP", TAP_SOURCES.index(tap) + 1 if tap else 0),
            *offset_writes(cfg.search_offset), ("IRQ_ENABLE", (1 << IRQ_CAUSES) - 1)]
    return out


def offset_writes(offset):
    """The SEARCH_OFFSET and SEARCH_LINEAR writes for the search offset ``(dx, dy, p, q)`` (two's
    complement fields)."""
    from heliovision.hdl.regs import BY_NAME

    dx, dy, p, q = offset
    (fdx, fdy), (fp, fq) = BY_NAME["SEARCH_OFFSET"].fields, BY_NAME["SEARCH_LINEAR"].fields
    return [("SEARCH_OFFSET", fdx.put(dx) | fdy.put(dy)), ("SEARCH_LINEAR", fp.put(p) | fq.put(q))]


def served(reads, n_frames, width, height):
    """Per-frame results from the words a :class:`heliovision.hdl.sim.processor.BusProcessor` read.

    A service starts with the read of IRQ_PENDING and ends with its snapshot of the status registers.
    The records of a pair are the next MATCH_FRAME_MATCHES minus newly lost ones in the order popped;
    those of a frame's streaks, the next COLOUR_COUNT minus newly lost ones.
    """
    from heliovision.hdl import regs
    from heliovision.hdl.model import matcher
    from heliovision.hdl.sim.payload import unpack
    from heliovision.hdl.sim.processor import SNAPSHOT
    from heliovision.hdl.ssd_group import MatchLayout
    from heliovision.hdl.streak import StreakLayout

    name = {r.offset: r.name for r in regs.REGISTERS}
    match_words, streak_words = [], []
    frames = [model.Frame(k, np.zeros(0, matcher.PAIR_DTYPE), 0, _streaks(unpack(StreakLayout(width, height), [])),
                          None) for k in range(n_frames)]
    last = dict.fromkeys(SNAPSHOT, 0)
    pending, snapshot = 0, {}
    for offset, value in zip(reads["offset"].tolist(), reads["value"].tolist()):
        reg = name[offset]
        if reg == "IRQ_PENDING":
            pending, snapshot = value, {}
        elif reg == "MATCH_DATA":
            match_words.append(value)
        elif reg == "STREAK_DATA":
            streak_words.append(value)
        elif reg in SNAPSHOT:
            snapshot[reg] = value
            if reg != SNAPSHOT[-1]:
                continue
            hist = histogram(snapshot)          # of whichever frame Harris last completed
            if hist is not None and hist[0]:
                j = _frame_of(hist[0], snapshot.get("COLOUR_FRAMES", 0), n_frames)
                if j is not None:
                    frames[j].histogram = hist[1]
            if pending & 1 and snapshot["MATCH_FRAME"] + 1 < n_frames:
                k = snapshot["MATCH_FRAME"] + 1
                n = snapshot["MATCH_FRAME_MATCHES"] - (snapshot["MATCH_LOST"] - last["MATCH_LOST"])
                recs = [sum(v << (32 * j) for j, v in enumerate(match_words[i:i + regs.MATCH_WORDS]))
                        for i in range(0, n * regs.MATCH_WORDS, regs.MATCH_WORDS)]
                del match_words[:n * regs.MATCH_WORDS]
                frames[k].matches = _pairs(unpack(MatchLayout(), recs))
                frames[k].skipped = snapshot["MATCH_SKIPPED"] - last["MATCH_SKIPPED"]
            if pending & 2 and 0 < snapshot["COLOUR_FRAMES"] <= n_frames:
                k = snapshot["COLOUR_FRAMES"] - 1
                n = snapshot["COLOUR_COUNT"] - (snapshot["STREAK_LOST"] - last["STREAK_LOST"])
                frames[k].streaks = _streaks(unpack(StreakLayout(width, height), streak_words[:n]))
                del streak_words[:n]
                frames[k].counters = dict(snapshot)
            if pending & 1:
                last["MATCH_LOST"], last["MATCH_SKIPPED"] = snapshot["MATCH_LOST"], snapshot["MATCH_SKIPPED"]
            if pending & 2:
                last["STREAK_LOST"] = snapshot["STREAK_LOST"]
    return frames


def histogram(counters):
    """The Harris candidate histogram in the status registers ``counters`` as read
    (``HARRIS_HIST_0..30``, ``docs/harris.md``): ``(frame, counts)``, the FRAME field every bin
    carries (frames the detector had completed, modulo 256: 0 before the first) and an int64 array of
    the COUNT fields; None when the registers were not read or not all of one frame (the detector
    published a frame while they were read).
    """
    from heliovision.hdl.model.harris import HIST_BINS
    from heliovision.hdl.regs import BY_NAME

    names = [f"HARRIS_HIST_{k}" for k in range(HIST_BINS)]
    if not all(n in counters for n in names):
        return None
    count, frame = BY_NAME[names[0]].fields
    frames = {frame.get(counters[n]) for n in names}
    if len(frames) != 1:
        return None
    return frames.pop(), np.array([count.get(counters[n]) for n in names], np.int64)


def _frame_of(tag, near, n_frames):
    """The frame index (from 0) whose histogram carries FRAME ``tag`` (index + 1 modulo 256), the
    one of the run's ``n_frames`` nearest to frame ``near``; None if there is none."""
    from heliovision.hdl.model.harris import HIST_FRAME_BITS

    period = 1 << HIST_FRAME_BITS
    options = range((tag - 1) % period, n_frames, period)
    return min(options, key=lambda j: abs(j - near), default=None)


def _pairs(fields):
    from heliovision.hdl.model import matcher

    out = np.zeros(len(fields["x"]), matcher.PAIR_DTYPE)
    for key in matcher.PAIR_DTYPE.names:
        out[key] = fields[key]
    return out


def _streaks(fields):
    from heliovision.hdl.model.streak import STREAK_DTYPE

    out = np.zeros(len(fields["cls"]), STREAK_DTYPE)
    for key, field in (("class", "cls"), ("row", "row"), ("first", "first"), ("last", "last")):
        out[key] = fields[field]
    return out


def tap_frames(pixels, width, height, tap):
    """The whole frames of a tap capture, shaped as images (HSV as ``(H, W, 3)``); a frame cut short
    by lost tap pixels is left out (TAP_LOST counts them)."""
    starts = np.flatnonzero(pixels["sof"])
    out = []
    for a, b in zip(starts, [*starts[1:], len(pixels["sof"])]):
        if b - a != width * height:
            continue
        data = np.asarray(pixels["data"][a:b], np.int64).reshape(height, width)
        if tap == "hsv":
            data = np.stack([data & 0xFF, data >> 8 & 0xFF, data >> 16 & 0xFF], -1)
        out.append(data.astype(np.uint8 if tap != "harris" else np.uint16))
    return out
