"""The integrated sensor at 640×480 and 100 MHz under Verilator (``heliovision.sw.sensor``): sustained frame
rate at the paper's 2,636 features per frame, latency from a frame's last pixel to its matches
interrupt, and the match-FIFO depth that load needs, for the default and the largest correlator."""

import numpy as np

from heliovision.hdl import regs
from heliovision.hdl.model import harris, matcher
from heliovision.hdl.model.rgb2gray import rgb2gray
from heliovision.sw import sensor
from tb import images

CLOCK = sensor.CLOCK_HZ
W, H = 640, 480
FEATURES = 2636
ORGANISATIONS = {"default": (matcher.GROUPS, 4), "largest": (4, 16)}
FIGURES = {"sensor.features_per_frame": "features detected per frame in the bench scene (the paper: 2,636)"}
for _name, (_g, _l) in ORGANISATIONS.items():
    _k = f"sensor.{_name}"
    FIGURES[f"{_k}.organisation"] = f"correlator of the {_name} configuration, groups x lanes"
    FIGURES[f"{_k}.match_cycles"] = "  cycles from a frame's last pixel to its pair's matches interrupt (mean)"
    FIGURES[f"{_k}.latency_ms"] = "  the same in ms at 100 MHz"
    FIGURES[f"{_k}.fps"] = "  sustained frames per second at 640x480 (the slower of pixels and matching)"
    FIGURES[f"{_k}.matches_per_pair"] = "  matches per pair (mean)"
    FIGURES[f"{_k}.fifo_words_per_pair"] = "  match-FIFO words of one pair: the depth a processor that only " \
                                           "drains at MATCHES needs"
    FIGURES[f"{_k}.fifo_peak_words"] = "  highest MATCH_LEVEL a processor served at every cause found"
    FIGURES[f"{_k}.sim_seconds"] = "  wall time of the 3-frame simulation, s"


def scene():
    """Three frames of a texture moving 2 px right and 1 px down per frame, with sensor noise (σ 8,
    new in every frame), and the threshold that gives the paper's feature count on the first."""
    big = images.make("texture", H + 8, W + 8, 3).astype(float)
    rng = np.random.default_rng(3)
    frames = [np.clip(np.repeat(big[4 - k:4 - k + H, 4 - 2 * k:4 - 2 * k + W, None], 3, -1)
                      + rng.normal(0, 8, (H, W, 1)), 0, 255).astype(np.uint8) for k in range(3)]
    strengths = np.sort(harris.features(rgb2gray(frames[0]), 1)["strength"])[::-1]
    threshold = int(strengths[min(FEATURES, len(strengths)) - 1])
    return frames, threshold


def run():
    frames, threshold = scene()
    cfg = sensor.Config(threshold)
    out = {"sensor.features_per_frame": int(len(harris.features(rgb2gray(frames[0]), threshold)))}
    period = int(CLOCK / 30)
    for name, (groups, lanes) in ORGANISATIONS.items():
        from heliovision.sw.backend import run_rtl

        cap = run_rtl("verilator", "sensor", frames, sensor.writes(cfg), groups=groups, lanes=lanes,
                      frame_cycles=period)
        reads, cycles = cap.records["reads"], cap.cycles["reads"]
        offsets = reads["offset"]
        pending = offsets == regs.BY_NAME["IRQ_PENDING"].offset
        starts = [c for c, _ in _events(cap, "frame_in")]
        served = [int(c) for c, v in zip(cycles[pending], reads["value"][pending]) if v & 1]
        latency = [s - (starts[k + 1] + W * H) for k, s in enumerate(served)]
        got = sensor.served(reads, len(frames), W, H)
        n = [len(f.matches) for f in got[1:]]
        level = reads["value"][offsets == regs.BY_NAME["MATCH_LEVEL"].offset]
        k = f"sensor.{name}"
        out[f"{k}.organisation"] = f"{groups}x{lanes}"
        out[f"{k}.match_cycles"] = int(np.mean(latency))
        out[f"{k}.latency_ms"] = float(np.mean(latency)) / CLOCK * 1e3
        out[f"{k}.fps"] = CLOCK / max(W * H, float(np.mean(latency)))
        out[f"{k}.matches_per_pair"] = float(np.mean(n))
        out[f"{k}.fifo_words_per_pair"] = int(max(n) * regs.MATCH_WORDS)
        out[f"{k}.fifo_peak_words"] = int(level.max())
        out[f"{k}.sim_seconds"] = cap.seconds
    return out


def _events(cap, name):
    return [(c, rest) for c, n, *rest in cap.events if n == name]

