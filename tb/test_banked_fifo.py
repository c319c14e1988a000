"""The banked FIFO (``hdl/banked_fifo.py``) against a queue, cycle by cycle, on both simulators: random
writes and reads, full and empty, banks of a non-power-of-two count."""

import cocotb
import numpy as np
import pytest

from tb import runner


async def _run(dut):
    from cocotb.clock import Clock
    from cocotb.triggers import ClockCycles, RisingEdge

    from tb.coretb import config
    from tb.scoreboard import compare_values

    cfg = config()
    depth, rng = cfg["depth"], np.random.default_rng(cfg["seed"])
    dut.w_en.value = dut.r_en.value = dut.w_data.value = 0
    Clock(dut.clk, 10, unit="ns").start()
    dut.rst.value = 1
    await ClockCycles(dut.clk, 3)
    dut.rst.value = 0
    queue, held, written, full_seen = [], None, 0, 0
    for cycle in range(cfg["cycles"]):
        # Phases: fill (writes mostly), drain (reads mostly), then both at random.
        phase = (cycle // 200) % 3
        w_p, r_p = [(0.9, 0.1), (0.1, 0.9), (0.5, 0.5)][phase]
        w_en, r_en, data = int(rng.random() < w_p), int(rng.random() < r_p), int(rng.integers(0, 256))
        dut.w_en.value, dut.r_en.value, dut.w_data.value = w_en, r_en, data
        await RisingEdge(dut.clk)
        # The values before this edge (what the core sampled).
        compare_values(f"level, cycle {cycle}", len(queue), int(dut.level.value))
        compare_values(f"w_rdy, cycle {cycle}", int(len(queue) < depth), int(dut.w_rdy.value))
        if held is not None:
            compare_values(f"r_data in cycle {cycle}, since the last take", held, int(dut.r_data.value))
        r_rdy = int(dut.r_rdy.value)
        assert not r_rdy or queue, f"cycle {cycle}: r_rdy with the FIFO empty"
        taken = queue.pop(0) if r_en and r_rdy else None
        held = held if taken is None else taken
        if w_en and len(queue) + (taken is not None) < depth:
            queue.append(data)
            written += 1
        full_seen += len(queue) == depth
    assert full_seen and written > 2 * depth, "the run never filled the FIFO or never wrapped its banks"


run_banked_fifo = cocotb.test()(_run)


@pytest.mark.parametrize("depth,bank_entries", [(10, 4), (16, 2048), (9, 3)])
def test_rtl_banked_fifo_is_a_queue(sim, depth, bank_entries):
    """3, 1 and 3 banks (10 entries in banks of 4: 4, 4 and 2, plus the imbalance of one)."""
    runner.run(sim, f"banked_fifo_{depth}_{bank_entries}", "heliovision.hdl.banked_fifo:BankedFIFO",
               {"width": 8, "depth": depth, "bank_entries": bank_entries}, "tb.test_banked_fifo",
               env={"depth": depth, "seed": depth, "cycles": 1500})
