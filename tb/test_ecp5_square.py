"""The ECP5 multiplier-block squarer (heliovision.hdl.ecp5_square) against three enabled registers in
Python, on both simulators, through the block's model ``hdl/sim/mult18x18d.v``: every difference,
random clock enables, and a reset in the middle. The correlator's use of it is ``test_matcher_rtl``."""

import cocotb
import numpy as np
from cocotb.triggers import FallingEdge, RisingEdge

from heliovision.hdl.sim import MULT18X18D
from tb import runner
from tb.coretb import CoreTB, config
from tb.scoreboard import compare_values


@cocotb.test()
async def squares_through_three_registers(dut):
    cfg = config()
    rng = np.random.default_rng(cfg["seed"])
    tb = CoreTB(dut, sources=(), sinks=())
    dut.d.value, dut.en.value = 0, 0
    await tb.reset()
    # Every difference −255…255 once in random order, then random ones; each register's enable is
    # on with probability ½, and the reset comes once, at cycle 700.
    ds = np.concatenate([rng.permutation(np.arange(-255, 256)), rng.integers(-255, 256, 1000)])
    regs = [0, 0, 0]                                    # input, pipeline, output: what they hold
    for k, d in enumerate(ds):
        en = int(rng.integers(0, 8))
        reset = k == 700
        await FallingEdge(dut.clk)
        compare_values(f"square at cycle {k}", regs[2], int(dut.square.value))
        dut.d.value, dut.en.value, dut.rst.value = int(d), en, int(reset)
        await RisingEdge(dut.clk)
        if reset:
            regs = [0, 0, 0]
            continue
        nxt = list(regs)
        if en & 1:
            nxt[0] = int(d)
        if en & 2:
            nxt[1] = regs[0] * regs[0]
        if en & 4:
            nxt[2] = regs[1]
        regs = nxt
    await FallingEdge(dut.clk)
    compare_values("square at the end", regs[2], int(dut.square.value))


def test_ecp5_square_is_three_registers(sim):
    runner.run(sim, "ecp5_square", "heliovision.hdl.ecp5_square:ECP5Square", {}, "tb.test_ecp5_square",
               env={"seed": 5}, extra_sources=[MULT18X18D])
