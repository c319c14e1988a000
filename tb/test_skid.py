"""The stream register slice (heliovision.hdl.skid), in Amaranth's simulator: order, the stream rule,
one word per clock, its count of the words it holds, and no combinational path from ``o.ready`` to
``i.ready``."""

import numpy as np
import pytest
from amaranth.sim import Simulator

from heliovision.hdl.skid import SkidBuffer


def _run(p_valid, p_ready, words=300, seed=0):
    """Drive ``words`` words through a SkidBuffer(16) with a producer offering with probability
    ``p_valid`` and a consumer ready with ``p_ready`` each cycle: what arrives, and the cycles."""
    rng = np.random.default_rng(seed)
    dut = SkidBuffer(16)
    sent = rng.integers(0, 1 << 16, words).tolist()
    got, cycles = [], [0]

    async def bench(ctx):
        k, offered, held, inside = 0, False, None, 0
        while len(got) < words:
            if not offered and k < words and rng.random() < p_valid:
                ctx.set(dut.i.payload, sent[k])
                ctx.set(dut.i.valid, 1)
                offered = True
            ready = int(rng.random() < p_ready)
            ready_before = ctx.get(dut.i.ready)
            ctx.set(dut.o.ready, ready)
            assert ctx.get(dut.i.ready) == ready_before, "i.ready follows o.ready combinationally"
            valid, payload = ctx.get(dut.o.valid), ctx.get(dut.o.payload)
            if held is not None:                    # offered and not taken last cycle: must stay
                assert valid and payload == held, "o withdrew or changed a word before its transfer"
            i_done = offered and ctx.get(dut.i.ready)
            assert ctx.get(dut.held) == inside, "held is not the words taken and not passed on"
            inside += int(i_done) - int(valid and ready)
            await ctx.tick()
            cycles[0] += 1
            if valid and ready:
                got.append(payload)
            held = payload if valid and not ready else None
            if i_done:
                k += 1
                offered = False
                ctx.set(dut.i.valid, 0)
            assert cycles[0] < 20 * words + 100, "the skid buffer stalled"

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return sent, got, cycles[0]


@pytest.mark.parametrize("p_valid, p_ready", [(1, 1), (0.7, 0.5), (1, 0.2), (0.3, 1)])
def test_skid_buffer_keeps_every_word_in_order(p_valid, p_ready):
    sent, got, _ = _run(p_valid, p_ready, seed=int(10 * p_valid + 100 * p_ready))
    assert got == sent


def test_skid_buffer_passes_one_word_per_clock():
    _, got, cycles = _run(1, 1)
    assert cycles <= len(got) + 2          # one cycle of latency, then a word every clock
