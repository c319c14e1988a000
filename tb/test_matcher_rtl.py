"""Correlator RTL (``hdl/matcher.py``, ``hdl/ssd_group.py``) against the golden model, both simulators.

The system under test is ``heliovision.hdl.sim.harness.MatcherSystem``: frames are written into SRAM by the frame
store, the matcher takes each pair and reads it back, and the testbench feeds the features of every
frame (Harris model features, or crafted ones at borders and corners). Model-side tests of the
function itself are in ``tb/test_matcher.py``.
"""

import json

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model import harris, matcher
from heliovision.hdl.model.pixel import frame_to_transfers
from heliovision.hdl.sim import DSP48, MULT18X18D, ZBT_SRAM, capture
from tb import images, runner
from tb.scoreboard import compare_records, compare_values


def scenario(cfg):
    """The frames and the features of each frame a configuration describes.

    Frames are crops of one larger image moving by ``shift`` per frame (inside the search range),
    with uniform noise of ±``noise`` added (0: exact copies, so periodic images give tied SSDs).
    Features are the Harris model's (at most ``max_features`` per frame, strongest kept in raster
    order), or with ``random_features`` that many random positions anywhere in (and some outside)
    the frame plus its four corners, or ``features``, the same positions in every frame. The last
    frame has none: no pair would use them.
    """
    w, h = cfg["size"]
    rng = np.random.default_rng(cfg["seed"])
    n, (dx, dy), noise = cfg["frames"], cfg.get("shift", [3, -2]), cfg.get("noise", 3)
    margin = 2 + (n - 1) * max(abs(dx), abs(dy))
    big = images.make(cfg.get("kind", "texture"), h + 2 * margin, w + 2 * margin, cfg["seed"]).astype(int)
    frames = []
    for j in range(n):
        crop = big[margin - j * dy:margin - j * dy + h, margin - j * dx:margin - j * dx + w]
        frames.append(np.clip(crop + rng.integers(-noise, noise + 1, crop.shape), 0, 255).astype(np.uint8))
    feats = []
    for frame in frames[:-1]:
        if cfg.get("features"):
            feats.append(np.array(cfg["features"], np.int64))
        elif cfg.get("random_features"):
            k = cfg["random_features"]
            xy = np.stack([rng.integers(0, w + 3, k), rng.integers(0, h + 3, k)], -1)
            corners = [[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1], [4, 4], [w - 4, h - 4], [3, 4]]
            feats.append(np.concatenate([corners, xy]))
        else:
            f = harris.features(frame, cfg.get("threshold", harris.DEFAULT_THRESHOLD))
            strongest = np.argsort(-f["strength"].astype(int), kind="stable")
            keep = np.sort(strongest[:cfg.get("max_features", len(f))])
            feats.append(np.stack([f["x"][keep], f["y"][keep]], -1).astype(np.int64))
    feats.append(np.zeros((0, 2), np.int64))     # the last frame's would never be matched
    return frames, feats


def expected_matches(frames, feats, t, offset=(0, 0)):
    """The model's ``(pairs, skipped)`` for the features of frame ``t`` matched into ``t + 1`` with
    the search ``offset``."""
    return matcher.match(frames[t], frames[t + 1], {"x": feats[t][:, 0], "y": feats[t][:, 1]}, offset=offset)


