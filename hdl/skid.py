"""A register slice for a valid/ready stream: both directions registered, one word per clock.

Spec: ``docs/pixel_stream.md`` (the stream rule); tested in ``tb/test_skid.py``.
"""

from amaranth import Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out


class SkidBuffer(wiring.Component):
    """Pass a stream through two registers so that neither ``valid`` nor ``ready`` crosses it
    combinationally: a chain of ready logic (a core's stages, a broadcast's AND of its consumers)
    ends here instead of running on into the producer.

    ``o`` carries ``i``'s words in order, one cycle later, at one word per clock while ``o`` is
    ready. When ``o`` stalls, the word ``i`` offered in that cycle is kept in the skid register and
    ``i.ready`` falls the cycle after.

    Parameters
    ----------
    shape : shape-castable
        Payload shape.

    Attributes
    ----------
    i : In(stream.Signature(shape))
    o : Out(stream.Signature(shape))
    held : Out(range(3))
        Words taken from ``i`` and not yet passed on from ``o`` (0, 1 or 2).
    """

    def __init__(self, shape):
        super().__init__({"i": In(stream.Signature(shape)), "o": Out(stream.Signature(shape)),
                          "held": Out(range(3))})

    def elaborate(self, platform):
        m = Module()
        i, o = self.i, self.o
        skid = Signal.like(i.payload, name="skid")
        skid_valid = Signal()
        m.d.comb += [i.ready.eq(~skid_valid), self.held.eq(o.valid + skid_valid)]
        with m.If(~o.valid | o.ready):                 # the output register may load
            with m.If(skid_valid):
                m.d.sync += [o.payload.eq(skid), o.valid.eq(1), skid_valid.eq(0)]
            with m.Else():
                m.d.sync += [o.payload.eq(i.payload), o.valid.eq(i.valid)]
        with m.Elif(i.valid & ~skid_valid):            # the output is held: keep the word offered
            m.d.sync += [skid.eq(i.payload), skid_valid.eq(1)]
        return m
