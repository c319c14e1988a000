"""Frame store: frames through the SRAM controller into rotating slots, read back by a mock matcher."""

import gc

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model.frame_store import PairStream, pack_frame, pairs, slot_geometry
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


@pytest.mark.filterwarnings("ignore::amaranth.hdl.UnusedElaboratable")      # refused, never elaborated
def test_fewer_than_eight_slots_are_refused():
    """Up to seven slots can be busy or current at once (docs/frame_store.md): seven would leave none."""
    from heliovision.hdl.frame_store import FrameStore

    with pytest.raises(ValueError, match="at least 8 slots") as refused:
        FrameStore(64, 32, slots=7)
    del refused                     # the traceback holds the half-built store: collect it here
    gc.collect()


def test_model_pair_stream_never_withdraws_and_offers_the_newest():
    model = PairStream()
    model.step(new_pair=(0, 1))
    assert not model.valid and model.pending == (0, 1)
    model.step()                                        # offered one edge after it became pending
    assert model.valid and model.offer == (0, 1)
    model.step(new_pair=(1, 2))                         # not taken: the offer stays, (1, 2) waits
    assert model.valid and model.offer == (0, 1) and model.pending == (1, 2)
    model.step(ready=True)                              # taken
    assert model.taken and not model.valid
    model.step(new_pair=(2, 3))                         # replaces (1, 2), which is lost
    model.step(new_pair=(3, 4))
    assert model.skipped == 2 and model.pending == (3, 4) and not model.valid
    model.step(done=True)
    model.step()                                        # free again: the newest pair is offered
    assert model.valid and model.offer == (3, 4) and model.pending is None and model.skipped == 2


async def _pair_monitor(dut, complete, stop):
    """Check ``pair`` on every cycle: the stream rule, then valid and frames against the model's
    :class:`PairStream`, stepped with the frames that complete (``stored``), ``ready`` and ``pair_done``."""
    from cocotb.triggers import RisingEdge

    order = [k for k, c in enumerate(complete) if c]      # frames in the order they complete
    model, prev, cycle = PairStream(), None, 0
    while not stop["done"]:
        await RisingEdge(dut.clk)
        now = (bool(dut.pair__valid.value), bool(dut.pair__ready.value), bool(dut.pair_done.value),
               int(dut.pair__payload.value), int(dut.stored.value))
        valid, _, _, word, stored = now
        if prev is not None:
            p_valid, p_ready, p_done, p_word, p_stored = prev
            if p_valid and not p_ready and not valid:
                raise AssertionError(f"pair: valid withdrawn before the transfer at cycle {cycle}")
            if p_valid and not p_ready and word != p_word:
                raise AssertionError(f"pair: payload changed before the transfer at cycle {cycle}")
            new = None
            if stored != p_stored:                        # a frame completed at the last edge
                k = order[p_stored]
                new = ((k - 1) & 0xFFFF, k & 0xFFFF) if k and complete[k - 1] else None
            model.step(new, p_ready, p_done)
            got = (word >> 2 * stop["addr_bits"] & 0xFFFF, word >> 2 * stop["addr_bits"] + 16)
            if valid != model.valid or (valid and got != model.offer):
                raise AssertionError(f"pair at cycle {cycle}: valid {valid}, frames {got}; the model "
                                     f"has valid {model.valid}, frames {model.offer}")
        prev, cycle = now, cycle + 1
    stop["model_skipped"] = model.skipped


async def _matcher(dut, tb, cfg, framing, w, h, taken, stop):
    """Take each offered pair, read both slots back through port b and check them, then release.

    With ``hold`` in the configuration the first pair is held until that many frames are stored."""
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
        while len(taken) == 1 and int(dut.stored.value) < cfg.get("hold", 0):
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
    taken, stop = [], {"done": False, "busy": False, "slots": set(), "addr_bits": cfg["addr_bits"]}
    monitor = cocotb.start_soon(_pair_monitor(dut, complete, stop))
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
    for task in (monitor, matcher):
        if task.done() and task.exception():
            raise task.exception()
    it = iter(expected)
    assert all(p in it for p in taken), f"pairs taken {taken} are not in order among {expected}"
    compare_values("pairs taken + skipped", len(expected), len(taken) + int(dut.skipped.value))
    compare_values("skipped (model)", stop["model_skipped"], int(dut.skipped.value))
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
    if cfg.get("hold"):
        assert taken and taken[0] == (0, 1), f"the first pair taken is {taken[:1]}, not (0, 1)"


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


def test_rtl_held_pair_is_never_overwritten(sim):
    """The matcher holds the first pair while all twelve frames are written (the rotation passes its
    slots after seven) and only then reads it back: both of its slots must be intact."""
    _sim(sim, [22, 10], kinds=KINDS, pattern="none", matcher_delay=0, seed=64, hold=len(KINDS))


def test_rtl_resynchronises_after_frame_errors(sim):
    faults = [None, None, "short", None, "bad_eol", None, "bad_start", "junk", None, "long", None, None]
    _sim(sim, [22, 10], kinds=KINDS, faults=faults, pattern="random", matcher_delay=0, seed=63)


@pytest.mark.parametrize("size,pattern", [([1, 6], "random"), ([2, 1], "none")])
def test_rtl_one_pixel_wide_and_two_pixel_frames(sim, size, pattern):
    """A frame one pixel wide ends a word and a row at its first pixel, where the row address is
    the slot's just chosen (the store's only such case); back-to-back frames of two pixels, the
    smallest, complete 2 cycles after they start, as soon as the frame number counted a cycle late
    may be used."""
    _sim(sim, size, kinds=KINDS, pattern=pattern, matcher_delay=0, seed=65)