async def _run(dut):
    from cocotb.triggers import ReadOnly, RisingEdge

    from heliovision.hdl.harris import FeatureRecord
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack, unpack
    from heliovision.hdl.ssd_group import MatchLayout
    from tb import streams
    from tb.coretb import CoreTB, config, report

    cfg = config()
    frames, feats = scenario(cfg)
    depth = cfg.get("buffer_depth", 8192)
    # As from the detector, a frame's features arrive after its pixels; with `late_features`, only
    # after the next frame's, once their pair is on offer, so the matcher must wait for them.
    late = int(cfg.get("late_features", False))
    if late:
        kept = feats                             # the buffer empties as they arrive: nothing is lost
    else:
        # All of a frame's features are buffered before its pair is taken: the first `depth` stay.
        before = np.cumsum([0] + [len(f) for f in feats])
        kept = [f[:max(0, depth - b)] for f, b in zip(feats, before)]
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"], sources=("i", "features"), sinks=("matches",))
    latency = cfg.get("latency") or int(np.random.default_rng(cfg["seed"]).integers(1, 5))
    dut.latency.value = latency
    await tb.reset()

    done = []                                    # (template frame, matches) of every done pulse
    # Search offsets, one per pair matched, in order. Each is set as the previous pair's done
    # pulses, before the matcher can take the next pair, as a processor guiding the search sets
    # it; once a pair's first match leaves, the inputs change to a random value, which that pair
    # must not see (the offset is the one it was taken with).
    offsets = [tuple(o) for o in cfg.get("offsets", [[0, 0]])]
    junk = np.random.default_rng(cfg["seed"] + 1)

    def set_offset(dx, dy, p=0, q=0):
        dut.search_dx.value = dx & ((1 << matcher.OFFSET_X_BITS) - 1)
        dut.search_dy.value = dy & ((1 << matcher.OFFSET_Y_BITS) - 1)
        dut.search_p.value, dut.search_q.value = (c & ((1 << matcher.LINEAR_BITS) - 1) for c in (p, q))

    set_offset(*offsets[0])

    async def steer():
        while True:
            await RisingEdge(dut.done)
            set_offset(*offsets[min(len(done) + 1, len(offsets) - 1)])

    async def disturb():
        while True:
            await RisingEdge(dut.matches__valid)
            set_offset(int(junk.integers(*matcher.OFFSET_X_RANGE)), int(junk.integers(*matcher.OFFSET_Y_RANGE)),
                       *(int(c) for c in junk.integers(*matcher.LINEAR_RANGE, size=2)))

    if len(offsets) > 1 or offsets[0] != (0, 0):
        cocotb.start_soon(steer())
        cocotb.start_soon(disturb())

    async def watch_done():
        while True:
            await RisingEdge(dut.done)
            await ReadOnly()                     # the status must describe the frame during the pulse
            done.append((int(dut.template_frame.value), int(dut.frame_matches.value)))

    cocotb.start_soon(watch_done())
    px = [frame_to_transfers(f) for f in frames]
    data, sof, eol = (np.concatenate([p[k] for p in px]) for k in range(3))
    pixels = pack(PixelLayout(8), data=data, sof=sof, eol=eol)
    xs = np.concatenate([np.append(f[:, 0], 0) for f in feats])
    ys = np.concatenate([np.append(f[:, 1], 0) for f in feats])
    eof = np.concatenate([np.append(np.zeros(len(f), int), 1) for f in feats])
    records = pack(FeatureRecord(), word__x=xs, word__y=ys, eof=eof)
    n_pairs = len(frames) - 1

    def all_pairs_accounted():
        """every pair matched or skipped by the frame store"""
        return len(done) + int(dut.store_skipped.value) >= n_pairs

    w, h = cfg["size"]
    record_frame = np.concatenate([[j] * (len(f) + 1) for j, f in enumerate(feats)])
    pixel_src = streams.Source(dut, "i", pixels, tb._pause(1, 4093))

    def frame_sent(k):
        """the frame of feature record k has been sent (or the next one, with late_features)"""
        return pixel_src.sent >= min(len(frames), record_frame[k] + 1 + late) * w * h

    sources = [pixel_src, streams.Source(dut, "features", records, tb._pause(2, 4093), gate=frame_sent)]
    sink = streams.Sink(dut, "matches", tb._pause(3, 4093, cfg.get("consumer")), 0)
    per_feature = 4200 * len(frames) * max(len(f) for f in feats) + 1
    await streams.run(dut.clk, sources, [sink], timeout=8 * len(pixels) + per_feature + 5000, settle=64,
                      until=all_pairs_accounted)
    got = unpack(MatchLayout(), sink.words)
    if cfg.get("corrupt") and len(sink.words):
        got["second"][len(sink.words) // 2] ^= 1
    fields = list(matcher.PAIR_DTYPE.names)

    pos, skipped, processed = 0, 0, []
    for j, (t, count) in enumerate(done):
        offset = offsets[min(j, len(offsets) - 1)]
        exp, skip = expected_matches(frames, kept, t, offset)
        compare_values(f"matches of frame {t}", len(exp), count)
        compare_records(f"matches of frame {t} (latency {latency}, search offset {offset})", exp,
                        {k: v[pos:pos + count] for k, v in got.items()}, fields)
        pos, skipped = pos + count, skipped + skip
        processed.append(t)
    compare_values("matches outside any frame", pos, len(sink.words))
    stale = sum(len(kept[t]) for t in range(max(processed, default=-1)) if t not in processed)
    compare_values("skipped", skipped, int(dut.skipped.value))
    compare_values("stale", stale, int(dut.stale.value))
    compare_values("matched", pos, int(dut.matched.value))
    compare_values("overflow", sum(map(len, feats)) - sum(map(len, kept)), int(dut.overflow.value))
    compare_values("pairs matched + skipped by the frame store", n_pairs,
                   len(done) + int(dut.store_skipped.value))
    if cfg.get("expect_stale"):
        assert stale > 0, "no frame's features went stale: the test tests nothing"
    n_matched_features = int(sum(len(kept[t]) for t in processed)) - skipped
    assert n_matched_features >= cfg.get("min_features", 0), f"only {n_matched_features} features matched"
    if cfg.get("expect_overflow"):
        assert int(dut.overflow.value) > 0, "the buffer did not overflow: the test tests nothing"
    tb.cycles, tb.latency = sink.last - sources[0].cycles[-1] if sink.words else 0, latency
    report(tb, features=n_matched_features, matches=pos)


run_matcher = cocotb.test()(_run)


def _sim(sim, size, groups=1, lanes=4, buffer_depth=8192, squares="table", products="fabric", **cfg):
    params = {"width": size[0], "height": size[1], "groups": groups, "lanes": lanes,
              "buffer_depth": buffer_depth, "squares": squares, "products": products}
    kinds = ([squares] if isinstance(squares, str) else squares) + [products]
    blocks = [MULT18X18D] * ("ecp5_dsp" in kinds) + [DSP48] * ("dsp48_table" in kinds)
    runner.run(sim, "matcher_system", "heliovision.hdl.sim.harness:MatcherSystem", params, "tb.test_matcher_rtl",
               env={"size": size, "buffer_depth": buffer_depth, **cfg}, extra_sources=[ZBT_SRAM, *blocks])


# Four cocotb configurations (each a Verilator build of up to two minutes): 70 × 40 frames, whose
# width is not a multiple of 4, with 4 lanes × 1 group, 8 × 2 with a 16-entry buffer and 16 × 2;
# 1021 × 33 with 16 × 2. Free-running: 70 × 40 with 16 × 2, and VGA with 16 × 4.
SMALL = [70, 40]
THRESHOLD_100K = int(harris.strength_code(100 << 10))


@pytest.mark.parametrize("lanes,groups,depth,squares,pattern,latency,offsets", [
    (4, 2, 8192, ["multiplier", "ecp5_dsp"], "random", 4, None),
    (8, 2, 16, ["dsp48_table", "table"], "bursty", 2, None),
    (16, 2, 8192, "table", "none", 1, None),
    # Two minutes under Icarus (make sim), seconds under Verilator (make test).
    pytest.param(16, 2, 8192, "table", "random", 3, [[20, -14], [-1024, 511], [6, -3]],
                 marks=pytest.mark.slow_on_icarus),
    pytest.param(16, 2, 8192, "table", "random", 2,
                 [[2, -3, 9830, -6554], [0, 0, -32768, 32767], [-7, 9, 1234, -23456]],
                 marks=pytest.mark.slow_on_icarus)],
    ids=["4-2-8192-multiplier+ecp5_dsp-random-4", "8-2-16-dsp48_table+table-bursty-2", "16-2-8192-table-none-1",
         "16-2-8192-table-random-3-offsets", "16-2-8192-table-random-2-linear-ecp5_dsp"])
def test_rtl_textured_pairs(sim, lanes, groups, depth, squares, pattern, latency, offsets):
    """Three frames moving by (3, −2): both pairs, every group organisation and every way of
    squaring (a group of multipliers beside one of ECP5 multiplier blocks, one with DSP48 differences
    beside one with fabric ones), back-pressure, each SRAM
    latency; with ``offsets``, four frames moving by (−6, 8) and a search offset per pair (in
    70 × 40 frames most areas clamp to a border: the extremes clamp all of them), changed between
    pairs and disturbed while a pair is matched. Of its 23 matches,
    6 differ from those without dy, 2 from those without dx, and 1 (the first feature of the
    second pair, buffered before that pair was taken) from the previous pair's offset. With a linear
    part (``linear``: a turn and scale of up to ±1 about the centre, the registers' extremes), each
    feature's area moves by its own offset, its four products in ECP5 multiplier blocks
    (``test_rtl_wide_frame``'s linear case has them in the fabric)."""
    extra = {"offsets": offsets, "frames": 4, "shift": [-6, 8], "min_features": 20} if offsets else {"frames": 3}
    products = "ecp5_dsp" if offsets and len(offsets[0]) == 4 else "fabric"   # the linear part's blocks
    _sim(sim, SMALL, groups, lanes, depth, squares, products, max_features=8, pattern=pattern,
         latency=latency, seed=71 + lanes, **extra)


def test_rtl_ties_and_late_features(sim):
    """A checkerboard copied exactly: every feature has many equal minima (the first in raster order
    wins), and each frame's features arrive only after its pair is on offer."""
    _sim(sim, SMALL, 2, 8, 16, frames=3, kind="checkerboard", noise=0, shift=[0, 0], max_features=8,
         late_features=True, pattern="random", latency=3, seed=86)


@pytest.mark.slow_on_icarus
def test_rtl_features_at_borders_and_corners(sim):
    """Random positions everywhere (some outside the frame), clamped search areas on every side."""
    _sim(sim, SMALL, 2, 8, 16, frames=2, kind="noise", random_features=9, pattern="random", seed=81)


@pytest.mark.parametrize("kind", ["texture", "noise"])
def test_rtl_matches_at_the_corners_of_their_search_areas(sim, kind):
    """Unmoved frames, features whose matches lie at the corners of their (clamped) search areas,
    u = 0 or 56 and v = 0 or 24 in a 70 × 40 frame: the neighbours beyond are outside
    (``SSD_NONE``), those inside are read from the surface's first and last words and rows. A
    minimum in the last word is found as pass 1 drains, and pass 2 must start from it: on noise the
    best before it lies anywhere, so starting pass 2 a cycle early gives another ``second``."""
    _sim(sim, SMALL, 2, 8, 16, frames=2, kind=kind, shift=[0, 0],
         features=[[4, 4], [64, 4], [4, 36], [64, 36], [33, 20]], pattern="random", seed=88)


@pytest.mark.slow_on_icarus
@pytest.mark.parametrize("offsets", [None, [[-300, 9], [445, -20]], [[10, 2, 3277, -1638], [-20, -3, -2000, 6000]]],
                         ids=["centred", "offsets", "linear"])
def test_rtl_wide_frame(sim, offsets):
    """1021 × 33: a width of 1 modulo 4, x up to the feature word's limit, search areas clamped on
    either side and centred in between; with ``offsets``, two pairs whose areas are moved by
    −300 and +445 columns (and clamped where that leaves the frame), each word phase of x + dx; with
    ``linear``, a turn of about 6° and a scale change of about 10 % about the centre moving the areas
    of the features at the sides by up to 30 rows and 50 columns."""
    extra = {"offsets": offsets, "frames": 3} if offsets else {"frames": 2}
    _sim(sim, [1021, 33], 2, 16, kind="texture", random_features=20, pattern="light", seed=87, **extra)


@pytest.mark.slow_on_icarus
def test_rtl_buffer_overflow_is_counted(sim):
    _sim(sim, SMALL, 2, 8, 16, frames=2, random_features=33, expect_overflow=True, pattern="light", seed=82)


@pytest.mark.slow_on_icarus
def test_rtl_features_of_skipped_pairs_are_discarded(sim):
    """A matcher too slow for the frame rate: the frame store replaces pairs, and the features of
    the frames it skipped are discarded as stale when a later pair is taken."""
    _sim(sim, SMALL, 1, 4, frames=5, max_features=5, pattern="light", consumer="heavy",
         expect_stale=True, seed=83)


def test_scoreboard_catches_a_corrupted_match(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, SMALL, 1, 4, frames=2, max_features=3, pattern="none", seed=85, corrupt=True)


def _check_capture(cap, frames, feats):
    """Compare a free-running capture (hdl/sim/capture.py) with the model, pair by pair."""
    got = cap.records["matches"]
    fields = list(matcher.PAIR_DTYPE.names)
    pos, skipped = 0, 0
    for _cycle, _name, t, count in cap.events:
        exp, skip = expected_matches(frames, feats, t)
        compare_values(f"matches of frame {t}", len(exp), count)
        compare_records(f"matches of frame {t}", exp, {k: v[pos:pos + count] for k, v in got.items()}, fields)
        pos, skipped = pos + count, skipped + skip
    compare_values("pairs matched", len(frames) - 1, len(cap.events))
    compare_values("matches outside any pair", pos, len(got["x"]))
    compare_values("skipped", skipped, cap.counters["skipped"])
    compare_values("stream-rule violations", 0, cap.counters["violations"])
    return pos


def test_freerun_pairs_under_back_pressure(sim):
    """Three frames through the free-running harness with idle cycles on both sources and a slow
    consumer of matches (the configuration of the CLI test: one build for both)."""
    cfg = {"size": SMALL, "frames": 3, "seed": 88, "max_features": 10}
    frames, feats = scenario(cfg)
    cap = capture.matcher(sim, frames, feats, groups=2, lanes=16, latency=2,
                          pause={"i": 40, "features": 80, "matches": 200}, seed=88)
    assert _check_capture(cap, frames, feats) >= 15


@pytest.mark.long
def test_freerun_vga_pair(sim):
    """One 640 × 480 pair with more than 1,000 Harris features, four groups of 16 lanes: 1.4 M cycles,
    7 s under Verilator after a build of over a minute (`make sim`)."""
    frames, feats = scenario({"size": [640, 480], "frames": 2, "seed": 84})
    cap = capture.matcher(sim, frames, feats, groups=4, lanes=16, pause={"i": 10, "matches": 10}, seed=84)
    assert _check_capture(cap, frames, feats) >= 1000


# --- command line --------------------------------------------------------------------------------

def _match_cli(capsys, *args):
    from heliovision.sw.cli import main

    code = main(["match", *map(str, args), "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 else None), err


def _frame_files(tmp_path, w=SMALL[0], h=SMALL[1]):
    import cv2

    frames, _ = scenario({"size": [w, h], "frames": 2, "seed": 91, "shift": [2, 1]})
    for name, frame in zip("ab", frames):
        cv2.imwrite(str(tmp_path / f"{name}.png"), frame)
    return frames, tmp_path / "a.png", tmp_path / "b.png"


def test_cli_match_model(tmp_path, capsys):
    frames, a, b = _frame_files(tmp_path)
    code, out, err = _match_cli(capsys, a, b)
    assert code == 0, err
    exp, skipped = matcher.match(frames[0], frames[1], harris.features(frames[0]))
    assert out["backend"] == "model" and out["count"] == len(exp) > 20 and out["skipped"] == skipped
    assert [tuple(p[k] for k in matcher.PAIR_DTYPE.names) for p in out["pairs"]] == exp.tolist()
    moved = sum((p["x2"] - p["x"], p["y2"] - p["y"]) == (2, 1) for p in out["pairs"])
    assert moved >= 0.9 * out["count"], "the frames move by (2, 1)"
    assert all({"x2_refined", "y2_refined", "refined"} <= set(p) for p in out["pairs"])


@pytest.mark.slow_on_icarus
def test_cli_match_rtl_equals_model(sim, tmp_path, capsys):
    _, a, b = _frame_files(tmp_path)
    # 24 of the 109 features (responses of 102,400 and more): faster
    _, ref, _ = _match_cli(capsys, a, b, "--threshold", THRESHOLD_100K)
    # The configuration of test_rtl_textured_pairs[16-2]: one build for both.
    code, out, err = _match_cli(capsys, a, b, "--threshold", THRESHOLD_100K, "--backend", sim, "--groups", 2,
                                "--lanes", 16)
    assert code == 0, err
    assert out["backend"] == sim and out["pairs"] == ref["pairs"] and out["count"] > 0
    assert (out["feature_count"], out["skipped"], out["overflow"]) == (ref["feature_count"], ref["skipped"], 0)


@pytest.mark.parametrize("args,message", [
    (["missing.png", "a.png"], "cannot read image"),
    (["a.png", "wide.png"], "differ in size"),
    (["small.png", "small.png"], "the correlator takes"),
    (["a.png", "b.png", "--groups", "0"], "--groups"),
])
def test_cli_match_errors(tmp_path, capsys, args, message):
    import cv2

    _frame_files(tmp_path)
    cv2.imwrite(str(tmp_path / "small.png"), np.zeros((20, 40), np.uint8))
    # Both sizes the correlator takes: the size check of each image comes before the comparison.
    cv2.imwrite(str(tmp_path / "wide.png"), np.zeros((SMALL[1], SMALL[0] + 10), np.uint8))
    code, _, err = _match_cli(capsys, *[tmp_path / a if a.endswith(".png") else a for a in args])
    assert code == 2 and message in err and "Traceback" not in err
