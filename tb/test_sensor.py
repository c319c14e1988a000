"""The integrated sensor (``hdl/sensor.py``) from camera pins to the processor bus, against the sensor model.

A processor model (``tb/wishbone_master.py``, with random wait states) configures the sensor, serves
its interrupts and drains the result FIFOs while a camera model drives the camera port on its own
clock. A scenario scripts each frame: clean or faulty, served or not, a register written in mid-frame.
Matches, streaks and counters must equal ``hdl/model/sensor.py`` wherever the outcome is defined.
"""

import cocotb
import numpy as np
import pytest

from heliovision.hdl import regs
from heliovision.hdl.model import sensor as model
from heliovision.hdl.model.colour_class import threshold_table
from heliovision.hdl.model.harris import strength_code
from heliovision.hdl.sim import ZBT_SRAM
from tb import images, runner
from tb.wishbone_master import Processor

SIZE = [70, 40]
CLASSES = [{"name": "red", "h": [235, 15], "s": [110, 255], "v": [60, 255]},
           {"name": "cyan", "h": [115, 142], "s": [110, 255], "v": [60, 255]}]
DOTS = [((230, 30, 30), 1), ((30, 200, 220), -1)]
#: The scene's Harris threshold: responses of 30,720 and more (the strength code of docs/harris.md).
THRESHOLD = int(strength_code(30 << 10))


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
            cx, cy = w / 2 + sign * (12 + 2 * (j % 4)), h / 2 + sign * 5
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


#: A step of a scenario: the frame the camera sends and what the processor does about it.
#: ``fault``: None, "short" (5 lines missing) or "long_line" (line 10 is 7 pixels long);
#: ``serve``: the processor serves the interrupts of this frame; ``threshold``: a THRESHOLD write
#: in the middle of this frame (it takes effect at the next frame).
CLEAN = {"fault": None, "serve": True, "threshold": None}


def scenario(name):
    """The steps of a named scenario."""
    if name == "frames":
        return [dict(CLEAN) for _ in range(4)]
    if name == "faults":
        steps = [dict(CLEAN) for _ in range(14)]
        for k in (2, 3):                              # the processor stops reading for two frames
            steps[k]["serve"] = False
        steps[6]["fault"], steps[9]["fault"] = "short", "long_line"
        steps[11]["threshold"] = int(strength_code(10 << 10))
        return steps
    if name.startswith("fault:"):                     # one camera fault in frame 2 of 5
        steps = [dict(CLEAN) for _ in range(5)]
        steps[2]["fault"] = name.split(":")[1]
        return steps
    raise ValueError(name)


def expected_results(frames, steps, threshold, table, enable):
    """The model's results with the configuration each frame was admitted with."""
    configs, current = [], threshold
    for step in steps:
        configs.append(model.Config(current, table, enable))
        current = step["threshold"] if step["threshold"] is not None else current
    return model.run(frames, configs)


def checked(steps):
    """Per step, whether its streaks and the matches of pair (k−1, k) have a defined outcome: the
    frames are whole, the processor served them, and it had emptied the FIFOs before."""
    out = []
    for k, step in enumerate(steps):
        clean = step["fault"] is None and step["serve"]
        prev_ok = k > 0 and steps[k - 1]["fault"] is None
        out.append({"streaks": clean, "pair": clean and prev_ok})
    return out


