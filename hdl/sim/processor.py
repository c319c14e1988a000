"""A processor in gates for free-running sensor simulations: the firmware loop of ``docs/sensor.md``.

Python cannot service a bus at full speed, so this small Wishbone master does what the processor's
interrupt handler does, and reports every word it reads on a stream. Nothing here is synthesised
into the sensor; :class:`heliovision.hdl.sim.harness.SensorRun` joins it to the sensor.
"""

from amaranth import Module, Mux, Signal
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl import regs
from heliovision.hdl.wishbone import wishbone_bus

#: Registers read after every interrupt, in this order: every status counter and the result FIFOs'
#: loss counters, so that each service gives a snapshot of the sensor's state.
SNAPSHOT = tuple(r.name for r in regs.REGISTERS
                 if r.kind == "ro" and r.name not in ("ID", "VERSION", "MATCH_LEVEL", "STREAK_LEVEL"))


class WriteLayout(data.StructLayout):
    """A configuration write: register byte ``offset``, ``value``, and ``last`` on the final one."""

    def __init__(self):
        super().__init__({"value": 32, "offset": 10, "last": 1})


class ReadLayout(data.StructLayout):
    """A word the processor read: register byte ``offset`` and ``value``."""

    def __init__(self):
        super().__init__({"value": 32, "offset": 10})


