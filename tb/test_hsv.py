"""RGB → HSV: golden model vs OpenCV on every colour, RTL vs golden model under stalls."""

import cv2
import numpy as np
import pytest

from heliovision.hdl.model.hsv import HUE_TABLE, SAT_TABLE, rgb2hsv
from heliovision.hdl.model.pixel import frame_to_transfers
from tb import images, runner
from tb.scoreboard import compare_frames


def every_colour():
    """All 2²⁴ RGB colours as a 4096 × 4096 image."""
    c = np.arange(1 << 24, dtype=np.uint32)
    return np.stack([c & 255, (c >> 8) & 255, c >> 16], axis=-1).astype(np.uint8).reshape(4096, 4096, 3)


def test_model_equals_opencv_on_every_colour():
    rgb = every_colour()
    ours = rgb2hsv(rgb)
    ref = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    # The documented tolerance is 0: the same reciprocal tables and rounding as OpenCV's 8-bit path.
    for c, name in enumerate("HSV"):
        diff = ours[..., c].astype(int) - ref[..., c]
        if c == 0:
            diff = (diff + 128) % 256 - 128          # hue is circular
        assert np.abs(diff).max() == 0, f"{name} differs from OpenCV on {np.count_nonzero(diff)} colours"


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


# --- RTL -----------------------------------------------------------------------------------------

def stimulus(seed):
    """Frames of random colours, the corner cases (greys, ties between channels, pure hues) and a
    disc scene: 4,608 pixels."""
    rng = np.random.default_rng(seed)
    random = rng.integers(0, 256, (32, 48, 3), dtype=np.uint8)
    v = rng.integers(0, 256, (32, 48, 1))
    ties = np.concatenate([np.repeat(v, 3, -1)[:10],                       # greys
                           np.concatenate([v, v, rng.integers(0, 256, (32, 48, 1))], -1)[10:21],
                           np.concatenate([v, rng.integers(0, 256, (32, 48, 1)), v], -1)[21:27],
                           np.concatenate([rng.integers(0, 256, (32, 48, 1)), v, v], -1)[27:]])
    return np.stack([random, ties.astype(np.uint8), images.colour_discs(32, 48, seed)])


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


def _sim(sim, **cfg):
    runner.run(sim, "hsv", "heliovision.hdl.hsv:RGBToHSV", {}, "tb.test_hsv", env=cfg)


@pytest.mark.parametrize("pattern", ["random", "bursty"])
def test_rtl_matches_model(sim, pattern):
    _sim(sim, pattern=pattern, seed=21)