class SensorTB:
    """Camera on its own clock, a processor on the bus (``tb.wishbone_master.Processor``)."""

    def __init__(self, dut, cfg):
        from cocotb.clock import Clock

        self.dut, self.cfg = dut, cfg
        for name in ("frame_valid", "line_valid", "rgb"):
            getattr(dut, name).value = 0
        Clock(dut.clk, 10, unit="ns").start()
        Clock(dut.cam_clk, cfg["cam_ns"], unit="ns").start()
        self.cpu = Processor(dut, cfg["seed"])

    async def reset(self):
        from cocotb.triggers import ClockCycles

        self.dut.rst.value = self.dut.cam_rst.value = 1
        await ClockCycles(self.dut.clk, 4)
        self.dut.rst.value = self.dut.cam_rst.value = 0
        await ClockCycles(self.dut.clk, 2)

    async def camera(self, fv, lv, rgb, halfway=None):
        """Drive one frame's camera samples; ``halfway`` (a coroutine function) runs from its middle."""
        import cocotb
        from cocotb.triggers import FallingEdge

        words = rgb[:, 0].astype(int) | rgb[:, 1].astype(int) << 8 | rgb[:, 2].astype(int) << 16
        task = None
        for j, (f, v, p) in enumerate(zip(fv.tolist(), lv.tolist(), words.tolist())):
            await FallingEdge(self.dut.cam_clk)
            self.dut.frame_valid.value, self.dut.line_valid.value, self.dut.rgb.value = int(f), int(v), p
            if halfway and j == len(words) // 2:
                task = cocotb.start_soon(halfway())
        if task:
            await task

    async def serve(self, k, want, errors=False):
        """Serve interrupts until the causes in ``want`` were seen; returns ``(pairs, streak words)``
        where ``pairs`` maps MATCH_FRAME to the records of that pair."""
        from cocotb.triggers import RisingEdge, SimTimeoutError, with_timeout

        w, h = SIZE
        seen, pairs, words, streaks = set(), {}, [], []
        while not want <= seen:
            if not int(self.dut.irq.value):
                try:
                    await with_timeout(RisingEdge(self.dut.irq), 2_000 * w * h, "ns")
                except SimTimeoutError:
                    state = {n: await self.cpu.read1(n) for n in ("IRQ_PENDING", "COLOUR_FRAMES", "MATCH_FRAME",
                                                                  "HARRIS_FRAMES", "FRAMES_IN")}
                    raise AssertionError(f"frame {k}: waiting for {want - seen}, no interrupt; {state}") from None
            pending = await self.cpu.read1("IRQ_PENDING")
            await self.cpu.write("IRQ_PENDING", pending)
            if pending & 0b100 and not errors:
                errors = {n: await self.cpu.read1(n) for n in ERRORS}
                raise AssertionError(f"frame {k}: error interrupt: {errors}")
            words += await self.drain("MATCH")
            streaks += await self.drain("STREAK")
            if pending & 1:
                pairs[await self.cpu.read1("MATCH_FRAME")] = words
                words = []
                seen.add("MATCHES")
            # A frame cut short by the camera completes only when the next one starts: the frame a
            # STREAKS cause is about is the COLOUR_FRAMES-th, and its records are the last COLOUR_COUNT.
            if pending & 2 and await self.cpu.read1("COLOUR_FRAMES") == k + 1:
                count = await self.cpu.read1("COLOUR_COUNT")
                streaks = streaks[len(streaks) - count:]
                seen.add("STREAKS")
        return pairs, streaks

    async def drain(self, fifo):
        level = await self.cpu.read1(f"{fifo}_LEVEL")
        return await self.cpu.read(f"{fifo}_DATA", level) if level else []

    async def flush(self):
        """Let the sensor finish, then clear every interrupt and empty both FIFOs, discarding them;
        returns the interrupt causes that were pending."""
        from cocotb.triggers import Timer

        await Timer(PAIR_NS, "ns")
        pending = await self.cpu.read1("IRQ_PENDING")
        await self.cpu.write("IRQ_PENDING", pending)
        while await self.drain("MATCH") or await self.drain("STREAK"):
            pass
        return pending


#: Time the correlator needs for the matches of one pair of the test scene, with margin.
PAIR_NS = 3_000_000


