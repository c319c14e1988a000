"""The sensor's image tap: one internal image, chosen by a register, on a stream port. Spec: ``docs/sensor.md``.

The images it chooses from are observed, not consumed: each is the transfer of a stream inside the
sensor (``valid & ready`` and the payload), so the tap can never stall a core. A board routes the
tap to a second memory (the paper's SDRAM); pixels it is not ready for are dropped and counted.
"""

from amaranth import Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.fifo import SyncFIFOBuffered
from amaranth.lib.wiring import In, Out

from heliovision.hdl.pixel import PixelLayout, pixel_stream
from heliovision.hdl.regs import TAP_SOURCES as SOURCES

#: Pixel bits of the tap port: the widest source (HSV, 3 × 8).
TAP_BITS = 24


class Observed(data.StructLayout):
    """One observed transfer: ``valid`` for the clock it happens and the pixel it carried."""

    def __init__(self):
        super().__init__({"valid": 1, "pixel": PixelLayout(TAP_BITS)})


class ImageTap(wiring.Component):
    """Forward whole frames of the selected source to ``o``, through a FIFO.

    A change of ``select`` takes effect at the next ``sof`` of the newly selected image after the
    current image's frame is complete (``height`` lines), so ``o`` carries whole frames only. A
    pixel that finds the FIFO full is dropped, and so is the rest of its frame; ``lost`` counts
    every dropped pixel. A frame that ends early (the next ``sof`` comes first) ends there.

    Parameters
    ----------
    height : int
        Lines per frame.
    depth : int
        FIFO entries.

    Attributes
    ----------
    sources : In(array of :class:`Observed`), one per :data:`SOURCES` entry
    select : In(3)
        0: off; k: ``SOURCES[k - 1]``.
    o : Out(pixel_stream(TAP_BITS))
    lost : Out(32)
    clear : In(1)
        Restarts ``lost``: 0 in the next cycle (an event in ``clear``'s cycle is not counted).
    """

    def __init__(self, height, depth=512):
        self.height, self.depth = height, depth
        super().__init__({"sources": In(data.ArrayLayout(Observed(), len(SOURCES))), "select": In(3),
                          "o": Out(pixel_stream(TAP_BITS)), "lost": Out(32),
                          "clear": In(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.fifo = fifo = SyncFIFOBuffered(width=PixelLayout(TAP_BITS).size, depth=self.depth)
        active = Signal(3)                      # the source whose frame is being forwarded (0: none)
        lines = Signal(range(self.height + 1))
        in_frame, dropping = Signal(), Signal()
        select = Mux(self.select <= len(SOURCES), self.select, 0)         # unknown codes are off
        current = Mux(in_frame, active, select)
        # The transfers are registered on entry: each source's valid and ready come from far across
        # the sensor, and with this choice and the line count behind them were its slowest path.
        sources = Signal.like(self.sources, name="observed")
        m.d.sync += sources.eq(self.sources)
        chosen = Signal(Observed())
        with m.Switch(current):
            for k in range(len(SOURCES)):
                with m.Case(k + 1):
                    m.d.comb += chosen.eq(sources[k])
            with m.Default():                           # off
                m.d.comb += chosen.eq(0)
        starts = chosen.valid & chosen.pixel.sof
        beat = chosen.valid & (in_frame | starts)
        with m.If(starts):
            m.d.sync += [active.eq(current), in_frame.eq(1), lines.eq(0)]
        keep = beat & ~(dropping & ~starts)
        m.d.comb += [fifo.w_data.eq(chosen.pixel), fifo.w_en.eq(keep & fifo.w_rdy)]
        with m.If(beat & ~fifo.w_rdy | beat & dropping & ~starts):
            m.d.sync += self.lost.eq(self.lost + 1)
        with m.If(keep & ~fifo.w_rdy):
            m.d.sync += dropping.eq(1)
        with m.Elif(starts):
            m.d.sync += dropping.eq(0)
        with m.If(beat & chosen.pixel.eol):
            m.d.sync += lines.eq(Mux(starts, 1, lines + 1))
            with m.If(Mux(starts, 1, lines + 1) == self.height):
                m.d.sync += in_frame.eq(0)
        m.d.comb += [self.o.valid.eq(fifo.r_rdy), self.o.payload.eq(fifo.r_data), fifo.r_en.eq(self.o.ready)]
        with m.If(self.clear):                       # last: it wins over the count above
            m.d.sync += self.lost.eq(0)
        return m
