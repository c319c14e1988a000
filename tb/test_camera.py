"""Camera ingress (``hdl/camera.py``): model rules, and the RTL across unrelated clocks against the model."""

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model import camera as model
from tb import images, runner

SIZE = [24, 10]


def scene(kinds, faults, seed):
    """RGB frames of the test size; a fault replaces a frame by one with a short line, a long line,
    one line too few or one too many."""
    w, h = SIZE
    rng = np.random.default_rng(seed)
    frames = []
    for j, (kind, fault) in enumerate(zip(kinds, faults)):
        rgb = images.colour_discs(h + 1, w + 3, seed + j) if kind == "discs" else \
            np.stack([images.make(kind, h + 1, w + 3, seed + j)] * 3, -1)
        rows = [rgb[y, :w] for y in range(h)]
        y = int(rng.integers(0, h))
        if fault == "short_line":
            rows[y] = rows[y][:w - 3]
        elif fault == "long_line":
            rows[y] = rgb[y, :w + 3]
        elif fault == "short_frame":
            rows = rows[:-1]
        elif fault == "long_frame":
            rows.append(rgb[h, :w])
        frames.append(rows)
    return frames


def test_model_markers_and_counters():
    frames = scene(["texture", "noise", "texture"], [None, "short_line", "long_frame"], 1)
    fv, lv, rgb = model.camera_signals(frames, seed=2)
    data, sof, eol, counts = model.ingress(fv, lv, rgb, *SIZE)
    w, h = SIZE
    assert counts == {"frames": 3, "bad_lines": 1, "bad_frames": 1}
    assert np.array_equal(data[:w * h].reshape(h, w, 3), np.stack(frames[0]))
    assert np.flatnonzero(sof).tolist() == [0, w * h, 2 * w * h - 3]
    assert np.flatnonzero(eol[:w * h]).tolist() == [w * k + w - 1 for k in range(h)]


# --- RTL -----------------------------------------------------------------------------------------

async def _run(dut):
    from cocotb.clock import Clock
    from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge

    from heliovision.hdl.pixel import PixelLayout, RGBLayout
    from heliovision.hdl.sim.payload import unpack
    from tb import streams
    from tb.coretb import CoreTB, config
    from tb.scoreboard import compare_records, compare_values

    cfg = config()
    frames = scene(cfg["kinds"], cfg["faults"], cfg["seed"])
    fv, lv, rgb = model.camera_signals(frames, h_blank=6, v_blank=2, seed=cfg["seed"])
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"], sources=(), sinks=("o",))
    for name in ("frame_valid", "line_valid", "rgb", "clear"):
        getattr(dut, name).value = 0
    Clock(dut.cam_clk, cfg["cam_ns"], unit="ns").start()
    dut.cam_rst.value = 1
    await ClockCycles(dut.cam_clk, 3)
    dut.cam_rst.value = 0
    await tb.reset()
    words = (rgb[:, 0].astype(int) | rgb[:, 1].astype(int) << 8 | rgb[:, 2].astype(int) << 16).tolist()
    sent = []

    async def camera():
        for f, v, p in zip(fv.tolist(), lv.tolist(), words):
            await FallingEdge(dut.cam_clk)
            dut.frame_valid.value, dut.line_valid.value, dut.rgb.value = int(f), int(v), p
        sent.append(True)

    cocotb.start_soon(camera())
    if cfg.get("stall"):                                # a consumer that stops during the first frame
        pause = np.arange(1 << 20) < cfg["stall"]
    else:
        pause = tb._pause(1, 4093)
    sink = streams.Sink(dut, "o", pause, 0)
    data, sof, eol, counts = model.ingress(fv, lv, rgb, *SIZE)

    def accounted():
        """the camera is done and every pixel arrived or was counted lost"""
        return bool(sent) and len(sink.words) + int(dut.lost.value) >= len(data)

    await streams.run(dut.clk, [], [sink], timeout=40 * len(fv) * cfg["cam_ns"] // 10 + 50_000, settle=200,
                      until=accounted)
    await ClockCycles(dut.clk, 10)                      # counters cross the synchronisers
    got = unpack(PixelLayout(RGBLayout()), sink.words)
    fields = ["r", "g", "b", "sof", "eol"]
    exp = {"r": data[:, 0], "g": data[:, 1], "b": data[:, 2], "sof": sof, "eol": eol}
    got = {"r": got["data.r"], "g": got["data.g"], "b": got["data.b"], "sof": got["sof"], "eol": got["eol"]}
    lost = int(dut.lost.value)
    for name, value in counts.items():
        compare_values(name, value, int(getattr(dut, name).value))
    if cfg.get("overflow"):
        assert lost > 0 and int(dut.overflow.value) == 1, "the overflow test lost no pixel"
        compare_values("pixels delivered + lost", len(data), len(got["r"]) + lost)
        # After the loss the next frame arrives whole: the last frame equals the model's.
        start, mine = np.flatnonzero(sof)[-1], np.flatnonzero(got["sof"])[-1]
        compare_records("last frame after the overflow", {k: v[start:] for k, v in exp.items()},
                        {k: v[mine:] for k, v in got.items()}, fields)
        dut.clear.value = 1
        await RisingEdge(dut.clk)
        dut.clear.value = 0
        await ClockCycles(dut.clk, 2)
        compare_values("lost after clear", 0, int(dut.lost.value))
        compare_values("overflow after clear", 0, int(dut.overflow.value))
    else:
        compare_records("ingress pixels", exp, got, fields)
        compare_values("lost", 0, lost)
        compare_values("overflow", 0, int(dut.overflow.value))


run_camera = cocotb.test()(_run)


def _sim(sim, depth=64, **cfg):
    runner.run(sim, f"camera{depth}", "heliovision.hdl.camera:CameraIngress",
               {"width": SIZE[0], "height": SIZE[1], "depth": depth}, "tb.test_camera", env=cfg)


@pytest.mark.parametrize("cam_ns,pattern", [(40, "random"), (25, "random"), (12, "light")])
def test_rtl_equals_model_across_clocks(sim, cam_ns, pattern):
    """Camera at 25, 40 and 83 MHz against a 100 MHz system clock, random blanking, back-pressure,
    and lines and frames of the wrong size (counted and passed on)."""
    _sim(sim, cam_ns=cam_ns, pattern=pattern, seed=31 + cam_ns,
         kinds=["discs", "texture", "noise", "discs", "texture"],
         faults=[None, "short_line", "long_line", "short_frame", "long_frame"])


def test_rtl_full_fifo_drops_until_next_frame(sim):
    """A consumer that stops for thousands of cycles: pixels are lost and counted, the camera is never
    stalled, the next frame arrives whole, and clear restarts the counters."""
    _sim(sim, depth=16, cam_ns=10, pattern="none", stall=500, overflow=True, seed=37,
         kinds=["texture", "noise", "discs"], faults=[None, None, None])
