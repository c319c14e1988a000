"""RGB → grayscale conversion, 1 pixel per clock. Spec: ``docs/rgb2gray.md``."""

from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from hdl.model.rgb2gray import WEIGHTS
from hdl.pixel import RGBLayout, pixel_stream


class RGBToGray(wiring.Component):
    """BT.601 luma in 8-bit fixed point: ``Y = (77 R + 150 G + 29 B + 128) >> 8``.

    Two pipeline stages; the whole pipeline stalls when ``o`` is not ready, so ``i.ready`` follows
    ``o.ready`` combinationally. Markers pass through unchanged; geometry is not checked here.

    Attributes
    ----------
    i : In(pixel_stream(RGBLayout()))
    o : Out(pixel_stream(8))
    """

    LATENCY = 2

    def __init__(self):
        super().__init__({"i": In(pixel_stream(RGBLayout())), "o": Out(pixel_stream(8))})

    def elaborate(self, platform):
        m = Module()
        wr, wg, wb = WEIGHTS
        en = Signal()
        m.d.comb += [en.eq(~self.o.valid | self.o.ready), self.i.ready.eq(en)]

        px = self.i.payload
        pr, pg, pb = Signal(16), Signal(16), Signal(15)
        v1, sof1, eol1 = Signal(), Signal(), Signal()
        with m.If(en):
            m.d.sync += [
                pr.eq(px.data.r * wr), pg.eq(px.data.g * wg), pb.eq(px.data.b * wb),
                v1.eq(self.i.valid), sof1.eq(px.sof), eol1.eq(px.eol),
                self.o.payload.data.eq((pr + pg + pb + 128) >> 8),
                self.o.payload.sof.eq(sof1), self.o.payload.eol.eq(eol1),
                self.o.valid.eq(v1),
            ]
        return m
