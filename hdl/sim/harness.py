"""The SRAM controller wired to the SRAM model, as one top level for simulation (``docs/sram.md``)."""

from amaranth import ClockSignal, Instance, Module, Signal
from amaranth.hdl import IOPort
from amaranth.lib import io, wiring
from amaranth.lib.wiring import In, Out, connect

from heliovision.hdl.sram import ADDR_BITS, MAX_LATENCY, SRAMController, client_port
from heliovision.hdl.zbt import PINS, ZBTBus


class SRAMSystem(wiring.Component):
    """:class:`heliovision.hdl.sram.SRAMController` with ``zbt_sram`` (``hdl/sim/zbt_sram.v``) on its bus.

    The model's latency follows the controller's ``latency`` input, as on a board where the
    controller is configured for the fitted part. Ports and counters are the controller's.
    """

    def __init__(self, addr_bits=ADDR_BITS):
        self.addr_bits = addr_bits
        members = {"a": In(client_port(addr_bits)), "b": In(client_port(addr_bits)),
                   "latency": In(3), "config_error": Out(1)}
        for port in "ab":
            members.update({f"{port}_reads": Out(32), f"{port}_writes": Out(32), f"{port}_stalls": Out(32)})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        ctrl = self._controller(m)
        m.submodules.sram = Instance(
            "zbt_sram", p_ADDR_BITS=self.addr_bits, p_MAX_LATENCY=MAX_LATENCY,
            i_clk=ClockSignal(),
            i_latency=self.latency, i_req=ctrl.bus.req, i_we=ctrl.bus.we, i_addr=ctrl.bus.addr,
            i_be=ctrl.bus.be, i_wdata=ctrl.bus.wdata, o_rdata=ctrl.bus.rdata,
        )
        return m

    def _controller(self, m):
        """The controller in ``m``, its client ports, latency and counters on this component's."""
        m.submodules.ctrl = ctrl = SRAMController(self.addr_bits)
        connect(m, wiring.flipped(self.a), ctrl.a)
        connect(m, wiring.flipped(self.b), ctrl.b)
        m.d.comb += [ctrl.latency.eq(self.latency), self.config_error.eq(ctrl.config_error)]
        for name in ("a_reads", "a_writes", "a_stalls", "b_reads", "b_writes", "b_stalls"):
            m.d.comb += getattr(self, name).eq(getattr(ctrl, name))
        return ctrl


class SRAMBoardSystem(SRAMSystem):
    """:class:`heliovision.hdl.sram.SRAMController` on a board: its bus through
    :class:`heliovision.hdl.zbt.ZBTBus` to the ``sram_*`` pins, which ``hdl/sim/board.py`` joins to the
    part's model (``hdl/sim/zbt_device.v``, one shared data bus). Ports are :class:`SRAMSystem`'s; the
    controller's ``latency`` must be ``ZBTBus.LATENCY``.
    """

    wrapper = ZBTBus

    def elaborate(self, platform):
        m = Module()
        ctrl = self._controller(m)
        pins = {}
        for name, width in PINS.items():
            low = name not in ("a", "dq")                 # active-low controls
            port = IOPort(width or self.addr_bits, name=f"sram_{name}{'_n' if low else ''}")
            pins[name] = io.SingleEndedPort(port, invert=low)
        m.submodules.zbt = zbt = self.wrapper(pins, self.addr_bits)
        connect(m, ctrl.bus, zbt.bus)
        return m


class FrameStoreSystem(wiring.Component):
    """:class:`heliovision.hdl.frame_store.FrameStore` writing through port ``a`` of an :class:`SRAMSystem`.

    Port ``b`` is left to the testbench (or the matcher) for reading the stored frames back.
    """

    def __init__(self, width, height, slots=8, addr_bits=ADDR_BITS):
        from heliovision.hdl.frame_store import FrameStore

        self.store = FrameStore(width, height, slots, addr_bits)
        self.addr_bits = addr_bits
        members = {"b": In(client_port(addr_bits)), "latency": In(3)}
        members.update({name: port for name, port in self.store.signature.members.items() if name != "mem"})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        m.submodules.store = store = self.store
        m.submodules.sram = sram = SRAMSystem(self.addr_bits)
        connect(m, store.mem, sram.a.req)
        m.d.comb += sram.a.resp.ready.eq(1)          # the store only writes
        connect(m, wiring.flipped(self.b), sram.b)
        connect(m, wiring.flipped(self.i), store.i)
        connect(m, store.pair, wiring.flipped(self.pair))
        m.d.comb += [sram.latency.eq(self.latency), store.pair_done.eq(self.pair_done)]
        for name in ("stored", "skipped", "frame", "frames", "frame_errors", "dropped", "error"):
            m.d.comb += getattr(self, name).eq(getattr(store, name))
        return m


