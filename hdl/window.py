"""N×N neighbourhood generator over a pixel stream, with line buffers. Spec: ``docs/window.md``."""

from types import SimpleNamespace

from amaranth import Cat, Module, Mux, Shape, Signal
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from heliovision.hdl.framing import FramingCheck
from heliovision.hdl.model.window import window_latency
from heliovision.hdl.pixel import check_geometry, pixel_stream


class WindowLayout(data.StructLayout):
    """One window: ``taps[r][c]`` is the pixel at ``(x - N//2 + c, y - N//2 + r)``.

    ``inside`` is set when the whole window lies in the image and every pixel of it was received
    in this frame; the taps of other windows are unspecified. ``sof``/``eol`` mark the centre as in
    a pixel stream, and ``x``/``y`` are the centre coordinates.
    """

    def __init__(self, shape, n, width, height):
        xw, yw = check_geometry(width, height)
        super().__init__({
            "taps": data.ArrayLayout(data.ArrayLayout(shape, n), n),
            "inside": 1, "sof": 1, "eol": 1, "x": xw, "y": yw,
        })


class WindowGenerator(wiring.Component):
    """Emit the N×N window centred on every pixel of a frame, one per clock, in raster order.

    The generator emits exactly ``width * height`` windows per frame. After the last pixel of a
    frame it runs :func:`window_latency` more steps without input to flush the bottom border, so
    it takes ``width * height + latency`` cycles per frame at full rate. Line buffering uses one
    block RAM of ``width`` words of ``(n - 1)`` pixels.

    Frame errors (see ``docs/pixel_stream.md``): a pixel without ``sof`` at the start of a frame is
    dropped; an early ``sof`` or a misplaced ``eol`` ends the frame, whose remaining windows are
    emitted with ``inside`` clear; the core then waits for the next ``sof``.

    Parameters
    ----------
    n : int
        Window size, odd, ≥ 3.
    shape : shape-castable
        Pixel shape (8 for grayscale; wider for gradient products etc.).
    width, height : int
        Frame geometry, at least ``n`` each.
    prefetch : bool
        Read the line buffer into four registers, up to three columns ahead of the next pixel, so
        that its block RAM's enable and address come from registers and not from the stream
        handshake (timing: in the whole sensor Harris's windows' RAMs were placed far from their
        step logic). Costs 5·(n − 1) pixel registers and needs ``width`` ≥ 5. The windows and
        their cycles are the same, except that the first pixel after reset waits three cycles for
        the registers to fill.

    Attributes
    ----------
    i : In(pixel_stream(shape))
    o : Out(stream.Signature(WindowLayout))
    frames : Out(32)
        Frames completed (including errored ones).
    frame_errors : Out(32)
        Early ``sof``, misplaced ``eol``, or a run of pixels arriving without ``sof``.
    dropped : Out(32)
        Pixels accepted and discarded while resynchronising.
    error : Out(1)
        High while the current frame is errored or the core is waiting for ``sof`` after an error.
    clear : In(1)
        Restarts ``frames``, ``frame_errors`` and ``dropped``: 0 in the next cycle (an event in
        ``clear``'s cycle is not counted).
    """

    def __init__(self, n=3, shape=8, width=640, height=480, prefetch=False):
        if n < 3 or n % 2 == 0:
            raise ValueError(f"window size must be odd and at least 3, got {n}")
        check_geometry(width, height, min_size=n)
        if prefetch and width < 5:
            raise ValueError(f"prefetch needs a width of at least 5, got {width}: reading three columns "
                             "ahead would read a column before the line above has written it")
        self.n, self.shape, self.width, self.height = n, shape, width, height
        self.prefetch = prefetch
        self.latency = window_latency(n, width)
        super().__init__({
            "i": In(pixel_stream(shape)),
            "o": Out(stream.Signature(WindowLayout(shape, n, width, height))),
            "frames": Out(32), "frame_errors": Out(32), "dropped": Out(32), "error": Out(1), "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        n, W, H, L = self.n, self.width, self.height, self.latency
        h = n // 2
        npix = W * H
        steps = npix + L

        m.submodules.lines = lines = Memory(
            shape=data.ArrayLayout(self.shape, n - 1), depth=W, init=[])
        rd = lines.read_port()
        wr = lines.write_port()

        k = Signal(range(steps))          # step within the frame
        ix = Signal(range(W))             # column of the next input pixel
        ox, oy = Signal(range(W)), Signal(range(H))
        poison = Signal()                 # frame ended early: no further pixel will arrive
        have_prev = Signal()              # last step consumed a pixel (p_last, col are real)
        p_last = Signal(self.shape)
        # The column above the pixel consumed last, out of the line buffer: read a step ahead, so
        # that the block RAM's output (slow: 5.8 ns from the clock on the ECP5) goes straight into
        # this register and not on through the taps' and the write-back's logic in the same cycle.
        col = Signal(data.ArrayLayout(self.shape, n - 1))
        x_last = Signal(range(W))

        # k's compares, registered as k steps: a 19-bit compare in front of `step` lay on one path
        # with the input's valid and every register that `step` enables.
        k_start, k_pixels = Signal(init=1), Signal(init=1)      # k == 0, k < npix
        k_out, k_last = Signal(init=L == 0), Signal(init=steps == 1)   # k >= L, k == steps - 1

        i, o = self.i, self.o
        px = i.payload
        out_free = ~o.valid | o.ready
        ahead = self._ahead(m, rd, ix) if self.prefetch else None
        consume = k_pixels & ~poison
        ix_end = Signal()                 # ix == W − 1, registered as ix steps (W ≥ 3)
        f = FramingCheck(m, i, active=consume & (ahead.have if ahead else 1), at_start=k_start,
                         line_end=ix_end, status=self, stuck=poison)
        good = f.good
        step = Signal()
        m.d.comb += [
            step.eq(out_free & (good | ~consume)),
            i.ready.eq((good & out_free) | f.drop),
            wr.addr.eq(x_last), wr.en.eq(step & have_prev),
            wr.data.eq(Cat(col.as_value()[Shape.cast(self.shape).width:], p_last)),
        ]
        if ahead:
            # A frame ended early inside a line: the reads ahead restart at column 0 at once, from
            # registers (not at the frame's last step, whose decision reached their resets: timing),
            # and are full again by the end of the frame's L steps without input.
            m.d.comb += [ahead.take.eq(step & good), ahead.restart.eq(poison & (ix != 0))]
        else:
            # The next pixel's column: the next in the line, or 0 after a line's or a frame's end
            # and while a frame's first pixel is awaited (so that `col` is never read undefined).
            m.d.comb += [rd.addr.eq(Mux(step & good & ~ix_end, ix + 1, 0)),
                         rd.en.eq(Mux(step, good | k_last, k_start))]
        with m.If(f.sof_early | f.eol_bad):
            m.d.sync += poison.eq(1)
        with m.If(good & out_free):
            m.d.sync += [ix.eq(ix + 1), ix_end.eq(ix == W - 2)]
            with m.If(ix_end):
                m.d.sync += ix.eq(0)

        column = [col[r] for r in range(n - 1)] + [p_last]
        taps = o.payload.taps
        with m.If(step):
            m.d.sync += [have_prev.eq(good), p_last.eq(px.data), col.eq(ahead.head if ahead else rd.data),
                         x_last.eq(ix),
                         k.eq(k + 1), k_start.eq(0),
                         k_pixels.eq(k + 1 < npix), k_out.eq(k + 1 >= L), k_last.eq(k + 1 == steps - 1)]
            for r in range(n):
                m.d.sync += [taps[r][c].eq(taps[r][c + 1]) for c in range(n - 1)]
                m.d.sync += taps[r][n - 1].eq(column[r])
            with m.If(k_out):
                inside = ((ox >= h) & (ox < W - h) & (oy >= h) & (oy < H - h)
                          & ~(poison & ~have_prev))
                m.d.sync += [
                    o.valid.eq(1), o.payload.x.eq(ox), o.payload.y.eq(oy),
                    o.payload.inside.eq(inside),
                    o.payload.sof.eq((ox == 0) & (oy == 0)), o.payload.eol.eq(ox == W - 1),
                    ox.eq(ox + 1),
                ]
                with m.If(ox == W - 1):
                    m.d.sync += [ox.eq(0), oy.eq(oy + 1)]
            with m.Else():
                m.d.sync += o.valid.eq(0)
            with m.If(k_last):
                m.d.sync += [k.eq(0), k_start.eq(1), k_pixels.eq(1), k_out.eq(L == 0), k_last.eq(steps == 1),
                             ix.eq(0), ix_end.eq(0), oy.eq(0), poison.eq(0),
                             self.frames.eq(self.frames + 1)]
        with m.Elif(o.ready):
            m.d.sync += o.valid.eq(0)
        if ahead:
            with m.If(ahead.restart):
                m.d.sync += [ix.eq(0), ix_end.eq(0)]
        with m.If(self.clear):                       # last: it wins over the counts above
            m.d.sync += [self.frames.eq(0), self.frame_errors.eq(0), self.dropped.eq(0)]
        return m

    def _ahead(self, m, rd, ix):
        """The line buffer read ahead in raster order into four registers (``prefetch``).

        Reads are issued from registers alone (fewer than four columns held or on their way), so the
        block RAM's enable and address leave registers. Each column read lands first in a register
        with no enable and no reset, then in one of the four: the block RAM's output (5.8 ns from the
        clock on the ECP5) drives only that register, which nextpnr can place beside it. The head is
        the column of ``ix``, the next pixel; ``restart`` (a frame ended early inside a line) empties
        the registers, discards the reads on their way and starts again at column 0.
        """
        W = self.width
        entry = data.ArrayLayout(self.shape, self.n - 1)
        regs = [Signal(entry, name=f"ahead{j}") for j in range(4)]
        landed = Signal(entry, name="ahead_landed", reset_less=True)   # rd.data, a cycle later
        count = Signal(range(5), name="ahead_count")
        rp, wp = Signal(2, name="ahead_rp"), Signal(2, name="ahead_wp")
        ra = Signal(range(W), name="ahead_addr")                # column of the next read
        read = Signal(name="ahead_read")                        # a read issued last cycle: rd.data holds it
        land = Signal(name="ahead_land")                        # `landed` holds a column
        ahead = SimpleNamespace(have=Signal(name="ahead_have"), take=Signal(name="ahead_take"),
                                restart=Signal(name="ahead_restart"),
                                head=Mux(rp[1], Mux(rp[0], regs[3], regs[2]), Mux(rp[0], regs[1], regs[0])))
        held = Signal(range(5), name="ahead_held")              # count + read + land
        issue = ~held[2]                                        # held <= 3
        nxt = count + land - ahead.take
        m.d.comb += [rd.en.eq(issue), rd.addr.eq(ra)]
        m.d.sync += [read.eq(issue), land.eq(read), landed.eq(rd.data), count.eq(nxt), ahead.have.eq(nxt != 0),
                     held.eq(held + issue - ahead.take)]
        with m.If(issue):
            m.d.sync += ra.eq(Mux(ra == W - 1, 0, ra + 1))
        with m.If(land):
            m.d.sync += wp.eq(wp + 1)
            for j, r in enumerate(regs):
                with m.If(wp == j):
                    m.d.sync += r.eq(landed)
        with m.If(ahead.take):
            m.d.sync += rp.eq(rp + 1)
        with m.If(ahead.restart):
            m.d.sync += [count.eq(0), ahead.have.eq(0), rp.eq(0), wp.eq(0), ra.eq(0), read.eq(0), land.eq(0),
                         held.eq(0)]
        return ahead
