"""RGB → grayscale: golden model vs OpenCV, and RTL vs golden model under stalls on both simulators."""

import cocotb
import cv2
import numpy as np
import pytest

from heliovision.hdl.model.pixel import frame_to_transfers
from heliovision.hdl.model.rgb2gray import rgb2gray
from heliovision.hdl.pixel import PixelLayout
from heliovision.hdl.sim.payload import pack_rgb_pixels
from tb import images, runner
from tb.scoreboard import compare_frames

KINDS = ["noise", "texture", "edges", "checkerboard", "flat", "black", "white"]


def frames_for(cfg):
    h, w = cfg["size"]
    return np.stack([images.make_rgb(k, h, w, cfg["seed"] + j) for j, k in enumerate(cfg["kinds"])])


# --- model ---------------------------------------------------------------------------------------

def test_model_within_one_of_opencv_on_every_colour():
    rgb = np.arange(1 << 24, dtype=np.uint32)
    rgb = np.stack([rgb & 255, (rgb >> 8) & 255, rgb >> 16], axis=-1).astype(np.uint8).reshape(4096, 4096, 3)
    ours = rgb2gray(rgb).astype(int)
    ref = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(int)
    assert np.abs(ours - ref).max() <= 1


def test_model_rejects_bad_input():
    with pytest.raises(ValueError):
        rgb2gray(np.zeros((4, 4), np.uint8))


# --- RTL -----------------------------------------------------------------------------------------

async def _run(dut):
    from tb.coretb import CoreTB, config, report

    cfg = config()
    frames = frames_for(cfg)
    data, sof, eol = zip(*(frame_to_transfers(f) for f in frames))
    data = np.concatenate(data)
    layout_out = PixelLayout(8)
    words = pack_rgb_pixels(data, np.concatenate(sof), np.concatenate(eol))
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    await tb.reset()
    got = await tb.stream({"i": words}, {"o": (layout_out, len(words))}, timeout=20 * len(words) + 1000)
    got = got["o"]
    shape = frames.shape[:3]
    expected = rgb2gray(frames)
    if cfg.get("corrupt"):
        got["data"][cfg["corrupt"]] ^= 1
    compare_frames("rgb2gray", expected, got["data"].reshape(shape))
    report(tb, pixels=int(np.prod(shape)))
    markers = np.stack([np.concatenate(sof), np.concatenate(eol)], -1).reshape(*shape, 2)
    compare_frames("rgb2gray markers", markers, np.stack([got["sof"], got["eol"]], -1).reshape(*shape, 2))


run_frames = cocotb.test()(_run)


def _sim(sim, **cfg):
    runner.run(sim, "rgb2gray", "heliovision.hdl.rgb2gray:RGBToGray", {}, "tb.test_rgb2gray", env=cfg)


@pytest.mark.parametrize("pattern", ["none", "random", "bursty"])
def test_rtl_matches_model(sim, pattern):
    _sim(sim, size=[24, 37], kinds=KINDS, pattern=pattern, seed=11)


def test_scoreboard_catches_corrupted_pixel(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, size=[24, 37], kinds=["texture"], pattern="none", seed=12, corrupt=5)


def test_rtl_full_vga_frame(sim):
    _sim(sim, size=[480, 640], kinds=["texture"], pattern="light", seed=5)
