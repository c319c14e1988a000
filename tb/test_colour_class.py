"""Colour classifier: golden model vs cv2.inRange, RTL vs golden model under stalls."""

import cv2
import numpy as np
import pytest

from heliovision.hdl.model.colour_class import MAX_CLASSES, classify, threshold_table
from heliovision.hdl.model.hsv import rgb2hsv
from heliovision.hdl.model.pixel import frame_to_transfers
from tb import images, runner
from tb.references import in_range
from tb.scoreboard import compare_frames
from tb.stimulus import TEST_CLASSES, threshold_word


def test_model_equals_cv2_inrange():
    rgb = np.concatenate([images.colour_discs(120, 160, s) for s in range(3)])
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    hsv[:8] = np.random.default_rng(0).integers(0, 256, (8, 160, 3))
    table, enable = threshold_table(TEST_CLASSES)
    mask = classify(hsv, table, enable)
    for k, c in enumerate(TEST_CLASSES):
        bit = (mask >> k & 1).astype(bool)
        assert np.array_equal(bit, in_range(hsv, c)), c["name"]
        assert bit.any(), f"{c['name']} never matches: the test image does not exercise it"
    assert (np.unpackbits(mask[..., None], axis=-1).sum(-1) >= 2).any()     # overlapping classes


def test_model_disabled_classes_and_bad_tables():
    hsv = np.array([[[0, 255, 255]]], np.uint8)
    table, enable = threshold_table(TEST_CLASSES)
    assert classify(hsv, table, enable)[0, 0] == 0b1000001
    assert classify(hsv, table, enable & ~1)[0, 0] == 0b1000000
    with pytest.raises(ValueError):
        threshold_table(TEST_CLASSES + TEST_CLASSES[:1])
    with pytest.raises(ValueError):
        threshold_table([{"h": [0, 256], "s": [0, 1], "v": [0, 1]}])


# --- RTL -----------------------------------------------------------------------------------------

def stimulus(seed):
    """HSV frames: random values, values at and next to every threshold, a disc scene."""
    rng = np.random.default_rng(seed)
    random = rng.integers(0, 256, (32, 48, 3))
    table, _ = threshold_table(TEST_CLASSES)
    edges = np.unique(np.clip(np.concatenate([table.ravel() + d for d in (-1, 0, 1)]), 0, 255))
    near = rng.choice(edges, (32, 48, 3))
    return np.stack([random, near, rgb2hsv(images.colour_discs(32, 48, seed))]).astype(np.uint8)


async def _run(dut):
    from heliovision.hdl.hsv import HSVLayout
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack
    from tb.coretb import CoreTB, config

    cfg = config()
    frames = stimulus(cfg["seed"])
    table, enable = threshold_table(TEST_CLASSES)
    enable &= cfg["enable"]
    data, sof, eol = (np.concatenate(x) for x in zip(*(frame_to_transfers(f) for f in frames)))
    words = pack(PixelLayout(HSVLayout()), data__h=data[:, 0], data__s=data[:, 1], data__v=data[:, 2],
                 sof=sof, eol=eol)
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    dut.thresholds.value = threshold_word(table)
    dut.enable.value = enable
    await tb.reset()
    got = (await tb.stream({"i": words}, {"o": (PixelLayout(8), len(words))},
                           timeout=20 * len(words) + 1000))["o"]
    shape = frames.shape[:3]
    compare_frames("class mask", classify(frames, table, enable), got["data"].reshape(shape))
    compare_frames("class markers", np.stack([sof, eol], -1).reshape(*shape, 2),
                   np.stack([got["sof"], got["eol"]], -1).reshape(*shape, 2))


try:
    import cocotb

    run_classes = cocotb.test()(_run)
except ImportError:  # pragma: no cover - cocotb is a test dependency
    pass


@pytest.mark.parametrize("pattern,enable", [("random", (1 << MAX_CLASSES) - 1), ("bursty", 0b10110101)])
def test_rtl_matches_model(sim, pattern, enable):
    runner.run(sim, "colour_class", "heliovision.hdl.colour_class:ColourClassifier", {}, "tb.test_colour_class",
               env={"pattern": pattern, "enable": enable, "seed": 31})
