"""Run a core's RTL on the user's frames and return exactly what it produced: nothing is compared.

These are the RTL backends of the commands (``--backend icarus|verilator``) and the long runs of the
tests, which compare the results with the golden models themselves. Each function streams whole
frames through a :class:`~heliovision.hdl.sim.freerun.FreeRun` harness; ``pause`` gives the idle /
not-ready fraction (out of 256) of every stream, from seeded generators inside the harness.

Every result carries ``counters`` (the core's status outputs and the harness figures, including
``violations`` of the stream rule and ``timeout``) and ``seconds`` of simulation.
"""

import dataclasses

import numpy as np

from heliovision.hdl.model.harris import DEFAULT_THRESHOLD
from heliovision.hdl.model.matcher import GROUPS
from heliovision.hdl.model.pixel import frame_to_transfers
from heliovision.hdl.sim import ZBT_SRAM, freerun
from heliovision.hdl.sim.payload import pack, pack_rgb_pixels, unpack

#: The components the backends simulate (``spec=None``); a test may point one at a broken core.
HARRIS = "heliovision.hdl.harris:Harris"
MATCHER_SYSTEM = "heliovision.hdl.sim.harness:MatcherSystem"
COLOUR_PIPELINE = "heliovision.hdl.colour_pipeline:ColourPipeline"
SENSOR_RUN = "heliovision.hdl.sim.harness:SensorRun"


@dataclasses.dataclass
class Capture:
    """Raw outputs of one run.

    Attributes
    ----------
    records : dict
        Sink name → dict of field arrays (:func:`heliovision.hdl.sim.payload.unpack`).
    cycles : dict
        Sink name → cycle of every transfer (counted from the end of reset).
    counters : dict
        See :class:`heliovision.hdl.sim.freerun.Result`.
    events : list
        See :class:`heliovision.hdl.sim.freerun.Result`.
    protocol : list of str
        Stream-rule violations, one line each.
    seconds : float
        Wall time of the simulation.
    """

    records: dict
    cycles: dict
    counters: dict
    events: list
    protocol: list
    seconds: float

    def check_finished(self, what):
        """Raise :class:`~heliovision.hdl.sim.freerun.SimulationError` when the run timed out."""
        if self.counters.get("timeout"):
            raise freerun.SimulationError(
                f"{what}: the run did not finish in {self.counters['cycles']:,} cycles")


def _capture(layouts, result):
    records = {name: unpack(layouts[name], words) for name, (_, words) in result.outputs.items()}
    cycles = {name: np.asarray(c, np.int64) for name, (c, _) in result.outputs.items()}
    return Capture(records, cycles, result.counters, result.events, result.protocol, result.seconds)


def transfers(frames):
    """``(data, sof, eol)`` of whole frames in a row (``(H, W)`` gray or ``(H, W, 3)`` RGB each)."""
    parts = [frame_to_transfers(np.asarray(f)) for f in frames]
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(3))


def harris(sim, frames=None, width=None, height=None, threshold=DEFAULT_THRESHOLD, nms=True, fifo_depth=4096,
           response=False, pause=None, seed=1, stream=None, spec=None):
    """Harris on gray frames (or on raw ``stream=(data, sof, eol)`` transfers, with faults).

    Returns a :class:`Capture` with ``records["features"]`` (``word.x``, ``word.y``,
    ``word.strength``, ``eof``) and, with ``response``, ``records["response"]``.
    """
    from heliovision.hdl.harris import FeatureRecord
    from heliovision.hdl.pixel import PixelLayout

    if stream is None:
        height, width = np.asarray(frames[0]).shape
        stream = transfers(frames)
    data, sof, eol = stream
    n_frames = int(np.count_nonzero(sof))
    run = freerun.FreeRun(sim, "harris", spec or HARRIS,
                          {"width": width, "height": height, "nms": nms, "fifo_depth": fifo_depth},
                          until=["features_marked"])
    words = pack(PixelLayout(8), data=data, sof=sof, eol=eol)
    # Each frame ends in exactly one end-of-frame record, whatever its faults (docs/harris.md).
    result = run.run({"i": words}, {"threshold": threshold},
                     capture=["features", "response"] if response else ["features"],
                     pause=pause, seed=seed, target=[n_frames], marks={"features": 32},
                     max_cycles=64 * len(words) + 100_000)
    return _capture({"features": FeatureRecord(), "response": PixelLayout(13)}, result)


def harris_features(capture):
    """Per frame, the structured array (``x``, ``y``, ``strength``) of a :func:`harris` capture."""
    f = capture.records["features"]
    ends = np.flatnonzero(f["eof"])
    out, start = [], 0
    for end in ends:
        part = np.zeros(end - start, [("x", "u2"), ("y", "u2"), ("strength", "u2")])
        part["x"], part["y"], part["strength"] = (f[k][start:end] for k in ("word.x", "word.y", "word.strength"))
        out.append(part)
        start = end + 1
    return out


