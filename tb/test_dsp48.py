"""The DSP48 byte differences (heliovision.hdl.dsp48) against ``a − b + 256`` in Python, on both
simulators, through the slice's model ``hdl/sim/dsp48.v``: every pair of bytes once, in random order
and lanes, a random clock enable and a reset in the middle. Its user's check is ``test_matcher_rtl``
(a group with ``squares="dsp48_table"``)."""

import cocotb
import numpy as np
from cocotb.triggers import FallingEdge, RisingEdge

from heliovision.hdl.dsp48 import LANES
from heliovision.hdl.sim import DSP48
from tb import runner
from tb.coretb import CoreTB, config
from tb.scoreboard import compare_values


def _pack(values, bits):
    return sum(int(v) << (bits * k) for k, v in enumerate(values))


@cocotb.test()
async def every_byte_difference(dut):
    rng = np.random.default_rng(config()["seed"])
    tb = CoreTB(dut, sources=(), sinks=())
    dut.a.value, dut.b.value, dut.en.value = 0, 0, 0
    await tb.reset()
    pairs = rng.permutation(np.array(np.meshgrid(np.arange(256), np.arange(256))).reshape(2, -1).T)
    held, k, cycle = [0] * LANES, 0, 0                # what the output register holds: 0 after reset
    while k < len(pairs):
        a, b = pairs[k:k + LANES, 0], pairs[k:k + LANES, 1]
        en, reset = int(rng.integers(0, 2)), cycle == 8000
        await FallingEdge(dut.clk)
        compare_values(f"differences at cycle {cycle}", _pack(held, 9), int(dut.d.value))
        dut.a.value, dut.b.value, dut.en.value, dut.rst.value = _pack(a, 8), _pack(b, 8), en, int(reset)
        await RisingEdge(dut.clk)
        cycle += 1
        if reset:
            held = [0] * LANES
        elif en:                                       # a pair not loaded comes again
            held, k = [int(x) - int(y) + 256 for x, y in zip(a, b)], k + LANES
    await FallingEdge(dut.clk)
    compare_values("differences at the end", _pack(held, 9), int(dut.d.value))


def test_dsp48_differences(sim):
    runner.run(sim, "dsp48_differences", "heliovision.hdl.dsp48:DSP48Differences", {}, "tb.test_dsp48",
               env={"seed": 9}, extra_sources=[DSP48])