async def _run(dut):
    from heliovision.hdl.model.camera import camera_signals
    from heliovision.hdl.sim.payload import unpack
    from heliovision.hdl.ssd_group import MatchLayout
    from tb.coretb import config
    from tb.scoreboard import compare_records, compare_values

    cfg = config()
    steps = scenario(cfg["scenario"])
    frames = scene(len(steps), cfg["seed"])
    words, table, enable = class_words(CLASSES)
    expected = expected_results(frames, steps, cfg["threshold"], table, enable)
    tb = SensorTB(dut, cfg)
    cpu = tb.cpu
    await tb.reset()

    compare_values("ID", regs.SENSOR_ID, await cpu.read1("ID"))
    compare_values("VERSION", regs.VERSION, await cpu.read1("VERSION"))
    compare_values("CONTROL after reset", regs.BY_NAME["CONTROL"].init, await cpu.read1("CONTROL"))
    await cpu.write("THRESHOLD", cfg["threshold"])
    for name, value in words.items():
        await cpu.write(name, value)
    await cpu.write("CLASS_ENABLE", enable)
    await cpu.write("IRQ_ENABLE", 0b11011)                    # errors are read from the counters
    await cpu.write("ID", 0)                                  # read-only: ignored and counted
    unmapped = await cpu._ops([(0xFC, None), (0xFC, 5)])      # unmapped: answered, counted
    compare_values("unmapped read", 0, unmapped[0])
    compare_values("THRESHOLD read back", cfg["threshold"], await cpu.read1("THRESHOLD"))

    w, h = SIZE
    rng = np.random.default_rng(cfg["seed"])
    fault_counts = {"short": 0, "long_line": 0}
    for k, (step, check) in enumerate(zip(steps, checked(steps))):
        rows = list(frames[k])
        if step["fault"] == "short":
            rows = rows[:-5]
        elif step["fault"] == "long_line":
            rows[10] = np.concatenate([rows[10], rows[10][:7]])
        if step["fault"]:
            fault_counts[step["fault"]] += 1
        # Varying blanking, eight lines at least: the frame gate waits there for Harris to finish.
        fv, lv, rgb = camera_signals([rows], h_blank=4, v_blank=8 + int(rng.integers(0, 4)))
        if k and not steps[k - 1]["serve"] and step["serve"]:
            pending = await tb.flush()                        # the processor reads again
            assert pending & 0b100, f"frame {k}: the lost records raised no error cause"
        change = step["threshold"]
        camera = cocotb.start_soon(tb.camera(fv, lv, rgb, halfway=(lambda v=change: cpu.write("THRESHOLD", v))
                                             if change else None))
        if not step["serve"] or step["fault"]:
            await camera
            if step["fault"]:
                assert await tb.flush() & 0b100, f"frame {k}: the {step['fault']} fault raised no error cause"
            else:
                from cocotb.triggers import Timer

                await Timer(PAIR_NS, "ns")
            continue
        # The processor serves while the frame arrives: the FIFOs are smaller than a frame's records.
        want = {"STREAKS"} | ({"MATCHES"} if check["pair"] else set())
        pairs, streaks = await tb.serve(k, want, errors=cfg["scenario"] == "faults")
        await camera
        compare_records(f"streaks of frame {k}", expected[k].streaks, _streak_records(streaks),
                        ["class", "row", "first", "last"])
        if check["pair"]:
            assert set(pairs) == {k - 1}, f"frame {k}: matches of pairs {sorted(pairs)}, expected ({k - 1}, {k})"
            compare_records(f"matches of pair ({k - 1}, {k})", expected[k].matches,
                            unpack(MatchLayout(), _match_ints(pairs[k - 1])), ["x", "y", "x2", "y2", "ssd", "second"])
            assert len(expected[k].matches) > 0, "a pair without matches tests nothing"
        elif k:
            await tb.flush()             # the pair with a faulty or unread frame: discarded

    n = len(steps)
    status = {"CAM_FRAMES": n, "CAM_LOST": 0, "CAM_BAD_LINES": fault_counts["long_line"],
              "CAM_BAD_FRAMES": fault_counts["short"], "FRAMES_IN": n, "GATE_TIMEOUTS": 0,
              "BUS_UNMAPPED": 2, "BUS_RO_WRITES": 1, "BUS_EMPTY_READS": 0, "TAP_LOST": 0,
              # The reframer gives the cores whole frames: 5 missing lines padded, 7 extra pixels cut.
              "FRAME_PADDED": 5 * w * fault_counts["short"], "FRAME_CUT": 7 * fault_counts["long_line"],
              "HARRIS_FRAME_ERRORS": 0, "STORE_FRAME_ERRORS": 0, "COLOUR_FRAME_ERRORS": 0, "RANK_FRAME_ERRORS": 0}
    if cfg["scenario"] == "frames":
        status.update({"HARRIS_FRAMES": n, "STORE_STORED": n, "STORE_SKIPPED": 0, "MATCH_STALE": 0,
                       "MATCH_MATCHED": sum(len(e.matches) for e in expected),
                       "MATCH_SKIPPED": sum(e.skipped for e in expected), "COLOUR_FRAMES": n,
                       "MATCH_LOST": 0, "STREAK_LOST": 0, "HARRIS_FRAME_FEATURES": len(expected[-1].features)})
    # The last frame's Harris candidate histogram (it is clean in both scenarios), read as registers:
    # each bin's count and the frame's number (the n-th the detector completed).
    count, frame = regs.BY_NAME["HARRIS_HIST_0"].fields
    status.update({f"HARRIS_HIST_{b}": count.put(int(v)) | frame.put(n) for b, v in enumerate(expected[-1].histogram)})
    assert sum(expected[-1].histogram) > len(expected[-1].features), "the histogram must see more than features"
    for name, value in status.items():
        compare_values(name, value, await cpu.read1(name))
    if cfg["scenario"] == "faults":
        lost = {name: await cpu.read1(name) for name in ("MATCH_LOST", "STREAK_LOST")}
        assert all(lost.values()), f"a processor that stopped reading lost nothing: {lost}"
    # CLEAR restarts every counter (each core its own) and raises no ERROR, though error counts fall.
    await cpu.write("IRQ_PENDING", await cpu.read1("IRQ_PENDING"))
    await cpu.write("COMMAND", 1)
    kept = {"HARRIS_FRAME_FEATURES", "MATCH_FRAME", "MATCH_FRAME_MATCHES", "COLOUR_COUNT"}
    cleared = [name for name, _, _ in regs.STATUS if name not in kept]
    cleared += ["FRAMES_IN", "FRAMES_DISCARDED", "GATE_TIMEOUTS", "MATCH_LOST", "STREAK_LOST", "TAP_LOST",
                "BUS_UNMAPPED", "BUS_RO_WRITES", "BUS_EMPTY_READS"]
    assert status["CAM_FRAMES"] and status["FRAMES_IN"], "nothing counted before CLEAR: the check tests nothing"
    for name in cleared:
        compare_values(f"{name} after CLEAR", 0, await cpu.read1(name))
    error = regs.BY_NAME["IRQ_PENDING"].fields[2]
    compare_values("IRQ_PENDING.ERROR after CLEAR", 0, error.get(await cpu.read1("IRQ_PENDING")))


