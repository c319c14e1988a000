"""The integrated sensor (``hdl/sensor.py``) from camera pins to the processor bus, against the sensor model.

A processor model (cocotbext-wishbone's master, with random wait states) configures the sensor,
waits for the interrupt and drains the result FIFOs; a camera model drives the camera port on its own
clock. Matches, streaks and counters must equal ``hdl/model/sensor.py`` on every frame.
"""

import cocotb
import numpy as np
import pytest

from heliovision.hdl import regs
from heliovision.hdl.model import sensor as model
from heliovision.hdl.model.colour_class import threshold_table
from heliovision.hdl.sim import ZBT_SRAM
from tb import images, runner
from tb.wishbone_master import Processor

SIZE = [70, 40]
CLASSES = [{"name": "red", "h": [235, 15], "s": [110, 255], "v": [60, 255]},
           {"name": "cyan", "h": [115, 142], "s": [110, 255], "v": [60, 255]}]
DOTS = [((230, 30, 30), 1), ((30, 200, 220), -1)]


def scene(n, seed, shift=(2, 1)):
    """``n`` RGB frames of a texture moving by ``shift`` per frame with a red and a cyan dot."""
    w, h = SIZE
    margin = 2 + n * max(map(abs, shift))
    big = images.make("texture", h + 2 * margin, w + 2 * margin, seed).astype(float)
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    frames = []
    for j in range(n):
        g = big[margin - j * shift[1]:margin - j * shift[1] + h, margin - j * shift[0]:margin - j * shift[0] + w]
        rgb = np.repeat(g[..., None] * 0.7 + 20, 3, -1)
        for colour, sign in DOTS:
            cx, cy = w / 2 + sign * (12 + 2 * j), h / 2 + sign * 5
            rgb[(xx - cx) ** 2 + (yy - cy) ** 2 < 25] = colour
        rgb += rng.normal(0, 2, rgb.shape)
        frames.append(np.clip(rgb, 0, 255).astype(np.uint8))
    return frames


def class_words(classes):
    table, enable = threshold_table(classes)
    out = {}
    for k, (hl, hh, sl, sh, vl, vh) in enumerate(table.tolist()):
        out[f"CLASS{k}_HS"] = hl | hh << 8 | sl << 16 | sh << 24
        out[f"CLASS{k}_V"] = vl | vh << 8
    return out, table, enable


async def _run(dut):
    from cocotb.clock import Clock
    from cocotb.triggers import ClockCycles, RisingEdge, with_timeout

    from heliovision.hdl.model.camera import camera_signals
    from heliovision.hdl.sim.payload import unpack
    from heliovision.hdl.ssd_group import MatchLayout
    from tb.coretb import config
    from tb.scoreboard import compare_records, compare_values

    cfg = config()
    frames = scene(cfg["frames"], cfg["seed"])
    words, table, enable = class_words(CLASSES)
    expected = model.run(frames, model.Config(cfg["threshold"], table, enable))
    for name in ("frame_valid", "line_valid", "rgb"):
        getattr(dut, name).value = 0
    Clock(dut.clk, 10, unit="ns").start()
    Clock(dut.cam_clk, cfg["cam_ns"], unit="ns").start()
    cpu = Processor(dut, cfg["seed"])
    dut.rst.value = dut.cam_rst.value = 1
    await ClockCycles(dut.clk, 4)
    dut.rst.value = dut.cam_rst.value = 0
    await ClockCycles(dut.clk, 2)

    compare_values("ID", regs.SENSOR_ID, await cpu.read1("ID"))
    compare_values("VERSION", regs.VERSION, await cpu.read1("VERSION"))
    compare_values("CONTROL after reset", regs.BY_NAME["CONTROL"].init, await cpu.read1("CONTROL"))
    await cpu.write("THRESHOLD", cfg["threshold"])
    for name, value in words.items():
        await cpu.write(name, value)
    await cpu.write("CLASS_ENABLE", enable)
    await cpu.write("IRQ_ENABLE", 0b111)
    await cpu.write("ID", 0)                                  # read-only: ignored and counted
    unmapped = await cpu._ops([(0xFC, None), (0xFC, 5)])      # unmapped: answered, counted
    compare_values("unmapped read", 0, unmapped[0])
    compare_values("THRESHOLD read back", cfg["threshold"], await cpu.read1("THRESHOLD"))

    w, h = SIZE
    # Eight lines of vertical blanking: the frame gate waits there for Harris to finish a frame.
    fv, lv, rgb = zip(*(camera_signals([f], h_blank=4, v_blank=8) for f in frames))
    got_matches, got_streaks = [], []
    for k in range(len(frames)):
        await camera_frame(dut, fv[k], lv[k], rgb[k])
        want = {"STREAKS"} | ({"MATCHES"} if k else set())
        seen, matches, streaks = set(), [], []
        while not want <= seen:
            if not int(dut.irq.value):
                await with_timeout(RisingEdge(dut.irq), 400 * w * h * (1 + cfg["frames"]), "ns")
            pending = await cpu.read1("IRQ_PENDING")
            await cpu.write("IRQ_PENDING", pending)
            if pending & 0b100:
                errors = {n: await cpu.read1(n) for n in ERRORS}
                raise AssertionError(f"frame {k}: error interrupt: {errors}")
            seen |= {name for bit, name in ((0, "MATCHES"), (1, "STREAKS")) if pending >> bit & 1}
            level = await cpu.read1("MATCH_LEVEL")
            if level:
                matches += await cpu.read("MATCH_DATA", level)
            level = await cpu.read1("STREAK_LEVEL")
            if level:
                streaks += await cpu.read("STREAK_DATA", level)
        got_matches.append(matches)
        got_streaks.append(streaks)

    fields = ["x", "y", "x2", "y2", "ssd", "second"]
    for k, exp in enumerate(expected):
        compare_records(f"matches of pair ({k - 1}, {k})", exp.matches,
                        unpack(MatchLayout(), _match_ints(got_matches[k])), fields)
        compare_records(f"streaks of frame {k}", exp.streaks, _streak_records(got_streaks[k]),
                        ["class", "row", "first", "last"])
        assert k == 0 or len(exp.matches) > 0, "a pair without matches tests nothing"
    n = len(frames)
    status = {"CAM_FRAMES": n, "CAM_LOST": 0, "CAM_BAD_LINES": 0, "CAM_BAD_FRAMES": 0, "HARRIS_FRAMES": n,
              "STORE_STORED": n, "STORE_SKIPPED": 0, "MATCH_MATCHED": sum(len(e.matches) for e in expected),
              "MATCH_SKIPPED": sum(e.skipped for e in expected), "MATCH_STALE": 0, "COLOUR_FRAMES": n,
              "MATCH_LOST": 0, "STREAK_LOST": 0, "FRAMES_IN": n, "BUS_UNMAPPED": 2, "BUS_RO_WRITES": 1,
              "BUS_EMPTY_READS": 0, "HARRIS_FRAME_FEATURES": len(expected[-1].features)}
    for name, value in status.items():
        compare_values(name, value, await cpu.read1(name))
    await cpu.write("COMMAND", 1)                              # clear
    for name in ("CAM_FRAMES", "HARRIS_FRAMES", "MATCH_MATCHED", "BUS_UNMAPPED"):
        compare_values(f"{name} after CLEAR", 0, await cpu.read1(name))


