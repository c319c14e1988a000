"""Rank transform: model vs a direct per-pixel count, RTL vs model on both simulators."""

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model.pixel import split_frames
from heliovision.hdl.model.rank import rank
from tb import images, runner
from tb.faults import transfers

KINDS = ["texture", "noise", "edges", "checkerboard", "flat", "black", "white"]


def test_model_against_direct_count():
    img = images.make("noise", 12, 15, 1)
    out = rank(img)
    for y in range(2, 10):
        for x in range(2, 13):
            patch = img[y - 2:y + 3, x - 2:x + 3].astype(int)
            assert out[y, x] == (patch < int(img[y, x])).sum()
    assert not out[:2].any() and not out[:, -2:].any()


def test_model_range_and_flat():
    assert rank(images.make("flat", 9, 9)).max() == 0          # nothing is darker than an equal pixel
    ramp = np.tile(np.arange(9, dtype=np.uint8) * 20, (9, 1))
    assert rank(ramp)[4, 4] == 10                              # two darker columns of five
    spike = np.zeros((9, 9), np.uint8)
    spike[4, 4] = 9
    assert rank(spike)[4, 4] == 24


async def _run(dut):
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack
    from tb.coretb import CoreTB, config, report
    from tb.scoreboard import compare_frames, compare_values

    cfg = config()
    w, h = cfg["size"]
    data, sof, eol = transfers(cfg)
    framing = split_frames(data, sof, eol, w, h)
    nf = len(framing.frames)
    expected = np.stack([rank(f, r) for f, r in zip(framing.frames, framing.received)])
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    await tb.reset()
    words = pack(PixelLayout(8), data=data, sof=sof, eol=eol)
    got = await tb.stream({"i": words}, {"o": (PixelLayout(5), nf * w * h)},
                          timeout=8 * (len(words) + nf * 3 * w) + 2000)
    out = got["o"]["data"].reshape(nf, h, w)
    if cfg.get("corrupt"):
        out[0, h // 2, w // 2] ^= 1
    compare_frames("rank", expected, out)
    compare_values("frame_errors", framing.errors, int(dut.frame_errors.value))
    compare_values("dropped", framing.dropped, int(dut.dropped.value))
    report(tb, pixels=nf * w * h)


run_rank = cocotb.test()(_run)


def _sim(sim, size, **cfg):
    runner.run(sim, "rank", "heliovision.hdl.rank:RankTransform", {"width": size[0], "height": size[1]},
               "tb.test_rank", env={"size": size, **cfg})


@pytest.mark.parametrize("pattern", ["none", "random", "bursty"])
def test_rtl_all_kinds(sim, pattern):
    _sim(sim, [23, 13], kinds=KINDS, pattern=pattern, seed=31)


def test_rtl_resynchronises_after_frame_errors(sim):
    _sim(sim, [23, 13], kinds=["texture", "noise", "edges", "noise", "texture", "edges", "texture"],
         faults=[None, "short", "bad_eol", "junk", "long", "bad_start", None], pattern="random", seed=32)


@pytest.mark.parametrize("size", [[5, 5], [1024, 6], [5, 512]])
def test_rtl_smallest_and_largest_sizes(sim, size):
    _sim(sim, size, kinds=["noise", "texture"], pattern="light", seed=33)


def test_rtl_full_vga_frame(sim):
    _sim(sim, [640, 480], kinds=["texture"], pattern="light", seed=34)


def test_scoreboard_catches_corrupted_rank(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, [23, 13], kinds=["texture"], pattern="none", seed=35, corrupt=True)
