"""Streak finder: golden model rules, RTL vs model under stalls, framing faults and overflow."""

import numpy as np
import pytest

from heliovision.hdl.model.pixel import split_frames
from heliovision.hdl.model.streak import mask_from_streaks, streaks
from heliovision.sw.components import streaks_from_mask
from tb import faults, runner

FIELDS = {"cls": "class", "row": "row", "first": "first", "last": "last"}
SIZE = [40, 24]                     # width, height: one build for every streak-finder test


def mask_frame(kind, h, w, seed):
    """An 8-bit class-mask frame of the named kind."""
    from heliovision.hdl.model.colour_class import classify, threshold_table
    from heliovision.hdl.model.hsv import rgb2hsv
    from tb import images
    from tb.test_colour_class import TEST_CLASSES

    rng = np.random.default_rng(seed)
    if kind == "discs":                                   # the real thing: eight classes of a scene
        return classify(rgb2hsv(images.colour_discs(h, w, seed)), *threshold_table(TEST_CLASSES))
    if kind == "full":                                    # every class over every whole row
        return np.full((h, w), 255, np.uint8)
    if kind == "edges":                                   # runs from column 0 and to column w-1
        xs = np.arange(w)
        a, b = rng.integers(0, w, (2, h, 8, 1))           # per row and class: [0, a] and [b, w-1]
        bits = (xs <= a) | (xs >= b)                      # (h, 8, w); overlapping ranges merge
        return (bits.astype(np.uint8) << np.arange(8, dtype=np.uint8)[:, None]).sum(1).astype(np.uint8)
    if kind == "stripes":                                 # random segments of random class sets
        out = np.zeros((h, w), np.uint8)
        for y in range(h):
            x = 0
            while x < w:
                n = int(rng.integers(1, 10))
                out[y, x:x + n] = rng.integers(0, 256)
                x += n
        return out
    if kind == "noise":                                   # a record storm: every bit random
        return rng.integers(0, 256, (h, w), dtype=np.uint8)
    if kind == "empty":
        return np.zeros((h, w), np.uint8)
    raise ValueError(kind)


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

def model_records(framing):
    """The model's records of every frame of a resynchronised input, one array per frame."""
    return [streaks(f, r) for f, r in zip(framing.frames, framing.received)]


async def check_records(dut, cfg, words, framing):
    """Stream ``words`` through a records-producing DUT and compare everything with the model.

    ``framing`` is the resynchronised view of the input (:func:`heliovision.hdl.model.pixel.split_frames`) of
    class masks. Without overflow the records must be equal; with ``cfg["overflow"]`` they must be
    an ordered subsequence whose shortfall the overflow counter accounts for exactly. Reports the
    latency from each record's last pixel to the record when the input has no faults.
    """
    from heliovision.hdl.streak import StreakLayout
    from tb.coretb import CoreTB, report
    from tb.scoreboard import compare_records, compare_values

    w, h = cfg["size"]
    per_frame = model_records(framing)
    expected = np.concatenate(per_frame)
    heavy = cfg.get("overflow", False)
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    await tb.reset()
    # With overflow the number of records depends on the stalls: collect until the FIFO drains.
    got = (await tb.stream({"i": words}, {"o": (StreakLayout(w, h), None if heavy else len(expected))},
                           timeout=20 * (len(words) + len(expected)) + 2000,
                           settle=40 * w if heavy else 32))["o"]
    if cfg.get("corrupt"):
        got["first"][len(expected) // 2] ^= 1
    got = {f: got[k] for k, f in FIELDS.items()}
    if heavy:
        lost = int(dut.overflow.value)
        assert lost > 0, "the overflow test did not overflow"
        compare_values("records received + overflow", len(expected), len(got["row"]) + lost)
        table = np.stack([got[f] for f in FIELDS.values()], -1)
        ref = np.stack([expected[f].astype(np.int64) for f in FIELDS.values()], -1)
        pos = 0
        for r in table:                                   # an ordered subsequence of the model's
            while pos < len(ref) and not np.array_equal(ref[pos], r):
                pos += 1
            assert pos < len(ref), f"record {r.tolist()} is not in the model's output (in order)"
            pos += 1
    else:
        compare_records("streaks", expected, got, list(FIELDS.values()))
        compare_values("overflow", 0, int(dut.overflow.value))
        compare_values("count of the last frame", len(per_frame[-1]), int(dut.count.value))
    compare_values("frames", len(framing.frames), int(dut.frames.value))
    compare_values("frame_errors", framing.errors, int(dut.frame_errors.value))
    compare_values("dropped", framing.dropped, int(dut.dropped.value))
    compare_values("error after a good last frame", 0, int(dut.error.value))
    if not cfg.get("faults") and not heavy:
        frame = np.concatenate([np.full(len(r), j) for j, r in enumerate(per_frame)])
        last_pixel = frame * w * h + got["row"] * w + got["last"]
        cycles = tb.transfer_cycles
        lat = np.asarray(cycles["o"]) - np.asarray(cycles["i"])[last_pixel]
        inner = got["last"] != w - 1
        report(tb, pixels=len(per_frame) * w * h, records=len(expected),
               records_per_frame=len(expected) / len(per_frame),
               record_latency_min=int(lat.min()) if len(lat) else None,
               record_latency_max=int(lat.max()) if len(lat) else None,
               # Runs that end inside their row wait for the next pixel to show the end.
               record_latency_inner_min=int(lat[inner].min()) if inner.any() else None,
               input_cycles=int(cycles["i"][-1] - cycles["i"][0] + 1))
    return tb


async def _run(dut):
    from heliovision.hdl.pixel import PixelLayout
    from tb.coretb import config
    from tb.payload import pack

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
