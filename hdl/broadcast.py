"""One stream to several consumers, each transfer delivered to every one of them."""

from amaranth import Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out


class Broadcast(wiring.Component):
    """Copy every word of ``i`` to ``o0`` … ``o{n-1}``, obeying the stream rule on every output.

    Each output offers the word until it takes it and then waits (``valid`` low) for the others; the
    input transfers once all have. Consumers that are always ready see one word per clock.

    Parameters
    ----------
    shape : shape-castable
        Payload shape.
    n : int
        Number of outputs.

    Attributes
    ----------
    i : In(stream.Signature(shape))
    o0 … o{n-1} : Out(stream.Signature(shape))
    """

    def __init__(self, shape, n):
        self.n = n
        super().__init__({"i": In(stream.Signature(shape)),
                          **{f"o{k}": Out(stream.Signature(shape)) for k in range(n)}})

    def elaborate(self, platform):
        m = Module()
        outs = [getattr(self, f"o{k}") for k in range(self.n)]
        taken = [Signal(name=f"taken{k}") for k in range(self.n)]
        done = [t | o.ready for t, o in zip(taken, outs)]
        last = Signal()
        m.d.comb += last.eq(self.i.valid & _all(done))
        m.d.comb += self.i.ready.eq(_all(done))
        for o, t in zip(outs, taken):
            m.d.comb += [o.valid.eq(self.i.valid & ~t), o.payload.eq(self.i.payload)]
            with m.If(last):
                m.d.sync += t.eq(0)
            with m.Elif(o.valid & o.ready):
                m.d.sync += t.eq(1)
        return m


def _all(values):
    out = values[0]
    for v in values[1:]:
        out = out & v
    return out
