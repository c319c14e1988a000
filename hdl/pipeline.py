"""Fixed-latency pipelines: stages between two streams that stall as a whole, and free-running registers."""

from types import SimpleNamespace

from amaranth import Mux, Shape, Signal
from amaranth.hdl import Value


def registered(m, name, value):
    """``value`` one cycle later, through a register named ``name`` that loads every cycle."""
    reg = Signal(Shape.cast(Value.cast(value).shape()), name=name)
    m.d.sync += reg.eq(value)
    return reg


def counter_moved(m, name, counter, clear=0, bits=8):
    """Whether ``counter`` changed since the cycle before, from its low ``bits`` kept in register
    ``name`` (0 at ``clear``, when the counters restart at 0). Exact for a counter that moves by less
    than ``2 ** bits`` in a cycle, and a compare of 8 bits, not 32."""
    last = Signal(bits, name=name)
    m.d.sync += last.eq(Mux(clear, 0, counter[:bits]))
    return last != counter[:bits]


def registered_below(m, name, level, inc, dec, limit):
    """Whether a FIFO's ``level`` is below ``limit`` (at least 1) in the next cycle, through a register
    named ``name``: exact, from this cycle's level, write (``inc``) and read (``dec``). A decision on
    the FIFO's room then starts at a register, not at the level's adder and compare (timing)."""
    reg = Signal(name=name, init=1)          # the level is 0 at reset
    m.d.sync += reg.eq(Mux(inc & ~dec, level < limit - 1, Mux(dec & ~inc, level < limit + 1, level < limit)))
    return reg


class Pipeline:
    """Build a pipeline from ``i`` to ``o`` one registered stage at a time.

    Every stage register loads when ``en = (~o.valid | o.ready) & ~hold``; ``i.ready`` is ``en``,
    so a stalled output holds the whole pipeline and no transfer is lost or repeated.

    Parameters
    ----------
    m : Module
    i : stream interface (the input, as seen from inside the component)
    o : stream interface (the output)
    hold : Value, optional
        An extra stall condition (it must not depend on ``i.valid`` combinationally).

    Examples
    --------
    ``s1 = p.stage(a=i.payload.data * 3)``, then ``p.output(data=s1.a + 1)``: two cycles of latency.
    """

    def __init__(self, m, i, o, hold=0):
        self.m, self.o = m, o
        self.en = Signal()
        m.d.comb += [self.en.eq((~o.valid | o.ready) & ~hold), i.ready.eq(self.en)]
        self._valid = i.valid
        self._stage_valid = {}
        self.latency = 0

    def stage(self, **values):
        """Register ``values`` (name → value) as the next stage; returns them as attributes."""
        regs = {}
        for name, value in values.items():
            value = Value.cast(value)
            regs[name] = reg = Signal(Shape.cast(value.shape()), name=f"s{self.latency + 1}_{name}")
            with self.m.If(self.en):
                self.m.d.sync += reg.eq(value)
        valid = Signal(name=f"s{self.latency + 1}_valid")
        with self.m.If(self.en):
            self.m.d.sync += valid.eq(self._valid)
        self._valid = valid
        self.latency += 1
        ns = SimpleNamespace(**regs)
        self._stage_valid[id(ns)] = valid
        return ns

    def valid_at(self, stage):
        """Whether ``stage`` (a value returned by :meth:`stage`) holds a transfer."""
        return self._stage_valid[id(stage)]

    def output(self, **fields):
        """Register ``fields`` of ``o.payload`` as the last stage."""
        with self.m.If(self.en):
            self.m.d.sync += [getattr(self.o.payload, k).eq(v) for k, v in fields.items()]
            self.m.d.sync += self.o.valid.eq(self._valid)
        with self.m.Elif(self.o.ready):      # taken while held: it must not be offered again
            self.m.d.sync += self.o.valid.eq(0)
        self.latency += 1
