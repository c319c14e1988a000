"""The SRAM controller's pins on a board: a pipelined ZBT SRAM with one shared data bus. Spec: ``docs/sram.md``.

:class:`heliovision.hdl.sram.SRAMController` drives separate read and write data and has no output
enable; a real ZBT part (pipelined, "no bus latency" SRAMs of the IDT71V3556 / CY7C1370 kind) has one
bidirectional data bus, active-low controls, and takes write data two clocks after the address. This
wrapper puts every pin in an I/O-block flip-flop (``lib.io.FFBuffer``) and delays the write data and
its output enable so that both reach the bus in the cycle the part samples them.
"""

from amaranth import Module
from amaranth.lib import io, wiring
from amaranth.lib.wiring import In

from heliovision.hdl.pipeline import registered
from heliovision.hdl.sram import ADDR_BITS, sram_bus

#: The pins, by the names :class:`ZBTBus` takes them under, and their widths: ``a`` address, ``dq``
#: data (the only bidirectional one), ``ce`` chip enable, ``we`` write, ``bw`` byte writes, ``ld`` load
#: a new address (ADV/LD low), ``oe`` output enable. The controls are active-low on the part: give their
#: ports ``invert=True`` (``PinsN`` on a platform); this core drives them active-high.
PINS = {"a": None, "dq": 32, "ce": 1, "we": 1, "bw": 4, "ld": 1, "oe": 1}


class ZBTBus(wiring.Component):
    """The controller's SRAM bus (``sram_bus()``) on the pins of a pipelined ZBT SRAM.

    Timing, with the controller's request on its bus after edge g: the pin flip-flops load at g + 1,
    the part takes the address at g + 2, the write data is on ``dq`` from g + 3 (two registers and the
    pin flip-flop) and taken by the part at g + 4, where read data is captured in the input flip-flop;
    the controller takes it at g + 5. So the controller's ``latency`` must be :attr:`LATENCY` (4):
    1 pin register + 2 clocks of the part + 1 input register. ``ce``, ``we`` and ``bw`` go with the
    address (the part samples byte writes with the command); ``ld`` and ``oe`` are held asserted: every
    access loads its own address, and the part drives ``dq`` only in its read-data cycles, so the bus
    changes direction with no idle cycle between any two accesses (the "zero bus turnaround").

    Parameters
    ----------
    pins : mapping
        Name → I/O port (``lib.io`` port-like: ``platform.request(..., dir="-")`` fields, or
        ``io.SingleEndedPort``) for every name of :data:`PINS`.
    addr_bits : int

    Attributes
    ----------
    bus : In(sram_bus(addr_bits))
        Connect to ``SRAMController.bus``.
    """

    LATENCY = 4
    #: Registers between the controller's write data and the pin flip-flop.
    WRITE_DELAY = 2

    def __init__(self, pins, addr_bits=ADDR_BITS):
        missing = set(PINS) - set(pins)
        if missing:
            raise ValueError(f"ZBTBus needs the pins {sorted(missing)}")
        self._pins, self.addr_bits = dict(pins), addr_bits
        super().__init__({"bus": In(sram_bus(addr_bits))})

    def elaborate(self, platform):
        m = Module()
        bus, pins = self.bus, self._pins
        write = bus.req & bus.we
        outputs = {"a": bus.addr, "ce": bus.req, "we": write, "bw": bus.be & write.replicate(4),
                   "ld": 1, "oe": 1}
        for name, value in outputs.items():
            m.submodules[f"{name}_pin"] = pin = io.FFBuffer("o", pins[name])
            m.d.comb += pin.o.eq(value)
        # Write data and its output enable: two cycles behind the command, then the pin flip-flop.
        data, drive = bus.wdata, write
        for k in range(self.WRITE_DELAY):
            data, drive = registered(m, f"wdata_{k}", data), registered(m, f"wdrive_{k}", drive)
        m.submodules.dq_pin = dq = io.FFBuffer("io", pins["dq"])
        m.d.comb += [dq.o.eq(data), dq.oe.eq(drive), bus.rdata.eq(dq.i)]
        return m
