"""Simulation speed: free-running harnesses against per-cycle cocotb, and the commands' RTL backends."""

import os
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np

from heliovision.hdl.model import harris
from heliovision.hdl.sim import capture
from tb import images
from tb.bench.simulate import measure

FIGURES = {}
for _s in ("icarus", "verilator"):
    FIGURES[f"sim.{_s}.harris_cycles_per_s"] = f"{_s}: Harris 640x480, free-running harness, cycles/s"
    FIGURES[f"sim.{_s}.correlator_cycles_per_s"] = (
        f"{_s}: frame store + matcher (1 group x 4 lanes) + SRAM model, free-running, cycles/s")
    FIGURES[f"sim.{_s}.cocotb_cycles_per_s"] = f"{_s}: RGB->gray 640x480 driven per cycle by cocotb, cycles/s"
FIGURES["sim.verilator.correlator_l16_g4_cycles_per_s"] = "verilator: the same, 4 groups x 16 lanes, VGA pair, cycles/s"
FIGURES["sim.match_vga_verilator_cold_s"] = "heliovision match A B --backend verilator, 640x480, empty cache, s"
FIGURES["sim.match_vga_verilator_warm_s"] = "  the same once built, s"
FIGURES["sim.match_64x32_icarus_cold_s"] = "heliovision match A B --backend icarus, 64x32, empty cache, s"
FIGURES["sim.match_64x32_icarus_warm_s"] = "  the same once built, s"


def _rate(cap):
    return cap.counters["cycles"] / cap.seconds


def _pair(h, w):
    a = images.make("texture", h, w, 1)
    return a, np.roll(a, (2, -3), axis=(0, 1))


def _match_seconds(sim, a, b, cache):
    with tempfile.TemporaryDirectory() as tmp:
        paths = [os.path.join(tmp, n) for n in ("a.png", "b.png")]
        for p, img in zip(paths, (a, b)):
            cv2.imwrite(p, img)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "heliovision.sw.cli", "match", *paths, "--backend", sim, "--json"],
                       check=True, stdout=subprocess.DEVNULL, env={**os.environ, "HV_CACHE": cache})
        return time.perf_counter() - t0


def run():
    out = {}
    vga = [images.make("texture", 480, 640, k) for k in range(3)]
    a, b = _pair(480, 640)
    feats = harris.features(a)
    # Icarus simulates the correlator at a few thousand cycles per second: a 160x120 pair for it.
    for sim, frames, pair, n_feat in (("verilator", vga, (a, b), 300), ("icarus", vga[:1], _pair(120, 160), 10)):
        out[f"sim.{sim}.harris_cycles_per_s"] = _rate(capture.harris(sim, frames))
        f = harris.features(pair[0])
        keep = f[np.linspace(0, len(f) - 1, n_feat).astype(int)]
        xy = np.stack([keep["x"], keep["y"]], -1).astype(np.int64)
        cap = capture.matcher(sim, list(pair), [xy, np.zeros((0, 2), np.int64)])
        out[f"sim.{sim}.correlator_cycles_per_s"] = _rate(cap)
        r = measure(sim, "rgb2gray", "heliovision.hdl.rgb2gray:RGBToGray", {}, "tb.test_rgb2gray",
                    size=[480, 640], kinds=["texture"], pattern="none", seed=1)
        out[f"sim.{sim}.cocotb_cycles_per_s"] = r["cycles"] / r["seconds"]
    xy = np.stack([feats["x"], feats["y"]], -1).astype(np.int64)
    cap = capture.matcher("verilator", [a, b], [xy, np.zeros((0, 2), np.int64)], groups=4, lanes=16)
    out["sim.verilator.correlator_l16_g4_cycles_per_s"] = _rate(cap)
    for sim, (h, w), key in (("verilator", (480, 640), "vga_verilator"), ("icarus", (32, 64), "64x32_icarus")):
        with tempfile.TemporaryDirectory() as cache:
            out[f"sim.match_{key}_cold_s"] = _match_seconds(sim, *_pair(h, w), cache)
            out[f"sim.match_{key}_warm_s"] = _match_seconds(sim, *_pair(h, w), cache)
    return out
