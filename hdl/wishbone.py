"""A Wishbone B4 (classic) register bank generated from a register description (``hdl/regs.py``).

Spec: ``docs/sensor.md`` (bus timing, kinds, bad accesses); tests: ``tb/test_sensor.py``.
"""

from amaranth import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.regs import REGISTERS, tables


def wishbone_bus(addr_bits):
    """A 32-bit Wishbone B4 bus as the master drives it (word address, byte selects)."""
    return wiring.Signature({
        "cyc": Out(1), "stb": Out(1), "we": Out(1), "adr": Out(addr_bits), "sel": Out(4),
        "dat_w": Out(32), "dat_r": In(32), "ack": In(1),
    })


def _ports(registers, addr_bits):
    members = {"bus": In(wishbone_bus(addr_bits)), "clear": In(1),
               "unmapped": Out(32), "ro_writes": Out(32), "empty_reads": Out(32)}
    for name, regs in tables(registers).items():
        members[f"{name}_index"] = Out(range(len(regs)))
        members[name] = In(32)
    for r in registers:
        if r.table:
            continue
        if r.kind == "rw":
            members[r.name.lower()] = Out(32, init=r.init)
        elif r.kind == "ro":
            members[r.name.lower()] = In(32)
        elif r.kind == "w1c":
            members[r.name.lower()] = Out(32)
            members[f"{r.name.lower()}_set"] = In(32)
        elif r.kind == "pop":
            members[r.name.lower()] = In(32)
            members[f"{r.name.lower()}_valid"] = In(1)
            members[f"{r.name.lower()}_pop"] = Out(1)
        elif r.kind == "w1p":
            members[r.name.lower()] = Out(32)
        else:
            raise ValueError(f"{r.name}: unknown kind {r.kind!r}")
    return members


