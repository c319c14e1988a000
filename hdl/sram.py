"""Dual-port controller for the external pipelined SRAM. Spec: ``docs/sram.md``.

The simulation model of the SRAM itself is ``hdl/sim/zbt_sram.v``.
"""

from amaranth import Module, Mux, Signal
from amaranth.lib import data, stream, wiring
from amaranth.lib.fifo import SyncFIFOBuffered
from amaranth.lib.wiring import In, Out

ADDR_BITS = 20          # 1 M words of 32 bits: the Helios board's 4 MB
MAX_LATENCY = 4


class SRAMRequest(data.StructLayout):
    """One access: word address, write data and byte enables (ignored for reads)."""

    def __init__(self, addr_bits=ADDR_BITS):
        super().__init__({"addr": addr_bits, "data": 32, "be": 4, "we": 1})


def client_port(addr_bits=ADDR_BITS):
    """A client's view of a controller port: requests out, read data back in request order."""
    return wiring.Signature({
        "req": Out(stream.Signature(SRAMRequest(addr_bits))),
        "resp": In(stream.Signature(32)),
    })


def sram_bus(addr_bits=ADDR_BITS):
    """The controller's pins to the SRAM (and to ``hdl/sim/zbt_sram.v``)."""
    return wiring.Signature({
        "req": Out(1), "we": Out(1), "addr": Out(addr_bits), "be": Out(4), "wdata": Out(32),
        "rdata": In(32),
    })


class SRAMController(wiring.Component):
    """Two request ports onto one pipelined SRAM, one access per clock.

    A request granted at clock edge g is on the SRAM pins after g, is taken by the SRAM at g + 1,
    and its read data enters the port's response FIFO at g + 1 + latency. Round-robin arbitration
    grants a port at most one cycle after it becomes eligible while the other port also requests.
    A read is eligible only when its port's response FIFO has room for it and for every read in
    flight, so responses are never lost when a client stops taking them.

    Parameters
    ----------
    addr_bits : int
        Word address width (20: 1 M words).
    resp_depth : int
        Response FIFO entries per port; ``latency + 3`` or more sustains one read per cycle.

    Attributes
    ----------
    a, b : In(client_port())
        The two client ports (the frame writer and the matcher in the sensor).
    bus : Out(sram_bus())
    latency : In(3)
        The SRAM's read latency in cycles, 1..4 (3 on Helios). Change it only while idle.
    config_error : Out(1)
        ``latency`` is outside 1..4: no request is granted until it is corrected.
    reads, writes, stalls : Out(32) each, per port (``a_reads`` …)
        Accesses served, and cycles a port offered a request that was not granted.
    clear : In(1)
        Restarts those counters: 0 in the next cycle (an event in ``clear``'s cycle is not counted).
    """

    def __init__(self, addr_bits=ADDR_BITS, resp_depth=8):
        if resp_depth < MAX_LATENCY + 3:
            raise ValueError(f"resp_depth must be at least {MAX_LATENCY + 3} for full bandwidth")
        self.addr_bits, self.resp_depth = addr_bits, resp_depth
        members = {
            "a": In(client_port(addr_bits)), "b": In(client_port(addr_bits)),
            "bus": Out(sram_bus(addr_bits)), "latency": In(3), "config_error": Out(1), "clear": In(1),
        }
        for port in "ab":
            members.update({f"{port}_reads": Out(32), f"{port}_writes": Out(32), f"{port}_stalls": Out(32)})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        ports = [self.a, self.b]
        fifos = []
        eligible = []
        credits = []
        for j, port in enumerate(ports):
            fifo = SyncFIFOBuffered(width=32, depth=self.resp_depth)
            m.submodules[f"resp_{'ab'[j]}"] = fifo
            fifos.append(fifo)
            credit = Signal(range(self.resp_depth + 1), init=self.resp_depth, name=f"credit_{'ab'[j]}")
            credits.append(credit)
            eligible.append(port.req.valid & (port.req.payload.we | (credit != 0)))
            m.d.comb += [
                port.resp.valid.eq(fifo.r_rdy), port.resp.payload.eq(fifo.r_data),
                fifo.r_en.eq(port.resp.ready),
            ]

        # Reads need a valid latency setting; writes do too, so that a bad setting stops all traffic
        # instead of corrupting some of it. The setting is decoded into registers (it changes only
        # while idle): decoded in the cycle, it lay on the path from the register bank through the
        # grant into the response FIFOs' write enables (timing).
        depth = MAX_LATENCY - 1
        pick = Signal(depth + 1)              # one-hot: bit latency − 1 (none when out of range)
        bad = Signal(init=1)                  # nothing is granted before the setting is decoded
        m.d.sync += [bad.eq((self.latency == 0) | (self.latency > MAX_LATENCY)),
                     pick.eq(1 << (self.latency - 1).as_unsigned())]
        m.d.comb += self.config_error.eq(bad)
        last = Signal()                       # port granted last, for round robin
        grant = Signal(2)
        with m.If(bad):
            pass
        with m.Elif(eligible[0] & eligible[1]):
            m.d.comb += grant.eq(Mux(last, 0b01, 0b10))
        with m.Elif(eligible[0]):
            m.d.comb += grant.eq(0b01)
        with m.Elif(eligible[1]):
            m.d.comb += grant.eq(0b10)

        chosen = Signal(SRAMRequest(self.addr_bits))
        m.d.comb += chosen.eq(Mux(grant[1], self.b.req.payload.as_value(), self.a.req.payload.as_value()))
        m.d.sync += [
            self.bus.req.eq(grant.any()), self.bus.we.eq(chosen.we), self.bus.addr.eq(chosen.addr),
            self.bus.be.eq(chosen.be), self.bus.wdata.eq(chosen.data),
        ]
        with m.If(grant.any()):
            m.d.sync += last.eq(grant[1])

        # Bit k of the tags is the read the SRAM took k edges ago; its data is on the pins while
        # k == latency - 1 and is pushed into the port's FIFO at the next edge.
        tag_valid = Signal(depth + 1)
        tag_port = Signal(depth + 1)
        issue_port = Signal()
        m.d.sync += [
            issue_port.eq(grant[1]),
            tag_valid.eq((tag_valid << 1) | (self.bus.req & ~self.bus.we)),
            tag_port.eq((tag_port << 1) | issue_port),
        ]
        back = Signal()
        back_port = Signal()
        m.d.comb += [
            back.eq((tag_valid & pick).any()),
            back_port.eq((tag_port & pick).any()),
        ]
        for j, (port, fifo, credit) in enumerate(zip(ports, fifos, credits)):
            granted = grant[j]
            m.d.comb += [
                port.req.ready.eq(granted),
                fifo.w_en.eq(back & (back_port == j)),
                fifo.w_data.eq(self.bus.rdata),
            ]
            taken = granted & ~port.req.payload.we
            popped = fifo.r_en & fifo.r_rdy
            m.d.sync += credit.eq(credit - taken + popped)
            name = "ab"[j]
            with m.If(granted & port.req.payload.we):
                m.d.sync += getattr(self, f"{name}_writes").eq(getattr(self, f"{name}_writes") + 1)
            with m.If(taken):
                m.d.sync += getattr(self, f"{name}_reads").eq(getattr(self, f"{name}_reads") + 1)
            with m.If(port.req.valid & ~granted):
                m.d.sync += getattr(self, f"{name}_stalls").eq(getattr(self, f"{name}_stalls") + 1)
            with m.If(self.clear):                   # last: it wins over the counts above
                m.d.sync += [getattr(self, f"{name}_{n}").eq(0) for n in ("reads", "writes", "stalls")]
        return m

