"""Whole frames from a camera that cannot be trusted: pad what is missing, cut what is extra.

Spec: ``docs/sensor.md`` (camera faults); tests: ``tb/test_reframe.py`` and the sensor's bad-input test.

A frame-aware core completes a frame that ended early only when the next ``sof`` arrives
(``docs/pixel_stream.md``, rule 4), and it then stops taking pixels while it flushes: behind a camera
that cannot wait, the next frame would be lost. The sensor therefore puts this core between the
camera ingress and the cores, so that they only ever see ``width`` × ``height`` frames.
"""

from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.pixel import RGBLayout, check_geometry, pixel_stream


class Reframer(wiring.Component):
    """Pass frames of exactly ``width`` × ``height`` pixels, whatever arrives.

    * a frame starts with a ``sof``; pixels before one are cut;
    * a line's pixels after column ``width − 1`` are cut (its ``eol`` is set at that column);
    * a line that ends early (``eol`` before ``width − 1``) is padded to its width;
    * lines after the ``height``-th are cut until the next ``sof``;
    * a frame that ends early (a ``sof`` before it is complete, or ``ended`` while no pixel of it
      waits) is padded to its height, at once, so that the cores finish it during the blanking.

    Padding pixels are 0. ``padded`` and ``cut`` count pixels.

    Attributes
    ----------
    i : In(pixel_stream(RGBLayout()))
    o : Out(pixel_stream(RGBLayout()))
    ended : In(1)
        The source knows the current frame is over (the camera ingress saw ``frame_valid`` fall
        on a wrong-size frame, or lost pixels and drops the rest of it).
    padded, cut : Out(32)
    clear : In(1)
        Restarts ``padded`` and ``cut``: 0 in the next cycle (an event in ``clear``'s cycle is not counted).
    """

    def __init__(self, width, height):
        check_geometry(width, height)
        self.width, self.height = width, height
        super().__init__({"i": In(pixel_stream(RGBLayout())), "o": Out(pixel_stream(RGBLayout())),
                          "ended": In(1), "padded": Out(32), "cut": Out(32),
                          "clear": In(1)})

    def elaborate(self, platform):
        m = Module()
        W, H = self.width, self.height
        i, o = self.i, self.o
        x, y = Signal(range(W)), Signal(range(H))
        in_frame, skip, pad_line, pad_frame, ended = Signal(), Signal(), Signal(), Signal(), Signal()
        head_sof = i.valid & i.payload.sof
        last_x = x == W - 1
        with m.If(self.ended & in_frame):
            m.d.sync += ended.eq(1)
        with m.If(~in_frame):
            # Waiting for a frame: a sof starts it, anything else is cut.
            m.d.comb += [o.valid.eq(head_sof), o.payload.eq(i.payload), o.payload.eol.eq(W == 1),
                         i.ready.eq(~i.payload.sof | o.ready)]
            with m.If(i.valid & ~i.payload.sof):
                m.d.sync += self.cut.eq(self.cut + 1)
        with m.Elif(pad_line | pad_frame):
            m.d.comb += [o.valid.eq(1), o.payload.eol.eq(last_x)]
        with m.Elif(skip):
            m.d.comb += i.ready.eq(~i.payload.sof)
            with m.If(i.valid & ~i.payload.sof):
                m.d.sync += self.cut.eq(self.cut + 1)
                with m.If(i.payload.eol):
                    m.d.sync += skip.eq(0)
            with m.If(head_sof | (ended & ~i.valid)):
                m.d.sync += [skip.eq(0), pad_frame.eq(1)]
        with m.Else():
            m.d.comb += [o.valid.eq(i.valid & ~i.payload.sof), o.payload.data.eq(i.payload.data),
                         o.payload.eol.eq(last_x), i.ready.eq(o.ready & ~i.payload.sof)]
            with m.If(head_sof | (ended & ~i.valid)):          # the frame was cut short
                m.d.sync += pad_frame.eq(1)
            with m.If(o.valid & o.ready):
                with m.If(i.payload.eol & ~last_x):
                    m.d.sync += pad_line.eq(1)
                with m.If(~i.payload.eol & last_x):
                    m.d.sync += skip.eq(1)
        self._advance(m, x, y, in_frame, pad_line, pad_frame, ended, skip)
        with m.If(self.clear):                       # last: it wins over the counts above
            m.d.sync += [self.padded.eq(0), self.cut.eq(0)]
        return m

    def _advance(self, m, x, y, in_frame, pad_line, pad_frame, ended, skip):
        """Count the position of every pixel sent; a frame ends at its last pixel."""
        o = self.o
        with m.If(o.valid & o.ready):
            with m.If(in_frame & (pad_line | pad_frame)):
                m.d.sync += self.padded.eq(self.padded + 1)
            with m.If(x == self.width - 1):
                m.d.sync += [x.eq(0), pad_line.eq(0), y.eq(y + 1)]
                with m.If(y == self.height - 1):
                    m.d.sync += [in_frame.eq(0), pad_frame.eq(0), ended.eq(0), y.eq(0), skip.eq(0)]
            with m.Else():
                m.d.sync += x.eq(x + 1)
            with m.If(~in_frame):                               # the sof: a frame starts
                m.d.sync += [in_frame.eq(self.height * self.width > 1), ended.eq(0)]