run_sensor = cocotb.test()(_run)


async def camera_frame(dut, fv, lv, rgb):
    """Drive one frame's camera samples on the camera clock."""
    from cocotb.triggers import FallingEdge

    words = rgb[:, 0].astype(int) | rgb[:, 1].astype(int) << 8 | rgb[:, 2].astype(int) << 16
    for f, v, p in zip(fv.tolist(), lv.tolist(), words.tolist()):
        await FallingEdge(dut.cam_clk)
        dut.frame_valid.value, dut.line_valid.value, dut.rgb.value = int(f), int(v), p


def _match_ints(words):
    from heliovision.hdl.sensor import MATCH_WORDS

    return [sum(v << (32 * j) for j, v in enumerate(words[i:i + MATCH_WORDS]))
            for i in range(0, len(words), MATCH_WORDS)]


def _streak_records(words):
    from heliovision.hdl.sim.payload import unpack
    from heliovision.hdl.streak import StreakLayout

    s = unpack(StreakLayout(*SIZE), words)
    return {"class": s["cls"], "row": s["row"], "first": s["first"], "last": s["last"]}


#: The counters behind the error interrupt (docs/sensor.md).
ERRORS = ("CAM_LOST", "CAM_BAD_LINES", "CAM_BAD_FRAMES", "HARRIS_FRAME_ERRORS", "HARRIS_OVERFLOW",
          "STORE_FRAME_ERRORS", "MATCH_OVERFLOW", "COLOUR_FRAME_ERRORS", "COLOUR_OVERFLOW", "MATCH_LOST",
          "STREAK_LOST")
PARAMS = {"width": SIZE[0], "height": SIZE[1]}


def _sim(sim, **cfg):
    runner.run(sim, "sensor_system", "heliovision.hdl.sim.harness:SensorSystem", PARAMS, "tb.test_sensor",
               env=cfg, extra_sources=[ZBT_SRAM])


@pytest.mark.parametrize("cam_ns", [40, pytest.param(25, marks=pytest.mark.long)])
def test_sensor_frames_through_the_bus(sim, cam_ns):
    """Four frames of a moving texture with a red and a cyan dot, camera at 25 MHz (and 40 MHz in
    `make sim`): about 150 k cycles; each build of the whole sensor takes minutes."""
    _sim(sim, frames=4, seed=61, threshold=30, cam_ns=cam_ns)


def test_model_scene_has_dots_and_features():
    frames = scene(4, 61)
    _, table, enable = class_words(CLASSES)
    out = model.run(frames, model.Config(30, table, enable))
    assert all(set(f.streaks["class"].tolist()) == {0, 1} for f in out)
    assert all(len(f.matches) > 0 for f in out[1:]) and all(0 < len(f.features) < 40 for f in out)
