"""N×N window generator: RTL vs golden model under stalls, frame errors and resynchronisation."""

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model.pixel import frame_to_transfers, split_frames
from heliovision.hdl.model.window import windows
from tb import runner
from tb.faults import transfers

KINDS = ["noise", "texture", "edges", "checkerboard", "flat", "black", "white"]


async def _run(dut):
    from heliovision.hdl.pixel import PixelLayout
    from heliovision.hdl.sim.payload import pack
    from heliovision.hdl.window import WindowLayout
    from tb.coretb import CoreTB, config, report
    from tb.scoreboard import compare_frames, compare_values

    cfg = config()
    n, (w, h) = cfg["n"], cfg["size"]
    data, sof, eol = transfers(cfg)
    framing = split_frames(data, sof, eol, w, h)
    count = len(framing.frames) * w * h
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    await tb.reset()
    words = pack(PixelLayout(8), data=data, sof=sof, eol=eol)
    got = await tb.stream({"i": words}, {"o": (WindowLayout(8, n, w, h), count)},
                          timeout=8 * (len(words) + len(framing.frames) * (n * w + n)) + 2000)
    got = {k: v.reshape(len(framing.frames), h, w, *v.shape[1:]) for k, v in got["o"].items()}
    if cfg.get("corrupt"):
        got["taps"][0, n // 2, n // 2 + 1, 0, 0] ^= 4
    exp = [windows(f, n, r) for f, r in zip(framing.frames, framing.received)]
    taps, inside = np.stack([t for t, _ in exp]), np.stack([i for _, i in exp])
    ys, xs = np.mgrid[0:h, 0:w]
    geometry = np.stack([xs, ys, xs == w - 1, (xs == 0) & (ys == 0)], -1)
    compare_frames("window inside", inside, got["inside"].astype(bool))
    compare_frames("window taps", taps, got["taps"], mask=inside)
    compare_frames("window x/y/eol/sof", np.broadcast_to(geometry, (len(exp), h, w, 4)),
                   np.stack([got["x"], got["y"], got["eol"], got["sof"]], -1))
    compare_values("frames", len(framing.frames), int(dut.frames.value))
    compare_values("frame_errors", framing.errors, int(dut.frame_errors.value))
    compare_values("dropped", framing.dropped, int(dut.dropped.value))
    report(tb, pixels=len(exp) * w * h)


run_windows = cocotb.test()(_run)


def _sim(sim, n, size, prefetch=False, **cfg):
    params = {"n": n, "width": size[0], "height": size[1], "prefetch": prefetch}
    runner.run(sim, f"window{n}", "heliovision.hdl.window:WindowGenerator", params, "tb.test_window",
               env={"n": n, "size": size, **cfg})


# --- model ---------------------------------------------------------------------------------------

def test_model_taps_and_border():
    frame = np.arange(35).reshape(5, 7)
    taps, inside = windows(frame, 3)
    assert taps[2, 3].tolist() == [[9, 10, 11], [16, 17, 18], [23, 24, 25]]
    assert inside.sum() == 3 * 5 and not inside[0].any() and not inside[:, -1].any()
    _, partial = windows(frame, 3, received=18)      # pixels 0..17 reach (x=3, y=2)
    assert np.argwhere(partial).tolist() == [[1, 1], [1, 2]]


def test_model_framing_rules():
    f = np.arange(12).reshape(3, 4)
    d, s, e = frame_to_transfers(f)
    junk = (d[:3], s[:3] & False, e[:3])
    seq = [np.concatenate(x) for x in zip((d[:5], s[:5], e[:5]), (d, s, e), junk, (d, s, e))]
    out = split_frames(*seq, 4, 3)                   # early sof, then 3 pixels without sof
    assert out.received == [5, 12, 12] and out.errors == 2 and out.dropped == 3
    e_bad = e.copy()
    e_bad[5] = True                                  # second line one pixel short
    out = split_frames(*[np.concatenate(x) for x in zip((d, s, e_bad), (d, s, e))], 4, 3)
    assert out.received == [5, 12] and out.errors == 2 and out.dropped == 1 + 6   # rest of the frame


# --- RTL -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("pattern,prefetch", [("none", False), ("random", False), ("bursty", False),
                                              ("none", True), ("bursty", True)])
def test_rtl_3x3_all_kinds(sim, pattern, prefetch):
    _sim(sim, 3, [13, 9], prefetch, kinds=KINDS, pattern=pattern, seed=3)


def test_rtl_5x5_all_kinds(sim):
    _sim(sim, 5, [21, 11], kinds=KINDS, pattern="random", seed=4)


@pytest.mark.parametrize("n,size,prefetch", [(3, [13, 9], False), (5, [21, 11], False), (3, [13, 9], True),
                                             (5, [21, 11], True)])
def test_rtl_resynchronises_after_frame_errors(sim, n, size, prefetch):
    kinds = ["texture", "noise", "edges", "noise", "texture", "checkerboard", "texture"]
    faults = [None, "short", "bad_eol", "junk", "long", "bad_start", None]
    _sim(sim, n, size, prefetch, kinds=kinds, faults=faults, pattern="random", seed=5)


@pytest.mark.parametrize("n,size,prefetch", [(3, [3, 3], False), (3, [5, 3], True), (3, [1024, 6], False),
                                             (5, [5, 512], False)])
def test_rtl_smallest_and_largest_geometry(sim, n, size, prefetch):
    _sim(sim, n, size, prefetch, kinds=["noise", "texture"], pattern="light", seed=6)


def test_prefetch_needs_five_columns():
    from heliovision.hdl.window import WindowGenerator
    with pytest.raises(ValueError, match="at least 5"):
        WindowGenerator(3, width=4, height=3, prefetch=True)


@pytest.mark.parametrize("n", [3, 5])
def test_rtl_full_vga_frame(sim, n):
    _sim(sim, n, [640, 480], kinds=["texture"], pattern="light", seed=7)


def test_scoreboard_catches_corrupted_window(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, 3, [13, 9], kinds=["texture"], pattern="none", seed=8, corrupt=True)
