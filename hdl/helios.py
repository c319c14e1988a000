"""The sensor on an XC4VFX60 board like Helios: an Amaranth platform, the board's top level, and the
ISE build tree (``make ise``). Spec: ``docs/implementation.md`` ("Board").

The board's pin locations come from a file the user edits (``constraints/helios_pins.toml``): the
Helios pin-out is not public, so pins left empty there are written into the UCF as comments marked
``UNPLACED``. The clock periods, I/O standards and bus widths are the design's.
"""

import pathlib

import tomllib
from amaranth import ClockDomain, ClockSignal, Elaboratable, Instance, Module, ResetSignal
from amaranth.build import Attrs, Clock, Pins, PinsN, Resource, Subsignal
from amaranth.lib import io
from amaranth.lib.cdc import ResetSynchronizer
from amaranth.lib.wiring import connect
from amaranth.vendor import XilinxPlatform

from heliovision.hdl.model.matcher import GROUPS
from heliovision.hdl.sensor import VIRTEX4, VisionSensor
from heliovision.hdl.sram import ADDR_BITS
from heliovision.hdl.zbt import PINS, ZBTBus

#: Bits of every pin group of the pin file: section → name → width.
PIN_GROUPS = {
    "clock": {"clk": 1},
    "camera": {"pclk": 1, "frame_valid": 1, "line_valid": 1, "r": 8, "g": 8, "b": 8},
    "sram": {"a": ADDR_BITS, "dq": 32, "ce_n": 1, "we_n": 1, "bw_n": 4, "ld_n": 1, "oe_n": 1},
    "uart": {"tx": 1, "rx": 1},
}
UNPLACED = "UNPLACED"

#: The processor subsystem the user's EDK project provides (a PowerPC 405 with a bridge from its bus
#: to the sensor's Wishbone slave, and the UART to the autopilot): a black box in this design.
PROCESSOR = "processor_subsystem"
_PROCESSOR_STUB = f"""// The processor side of the sensor, provided by the user's EDK project (docs/implementation.md).
(* box_type = "user_black_box" *)
module {PROCESSOR} (
    input  wire        clk, rst, irq, wb_ack, uart_rx,
    input  wire [31:0] wb_dat_r,
    output wire        wb_cyc, wb_stb, wb_we, uart_tx,
    output wire [7:0]  wb_adr,
    output wire [3:0]  wb_sel,
    output wire [31:0] wb_dat_w
);
endmodule
"""


def read_pins(path):
    """The pin file as ``{section: {name: [location per bit]}}`` plus its standards and periods.

    Raises ``ValueError`` naming the entry for a missing section or name, or a wrong number of bits.
    """
    path = pathlib.Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"cannot read the pin file {path}: {exc}") from None
    pins = {}
    for section, names in PIN_GROUPS.items():
        entry = data.get(section)
        if not isinstance(entry, dict):
            raise ValueError(f"{path}: no [{section}] section")
        pins[section] = {"iostandard": str(entry.get("iostandard", "LVCMOS33"))}
        if "period_ns" in entry:
            pins[section]["period_ns"] = float(entry["period_ns"])
        for name, width in names.items():
            value = entry.get(name)
            locs = [value] if isinstance(value, str) else value
            if not isinstance(locs, list) or len(locs) != width or not all(isinstance(v, str) for v in locs):
                wanted = "a string" if width == 1 else f"{width} strings"
                raise ValueError(f"{path}: [{section}] {name} must be {wanted}")
            pins[section][name] = [v.strip() for v in locs]
    return pins


def _pins(locations, tag, invert=False, dir="io"):
    names = [loc or f"{UNPLACED}_{tag}_{k}" for k, loc in enumerate(locations)]
    return (PinsN if invert else Pins)(" ".join(names), dir=dir)


def resources(pins):
    """The platform resources of a pin file (:func:`read_pins`)."""
    clk, cam, sram, uart = (pins[s] for s in ("clock", "camera", "sram", "uart"))

    def std(section):
        return Attrs(IOSTANDARD=section["iostandard"])

    cam_subs = [Subsignal("pclk", _pins(cam["pclk"], "pclk", dir="i"), Clock(1e9 / cam["period_ns"]))]
    cam_subs += [Subsignal(n, _pins(cam[n], n, dir="i")) for n in ("frame_valid", "line_valid")]
    cam_subs.append(Subsignal("rgb", _pins(cam["r"] + cam["g"] + cam["b"], "rgb", dir="i")))
    sram_subs = [Subsignal(n.removesuffix("_n"), _pins(sram[n], n, invert=n.endswith("_n"),
                                                          dir="io" if n == "dq" else "o"))
                 for n in PIN_GROUPS["sram"]]
    return [
        Resource("clk100", 0, _pins(clk["clk"], "clk", dir="i"), Clock(1e9 / clk["period_ns"]), std(clk)),
        Resource("camera", 0, *cam_subs, std(cam)),
        Resource("sram", 0, *sram_subs, std(sram)),
        Resource("uart", 0, Subsignal("tx", _pins(uart["tx"], "tx", dir="o")),
                 Subsignal("rx", _pins(uart["rx"], "rx", dir="i")), std(uart)),
    ]


