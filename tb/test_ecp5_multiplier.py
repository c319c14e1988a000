"""The ECP5 multiplier block (heliovision.hdl.ecp5_multiplier) against enabled registers in Python, on
both simulators, through the block's model ``hdl/sim/mult18x18d.v``: random signed operands over the
whole 18-bit range and the byte differences the correlator squares, random clock enables, a reset in
the middle, with and without the pipeline register. Its users' checks are ``test_matcher_rtl`` and
``test_hsv``."""

import cocotb
import numpy as np
import pytest
from cocotb.triggers import FallingEdge, RisingEdge

from heliovision.hdl.sim import MULT18X18D
from tb import runner
from tb.coretb import CoreTB, config
from tb.scoreboard import compare_values


@cocotb.test()
async def products_through_the_registers(dut):
    cfg = config()
    rng = np.random.default_rng(cfg["seed"])
    n_regs = len(dut.en)
    tb = CoreTB(dut, sources=(), sinks=())
    dut.a.value, dut.b.value, dut.en.value = 0, 0, 0
    await tb.reset()
    # Every byte difference squared once in random order, then random full-range pairs; each
    # register's enable is on with probability ½, and the reset comes once, at cycle 700.
    ds = rng.permutation(np.arange(-255, 256))
    ops = list(zip(ds, ds)) + list(zip(*rng.integers(-(1 << 17), 1 << 17, (2, 1000))))
    regs = [(0, 0)] + [0] * (n_regs - 1)                # what the input, (pipeline,) output registers hold
    for k, (a, b) in enumerate(ops):
        en = int(rng.integers(0, 1 << n_regs))
        reset = k == 700
        await FallingEdge(dut.clk)
        compare_values(f"product at cycle {k}", regs[-1], int(dut.p.value.to_signed()))
        dut.a.value, dut.b.value, dut.en.value, dut.rst.value = int(a), int(b), en, int(reset)
        await RisingEdge(dut.clk)
        if reset:
            regs = [(0, 0)] + [0] * (n_regs - 1)
            continue
        stage_in = [(int(a), int(b)), regs[0][0] * regs[0][1], *regs[1:-1]]
        regs = [new if en >> i & 1 else old for i, (new, old) in enumerate(zip(stage_in, regs))]
    await FallingEdge(dut.clk)
    compare_values("product at the end", regs[-1], int(dut.p.value.to_signed()))


@pytest.mark.parametrize("pipeline", [True, False])
def test_ecp5_multiplier_is_its_registers(sim, pipeline):
    runner.run(sim, f"ecp5_multiplier_{'p' if pipeline else 'np'}", "heliovision.hdl.ecp5_multiplier:ECP5Multiplier",
               {"pipeline": pipeline}, "tb.test_ecp5_multiplier", env={"seed": 5}, extra_sources=[MULT18X18D])