run_sensor = cocotb.test()(_run)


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
          "STREAK_LOST", "TAP_LOST", "RANK_FRAME_ERRORS", "FRAME_PADDED", "FRAME_CUT")
PARAMS = {"width": SIZE[0], "height": SIZE[1]}
#: FIFOs smaller than one pair's matches and one frame's streaks of the test scene: the processor
#: keeps them whole by serving MATCH_HALF and STREAK_HALF, and loses records when it stops reading.
SMALL_FIFOS = {**PARAMS, "match_fifo": 64, "streak_fifo": 16}
FAULTS_SEED, FAULTS_THRESHOLD = 64, int(strength_code(20 << 10))


def _sim(sim, params, **cfg):
    runner.run(sim, "sensor_system", "heliovision.hdl.sim.harness:SensorSystem", params, "tb.test_sensor",
               env=cfg, extra_sources=[ZBT_SRAM])


@pytest.mark.parametrize("cam_ns", [40, pytest.param(25, marks=pytest.mark.long)])
def test_sensor_frames_through_the_bus(sim, cam_ns):
    """Four frames of a moving texture with a red and a cyan dot, camera at 25 MHz (and 40 MHz in
    `make sim`): about 150 k cycles. The small FIFOs are served at half full; they are also the
    build of the bad-input test (each build of the whole sensor takes minutes)."""
    _sim(sim, SMALL_FIFOS, scenario="frames", frames=4, seed=61, threshold=THRESHOLD, cam_ns=cam_ns)


def test_sensor_bad_input(sim):
    """Fourteen frames, camera at 40 MHz: a processor that stops reading for two frames (both FIFOs
    overflow, counted; the camera never stalls; the next pair is right once it reads again); a short
    frame and a long line (counted; the frames after them right); THRESHOLD written in mid-frame
    (the frame in progress keeps the old one)."""
    _sim(sim, SMALL_FIFOS, scenario="faults", seed=FAULTS_SEED, threshold=FAULTS_THRESHOLD, cam_ns=25)


def test_model_scene_has_dots_and_features():
    frames = scene(4, 61)
    _, table, enable = class_words(CLASSES)
    out = model.run(frames, model.Config(THRESHOLD, table, enable))
    assert all(set(f.streaks["class"].tolist()) == {0, 1} for f in out)
    assert all(len(f.matches) > 0 for f in out[1:]) and all(0 < len(f.features) < 40 for f in out)


def test_mid_frame_threshold_changes_the_result():
    """The scenario's mid-frame THRESHOLD write must matter, or the test could not tell when it
    takes effect."""
    steps = scenario("faults")
    frames = scene(len(steps), FAULTS_SEED)
    _, table, enable = class_words(CLASSES)
    k = next(j for j, s in enumerate(steps) if s["threshold"])
    late = expected_results(frames, steps, FAULTS_THRESHOLD, table, enable)
    early = model.run(frames, [model.Config(FAULTS_THRESHOLD if j < k else steps[k]["threshold"], table, enable)
                               for j in range(len(steps))])
    assert len(late[k + 1].matches) != len(early[k + 1].matches)
