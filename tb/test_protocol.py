"""The stream-rule monitors catch a producer that breaks the rule: the cocotb sink and the harness's."""

import cocotb
import pytest
from amaranth import Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import Out

from heliovision.hdl.sim.freerun import FreeRun
from tb import runner


class BrokenProducer(wiring.Component):
    """A producer that breaks the stream rule on purpose: with ``withdraw`` its ``valid`` follows a
    counter whatever ``ready`` says; otherwise ``valid`` stays up but ``payload`` counts every cycle."""

    o: Out(stream.Signature(8))

    def __init__(self, withdraw=True):
        self.withdraw = withdraw
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        count = Signal(12)
        m.d.sync += count.eq(count + 1)
        m.d.comb += [self.o.valid.eq(count[2] if self.withdraw else 1), self.o.payload.eq(count[4:])]
        return m


SPEC = "tb.test_protocol:BrokenProducer"
WHAT = {True: "valid withdrawn", False: "payload changed"}


async def _run(dut):
    from tb.coretb import CoreTB, config
    from tb.streams import ProtocolError

    tb = CoreTB(dut, "heavy", 3, sources=(), sinks=("o",))
    await tb.reset()
    try:
        await tb.stream({}, {"o": (8, 200)}, timeout=5000)
    except ProtocolError as exc:
        assert config()["expect"] in str(exc) and "cycle" in str(exc), exc
        return
    raise AssertionError("the sink's monitor let a broken stream through")


run_monitor = cocotb.test()(_run)


@pytest.mark.parametrize("withdraw", [True, pytest.param(False, marks=pytest.mark.long)])
def test_cocotb_sink_catches_a_broken_stream(sim, withdraw):
    runner.run(sim, f"broken{int(withdraw)}", SPEC, {"withdraw": withdraw}, "tb.test_protocol",
               env={"expect": WHAT[withdraw]})


@pytest.mark.parametrize("withdraw", [True, False])
def test_harness_sink_catches_a_broken_stream(sim, withdraw):
    run = FreeRun(sim, f"broken{int(withdraw)}", SPEC, {"withdraw": withdraw})
    result = run.run({}, pause={"o": 180}, settle=400)
    assert result.counters["violations"] > 0 and len(result.protocol) == result.counters["violations"]
    assert WHAT[withdraw] in result.protocol[0] and result.protocol[0].split()[0].isdigit()


def test_counters_with_unknown_bits_are_a_simulation_error(tmp_path):
    """Icarus prints an output with X bits as ``x``: the run fails with the output's name, not a
    ValueError from deep inside the parser."""
    from heliovision.hdl.sim.freerun import SimulationError, read_counters

    path = tmp_path / "counters.txt"
    path.write_text("cycles 120\nserved_matches x\ntimeout 0\n")
    with pytest.raises(SimulationError, match="served_matches"):
        read_counters(path, "sensor_run on icarus")
    path.write_text("cycles 120\ntimeout 0\n")
    assert read_counters(path, "x") == {"cycles": 120, "timeout": 0}
