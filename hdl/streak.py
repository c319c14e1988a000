"""Streak finder: runs of each colour class in each row become records. Spec: ``docs/streak.md``."""

from amaranth import Cat, Const, Module, Mux, Signal, Value
from amaranth.lib import data, stream, wiring
from amaranth.lib.fifo import SyncFIFOBuffered
from amaranth.lib.wiring import In, Out
from amaranth.utils import ceil_log2

from heliovision.hdl.model.colour_class import MAX_CLASSES
from heliovision.hdl.pipeline import registered
from heliovision.hdl.pixel import check_geometry, pixel_stream
from heliovision.hdl.skid import SkidBuffer


class StreakLayout(data.StructLayout):
    """One record: class ``cls``, ``row``, inclusive ``first`` and ``last`` columns."""

    def __init__(self, width, height):
        xw, yw = check_geometry(width, height)
        super().__init__({"cls": ceil_log2(MAX_CLASSES), "row": yw, "first": xw, "last": xw})


class _EventLayout(data.StructLayout):
    """Everything that ended at one input pixel at column ``x``: runs whose last pixel is
    ``x − 1`` (``prev``) and, at the end of a line, runs whose last pixel is ``x`` (``here``).
    ``firsts`` are the first columns of the runs open before this pixel, ``cont`` says which
    classes had one; a ``here`` run without one started at ``x``."""

    def __init__(self, xw, yw):
        super().__init__({"row": yw, "x": xw, "prev": MAX_CLASSES, "here": MAX_CLASSES,
                          "cont": MAX_CLASSES, "firsts": data.ArrayLayout(xw, MAX_CLASSES)})


def _popcount(value):
    """The number of set bits, summed as a balanced tree (a chain of adders is as deep as it is wide)."""
    terms = [value[k] for k in range(len(value))]
    while len(terms) > 1:
        terms = [a + b for a, b in zip(terms[0::2], terms[1::2])] + terms[len(terms) & ~1:]
    return terms[0]


