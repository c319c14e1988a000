"""A processor model for the sensor's Wishbone bus (classic B4 single accesses), shared by its benches.

cocotbext-wishbone was evaluated first: its master's idle values are written as immediate writes,
which make no event in Icarus, so a slave that never sees ``cyc`` leave Z holds ``ack`` at X and
every access times out there (it works under Verilator). This master is a few lines of the same
protocol, with random idle cycles before each access and a timeout on ``ack``.
"""

import numpy as np
from cocotb.triggers import Lock, RisingEdge

from heliovision.hdl import regs

ACK_TIMEOUT = 64


class Processor:
    """The firmware's side of the bus: register accesses by name (``hdl/regs.py``) or word address.

    Parameters
    ----------
    dut : cocotb handle with a Wishbone port ``<name>__cyc`` … and ``clk``
    seed : int
        Seed of the 0–3 idle cycles before each access.
    name : str
        Prefix of the bus port.
    """

    def __init__(self, dut, seed, name="wb"):
        self.clk = dut.clk
        self.rng = np.random.default_rng(seed)
        self.pins = {s: getattr(dut, f"{name}__{s}") for s in ("cyc", "stb", "we", "adr", "sel", "dat_w",
                                                               "dat_r", "ack")}
        for s in ("cyc", "stb", "we", "adr", "sel", "dat_w"):
            self.pins[s].value = 0
        self.lock = Lock()                  # one access at a time, from however many coroutines

    async def access(self, adr, data=None, sel=0xF):
        """One classic cycle: a write of ``data`` (with byte selects ``sel``) or a read; returns the
        read data (0 for a write). Raises ``AssertionError`` when no ``ack`` comes."""
        async with self.lock:
            return await self._access(adr, data, sel)

    async def _access(self, adr, data, sel):
        p = self.pins
        for _ in range(int(self.rng.integers(0, 4))):
            await RisingEdge(self.clk)
        p["cyc"].value, p["stb"].value, p["adr"].value, p["sel"].value = 1, 1, adr, sel
        p["we"].value, p["dat_w"].value = int(data is not None), data or 0
        for _ in range(ACK_TIMEOUT):
            await RisingEdge(self.clk)
            if p["ack"].value == 1:                 # the value of the cycle before this edge
                break
        else:
            raise AssertionError(f"no ack from the slave for address 0x{adr:x} in {ACK_TIMEOUT} cycles")
        value = int(p["dat_r"].value)
        p["cyc"].value = p["stb"].value = p["we"].value = 0
        return value if data is None else 0

    async def _ops(self, ops):
        return [await self.access(a, d) for a, d in ops]

    async def write(self, name, value):
        await self.access(regs.BY_NAME[name].offset >> 2, value)

    async def read(self, name, count=1):
        return [await self.access(regs.BY_NAME[name].offset >> 2) for _ in range(count)]

    async def read1(self, name):
        return (await self.read(name))[0]