class MatcherSystem(wiring.Component):
    """The correlator as in the sensor: frames into a :class:`heliovision.hdl.frame_store.FrameStore` (port ``a``),
    the :class:`heliovision.hdl.matcher.Matcher` reading them back (port ``b``), and its features from outside.

    Ports are the frame store's pixel input ``i``, the matcher's ``features`` and ``matches``, and
    the SRAM ``latency``; ``addr_bits`` defaults to the smallest SRAM that holds the 8 slots; status
    signals of both are brought out (the store's prefixed ``store_``).
    """

    def __init__(self, width, height, groups=1, lanes=4, buffer_depth=8192, addr_bits=None, squares="table",
                 products="fabric"):
        from heliovision.hdl.frame_store import FrameStore
        from heliovision.hdl.matcher import Matcher
        from heliovision.hdl.model.frame_store import slot_geometry

        if addr_bits is None:        # just big enough for the 8 slots: a smaller model simulates faster
            addr_bits = slot_geometry(width, height, 8, ADDR_BITS)[1] + 3
        self.store = FrameStore(width, height, 8, addr_bits)
        self.matcher = Matcher(width, height, groups, lanes, buffer_depth, addr_bits, squares, products)
        self.addr_bits = addr_bits
        members = {"i": self.store.signature.members["i"], "latency": In(3)}
        members.update({f"store_{n}": Out(32) for n in ("stored", "skipped", "frame_errors")})
        members.update({name: port for name, port in self.matcher.signature.members.items()
                        if name not in ("pair", "pair_done", "mem")})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        m.submodules.store = store = self.store
        m.submodules.matcher = matcher = self.matcher
        m.submodules.sram = sram = SRAMSystem(self.addr_bits)
        connect(m, store.mem, sram.a.req)
        m.d.comb += sram.a.resp.ready.eq(1)          # the store only writes
        connect(m, matcher.mem, sram.b)
        connect(m, store.pair, matcher.pair)
        m.d.comb += store.pair_done.eq(matcher.pair_done)
        connect(m, wiring.flipped(self.i), store.i)
        connect(m, wiring.flipped(self.features), matcher.features)
        connect(m, matcher.matches, wiring.flipped(self.matches))
        m.d.comb += sram.latency.eq(self.latency)
        for name in ("search_dx", "search_dy", "search_p", "search_q"):
            m.d.comb += getattr(matcher, name).eq(getattr(self, name))
        for name in ("stored", "skipped", "frame_errors"):
            m.d.comb += getattr(self, f"store_{name}").eq(getattr(store, name))
        for name in ("done", "template_frame", "frame_matches", "matched", "skipped", "stale", "overflow"):
            m.d.comb += getattr(self, name).eq(getattr(matcher, name))
        return m


