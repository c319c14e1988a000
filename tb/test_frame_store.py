"""Frame store: frames through the SRAM controller into rotating slots, read back by a mock matcher."""

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model.frame_store import pack_frame, pairs, slot_geometry
from heliovision.hdl.model.pixel import split_frames
from heliovision.hdl.sim import ZBT_SRAM
from tb import runner
from tb.faults import transfers

ADDR_BITS = 16


def test_model_packing_and_slots():
    frame = np.arange(30, dtype=np.uint8).reshape(3, 10)
    words = pack_frame(frame)
    assert words.shape == (3, 3) and words[0, 0] == 0x03020100 and words[1, 2] == 0x00001312
    assert slot_geometry(640, 480, 8, 20) == (160, 17)           # 8 VGA slots fill the 4 MB exactly
    with pytest.raises(ValueError):
        slot_geometry(1024, 512, 16, 20)
    assert pairs([True, True, False, True, True, True]) == [(0, 1), (3, 4), (4, 5)]


async def _matcher(dut, tb, cfg, framing, w, h, taken, stop):
    """Take each offered pair, read both slots back through port b and check them, then release."""
    from cocotb.triggers import RisingEdge

    from heliovision.hdl.frame_store import PairLayout
    from heliovision.hdl.sim.payload import pack, unpack
    from heliovision.hdl.sram import SRAMRequest
    from tb import streams

    rng = np.random.default_rng(cfg["seed"] + 1)
    bits = cfg["addr_bits"]
    wpr, _ = slot_geometry(w, h, 8, bits)
    offsets = np.arange(h * wpr)                    # a slot's words, rows back to back
    while not stop["done"]:
        await RisingEdge(dut.clk)
        if not dut.pair__valid.value:
            continue
        pair = unpack(PairLayout(bits), [int(dut.pair__payload.value)])
        stop["busy"] = True
        dut.pair__ready.value = 1
        await RisingEdge(dut.clk)
        dut.pair__ready.value = 0
        t, s = int(pair["template_frame"][0]), int(pair["search_frame"][0])
        taken.append((t, s))
        stop["slots"] |= {int(pair["template_base"][0]), int(pair["search_base"][0])}
        for _ in range(int(rng.integers(0, cfg["matcher_delay"] + 1))):
            await RisingEdge(dut.clk)
        for which, frame_no in (("template_base", t), ("search_base", s)):
            base = int(pair[which][0])
            reqs = pack(SRAMRequest(bits), addr=base + offsets)
            src = streams.Source(dut, "b__req", reqs, tb._pause(7, 997))
            snk = streams.Sink(dut, "b__resp", tb._pause(8, 991), len(reqs))
            await streams.run(dut.clk, [src], [snk], timeout=20 * len(reqs) + 100)
            dut.b__req__valid.value = 0
            got = np.array(snk.words, dtype=np.uint64).reshape(h, wpr)
            exp = pack_frame(framing.frames[frame_no]).astype(np.uint64)
            last = (w - 1) % 4                       # bytes past the row end are not compared
            mask = np.full((h, wpr), 0xFFFFFFFF, np.uint64)
            mask[:, -1] = (1 << (8 * (last + 1))) - 1
            bad = np.argwhere((got & mask) != (exp & mask))
            if len(bad):
                y, k = bad[0]
                raise AssertionError(f"frame {frame_no} read back from slot at {base:#x}: word {k} of row "
                                     f"{y} is {int(got[y, k]):#010x}, expected {int(exp[y, k]):#010x}")
        dut.pair_done.value = 1
        await RisingEdge(dut.clk)
        dut.pair_done.value = 0
        stop["busy"] = False


async def _run(dut):
    from cocotb.triggers import ClockCycles

    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack
    from tb import streams
    from tb.coretb import CoreTB, config, report
    from tb.scoreboard import compare_values

    cfg = config()
    w, h = cfg["size"]
    data, sof, eol = transfers(cfg)
    framing = split_frames(data, sof, eol, w, h)
    complete = [r == w * h for r in framing.received]
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"], sources=("i", "b__req"), sinks=("pair", "b__resp"))
    dut.latency.value = int(np.random.default_rng(cfg["seed"]).integers(1, 5))
    dut.pair_done.value = 0
    await tb.reset()
    taken, stop = [], {"done": False, "busy": False, "slots": set()}
    matcher = cocotb.start_soon(_matcher(dut, tb, cfg, framing, w, h, taken, stop))
    src = streams.Source(dut, "i", pack(PixelLayout(8), data=data, sof=sof, eol=eol), tb._pause(1, 4093))
    await streams.run(dut.clk, [src], [], timeout=40 * len(data) + 1000)
    dut.i__valid.value = 0
    expected = pairs(complete)
    for _ in range(1000):                    # let the matcher finish the pairs still on offer
        if matcher.done() or (not stop["busy"] and len(taken) + int(dut.skipped.value) >= len(expected)):
            break
        await ClockCycles(dut.clk, 50)
    stop["done"] = True
    await ClockCycles(dut.clk, 5)
    if matcher.done() and matcher.exception():
        raise matcher.exception()
    it = iter(expected)
    assert all(p in it for p in taken), f"pairs taken {taken} are not in order among {expected}"
    compare_values("pairs taken + skipped", len(expected), len(taken) + int(dut.skipped.value))
    compare_values("stored", sum(complete), int(dut.stored.value))
    compare_values("frames", len(framing.frames), int(dut.frames.value))
    compare_values("frame_errors", framing.errors, int(dut.frame_errors.value))
    compare_values("dropped", framing.dropped, int(dut.dropped.value))
    tb.cycles, tb.latency = src.cycles[-1] - src.cycles[0] + 1, 0
    report(tb, frames=len(framing.frames), pixels=len(data))
    if cfg.get("expect_skips"):
        assert int(dut.skipped.value) > 0, "the slow matcher skipped no pair: the test tests nothing"
    if cfg.get("all_slots"):
        compare_values("slots read back", 8, len(stop["slots"]))


run_frame_store = cocotb.test()(_run)


def _sim(sim, size, **cfg):
    runner.run(sim, "frame_store_system", "heliovision.hdl.sim.harness:FrameStoreSystem",
               {"width": size[0], "height": size[1], "addr_bits": ADDR_BITS}, "tb.test_frame_store",
               env={"size": size, "addr_bits": ADDR_BITS, **cfg}, extra_sources=[ZBT_SRAM])


KINDS = ["texture", "noise", "edges", "checkerboard", "texture", "noise", "texture", "edges", "noise",
         "texture", "checkerboard", "noise"]


@pytest.mark.parametrize("pattern", ["none", "random"])
def test_rtl_every_frame_reads_back_from_every_slot(sim, pattern):
    """Twelve frames with a matcher fast enough to take every pair: all eight slots are used."""
    _sim(sim, [22, 10], kinds=KINDS, pattern=pattern, matcher_delay=0, seed=61, all_slots=True)


def test_rtl_slow_matcher_skips_pairs(sim):
    _sim(sim, [22, 10], kinds=KINDS, pattern="light", matcher_delay=2000, seed=62, expect_skips=True)


def test_rtl_resynchronises_after_frame_errors(sim):
    faults = [None, None, "short", None, "bad_eol", None, "bad_start", "junk", None, "long", None, None]
    _sim(sim, [22, 10], kinds=KINDS, faults=faults, pattern="random", matcher_delay=0, seed=63)