class HeliosPlatform(XilinxPlatform):
    """An XC4VFX60 (FF1152, speed 10) board like Helios, its pins from a pin file.

    ISE packs the pins' flip-flops into the I/O blocks (``map -pr b``); the two clocks get their periods
    from the pin file and the crossings between them are bounded to a period (``DATAPATHONLY``), as in
    ``constraints/heliovision.ucf``. Pins without a location are written as comments marked ``UNPLACED``.
    """

    device, package, speed = "xc4vfx60", "ff1152", "10"
    default_clk = "clk100"
    resources, connectors = [], []

    def __init__(self, pins):
        super().__init__(toolchain="ISE")
        self.add_resources(resources(pins))
        self.unplaced = sorted(f"{s}.{n}" for s, group in PIN_GROUPS.items() for n in group
                               if not all(pins[s][n]))

    @property
    def file_templates(self):
        templates = dict(super().file_templates)
        ucf = templates["{{name}}.ucf"]
        # An unplaced pin keeps its I/O standard; its LOC is a comment for the user to fill.
        templates["{{name}}.ucf"] = ucf.replace(
            'NET "{{port_name}}" LOC={{pin_name}};',
            '{% if pin_name.startswith("' + UNPLACED + '") %}# UNPLACED: NET "{{port_name}}" LOC=?;  '
            '(fill its location in the pin file)\n{% else %}NET "{{port_name}}" LOC={{pin_name}};{% endif %}')
        return templates


_CROSSINGS = """# The camera ingress's AsyncFIFO and counter synchronisers are the only paths between the clocks:
# bounded to one period without clock skew, neither timed as synchronous nor ignored.
TIMESPEC "TS_cam_to_clk" = FROM "PRD{cam}" TO "PRD{clk}" {clk_ns} ns DATAPATHONLY;
TIMESPEC "TS_clk_to_cam" = FROM "PRD{clk}" TO "PRD{cam}" {cam_ns} ns DATAPATHONLY;
"""


class HeliosTop(Elaboratable):
    """The board's top level: camera pins → :class:`VisionSensor` → :class:`ZBTBus` on the SRAM pins,
    the sensor's Wishbone slave and interrupt to the :data:`PROCESSOR` black box, which has the UART.

    Every camera input is registered in its I/O block on the pixel clock. The image tap has no second
    memory on this board: its port is never ready, so a selected tap only counts ``TAP_LOST``. The
    processor must write the SRAM latency ``ZBTBus.LATENCY`` (4) into ``CONTROL`` before enabling the
    sensor (the reset value, 3, is that of the bare part).
    """

    def __init__(self, width=640, height=480, groups=GROUPS, lanes=4, squares=VIRTEX4["squares"]):
        self.sensor = VisionSensor(width, height, groups, lanes, squares=squares)

    def elaborate(self, platform):
        m = Module()
        m.submodules.sensor = sensor = self.sensor
        cam = platform.request("camera", 0, dir="-")
        m.submodules.pclk = pclk = io.Buffer("i", cam.pclk)
        m.domains.cam = ClockDomain("cam")
        m.d.comb += ClockSignal("cam").eq(pclk.i)
        m.submodules.cam_reset = ResetSynchronizer(ResetSignal("sync", allow_reset_less=True), domain="cam")
        for name, target in (("frame_valid", sensor.frame_valid), ("line_valid", sensor.line_valid),
                             ("rgb", sensor.rgb)):
            m.submodules[f"cam_{name}"] = pin = io.FFBuffer("i", getattr(cam, name), i_domain="cam")
            m.d.comb += target.eq(pin.i)
        sram = platform.request("sram", 0, dir="-")
        m.submodules.zbt = zbt = ZBTBus({n: getattr(sram, n) for n in PINS}, sensor.addr_bits)
        connect(m, sensor.sram, zbt.bus)
        m.d.comb += sensor.tap.ready.eq(0)
        uart = platform.request("uart", 0, dir="-")
        m.submodules.uart_tx, m.submodules.uart_rx = tx, rx = io.Buffer("o", uart.tx), io.Buffer("i", uart.rx)
        wb = sensor.wb
        m.submodules.processor = Instance(
            PROCESSOR, i_clk=ClockSignal(), i_rst=ResetSignal(allow_reset_less=True), i_irq=sensor.irq, i_wb_ack=wb.ack,
            i_wb_dat_r=wb.dat_r, o_wb_cyc=wb.cyc, o_wb_stb=wb.stb, o_wb_we=wb.we, o_wb_adr=wb.adr,
            o_wb_sel=wb.sel, o_wb_dat_w=wb.dat_w, o_uart_tx=tx.o, i_uart_rx=rx.i)
        return m


def write_ise_tree(pins_file, out, name="heliovision", **sensor):
    """Write the complete ISE build tree of :class:`HeliosTop` into ``out`` without running ISE.

    ``sensor`` are :class:`HeliosTop`'s parameters. Returns ``(files written, unplaced pins)``.
    """
    pins = read_pins(pins_file)
    platform = HeliosPlatform(pins)
    platform.add_file(f"{PROCESSOR}.v", _PROCESSOR_STUB)
    clk, cam = "clk100_0__io", "camera_0__pclk__io"
    plan = platform.build(HeliosTop(**sensor), name=name, do_build=False,
                          map_opts=["-pr", "b"],
                          add_constraints=_CROSSINGS.format(cam=cam, clk=clk, clk_ns=pins["clock"]["period_ns"],
                                                            cam_ns=pins["camera"]["period_ns"]))
    out = pathlib.Path(out)
    plan.extract(out)
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()), platform.unplaced