class SensorSystem(wiring.Component):
    """:class:`heliovision.hdl.sensor.VisionSensor` with ``zbt_sram`` on its SRAM pins.

    The SRAM model's latency is the constant ``sram_latency``: the processor must leave
    ``CONTROL.SRAM_LATENCY`` at that value (its reset value is 3). Ports are the sensor's but ``sram``.
    """

    def __init__(self, width, height, groups=1, lanes=4, camera=True, sram_latency=3, addr_bits=None,
                 match_fifo=4096, streak_fifo=2048, tap_fifo=512):
        from heliovision.hdl.model.frame_store import slot_geometry
        from heliovision.hdl.sensor import VisionSensor

        if addr_bits is None:        # just big enough for the 8 slots: a smaller model simulates faster
            addr_bits = slot_geometry(width, height, 8, ADDR_BITS)[1] + 3
        self.sensor = VisionSensor(width, height, groups, lanes, camera, addr_bits, match_fifo, streak_fifo, tap_fifo)
        self.addr_bits, self.sram_latency = addr_bits, sram_latency
        super().__init__({name: port for name, port in self.sensor.signature.members.items() if name != "sram"})

    def elaborate(self, platform):
        m = Module()
        m.submodules.sensor = sensor = self.sensor
        for name, member in self.signature.members.items():
            if member.is_port:
                ours, theirs = getattr(self, name), getattr(sensor, name)
                m.d.comb += (theirs.eq(ours) if member.flow == wiring.In else ours.eq(theirs))
            else:
                connect(m, wiring.flipped(getattr(self, name)), getattr(sensor, name))
        bus = sensor.sram
        m.submodules.sram = Instance(
            "zbt_sram", p_ADDR_BITS=self.addr_bits, p_MAX_LATENCY=MAX_LATENCY,
            i_clk=ClockSignal(), i_latency=self.sram_latency, i_req=bus.req, i_we=bus.we, i_addr=bus.addr,
            i_be=bus.be, i_wdata=bus.wdata, o_rdata=bus.rdata,
        )
        return m


class SensorRun(wiring.Component):
    """A :class:`SensorSystem` fed by a pixel stream and served by a
    :class:`heliovision.hdl.sim.processor.BusProcessor`: the whole sensor as free-running simulations
    see it (``heliovision.hdl.sim.capture.sensor``).

    Pixels wait until the processor has made its configuration writes, and each frame's first pixel
    until ``frame_cycles`` have passed since the previous one's, as a camera's frame rate paces them
    (0: frames as fast as the sensor takes them). Ports: ``i`` (RGB pixels), ``frame_cycles``,
    ``config`` (the writes), ``reads`` (every word the processor read), ``tap`` (the image tap) and
    the processor's ``served_*`` and ``skipped_pairs`` counts, and ``frame_in``, high in the cycle
    a frame's first pixel enters the sensor.
    """

    COUNTS = ("served_matches", "served_streaks", "served_errors", "skipped_pairs")

    def __init__(self, width, height, groups=1, lanes=4, sram_latency=3, addr_bits=None,
                 match_fifo=4096, streak_fifo=2048, tap_fifo=512):
        from heliovision.hdl.sim.processor import BusProcessor

        self.system = SensorSystem(width, height, groups, lanes, False, sram_latency, addr_bits, match_fifo,
                                   streak_fifo, tap_fifo)
        self.cpu = BusProcessor()
        cpu = self.cpu.signature.members
        super().__init__({"i": self.system.signature.members["i"], "frame_cycles": In(32), "config": cpu["config"],
                          "reads": cpu["reads"], "tap": self.system.signature.members["tap"],
                          **{n: cpu[n] for n in self.COUNTS}, "frame_in": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.system = system = self.system
        m.submodules.cpu = cpu = self.cpu
        connect(m, cpu.bus, system.wb)
        connect(m, wiring.flipped(self.config), cpu.config)
        connect(m, cpu.reads, wiring.flipped(self.reads))
        connect(m, system.tap, wiring.flipped(self.tap))
        since, started = Signal(32), Signal()          # cycles since the last frame started
        go = Signal()
        m.d.comb += go.eq(cpu.configured & ~(self.i.payload.sof & started & (since < self.frame_cycles)))
        m.d.sync += since.eq(since + (since != 0xFFFF_FFFF))
        # frame_in as an expression, not a comb statement under the If: Icarus would leave it X until the first frame.
        m.d.comb += self.frame_in.eq(self.i.valid & self.i.ready & self.i.payload.sof)
        with m.If(self.frame_in):
            m.d.sync += [since.eq(1), started.eq(1)]
        m.d.comb += [cpu.irq.eq(system.irq), system.i.payload.eq(self.i.payload),
                     system.i.valid.eq(self.i.valid & go), self.i.ready.eq(system.i.ready & go)]
        for name in self.COUNTS:
            m.d.comb += getattr(self, name).eq(getattr(cpu, name))
        return m
