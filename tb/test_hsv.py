"""RGB → HSV: golden model vs OpenCV on every colour, RTL vs golden model under stalls."""

import cv2
import numpy as np
import pytest

from heliovision.hdl.model.hsv import HUE_TABLE, SAT_TABLE, SHIFT, hue_numerator, rgb2hsv, rgb2hsv_arithmetic
from heliovision.hdl.model.pixel import frame_to_transfers
from heliovision.hdl.sim import MULT18X18D
from tb import images, runner
from tb.scoreboard import compare_frames


def every_colour():
    """All 2²⁴ RGB colours as a 4096 × 4096 image."""
    c = np.arange(1 << 24, dtype=np.uint32)
    return np.stack([c & 255, (c >> 8) & 255, c >> 16], axis=-1).astype(np.uint8).reshape(4096, 4096, 3)


def test_model_equals_opencv_on_every_colour():
    """The spec's datapath step by step (``rgb2hsv_arithmetic``) equals OpenCV's 8-bit conversion on
    every colour, so the model may compute it that way (``rgb2hsv``); both are checked."""
    rgb = every_colour()
    ours = rgb2hsv_arithmetic(rgb)
    ref = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    # The documented tolerance is 0: the same reciprocal tables and rounding as OpenCV's 8-bit path.
    for c, name in enumerate("HSV"):
        diff = ours[..., c].astype(int) - ref[..., c]
        if c == 0:
            diff = (diff + 128) % 256 - 128          # hue is circular
        assert np.abs(diff).max() == 0, f"{name} differs from OpenCV on {np.count_nonzero(diff)} colours"
    assert np.array_equal(rgb2hsv(rgb), ours)
    assert np.array_equal(rgb2hsv(rgb[:5, :7].reshape(7, 5, 3)[None]), ours[:5, :7].reshape(7, 5, 3)[None])
    assert np.array_equal(rgb2hsv(rgb[0, :9]), ours[0, :9]) and rgb2hsv(rgb[:0]).shape == (0, 4096, 3)


def test_model_known_values_and_tables():
    px = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [0, 0, 0],
                   [128, 128, 128], [255, 0, 1], [220, 30, 40]], np.uint8)
    assert rgb2hsv(px).tolist() == [[0, 255, 255], [85, 255, 255], [171, 255, 255], [43, 255, 255],
                                    [0, 0, 0], [0, 0, 128], [0, 255, 255], [254, 220, 220]]
    assert SAT_TABLE[1] == 255 << 12 and SAT_TABLE[255] == 1 << 12 and SAT_TABLE.max() < 1 << 20
    assert HUE_TABLE[1] == 174763 and HUE_TABLE.max() < 1 << 18


def test_model_rejects_bad_input():
    with pytest.raises(ValueError):
        rgb2hsv(np.zeros((4, 4), np.float32))


def tie_classes():
    """Where S and H round a tie (an exact ``.5`` before the shift), from the arithmetic of docs/hsv.md.

    S ties depend only on ``(v, d)``: ``d·SAT[v]`` is ``2¹¹`` modulo ``2¹²``. H ties depend only on
    ``(n, d)``: ``n·HUE[d]`` is ``2¹¹`` modulo ``2¹²``, for the numerators a sextant can produce,
    ``−d ≤ n < 5d`` (R: ``g − b``; G: ``2d + b − r`` up to ``3d``; B: ``4d + r − g``).
    Returns ``(s_ties, h_ties)``: arrays of ``(v, d)`` and of ``(n, d)``.
    """
    half, mask = 1 << (SHIFT - 1), (1 << SHIFT) - 1
    v, d = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    s_ties = np.argwhere((d <= v) & ((d * SAT_TABLE[v]) & mask == half))
    n, d = np.meshgrid(np.arange(-255, 1276), np.arange(256), indexing="ij")
    h = (n >= -d) & (n < 5 * d) & ((n * HUE_TABLE[d]) & mask == half)
    h_ties = np.stack([n[h], d[h]], -1)
    return s_ties, h_ties