class StreakFinder(wiring.Component):
    """Find the runs of every class in an 8-bit class-mask stream and stream them out as records.

    The input is always ready (a camera-side stream cannot be stalled): every pixel is examined in
    the cycle it arrives. Each pixel ends at most one *event* (all the runs that end there, up to 8
    records); events enter a FIFO of ``depth`` entries and a serialiser emits their records one
    per clock in order (row, last, class). An event that finds the FIFO full is lost and its
    records are counted in ``overflow``. A run is recorded when its end is seen: the next pixel of
    its line arrived without its class bit, or its last pixel is at the end of a line.

    Framing (``docs/pixel_stream.md``): a frame that ends early (early ``sof``, misplaced ``eol``)
    counts as a frame; its open runs are discarded.

    Parameters
    ----------
    width, height : int
        Frame geometry (width ≥ 2).
    depth : int
        Event FIFO entries.

    Attributes
    ----------
    i : In(pixel_stream(8))
    o : Out(stream.Signature(StreakLayout))
    frames, frame_errors, dropped : Out(32)
        As for every frame-aware core.
    error : Out(1)
        High from a framing error until a frame completes without one.
    count : Out(32)
        Records queued for the last completed frame (what the consumer reads for it).
    overflow : Out(32)
        Records lost because the FIFO was full, since reset (wrapping).
    clear : In(1)
        Restarts ``frame_errors``, ``dropped`` and ``overflow``: 0 in the next cycle (the counters
        lag the pixels by two cycles; what they have not counted by ``clear``'s cycle is not
        counted). ``frames`` and ``count`` go on (the sensor's frame gate follows ``frames``).
    """

    def __init__(self, width=640, height=480, depth=16):
        xw, yw = check_geometry(width, height)
        if width < 2:
            raise ValueError("the streak finder needs frames at least 2 pixels wide")
        self.width, self.height, self.depth, self.xw, self.yw = width, height, depth, xw, yw
        super().__init__({
            "i": In(pixel_stream(8)), "o": Out(stream.Signature(StreakLayout(width, height))),
            "frames": Out(32), "frame_errors": Out(32), "dropped": Out(32), "error": Out(1),
            "count": Out(32), "overflow": Out(32), "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        find_streaks(m, self.i, self.o, self, self.width, self.height, self.depth)
        return m


def find_streaks(m, i, o, status, width, height, depth):
    """Add the :class:`StreakFinder` logic to module ``m``: class masks from stream ``i``, records
    to stream ``o``, counters to the like-named signals of ``status``."""
    W, H, C = width, height, MAX_CLASSES
    xw, yw = check_geometry(width, height)
    layout = _EventLayout(xw, yw)
    m.submodules.fifo = fifo = SyncFIFOBuffered(width=layout.size, depth=depth)

    # --- framing and run tracking ------------------------------------------------------------
    in_frame, dropping, error = Signal(), Signal(), Signal()
    k = Signal(range(W * H))
    ix, iy = Signal(range(W)), Signal(range(H))
    prev = Signal(C)                        # class bits of the previous pixel of this line
    first = Signal(data.ArrayLayout(xw, C))
    acc = Signal(32)                        # records queued for the current frame (two cycles behind)

    px = i.payload
    mask = px.data

    def wire(name, value):
        # A named net per shared term: the expressions are used many times, and without this
        # each use is its own copy in the Verilog (slow in event-driven simulators).
        sig = Signal(Value.cast(value).shape(), name=name)
        m.d.comb += sig.eq(value)
        return sig

    start = wire("start", i.valid & px.sof)                 # rule 2: an early sof starts a frame
    early = wire("early", start & in_frame)
    junk = wire("junk", i.valid & ~px.sof & ~in_frame)      # rule 1
    col = wire("col", Mux(start, 0, ix))
    row = wire("row", Mux(start, 0, iy))
    take = wire("take", i.valid & (start | in_frame))
    bad_eol = wire("bad_eol", take & (px.eol != (col == W - 1)))   # rule 3
    good = wire("good", take & ~bad_eol)
    last_px = wire("last_px", good & (Mux(start, 0, k) == W * H - 1))

    # No run continues into column 0: prev is cleared by a line's last pixel and by a bad eol, so
    # only a sof (which may cut a frame short) must clear it here; no compare of the column (timing).
    pm = wire("pm", Mux(start, 0, prev))
    ended_prev = wire("ended_prev", pm & ~mask)
    ended_here = wire("ended_here", Mux(px.eol, mask, 0))
    ends = wire("ends", Cat(ended_prev, ended_here))
    # One Cat in field order, not field-by-field assignments into a view: the fields change at
    # different rates, and a wide net assembled from parts is slow in event-driven simulators.
    event = Cat(row, col, ended_prev, ended_here, pm, first)
    assert len(event) == layout.size and list(layout)[-1][0] == "firsts"
    push = wire("push", good & (ends != 0))
    # The queue is written from registers, one cycle after the pixel: its write data would otherwise
    # follow the run and framing logic in the same cycle (timing). The word only changes when an
    # event is pushed (simulation speed).
    w_push, w_ends = registered(m, "w_push", push), registered(m, "w_ends", _popcount(ends))
    w_event = Signal.like(event, name="w_event")
    with m.If(push):
        m.d.sync += w_event.eq(event)
    m.d.comb += [fifo.w_data.eq(w_event), fifo.w_en.eq(w_push), i.ready.eq(1), status.error.eq(error)]

    with m.If(good):
        m.d.sync += [prev.eq(Mux(px.eol, 0, mask)), k.eq(Mux(start, 0, k) + 1),
                     ix.eq(Mux(px.eol, 0, col + 1)), iy.eq(Mux(px.eol, row + 1, row)),
                     in_frame.eq(1)]
        for c in range(C):
            with m.If(mask[c] & ~pm[c]):                    # a run of class c starts here
                m.d.sync += first[c].eq(col)
    with m.If(start):
        m.d.sync += dropping.eq(0)
    with m.If(junk):
        m.d.sync += dropping.eq(1)
    with m.If((junk & ~dropping) | early | bad_eol):
        m.d.sync += error.eq(1)
    with m.If(bad_eol):
        # The frame (the one just started, after an early sof) ends; wait for the next sof.
        m.d.sync += [in_frame.eq(0), prev.eq(0)]
    with m.If(last_px):
        m.d.sync += [in_frame.eq(0), error.eq(0)]
    pixel = dict(good=good, early=early, junk=junk, new_junk=junk & ~dropping, bad_eol=bad_eol, last_px=last_px)
    _account(m, status, acc, queued=Mux(w_push & fifo.w_rdy, w_ends, 0), lost=Mux(w_push & ~fifo.w_rdy, w_ends, 0),
             **{name: registered(m, f"w_{name}", value) for name, value in pixel.items()})

    # --- serialiser: one record per clock from the FIFO head -------------------------------
    held = Signal(layout)
    rem = Signal(2 * C)                     # records of the held event still to emit
    j = Signal(range(2 * C))
    for b in reversed(range(2 * C)):        # lowest set bit wins: prev before here, class order
        with m.If(rem[b]):
            m.d.comb += j.eq(b)
    out_free = wire("out_free", ~o.valid | o.ready)
    busy = wire("busy", rem != 0)
    cls = j[:ceil_log2(C)]
    with m.If(out_free):
        m.d.sync += o.valid.eq(busy)
        with m.If(busy):
            m.d.sync += [
                o.payload.cls.eq(cls), o.payload.row.eq(held.row),
                o.payload.first.eq(Mux(held.cont.bit_select(cls, 1), held.firsts[cls], held.x)),
                o.payload.last.eq(Mux(j < C, held.x - 1, held.x)),
                rem.eq(rem & ~(Const(1, 2 * C) << j)),
            ]
    # The FIFO head reaches the serialiser through a register slice: the load decision, which
    # weighs the held event's records, would otherwise run on into the FIFO's read enable and its
    # level counter in the same cycle (timing: the 1-group sensor's worst path).
    m.submodules.event_head = head = SkidBuffer(layout)
    m.d.comb += [head.i.valid.eq(fifo.r_rdy), head.i.payload.eq(fifo.r_data), fifo.r_en.eq(head.i.ready)]
    single = (rem & (rem - 1)) == 0
    load = wire("load", head.o.valid & (~busy | (out_free & single)))
    m.d.comb += head.o.ready.eq(load)
    with m.If(load):
        m.d.sync += [held.eq(head.o.payload), rem.eq(Cat(head.o.payload.prev, head.o.payload.here))]


def _account(m, status, acc, **events):
    """The counters, from the ``events`` of the queue's write cycle registered once more: they change
    two cycles after the pixel, so that no 32-bit addition follows the queue's logic (timing)."""
    e = {name: registered(m, f"acct_{name}", value) for name, value in events.items()}
    with m.If(e["lost"] != 0):
        m.d.sync += status.overflow.eq(status.overflow + e["lost"])
    # Later statements take precedence, so completion comes last.
    with m.If(e["good"]):
        m.d.sync += acc.eq(Mux(e["early"], 0, acc) + e["queued"])
    with m.If(e["early"]):
        m.d.sync += [status.frames.eq(status.frames + 1), status.count.eq(acc)]
    with m.If(e["junk"]):
        m.d.sync += status.dropped.eq(status.dropped + 1)
    with m.If(e["new_junk"] | e["early"] | e["bad_eol"]):
        m.d.sync += status.frame_errors.eq(status.frame_errors + 1 + (e["early"] & e["bad_eol"]))
    with m.If(e["bad_eol"]):
        m.d.sync += [status.dropped.eq(status.dropped + 1), acc.eq(0),
                     status.frames.eq(status.frames + 1 + e["early"]),
                     status.count.eq(Mux(e["early"], 0, acc))]
    with m.If(e["last_px"]):
        m.d.sync += [acc.eq(0), status.frames.eq(status.frames + 1 + e["early"]),
                     status.count.eq(Mux(e["early"], 0, acc) + e["queued"])]
    with m.If(status.clear):
        m.d.sync += [status.overflow.eq(0), status.dropped.eq(0), status.frame_errors.eq(0)]
