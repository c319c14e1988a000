"""RGB → grayscale conversion, 1 pixel per clock. Spec: ``docs/rgb2gray.md``."""

from amaranth import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.model.rgb2gray import WEIGHTS
from heliovision.hdl.pipeline import Pipeline
from heliovision.hdl.pixel import RGBLayout, pixel_stream
from heliovision.hdl.shift_add import times


class RGBToGray(wiring.Component):
    """BT.601 luma in 8-bit fixed point: ``Y = (77 R + 150 G + 29 B + 128) >> 8``.

    Two pipeline stages; the weights are constants, so each product is a sum of shifted copies of its
    input in logic, not a multiplier: a multiplier is a fixed site, and routing to one far away was
    the sensor's slowest path on the ECP5. The whole pipeline stalls when ``o`` is not ready, so ``i.ready`` follows
    ``o.ready`` combinationally. Markers pass through unchanged; geometry is not checked here.

    Attributes
    ----------
    i : In(pixel_stream(RGBLayout()))
    o : Out(pixel_stream(8))
    """

    def __init__(self):
        super().__init__({"i": In(pixel_stream(RGBLayout())), "o": Out(pixel_stream(8))})

    def elaborate(self, platform):
        m = Module()
        wr, wg, wb = WEIGHTS
        p = Pipeline(m, self.i, self.o)
        px = self.i.payload
        s1 = p.stage(r=times(px.data.r, wr), g=times(px.data.g, wg), b=times(px.data.b, wb),
                     sof=px.sof, eol=px.eol)
        p.output(data=(s1.r + s1.g + s1.b + 128) >> 8, sof=s1.sof, eol=s1.eol)
        return m