class BusProcessor(wiring.Component):
    """Configure the sensor, then serve its interrupt for ever, reporting every read.

    First the writes offered on ``config`` are made, up to the one marked ``last`` (``configured``
    rises then). Then, on each ``irq``: read IRQ_PENDING and write it back (clearing it); read
    MATCH_LEVEL and pop that many MATCH_DATA words; the same for the streak FIFO (whatever the cause,
    so a half-full cause empties its FIFO); read every
    :data:`SNAPSHOT` register; count the causes served (``served_matches`` … ``served_errors``).
    Every read goes out on ``reads``; a consumer that is not ready stalls the processor, as a slow
    processor would stall (the sensor's FIFOs fill meanwhile).

    Attributes
    ----------
    bus : Out(wishbone_bus(addr_bits))
    irq : In(1)
    config : In(stream.Signature(WriteLayout()))
    reads : Out(stream.Signature(ReadLayout()))
    configured : Out(1)
    served_matches, served_streaks, served_errors : Out(32)
    skipped_pairs : Out(32)
        STORE_SKIPPED as last read: pairs that will never raise MATCHES.
    """

    def __init__(self, addr_bits=8):
        self.addr_bits = addr_bits
        super().__init__({"bus": Out(wishbone_bus(addr_bits)), "irq": In(1),
                          "config": In(stream.Signature(WriteLayout())),
                          "reads": Out(stream.Signature(ReadLayout())), "configured": Out(1),
                          "served_matches": Out(32), "served_streaks": Out(32), "served_errors": Out(32),
                          "skipped_pairs": Out(32)})

    def elaborate(self, platform):
        m = Module()
        bus, report = self.bus, self.reads
        offset, wdata = Signal(10), Signal(32)               # the register of the next access
        pending, count = Signal(regs.IRQ_CAUSES), Signal(32)
        snap = Signal(range(len(SNAPSHOT)))
        following = Signal(10)                               # offset of SNAPSHOT[snap + 1]
        # An OR of masked constants, not comb statements in a Switch: Icarus would leave it X until snap changes.
        table = 0
        for k, name in enumerate(SNAPSHOT[1:]):
            table = table | Mux(snap == k, regs.BY_NAME[name].offset, 0)
        m.d.comb += following.eq(table)
        done = Signal()                                      # the bus access of this cycle completed
        m.d.comb += done.eq(bus.cyc & bus.ack)
        off = {name: regs.BY_NAME[name].offset for name in
               ("IRQ_PENDING", "MATCH_LEVEL", "MATCH_DATA", "STREAK_LEVEL", "STREAK_DATA", SNAPSHOT[0])}

        def read_then(next_state):
            """Read ``offset`` (``_bus`` starts the access); offer the word on ``reads`` until it is
            taken, then go to ``next_state``."""
            with m.If(done):
                m.d.sync += [report.valid.eq(1), report.payload.value.eq(bus.dat_r),
                             report.payload.offset.eq(offset)]
            with m.If(report.valid & report.ready):
                m.d.sync += report.valid.eq(0)
                m.next = next_state

        def drain(fifo, then, then_offset):
            """States ``<fifo>_LEVEL`` and ``<fifo>_POP``: read the level, pop that many words."""
            with m.State(f"{fifo}_LEVEL"):
                read_then(f"{fifo}_POP")
                with m.If(done):
                    m.d.sync += [count.eq(bus.dat_r), offset.eq(off[f"{fifo}_DATA"])]
            with m.State(f"{fifo}_POP"):
                with m.If((count == 0) & ~report.valid):
                    m.d.sync += offset.eq(then_offset)
                    m.next = then
                with m.Else():
                    read_then(f"{fifo}_POP")
                    with m.If(done):
                        m.d.sync += count.eq(count - 1)

        with m.FSM() as fsm:
            with m.State("CONFIG"):
                with m.If(self.config.valid):
                    with m.If(done & self.config.payload.last):
                        m.d.sync += self.configured.eq(1)
                        m.next = "IDLE"
            with m.State("IDLE"):
                with m.If(self.irq):
                    m.d.sync += offset.eq(off["IRQ_PENDING"])
                    m.next = "PENDING"
            with m.State("PENDING"):
                read_then("CLEAR")
                with m.If(done):
                    m.d.sync += [pending.eq(bus.dat_r), wdata.eq(bus.dat_r)]
            with m.State("CLEAR"):
                with m.If(done):
                    m.d.sync += offset.eq(off["MATCH_LEVEL"])
                    m.next = "MATCH_LEVEL"
            drain("MATCH", "STREAK_LEVEL", off["STREAK_LEVEL"])
            drain("STREAK", "SNAPSHOT", off[SNAPSHOT[0]])
            with m.State("SNAPSHOT"):
                read_then("SNAPSHOT")
                with m.If(done & (offset == regs.BY_NAME["STORE_SKIPPED"].offset)):
                    m.d.sync += self.skipped_pairs.eq(bus.dat_r)
                with m.If(report.valid & report.ready):
                    m.d.sync += [snap.eq(snap + 1), offset.eq(following)]
                    with m.If(snap == len(SNAPSHOT) - 1):
                        m.d.sync += snap.eq(0)
                        m.next = "SERVED"
            with m.State("SERVED"):
                m.d.sync += [self.served_matches.eq(self.served_matches + pending[0]),
                             self.served_streaks.eq(self.served_streaks + pending[1]),
                             self.served_errors.eq(self.served_errors + pending[2])]
                m.next = "IDLE"
        self._bus(m, fsm, count, offset, wdata)
        return m

    def _bus(self, m, fsm, count, offset, wdata):
        """The bus signals as plain expressions of the state, never comb statements inside the FSM:
        Icarus does not evaluate those at time 0, and they stay X (as in ``hdl/ssd_group.py``)."""
        bus, config, on = self.bus, self.config, fsm.ongoing
        popping = (on("MATCH_POP") | on("STREAK_POP")) & (count != 0)
        reads = ~self.reads.valid & (on("PENDING") | on("MATCH_LEVEL") | on("STREAK_LEVEL") | on("SNAPSHOT")
                                     | popping)
        configuring = on("CONFIG") & config.valid
        writes = configuring | on("CLEAR")
        m.d.comb += [
            bus.cyc.eq(reads | writes), bus.stb.eq(reads | writes), bus.we.eq(writes), bus.sel.eq(0b1111),
            bus.adr.eq(Mux(configuring, config.payload.offset, offset) >> 2),
            bus.dat_w.eq(Mux(configuring, config.payload.value, wdata)),
            config.ready.eq(configuring & bus.ack),
        ]
