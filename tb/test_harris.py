"""Harris detector: model vs OpenCV, RTL vs model (response image and feature words) on both simulators."""

import json

import cocotb
import cv2
import numpy as np
import pytest
from amaranth import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import connect
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from heliovision.hdl.model import harris as model
from heliovision.hdl.model.pixel import split_frames
from heliovision.hdl.sim import MULT18X18D, capture
from tb import images, runner
from tb.faults import transfers
from tb.scoreboard import compare_frames, compare_records, compare_values

KINDS = ["texture", "noise", "edges", "checkerboard", "flat", "black", "white"]


# --- model ---------------------------------------------------------------------------------------

def test_model_widths_hold_on_extreme_input():
    """The worst cases for every documented width: a full-swing checkerboard of single pixels."""
    frame = np.indices((32, 32)).sum(0) % 2 * 255
    pxx, pyy, pxy, _ = model.products(frame.astype(np.uint8))
    assert pxx.max() < 1 << 12 and pyy.max() < 1 << 12 and -(1 << 12) <= pxy.min() and pxy.max() < 1 << 12
    corner = np.zeros((16, 16), np.uint8)
    corner[8:, 8:] = 255
    strength, defined = model.response(corner)
    assert strength.max() <= model.STRENGTH_MAX and defined[2:-2, 2:-2].all() and not defined[:2].any()


def _spec_code(r):
    """The strength code of one response, as docs/harris.md states it."""
    if r <= 0:
        return 0
    if r < 512:
        return r
    n = r.bit_length()
    return (n - 8) * 256 + ((r >> (n - 9)) & 255)