class RegisterBank(wiring.Component):
    """Registers of ``registers`` on a Wishbone B4 classic slave port.

    An access is acknowledged one cycle after ``cyc & stb`` (``ack`` is registered; the next access
    may start in the cycle after the ``ack``), so a master may insert any number of wait states.
    Writes honour ``sel``. Every access is answered: an unmapped address reads 0 and is counted in
    ``unmapped``; a write to a ``ro`` or ``pop`` register is ignored and counted in ``ro_writes``; a
    read of an empty ``pop`` register gives 0 and is counted in ``empty_reads``.

    Parameters
    ----------
    registers : list of :class:`heliovision.hdl.regs.Register`
    addr_bits : int
        Word-address bits of the bus (byte offsets up to ``4 << addr_bits``).

    Attributes
    ----------
    bus : In(wishbone_bus(addr_bits))
    <name> : per register, lower-case: ``rw`` and ``w1p`` Out(32), ``ro`` In(32), ``w1c`` Out(32)
        with ``<name>_set`` In(32) (bits to set), ``pop`` In(32) data with ``<name>_valid`` In(1)
        and the ``<name>_pop`` Out(1) strobe.
    <table>_index, <table> : Out(range(n)), In(32)
        Per table of ``n`` registers (``Register.table``): the index of the one the bus addresses
        (its offset minus the first's, over 4) and, in the same cycle, its value (an asynchronous
        read of the core's memory). One term of the read multiplexer for the whole table.
    clear : In(1)
        Restart the bus counters.
    unmapped, ro_writes, empty_reads : Out(32)
    """

    def __init__(self, registers=REGISTERS, addr_bits=8):
        if max(r.offset for r in registers) >> 2 >= 1 << addr_bits:
            raise ValueError(f"the register map does not fit {addr_bits} word-address bits")
        self.registers, self.addr_bits = list(registers), addr_bits
        super().__init__(_ports(self.registers, addr_bits))

    def elaborate(self, platform):
        m = Module()
        bus = self.bus
        access = bus.cyc & bus.stb & ~bus.ack
        write = access & bus.we
        wmask = Signal(32)
        m.d.comb += wmask.eq(bus.sel[0].replicate(8) | (bus.sel[1].replicate(8) << 8)
                             | (bus.sel[2].replicate(8) << 16) | (bus.sel[3].replicate(8) << 24))
        m.d.sync += bus.ack.eq(access)
        hit = Signal()
        read_data = Signal(32)
        counters = {"unmapped": self.unmapped, "ro_writes": self.ro_writes, "empty_reads": self.empty_reads}
        bump = {name: Signal(name=f"bump_{name}") for name in counters}
        # One-hot decode and an OR of the selected values: no priority chain or case statement.
        terms, hits = [], []
        for name, regs in tables(self.registers).items():
            base, index = regs[0].offset >> 2, getattr(self, f"{name}_index")
            sel = Signal(name=f"sel_{name}")
            m.d.comb += [sel.eq((bus.adr >> len(index) == base >> len(index)) & (bus.adr[:len(index)] < len(regs))),
                         index.eq(bus.adr[:len(index)])]
            with m.If(write & sel):
                m.d.comb += bump["ro_writes"].eq(1)
            hits.append(sel)
            terms.append(sel.replicate(32) & getattr(self, name))
        for r in self.registers:
            if r.table:
                continue
            sel = Signal(name=f"sel_{r.name.lower()}")
            m.d.comb += sel.eq(bus.adr == r.offset >> 2)
            hits.append(sel)
            terms.append(sel.replicate(32) & self._register(m, r, sel, access, write, wmask, bump))
        m.d.comb += [hit.eq(_tree(hits)), read_data.eq(_tree(terms))]
        with m.If(access):
            m.d.sync += bus.dat_r.eq(read_data)
            with m.If(~hit):
                m.d.comb += bump["unmapped"].eq(1)
        for r in self.registers:
            if r.kind == "w1c":            # a new cause in the same cycle as its clear is kept
                value, cleared = getattr(self, r.name.lower()), Signal(32, name=f"{r.name.lower()}_cleared")
                m.d.comb += cleared.eq(Mux(write & (bus.adr == r.offset >> 2), bus.dat_w & wmask, 0))
                m.d.sync += value.eq(((value & ~cleared) | getattr(self, f"{r.name.lower()}_set")) & r.mask)
        for name, count in counters.items():
            with m.If(self.clear):
                m.d.sync += count.eq(0)
            with m.Elif(bump[name]):
                m.d.sync += count.eq(count + 1)
        return m

    def _register(self, m, r, sel, access, write, wmask, bump):
        """The logic of one register; returns the value it reads as."""
        port = getattr(self, r.name.lower())
        write, access = write & sel, access & sel
        if r.kind == "rw":
            # A byte enable per lane, not a multiplexer per bit: each byte's flip-flops load the bus's
            # byte when it is selected (their clock enable), and bits outside the mask stay 0.
            for lane in range(4):
                with m.If(write & self.bus.sel[lane]):
                    m.d.sync += port.word_select(lane, 8).eq(self.bus.dat_w.word_select(lane, 8)
                                                             & ((r.mask >> (8 * lane)) & 0xFF))
            return port
        if r.kind in ("ro", "w1c"):
            if r.kind == "ro":
                with m.If(write):
                    m.d.comb += bump["ro_writes"].eq(1)
            return port
        if r.kind == "pop":
            valid = getattr(self, f"{r.name.lower()}_valid")
            with m.If(write):
                m.d.comb += bump["ro_writes"].eq(1)
            with m.Elif(access & valid):
                m.d.comb += getattr(self, f"{r.name.lower()}_pop").eq(1)
            with m.Elif(access):
                m.d.comb += bump["empty_reads"].eq(1)
            return valid.replicate(32) & port
        m.d.sync += port.eq(0)                          # w1p: a pulse of the written bits
        with m.If(write):
            m.d.sync += port.eq(self.bus.dat_w & wmask & r.mask)
        return 0


def _tree(values):
    """OR of ``values`` as a balanced tree."""
    values = list(values)
    while len(values) > 1:
        values = [values[k] | values[k + 1] if k + 1 < len(values) else values[k] for k in range(0, len(values), 2)]
    return values[0]