def tie_colours(seed, count):
    """``count`` RGB colours that each round a tie in S or H, every tie class in turn (S and H
    alternately), each time with a new random value and channel order where the class allows."""
    rng = np.random.default_rng(seed)
    s_ties, h_ties = tie_classes()
    out = []
    for j in range(count):
        if j % 2 == 0:                               # S tie (v, d): max v, min v - d, one between
            v, d = s_ties[(j // 2) % len(s_ties)]
            rgb = rng.permutation([v, v - d, rng.integers(v - d, v + 1)])
        else:                                        # H tie (n, d) in its sextant
            n, d = h_ties[(j // 2) % len(h_ties)]
            v = int(rng.integers(d, 256))
            lo = v - d
            if n <= d:                               # R max: n = g - b
                rgb = [v, lo + n, lo] if n >= 0 else [v, lo, lo - n]
            elif n <= 3 * d:                         # G max: n = 2d + b - r
                t = n - 2 * d
                rgb = [lo, v, lo + t] if t >= 0 else [lo - t, v, lo]
            else:                                    # B max: n = 4d + r - g
                t = n - 4 * d
                rgb = [lo + t, lo, v] if t >= 0 else [lo, lo - t, v]
        out.append(rgb)
    return np.array(out, dtype=np.uint8)


def test_model_rounds_every_tie_up():
    """The tie colours are ties, cover every tie class, and S and H round them up (docs/hsv.md)."""
    s_ties, h_ties = tie_classes()
    assert len(s_ties) > 300 and len(h_ties) > 200 and (h_ties[:, 0] < 0).any()
    rgb = tie_colours(5, 2 * max(len(s_ties), len(h_ties)))
    x = rgb.astype(np.int64)
    v, d = x.max(-1), x.max(-1) - x.min(-1)
    n = hue_numerator(x[:, 0], x[:, 1], x[:, 2], v, d)
    s_num, h_num = d * SAT_TABLE[v], n * HUE_TABLE[d]
    half, mask = 1 << (SHIFT - 1), (1 << SHIFT) - 1
    s_tie, h_tie = (s_num & mask) == half, (h_num & mask) == half
    assert (s_tie[0::2]).all() and (h_tie[1::2]).all(), "a constructed colour is not a tie"
    assert len(set(zip(v[0::2], d[0::2]))) == len(s_ties) and len(set(zip(n[1::2], d[1::2]))) == len(h_ties)
    # A tie is k + 1/2 exactly: up is k + 1, with k the floor (towards -inf for negative hues).
    hsv = rgb2hsv(rgb).astype(np.int64)
    assert np.array_equal(hsv, rgb2hsv_arithmetic(rgb))
    assert (hsv[s_tie, 1] == (s_num[s_tie] >> SHIFT) + 1).all()
    assert (hsv[h_tie, 0] == ((h_num[h_tie] >> SHIFT) + 1) % 256).all()


# --- RTL -----------------------------------------------------------------------------------------

def stimulus(seed):
    """Frames of random colours, the corner cases (greys, ties between channels, pure hues), a
    disc scene and the rounding ties of S and H (:func:`tie_colours`, every class twice or more):
    6,144 pixels."""
    rng = np.random.default_rng(seed)
    random = rng.integers(0, 256, (32, 48, 3), dtype=np.uint8)
    v = rng.integers(0, 256, (32, 48, 1))
    ties = np.concatenate([np.repeat(v, 3, -1)[:10],                       # greys
                           np.concatenate([v, v, rng.integers(0, 256, (32, 48, 1))], -1)[10:21],
                           np.concatenate([v, rng.integers(0, 256, (32, 48, 1)), v], -1)[21:27],
                           np.concatenate([rng.integers(0, 256, (32, 48, 1)), v, v], -1)[27:]])
    rounding = tie_colours(seed, 32 * 48).reshape(32, 48, 3)
    return np.stack([random, ties.astype(np.uint8), images.colour_discs(32, 48, seed), rounding])


async def _run(dut):
    from heliovision.hdl.hsv import HSVLayout
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack_rgb_pixels
    from tb.coretb import CoreTB, config, report

    cfg = config()
    frames = stimulus(cfg["seed"])
    data, sof, eol = (np.concatenate(x) for x in zip(*(frame_to_transfers(f) for f in frames)))
    words = pack_rgb_pixels(data, sof, eol)
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    await tb.reset()
    got = await tb.stream({"i": words}, {"o": (PixelLayout(HSVLayout()), len(words))},
                          timeout=20 * len(words) + 1000)
    got = got["o"]
    shape = frames.shape[:3]
    hsv = np.stack([got["data.h"], got["data.s"], got["data.v"]], -1).reshape(*shape, 3)
    compare_frames("hsv", rgb2hsv(frames), hsv)
    compare_frames("hsv markers", np.stack([sof, eol], -1).reshape(*shape, 2),
                   np.stack([got["sof"], got["eol"]], -1).reshape(*shape, 2))
    report(tb, pixels=int(np.prod(shape)))


try:
    import cocotb

    run_hsv = cocotb.test()(_run)
except ImportError:  # pragma: no cover - cocotb is a test dependency
    pass


def _sim(sim, products="fabric", **cfg):
    runner.run(sim, f"hsv_{products}", "heliovision.hdl.hsv:RGBToHSV", {"products": products}, "tb.test_hsv",
               env=cfg, extra_sources=[MULT18X18D] if products == "ecp5_dsp" else [])


@pytest.mark.parametrize("products,pattern", [("fabric", "random"), ("fabric", "bursty"), ("ecp5_dsp", "bursty")])
def test_rtl_matches_model(sim, products, pattern):
    _sim(sim, products, pattern=pattern, seed=21)