def _spec_harris(img, threshold, nms, received=None):
    """docs/harris.md transcribed pixel by pixel, in Python integers: the strength image and the
    feature list ``[(x, y, strength)]`` in raster order. The independent oracle of the fast model."""
    h, w = img.shape
    arrived = h * w if received is None else received
    pix = [[int(v) for v in row] for row in img]
    prod = {}
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            if (y + 1) * w + x + 1 >= arrived:          # the window's last pixel never came
                continue
            gv = sum(pix[y + r - 1][x + 1] - pix[y + r - 1][x - 1] for r in range(3)) >> 2
            gh = sum(pix[y - 1][x + c - 1] - pix[y + 1][x + c - 1] for c in range(3)) >> 2
            prod[x, y] = ((gv * gv) >> 4, (gh * gh) >> 4, (gv * gh) >> 4)
    strength = np.zeros((h, w), np.int64)
    for y in range(2, h - 2):
        for x in range(2, w - 2):
            block = [prod.get((x + dx, y + dy)) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
            if None in block:
                continue
            sxx, syy, sxy = (sum(p[i] for p in block) for i in range(3))
            strength[y, x] = _spec_code(sxx * syy - sxy * sxy - ((sxx + syy) ** 2 >> 4))
    feats = []
    for y in range(3, h - 3):
        for x in range(3, w - 3):
            s = strength[y, x]
            if s < max(threshold, 1):
                continue
            earlier = [strength[y - 1, x + d] for d in (-1, 0, 1)] + [strength[y, x - 1]]
            later = [strength[y, x + 1]] + [strength[y + 1, x + d] for d in (-1, 0, 1)]
            if not nms or (all(s > e for e in earlier) and all(s >= q for q in later)):
                feats.append((x, y, int(s)))
    return strength, feats


@st.composite
def _small_frames(draw):
    h, w = draw(st.integers(7, 14)), draw(st.integers(7, 16))
    # Few levels make plateaus (ties in the suppression) and saturated gradients likely.
    levels = draw(st.sampled_from([st.integers(0, 255), st.sampled_from([0, 255]), st.sampled_from([0, 1, 2, 200])]))
    frame = draw(arrays(np.uint8, (h, w), elements=levels))
    received = draw(st.one_of(st.none(), st.integers(0, h * w)))
    return frame, received


@settings(max_examples=300, deadline=None)
@given(case=_small_frames(), threshold=st.integers(0, 3000), nms=st.booleans())
def test_model_equals_the_spec_transcribed_pixel_by_pixel(case, threshold, nms):
    """The vectorised model (shifted slices, float exponents) against docs/harris.md written out per
    pixel, on small frames with plateaus, saturation and frames cut short."""
    frame, received = case
    strength, feats = _spec_harris(frame, threshold, nms, received)
    np.testing.assert_array_equal(model.response(frame, received)[0], strength)
    got = model.features(frame, threshold, nms, received)
    assert [tuple(int(v) for v in f) for f in got[["x", "y", "strength"]].tolist()] == feats


@settings(max_examples=200, deadline=None)
@given(case=_small_frames(), threshold=st.integers(0, 3000), nms=st.booleans())
def test_model_histogram_equals_the_spec(case, threshold, nms):
    """The candidate histogram (docs/harris.md, "Strength histogram") against the spec's features at
    threshold 1, binned by code >> 8; and the features of ``features_and_histogram`` are those of
    ``features`` at any threshold."""
    frame, received = case
    _, candidates = _spec_harris(frame, 1, nms, received)
    want = [0] * model.HIST_BINS
    for _, _, s in candidates:       # the octave of R: its bit length − 1 (code: exponent n − 8 from 512 on)
        want[s.bit_length() - 1 if s < 512 else (s >> 8) + 7] += 1
    assert model.histogram(frame, nms, received).tolist() == want
    feats, hist = model.features_and_histogram(frame, threshold, nms, received)
    assert hist.tolist() == want and feats.tolist() == model.features(frame, threshold, nms, received).tolist()


def test_model_histogram_bins_and_widths():
    """31 bins cover every code (6,143 in bin 30), a bin's floor is a threshold, and 20 bits hold
    every pixel of the largest frame."""
    assert model.HIST_BINS == 31 and model.CODE_MAX == 6143 == model.strength_code((1 << 31) - 1)
    assert model.hist_bin(model.CODE_MAX) == model.HIST_BINS - 1 and 1 << model.HIST_BITS > 1024 * 512
    frame = images.photo("gravel", 1.25)[:240, :320]
    hist = model.histogram(frame)
    for b in range(model.HIST_BINS):
        assert model.count_at_least(hist, b) == len(model.features(frame, model.hist_floor(b)))
    assert [model.hist_floor(b) for b in (0, 1, 8, 9, 10, 30)] == [1, 2, 256, 512, 768, 5888]


def test_histogram_can_be_left_out():
    """``histogram=False``: no port and no histogram memory in the Verilog (every RTL bench checks
    the default, with it)."""
    from amaranth.back import verilog

    from heliovision.hdl.harris import Harris

    without = Harris(16, 12, histogram=False)
    assert not {"hist", "hist_bin"} & set(without.signature.members)
    text = verilog.convert(without, name="harris")
    assert "hist" not in text


def test_model_strength_code_equals_the_spec():
    rng = np.random.default_rng(0)
    powers = ((1 << np.arange(1, 52)) + np.array([[-1], [0], [1]])).ravel()     # around every bit length
    r = np.concatenate([np.arange(-600, 5000), rng.integers(-(1 << 31), 1 << 31, 20_000), powers])
    assert model.strength_code(r).tolist() == [_spec_code(int(v)) for v in r]


def test_rtl_strength_code_equals_the_model():
    """The datapath's code function (``hdl/harris.py``, ``strength_code``) against the model on
    every bit length of R and its neighbours, the linear range's ends, negatives and random values:
    the frames of the cocotb benches reach only the exponents their textures give."""
    from amaranth import Signal, signed
    from amaranth.sim import Simulator

    from heliovision.hdl.harris import strength_code

    rng = np.random.default_rng(3)
    powers = ((1 << np.arange(1, 31)) + np.array([[-1], [0], [1]])).ravel()
    values = np.concatenate([np.arange(-3, 520), [-(1 << 31), (1 << 31) - 1], powers,
                             rng.integers(-(1 << 31), 1 << 31, 400), rng.integers(1, 1 << 20, 400)])
    m = Module()
    r = Signal(signed(32))
    code = strength_code(m, r)
    got = []

    async def bench(ctx):
        for v in values.tolist():
            ctx.set(r, v)
            got.append(ctx.get(code))

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()
    assert got == model.strength_code(values).tolist()


def test_rtl_hist_bin_equals_the_model():
    """The datapath's bin of every code 1..6,143 (``hdl/harris.py``, ``hist_bin``) against the model."""
    from amaranth import Signal
    from amaranth.sim import Simulator

    from heliovision.hdl.harris import hist_bin

    m = Module()
    code = Signal(model.STRENGTH_BITS)
    b = Signal(5)
    m.d.comb += b.eq(hist_bin(m, code))
    got = []

    async def bench(ctx):
        for v in range(1, model.CODE_MAX + 1):
            ctx.set(code, v)
            got.append(ctx.get(b))

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()
    assert got == model.hist_bin(np.arange(1, model.CODE_MAX + 1)).tolist()


def test_model_plateau_tie_rule():
    strength = np.zeros((9, 9), np.int64)
    strength[4, 4:6] = 7                       # two equal neighbours: the first in raster order wins
    strength[5, 4] = 7
    assert np.argwhere(model.suppress(strength, 1)).tolist() == [[4, 4]]
    assert len(np.argwhere(model.suppress(strength, 1, nms=False))) == 3


def test_model_is_a_harris_detector_like_opencv():
    """The 50 strongest model features are local maxima of cv2.cornerHarris (Sobel 3, block 3, k 1/16).

    Tolerance: a model feature agrees when a positive 3×3 local maximum of OpenCV's response lies
    within 1 px (Chebyshev). Measured: 0.96–1.00 per image (docs/harris.md).
    """
    agree = [_agreement_with_opencv(images.make("texture", 240, 320, seed)) for seed in range(6)]
    assert min(agree) >= 0.95, agree


def _agreement_with_opencv(img, n=50):
    """The share of the ``n`` strongest model features within 1 px of a positive 3×3 local maximum of
    ``cv2.cornerHarris`` on ``img``."""
    feats = model.features(img)
    top = feats[np.argsort(-feats["strength"].astype(int), kind="stable")[:n]]
    ref = cv2.cornerHarris(img.astype(np.float32), blockSize=3, ksize=3, k=1 / 16)
    peaks = (ref == cv2.dilate(ref, np.ones((3, 3)))) & (ref > 0)
    near = cv2.dilate(peaks.astype(np.uint8), np.ones((3, 3))).astype(bool)
    return near[top["y"], top["x"]].mean()


@pytest.mark.parametrize("name", images.PHOTOS)
def test_model_on_photographed_ground(name):
    """Issue 13's counts on a real photograph at 640×480 (enlarged 1.25×, so soft), at the default
    threshold: ≥ 2,000 features, and ≥ 500 on the frame blurred with σ = 2 px; and its strongest
    features are OpenCV's Harris corners, as on the rendered textures."""
    frame = images.photo(name, 1.25)[:480, :640]
    assert len(model.features(frame)) >= 2000
    assert len(model.features(cv2.GaussianBlur(frame, (0, 0), 2))) >= 500
    assert _agreement_with_opencv(frame, 200) >= 0.95


def test_model_features_are_repeatable_under_shift():
    img = images.make("texture", 200, 260, 4)
    a = model.features(img[:-5, :-7], threshold=20)
    b = model.features(img[5:, 7:], threshold=20)
    pa = {(int(x) - 7, int(y) - 5) for x, y in zip(a["x"], a["y"])}
    pb = {(int(x), int(y)) for x, y in zip(b["x"], b["y"])}
    assert len(pa & pb) >= 0.9 * min(len(pa), len(pb)) > 20


def test_model_finds_many_features_in_a_vga_frame():
    """Its speed is a `make bench` figure (harris.model_ms_per_frame), not asserted here."""
    assert len(model.features(images.make("texture", 480, 640, 0))) > 1000


# --- RTL -----------------------------------------------------------------------------------------

def scene_frames(kinds, h, w, seed):
    """Gray frames of the named kinds: those of :mod:`tb.images`, and ``photo:NAME`` (a crop of a
    photograph of ground, enlarged 1.25×), ``soft:NAME`` (the same blurred σ 2 px at a quarter of its
    contrast), ``saturated`` (a texture at three times its contrast, clipped to 0 and 255)."""
    rng = np.random.default_rng(seed)
    out = []
    for j, kind in enumerate(kinds):
        name = kind.split(":")[-1]
        if kind.startswith(("photo:", "soft:")):
            big = images.photo(name, 1.25)
            y, x = (int(rng.integers(0, n - m)) for n, m in zip(big.shape, (h, w)))
            g = big[y:y + h, x:x + w]
            if kind.startswith("soft:"):
                g = np.clip(128 + (cv2.GaussianBlur(g.astype(np.float32), (0, 0), 2) - g.mean()) / 4, 0, 255)
            out.append(g.astype(np.uint8))
        elif kind == "saturated":
            t = images.make("texture", h, w, seed + j).astype(float)
            out.append(np.clip((t - 128) * 3 + 128, 0, 255).astype(np.uint8))
        else:
            out.append(images.make(kind, h, w, seed + j))
    return out


class HistogramMonitor:
    """Reads the published histogram through ``hist_bin``/``hist``, one bin a cycle in turn, and keeps
    each bin's values in the order they appear: per bin, the ``(frame, count)`` of every frame
    published, the reset value first. A frame's publication holds until the next frame's, at least a
    frame's pixels later, and the smallest frame (7 × 7) is longer than a round of the 31 bins: no
    value is missed."""

    def __init__(self, dut):
        self.dut, self.seen = dut, [[] for _ in range(model.HIST_BINS)]

    async def run(self):
        from cocotb.triggers import RisingEdge

        read = None
        while True:
            await RisingEdge(self.dut.clk)
            if read is not None:            # the bin set a cycle before, read asynchronously
                word = int(self.dut.hist.value)
                value = (word >> model.HIST_BITS, word & ((1 << model.HIST_BITS) - 1))
                if not self.seen[read] or self.seen[read][-1] != value:
                    self.seen[read].append(value)
            read = 0 if read is None else (read + 1) % model.HIST_BINS
            self.dut.hist_bin.value = read


async def _run(dut):
    import cocotb

    from heliovision.hdl.harris import FeatureRecord
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack
    from tb.coretb import CoreTB, config, report

    cfg = config()
    w, h = cfg["size"]
    frames = scene_frames(cfg["kinds"], h, w, cfg["seed"]) if cfg.get("scenes") else None
    data, sof, eol = transfers(cfg, frames)
    framing = split_frames(data, sof, eol, w, h)
    nf = len(framing.frames)
    pairs = list(zip(framing.frames, framing.received))
    expected = [model.features(f, cfg["threshold"], cfg["nms"], r) for f, r in pairs]
    hists = [model.histogram(f, cfg["nms"], r).tolist() for f, r in pairs]
    strengths = np.stack([model.response(f, r)[0] for f, r in pairs])
    n_feat = sum(len(e) for e in expected)
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"], sinks=("response", "features"))
    dut.threshold.value = cfg["threshold"]
    await tb.reset()
    monitor = HistogramMonitor(dut) if cfg["histogram"] else None
    if monitor:
        cocotb.start_soon(monitor.run())
    words = pack(PixelLayout(8), data=data, sof=sof, eol=eol)
    overflow = cfg.get("overflow", False)
    got = await tb.stream(
        {"i": words},
        {"response": (PixelLayout(13), nf * w * h),
         "features": (FeatureRecord(), (lambda word: word >> 32, nf) if overflow else n_feat + nf)},
        timeout=40 * (len(words) + nf * 3 * (w + 4)) + 5000,
        patterns={"features": cfg.get("consumer", "starved")} if overflow else None)
    resp = got["response"]["data"].reshape(nf, h, w)
    if cfg.get("corrupt"):
        resp[0, h // 2, w // 2] += 1
    compare_frames("harris response", strengths, resp)
    feats = got["features"]
    eof = feats["eof"].astype(bool)
    compare_values("end-of-frame records", nf, int(eof.sum()))
    frames_got = np.split(np.arange(len(eof)), np.nonzero(eof)[0] + 1)[:nf]
    dropped = 0
    for j, (idx, exp) in enumerate(zip(frames_got, expected)):
        idx = idx[:-1]                                  # the eof record itself
        got_f = [(int(x), int(y), int(s)) for x, y, s in
                 zip(feats["word.x"][idx], feats["word.y"][idx], feats["word.strength"][idx])]
        exp_f = [(int(x), int(y), int(s)) for x, y, s in zip(exp["x"], exp["y"], exp["strength"])]
        if overflow:                                    # what arrives is the model's, in order, minus drops
            it = iter(exp_f)
            assert all(f in it for f in got_f), f"frame {j}: features out of order or not in the model"
            if j == 0 and cfg.get("consumer") == "closed":
                # Nothing is taken during frame 0: the FIFO keeps depth − 1 features (its last entry is
                # the end-of-frame record's) and 3 wait in the output registers; the rest are dropped.
                assert len(exp_f) > cfg["fifo_depth"] + 2, "frame 0 fits the FIFO: the test tests nothing"
                compare_values("frame 0's features kept by a closed consumer", exp_f[:cfg["fifo_depth"] + 2], got_f)
            dropped += len(exp_f) - len(got_f)
        elif got_f != exp_f:
            first = next(k for k in range(len(exp_f) + 1) if k >= len(got_f) or got_f[k] != exp_f[k])
            raise AssertionError(f"harris features, frame {j}: {len(got_f)} from the DUT, {len(exp_f)} "
                                 f"expected; first difference at index {first}: "
                                 f"{got_f[first:first + 1]} vs {exp_f[first:first + 1]}")
    compare_values("overflow", dropped, int(dut.overflow.value))
    assert dropped > 0 or not overflow, "the overflow test dropped no feature: it tests nothing"
    if not overflow:
        compare_values("frame_features", len(expected[-1]), int(dut.frame_features.value))
    compare_values("frames", nf, int(dut.frames.value))
    compare_values("frame_errors", framing.errors, int(dut.frame_errors.value))
    compare_values("dropped", framing.dropped, int(dut.dropped.value))
    if monitor:
        from cocotb.triggers import ClockCycles

        await ClockCycles(dut.clk, 3 * model.HIST_BINS)    # the last frame's publication has been read
        # Every frame's histogram as published (a frame cut short by a framing error too), in order,
        # each bin with the frame's number (from 1; 0 and a count of 0 after reset), bin by bin.
        for b, got_b in enumerate(monitor.seen):
            want_b = [(j % (1 << model.HIST_FRAME_BITS), c[b]) for j, c in enumerate([[0] * model.HIST_BINS] + hists)]
            if got_b != want_b:
                first = next(k for k in range(len(want_b) + 1) if k >= len(got_b) or got_b[k] != want_b[k])
                raise AssertionError(f"histogram bin {b}: {len(got_b)} published values, {len(want_b)} expected; "
                                     f"first difference at {first}: {got_b[first:first + 1]} vs "
                                     f"{want_b[first:first + 1]}")
        assert any(map(any, hists)) or not cfg.get("scenes"), "no frame has a candidate: the test tests nothing"
        # A reset without reconfiguration: the published bins read 0 again (the memories have no
        # reset; the clearing sweep writes them) once the sweep is over.
        await tb.reset()
        await ClockCycles(dut.clk, 16 + 2 * model.HIST_BINS)
        compare_values("histogram after a second reset", [(0, 0)] * model.HIST_BINS,
                       [seen[-1] for seen in monitor.seen])
    report(tb, pixels=nf * w * h, features=n_feat)


run_harris = cocotb.test()(_run)


def _sim(sim, size, nms=True, fifo_depth=4096, threshold=model.DEFAULT_THRESHOLD, histogram=True, spec=None,
         products=None, **cfg):
    params = {"width": size[0], "height": size[1], "nms": nms, "fifo_depth": fifo_depth, "histogram": histogram}
    if products:
        params["products"] = products
    runner.run(sim, "harris", spec or "heliovision.hdl.harris:Harris", params, "tb.test_harris",
               env={"size": size, "nms": nms, "threshold": threshold, "histogram": histogram, "fifo_depth": fifo_depth,
                    **cfg}, extra_sources=[MULT18X18D] if products == "ecp5_dsp" else [])


@pytest.mark.parametrize("pattern,products", [("none", None), ("random", None), ("bursty", "ecp5_dsp")])
def test_rtl_all_kinds(sim, pattern, products):
    """Every image kind; the bursty run with the gradients' and the response's products in ECP5
    multiplier blocks."""
    _sim(sim, [40, 24], kinds=KINDS, pattern=pattern, seed=21, products=products)


def test_rtl_threshold_and_paper_mode(sim):
    _sim(sim, [40, 24], nms=False, threshold=40, kinds=["texture", "noise"], pattern="random", seed=22)


def test_rtl_resynchronises_after_frame_errors(sim):
    kinds = ["texture", "noise", "texture", "checkerboard", "noise", "edges", "noise", "texture"]
    _sim(sim, [40, 24], kinds=kinds,
         faults=[None, "short", "bad_eol", "junk", "long", "bad_start", "long_line", None],
         pattern="random", seed=23)


def test_rtl_histogram_on_photographs_and_framing_errors(sim):
    """The candidate histogram, published at each frame's end with its number, equals the model's on
    crops of the photographs (crisp and soft), a saturated texture and a flat frame, with a frame
    cut short and a short line among them (their histograms count the pixels that arrived). Paper
    mode (no suppression) is checked by the threshold test's frames."""
    kinds = ["photo:gravel", "soft:grass", "saturated", "flat", "photo:grass", "soft:gravel"]
    _sim(sim, [40, 24], kinds=kinds, faults=[None, None, None, None, "short", "bad_eol"], scenes=True,
         pattern="random", seed=31)


def test_rtl_feature_overflow_is_counted(sim):
    _sim(sim, [40, 24], fifo_depth=16, kinds=["noise", "noise", "texture"], pattern="random",
         overflow=True, seed=24)


def test_rtl_fifo_keeps_its_last_entry_for_the_end_of_frame(sim):
    """A consumer closed through the first frames: frame 0's first depth + 2 features arrive (depth − 1
    in the FIFO, 3 in its output registers), not one more: the last entry is the eof record's."""
    _sim(sim, [40, 24], fifo_depth=8, kinds=["noise"] * 3, pattern="none", overflow=True, consumer="closed",
         seed=29)


def test_rtl_end_of_frame_waits_for_fifo_room(sim):
    """A consumer that stalls across frame ends with a 4-entry FIFO: the end-of-frame record must
    wait for room without the response stream repeating words (it did, found in review). 24×12
    noise has 4 to 8 features a frame, more than the FIFO holds, so stalled frames drop some."""
    _sim(sim, [24, 12], fifo_depth=4, kinds=["noise"] * 6, pattern="none", overflow=True,
         consumer="stalled", seed=28)


@pytest.mark.parametrize("size", [[7, 7], [1024, 9], [7, 512]])
def test_rtl_smallest_and_largest_sizes(sim, size):
    """7x7 is the smallest frame with a feature position; 1024 and 512 are the feature word's x and
    y limits (a full 1024x512 frame would take minutes; each limit is reached on its own)."""
    _sim(sim, size, kinds=["noise", "texture"], pattern="light", seed=25)


def _check_capture(cap, frames, stream=None, threshold=model.DEFAULT_THRESHOLD, nms=True):
    """Compare a free-running capture (hdl/sim/capture.py) with the model, frame by frame."""
    h, w = frames[0].shape
    data, sof, eol = stream if stream is not None else capture.transfers(frames)
    framing = split_frames(data, sof, eol, w, h)
    got = capture.harris_features(cap)
    compare_values("frames with an end-of-frame record", len(framing.frames), len(got))
    for j, (f, r) in enumerate(zip(framing.frames, framing.received)):
        exp = model.features(f, threshold, nms, r)
        compare_records(f"harris features, frame {j}", exp, got[j], ["x", "y", "strength"])
    if "response" in cap.records:
        resp = cap.records["response"]["data"].reshape(-1, h, w)
        compare_frames("harris response", np.stack([model.response(f, r)[0] for f, r in
                                                     zip(framing.frames, framing.received)]), resp)
    compare_values("stream-rule violations", 0, cap.counters["violations"])
    compare_values("frame_errors", framing.errors, cap.counters["frame_errors"])


def test_freerun_vga_frames(sim):
    """Three 640 × 480 frames through the free-running harness, with idle cycles and back-pressure
    from inside it: features and the response image equal the model's."""
    frames = [images.make(k, 480, 640, 26 + j) for j, k in enumerate(["texture", "noise", "edges"])]
    cap = capture.harris(sim, frames, response=True, pause={"i": 20, "response": 30, "features": 60}, seed=26)
    _check_capture(cap, frames)


def test_freerun_framing_faults_and_threshold(sim):
    """The free-running source carries faulty framing too; resynchronisation and threshold as in the
    per-cycle bench."""
    cfg = {"size": [48, 30], "seed": 29, "kinds": ["texture", "noise", "texture", "noise", "edges"],
           "faults": [None, "short", "long_line", "long", None]}
    stream = transfers(cfg)
    frames = [images.make("texture", 30, 48, 0)]
    cap = capture.harris(sim, stream=stream, width=48, height=30, threshold=30, nms=False, response=True,
                         pause={"i": 60, "response": 60, "features": 120}, seed=29)
    _check_capture(cap, frames, stream, threshold=30, nms=False)


def test_scoreboard_catches_corrupted_response(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, [40, 24], kinds=["texture"], pattern="none", seed=27, corrupt=True)


# --- command line --------------------------------------------------------------------------------

def _features_cli(tmp_path, capsys, *args):
    from heliovision.sw.cli import main

    code = main(["features", *map(str, args), "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 else None), err


def test_cli_features_model(tmp_path, capsys):
    img = images.make("texture", 48, 64, 9)
    cv2.imwrite(str(tmp_path / "scene.png"), img)
    code, out, _ = _features_cli(tmp_path, capsys, tmp_path / "scene.png", "--threshold", 5)
    exp = model.features(img, 5)
    assert code == 0 and out["backend"] == "model" and (out["width"], out["height"]) == (64, 48)
    assert [(f["x"], f["y"], f["strength"]) for f in out["features"]] == [tuple(map(int, f)) for f in exp]
    assert out["overflow"] == 0 and out["count"] == len(exp) > 0


def test_cli_features_rtl_equals_model(sim, tmp_path, capsys):
    img = images.make("texture", 24, 40, 10)
    cv2.imwrite(str(tmp_path / "scene.png"), cv2.cvtColor(np.stack([img] * 3, -1), cv2.COLOR_RGB2BGR))
    _, ref, _ = _features_cli(tmp_path, capsys, tmp_path / "scene.png")
    code, out, err = _features_cli(tmp_path, capsys, tmp_path / "scene.png", "--backend", sim)
    assert code == 0, err
    assert out["backend"] == sim and out["features"] == ref["features"] and out["count"] > 0


class MisplacedHarris(wiring.Component):
    """Harris with a deliberate bug: bit 0 of every feature's x is inverted."""

    def __init__(self, **params):
        from heliovision.hdl.harris import Harris

        self.core = Harris(**params)
        super().__init__(dict(self.core.signature.members))

    def elaborate(self, platform):
        m = Module()
        m.submodules.core = core = self.core
        connect(m, wiring.flipped(self.i), core.i)
        connect(m, core.response, wiring.flipped(self.response))
        m.d.comb += [self.features.valid.eq(core.features.valid), core.features.ready.eq(self.features.ready),
                     self.features.payload.eq(core.features.payload),
                     self.features.payload.word.x.eq(core.features.payload.word.x ^ 1),
                     core.threshold.eq(self.threshold)]
        for name in ("frame_features", "overflow", "frames", "frame_errors", "dropped", "error", "hist"):
            m.d.comb += getattr(self, name).eq(getattr(core, name))
        m.d.comb += core.hist_bin.eq(self.hist_bin)
        return m


def test_cli_shows_what_a_wrong_rtl_produced(sim, tmp_path, capsys, monkeypatch):
    """The RTL backend reports the RTL's output, not a comparison: a broken core's features reach the
    user as they came out."""
    img = images.make("texture", 24, 40, 10)
    cv2.imwrite(str(tmp_path / "scene.png"), img)
    _, ref, _ = _features_cli(tmp_path, capsys, tmp_path / "scene.png")
    monkeypatch.setattr(capture, "HARRIS", "tb.test_harris:MisplacedHarris")
    code, out, err = _features_cli(tmp_path, capsys, tmp_path / "scene.png", "--backend", sim)
    assert code == 0, err
    assert [(f["x"] ^ 1, f["y"], f["strength"]) for f in out["features"]] == \
        [(f["x"], f["y"], f["strength"]) for f in ref["features"]] and ref["count"] > 0


@pytest.mark.parametrize("args,message", [
    (["missing.png"], "cannot read image"),
    (["tiny.png"], "the detector takes"),
    (["scene.png", "--threshold", "9000"], "--threshold"),
])
def test_cli_features_errors(tmp_path, capsys, args, message):
    cv2.imwrite(str(tmp_path / "tiny.png"), np.zeros((4, 4), np.uint8))
    cv2.imwrite(str(tmp_path / "scene.png"), images.make("texture", 24, 40, 1))
    code, _, err = _features_cli(tmp_path, capsys, *[tmp_path / a if a.endswith(".png") else a for a in args])
    assert code == 2 and message in err and "Traceback" not in err


def test_freerun_vga_paper_mode_frame_features_does_not_wrap(sim):
    """Paper mode (no NMS) on a 640 × 480 noise frame: about 300k features, more than 16 bits (and
    18 bits) count; a 16-bit ``frame_features`` reported the count modulo 65,536. The counter is 20
    bits, enough for every pixel of a 1024 × 512 frame. (A VGA frame: Icarus runs it in ``make sim``.)"""
    from heliovision.hdl.harris import FRAME_FEATURES_BITS

    frame = images.make("noise", 480, 640, 1)
    exp = model.features(frame, 1, nms=False)
    assert len(exp) > 1 << 18, "the frame must hold more features than 18 bits count"
    assert 1 << FRAME_FEATURES_BITS > 1024 * 512
    cap = capture.harris(sim, [frame], threshold=1, nms=False, seed=30)
    compare_records("harris features", exp, capture.harris_features(cap)[0], ["x", "y", "strength"])
    compare_values("frame_features", len(exp), cap.counters["frame_features"])
    compare_values("overflow", 0, cap.counters["overflow"])


def test_strength_code_covers_the_whole_response_range():
    """The strength code (docs/harris.md) is monotonic, exact below 512, and never saturates: every
    response of the datapath (below 2^31) has its own code, and an old linear threshold t < 512
    (R >> 10) selects exactly as the code of R = 1,024·t."""
    high = np.unique(np.geomspace(1 << 16, (1 << 31) - 1, 200_000).astype(np.int64))
    r = np.concatenate([np.arange(0, 1 << 16), high])
    code = model.strength_code(r)
    assert (np.diff(code) >= 0).all() and code.max() < 1 << model.STRENGTH_BITS
    np.testing.assert_array_equal(code[:512], np.arange(512))
    assert (model.strength_code(model.response_floor(code)) == code).all() and (model.response_floor(code) <= r).all()
    assert model.strength_code(-5) == 0
    for t in (1, 5, 30, 100, 511):
        np.testing.assert_array_equal(code >= model.strength_code(t << 10), r >= t << 10)
    assert model.DEFAULT_THRESHOLD == model.strength_code(1 << 10)


def test_soft_frames_keep_features_below_the_old_lowest_threshold():
    """A blurred, low-contrast frame where the linear strength saw nothing above its lowest threshold
    (R ≥ 1,024) still has corners for a lower code."""
    import cv2

    soft = cv2.GaussianBlur(images.make("texture", 120, 160, 4), (0, 0), 2.5) // 4 + 100
    r = model.response_floor(model.response(soft)[0])
    assert len(model.features(soft)) < 5 and r.max() < 1 << 12
    assert len(model.features(soft, threshold=1)) > 20