def matcher(sim, frames, features, groups=1, lanes=4, buffer_depth=8192, latency=3, pause=None, seed=1,
            spec=None):
    """The correlator system (frame store, matcher, SRAM model) on gray frames.

    ``features[k]`` is an ``(N, 2)`` array of ``(x, y)`` positions detected in frame ``k``; they are
    sent after frame ``k``'s pixels, ended by an end-of-frame record, as the detector sends them.
    Returns a :class:`Capture` with ``records["matches"]`` (``MatchLayout`` fields) and one event per
    ``done`` pulse: ``(cycle, "done", template_frame, frame_matches)``.
    """
    from heliovision.hdl.harris import FeatureRecord
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.ssd_group import MatchLayout

    height, width = np.asarray(frames[0]).shape
    data, sof, eol = transfers(frames)
    pixels = pack(PixelLayout(8), data=data, sof=sof, eol=eol)
    records = []
    for k, xy in enumerate(features):
        xy = np.asarray(xy, np.int64).reshape(-1, 2)
        words = pack(FeatureRecord(), word__x=np.append(xy[:, 0], 0), word__y=np.append(xy[:, 1], 0),
                     eof=np.append(np.zeros(len(xy), int), 1))
        records += [(w, (k + 1) * width * height) for w in words]
    run = freerun.FreeRun(sim, "matcher_system", spec or MATCHER_SYSTEM,
                          {"width": width, "height": height, "groups": groups, "lanes": lanes,
                           "buffer_depth": buffer_depth},
                          events={"done": ["template_frame", "frame_matches"]},
                          until=["done_count + out_store_skipped"], extra_sources=[ZBT_SRAM])
    # Every pair is matched (a done pulse) or skipped by the frame store.
    result = run.run({"i": pixels, "features": records}, {"latency": latency}, pause=pause, seed=seed,
                     target=[len(frames) - 1], max_cycles=16 * len(pixels) + 8000 * (len(records) + 1))
    return _capture({"matches": MatchLayout()}, result)


def colour_pipeline(sim, frames=None, table=None, enable=0xFF, pause=None, seed=1, stream=None,
                    width=None, height=None, spec=None):
    """The colour pipeline on RGB frames (or raw ``stream`` transfers) with an ``(8, 6)`` threshold
    table; returns a :class:`Capture` with ``records["o"]`` (``cls``, ``row``, ``first``, ``last``).

    The streak finder emits no end-of-frame record, so the run ends once the input is drained and
    the pipeline has been idle long enough to empty its queue.
    """
    from heliovision.hdl.colour_class import FIELDS, thresholds_port
    from heliovision.hdl.streak import StreakLayout

    if stream is None:
        height, width = np.asarray(frames[0]).shape[:2]
        stream = transfers(frames)
    data, sof, eol = stream
    table = np.asarray(table)
    word = pack(thresholds_port(), **{f: table[None, :, j] for j, f in enumerate(FIELDS)})[0]
    run = freerun.FreeRun(sim, "colour_pipeline", spec or COLOUR_PIPELINE, {"width": width, "height": height})
    result = run.run({"i": pack_rgb_pixels(np.asarray(data).reshape(-1, 3), sof, eol)},
                     {"thresholds": word, "enable": enable}, pause=pause, seed=seed,
                     settle=64 * width + 512)
    return _capture({"o": StreakLayout(width, height)}, result)


def sensor(sim, frames, writes, groups=GROUPS, lanes=4, frame_cycles=0, pause=None, seed=1, max_cycles=None, spec=None,
           **params):
    """The integrated sensor (:class:`heliovision.hdl.sim.harness.SensorRun`) on RGB frames.

    ``writes`` are the processor's configuration writes, ``(register name, value)`` in order; a frame
    starts ``frame_cycles`` after the previous one at the earliest (the camera's frame period). The run
    ends when the processor has served the streaks of every frame and the matches (or the skip) of
    every pair. Returns a :class:`Capture` with ``records["reads"]`` (``offset``, ``value`` of every
    word the processor read, in order), ``records["tap"]`` (the tap port's pixels) and one event
    ``(cycle, "frame_in")`` per frame entering the sensor.
    ``params``: further :class:`SensorRun` parameters (``match_fifo``, ``tap_fifo`` …).
    """
    from heliovision.hdl import regs
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.processor import ReadLayout, WriteLayout
    from heliovision.hdl.tap import TAP_BITS

    height, width = np.asarray(frames[0]).shape[:2]
    data, sof, eol = transfers(frames)
    pixels = pack_rgb_pixels(np.asarray(data).reshape(-1, 3), sof, eol)
    config = pack(WriteLayout(), offset=[regs.BY_NAME[n].offset for n, _ in writes], value=[v for _, v in writes],
                  last=[j == len(writes) - 1 for j in range(len(writes))])
    run = freerun.FreeRun(sim, "sensor_run", spec or SENSOR_RUN,
                          {"width": width, "height": height, "groups": groups, "lanes": lanes, **params},
                          events={"frame_in": []},
                          until=["out_served_streaks", "out_served_matches + out_skipped_pairs"],
                          extra_sources=[ZBT_SRAM])
    result = run.run({"i": pixels, "config": list(config)}, {"frame_cycles": frame_cycles}, pause=pause, seed=seed,
                     target=[len(frames), len(frames) - 1], settle=256,
                     max_cycles=max_cycles or 32 * len(pixels) + (frame_cycles + 4_000_000) * len(frames))
    return _capture({"reads": ReadLayout(), "tap": PixelLayout(TAP_BITS)}, result)
