"""The part of every core's cocotb testbench that is the same: clock, reset, streams, config.

A core's test module builds its input words and golden output, then calls :meth:`CoreTB.stream`.
"""

import json
import os

from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge

from heliovision.hdl.sim import payload
from tb import streams

CLOCK_NS = 10


def config():
    """The test configuration the pytest side passed in ``HV_TEST``."""
    return json.loads(os.environ.get("HV_TEST", "{}"))


class CoreTB:
    """Clock and reset a DUT with ``clk``/``rst`` and drive its streams.

    Parameters
    ----------
    dut : cocotb handle of the top level.
    pattern : str
        Pause pattern name (:data:`tb.streams.PATTERNS`) for every source and sink.
    seed : int
        Seed of the pause patterns; each stream gets its own derived seed.
    sources, sinks : tuple of str
        Stream ports the testbench drives and collects; they are held idle from time zero so
        that no undriven (``Z``) input reaches the DUT (and so is a ``clear`` input, low).
    """

    def __init__(self, dut, pattern="none", seed=0, sources=("i",), sinks=("o",)):
        self.dut, self.pattern, self.seed = dut, pattern, seed
        self.cycles = self.latency = 0
        self.transfer_cycles = {}           # port name → cycle of each transfer of the last run
        for name in sources:
            getattr(dut, f"{name}__valid").value = 0
            getattr(dut, f"{name}__payload").value = 0
        for name in sinks:
            getattr(dut, f"{name}__ready").value = 0
        if hasattr(dut, "clear"):           # a core's counter restart, held off unless a test drives it
            dut.clear.value = 0
        Clock(dut.clk, CLOCK_NS, unit="ns").start()

    async def reset(self, cycles=3):
        self.dut.rst.value = 1
        await ClockCycles(self.dut.clk, cycles)
        self.dut.rst.value = 0
        await RisingEdge(self.dut.clk)

    def _pause(self, salt, cycles, pattern=None):
        return streams.pauses(pattern or self.pattern, cycles, self.seed * 7919 + salt)

    async def stream(self, inputs, outputs, timeout, settle=32, limit=None, patterns=None):
        """Drive ``inputs`` and collect ``outputs``; returns ``{name: unpacked fields}``.

        ``inputs`` maps port name → list of packed words; ``outputs`` maps port name →
        ``(layout, expect)`` with ``expect`` as for :class:`tb.streams.Sink`, or None: whatever
        arrives until ``settle`` cycles after the inputs are drained (e.g. records of a core that
        may drop some on overflow). Every stream gets a pause pattern of its own. With ``limit``
        the run stops after that many cycles and the output counts are not checked. ``patterns``
        overrides the pause pattern of named streams.
        """
        patterns = patterns or {}
        period = 4093
        sources = [streams.Source(self.dut, name, words, self._pause(j, period, patterns.get(name)))
                   for j, (name, words) in enumerate(inputs.items())]
        sinks = [streams.Sink(self.dut, name, self._pause(100 + j, period, patterns.get(name)), count or 0)
                 for j, (name, (_layout, count)) in enumerate(outputs.items())]
        await streams.run(self.dut.clk, sources, sinks, timeout, settle, limit)
        for source in sources:                  # leave the inputs idle, also after a cut-off run
            source.valid.value = 0
        self.transfer_cycles = {name: s.cycles for name, s in zip([*inputs, *outputs], [*sources, *sinks])}
        if sources and sinks and sources[0].first is not None and sinks[0].first is not None:
            # From the first input transfer to the first and to the last output transfer.
            self.latency = sinks[0].first - sources[0].first
            self.cycles = sinks[0].last - sources[0].first + 1
        result = {}
        for sink, (name, (layout, count)) in zip(sinks, outputs.items()):
            if sink.until is None and count is not None and limit is None and len(sink.words) != count:
                raise AssertionError(f"{name}: {len(sink.words)} words from the DUT, {count} expected")
            result[name] = payload.unpack(layout, sink.words)
        return result



def report(tb, **values):
    """Write the run's measurements (cycles, latency, extra values) where ``make bench`` asked."""
    path = config().get("result")
    if path:
        with open(path, "w") as fh:
            json.dump({"cycles": tb.cycles, "latency": tb.latency, **values}, fh)
