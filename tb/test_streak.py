"""Streak finder: golden model rules, RTL vs model under stalls, framing faults and overflow."""

import numpy as np
import pytest

from heliovision.hdl.model.pixel import split_frames
from heliovision.hdl.model.streak import mask_from_streaks, streaks, streaks_from_mask
from tb import faults, runner
from tb.stimulus import mask_frame
from tb.streak_check import check_records

SIZE = [40, 24]                     # width, height: one build for every streak-finder test


# --- model ---------------------------------------------------------------------------------------

def test_model_runs_ends_and_order():
    mask = np.array([[1, 3, 3, 2, 0, 1],
                     [255, 255, 0, 0, 0, 4]], np.uint8)
    rec = streaks(mask)
    got = [tuple(int(v) for v in r) for r in rec[["class", "row", "first", "last"]]]
    expect = [(0, 0, 0, 2), (1, 0, 1, 3), (0, 0, 5, 5)]
    expect += [(k, 1, 0, 1) for k in range(8)] + [(2, 1, 5, 5)]
    assert got == expect                                  # raster order of the last pixel, then class
    assert np.array_equal(mask_from_streaks(rec, 2, 6), mask)


def test_model_early_end_keeps_only_seen_ends():
    mask = np.array([[1, 1, 0, 1, 1, 1],
                     [1, 1, 1, 0, 0, 0]], np.uint8)

    def seen(n):
        return [(int(r["row"]), int(r["first"]), int(r["last"])) for r in streaks(mask, n)]

    assert seen(3) == [(0, 0, 1)]                         # pixel 2 shows the first run's end
    assert seen(5) == [(0, 0, 1)]                         # the run at 3..4 may go on
    assert seen(6) == [(0, 0, 1), (0, 3, 5)]              # a line end is an end
    assert seen(9) == [(0, 0, 1), (0, 3, 5)]
    assert seen(10) == [(0, 0, 1), (0, 3, 5), (1, 0, 2)]


def test_model_matches_run_length_encoding_per_class():
    mask = mask_frame("stripes", 24, 40, 1)
    rec = streaks(mask)
    for k in range(8):
        ref = streaks_from_mask(mask >> k & 1, k)
        mine = rec[rec["class"] == k]
        assert np.array_equal(np.sort(mine, order=["row", "first"]), ref)


# --- RTL -----------------------------------------------------------------------------------------



async def _run(dut):
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack
    from tb.coretb import config

    cfg = config()
    w, h = cfg["size"]
    frames = [mask_frame(k, h, w, cfg["seed"] + j) for j, k in enumerate(cfg["kinds"])]
    data, sof, eol = faults.transfers(cfg, frames)
    framing = split_frames(data, sof, eol, w, h)
    tb = await check_records(dut, cfg, pack(PixelLayout(8), data=data, sof=sof, eol=eol), framing)
    if cfg.get("faults"):
        # Junk after the last frame: one more error, and the error flag is up while waiting.
        junk = pack(PixelLayout(8), data=data[:5], sof=np.zeros(5, bool), eol=np.zeros(5, bool))
        await tb.stream({"i": junk}, {}, timeout=1000)
        assert int(dut.error.value) == 1, "error flag low while dropping junk"
        assert int(dut.frame_errors.value) == framing.errors + 1
        assert int(dut.dropped.value) == framing.dropped + 5


try:
    import cocotb

    run_streaks = cocotb.test()(_run)
except ImportError:  # pragma: no cover - cocotb is a test dependency
    pass


def _sim(sim, **cfg):
    runner.run(sim, "streak", "heliovision.hdl.streak:StreakFinder", {"width": SIZE[0], "height": SIZE[1]},
               "tb.test_streak", env={"size": SIZE, **cfg})


KINDS = ["discs", "full", "edges", "stripes", "empty", "discs"]


def test_rtl_matches_model_under_bursty_stalls(sim):
    # Random stalls are in the framing test below; one run each keeps the suite short.
    _sim(sim, kinds=KINDS, pattern="bursty", seed=41)


def test_rtl_resynchronises_after_frame_errors(sim):
    kinds = ["discs", "stripes", "edges", "discs", "stripes", "full", "discs"]
    _sim(sim, kinds=kinds, faults=[None, "short", "bad_eol", "junk", "long", "bad_start", None],
         pattern="random", seed=42)


def test_rtl_overflow_is_counted_never_silent(sim):
    _sim(sim, kinds=["noise", "noise"], pattern="heavy", seed=43, overflow=True)


def test_scoreboard_catches_corrupted_record(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, kinds=["discs"], pattern="none", seed=44, corrupt=True)
