"""The reframer (``hdl/reframe.py``) against its model (``hdl/model/reframe.py``), free-running on both
simulators with seeded idle cycles and back-pressure, on every framing fault of ``tb/faults.py``."""

import numpy as np
import pytest

from heliovision.hdl.model.reframe import reframe
from heliovision.hdl.sim import freerun
from heliovision.hdl.sim.capture import _capture
from heliovision.hdl.sim.payload import pack_rgb_pixels
from tb import faults
from tb.scoreboard import compare_records

SIZE = [23, 9]


def _run(sim, data, sof, eol, pause, seed):
    from heliovision.hdl.pixel import PixelLayout, RGBLayout

    run = freerun.FreeRun(sim, "reframer", "heliovision.hdl.reframe:Reframer",
                          {"width": SIZE[0], "height": SIZE[1]})
    result = run.run({"i": pack_rgb_pixels(data, sof, eol)}, {"ended": 0}, pause=pause, seed=seed,
                     settle=SIZE[0] * SIZE[1] + 64)
    return _capture({"o": PixelLayout(RGBLayout())}, result)


@pytest.mark.parametrize("fault", faults.FAULTS)
@pytest.mark.parametrize("pause", [{}, {"i": 80, "o": 120}], ids=["full_rate", "stalls"])
def test_reframer_equals_model(sim, fault, pause):
    """A faulty frame between two clean ones: every frame leaves whole, padded or cut by the rule."""
    rng = np.random.default_rng(len(fault))
    frames = [rng.integers(0, 256, (SIZE[1], SIZE[0], 3)) for _ in range(3)]
    data, sof, eol = faults.transfers({"size": SIZE, "seed": 7, "faults": [None, fault, None]}, frames)
    want_d, want_s, want_e, padded, cut = reframe(data, sof, eol, *SIZE)
    cap = _run(sim, data, sof, eol, pause, seed=3)
    got = cap.records["o"]
    assert cap.protocol == []
    exp = {"r": want_d[:, 0], "g": want_d[:, 1], "b": want_d[:, 2], "sof": want_s, "eol": want_e}
    act = {"r": got["data.r"], "g": got["data.g"], "b": got["data.b"], "sof": got["sof"], "eol": got["eol"]}
    compare_records(f"{fault} frame", exp, act, ["r", "g", "b", "sof", "eol"])
    assert (cap.counters["padded"], cap.counters["cut"]) == (padded, cut)
    assert len(want_s) == 3 * SIZE[0] * SIZE[1] and want_s.sum() == 3      # whole frames only
    np.testing.assert_array_equal(want_d[-SIZE[0] * SIZE[1]:].reshape(SIZE[1], SIZE[0], 3), frames[-1])
