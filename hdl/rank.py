"""Rank transform, 1 pixel per clock. Spec: ``docs/rank.md``; model ``hdl/model/rank.py``."""

from amaranth import Cat, Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out, connect

from heliovision.hdl.model.rank import RANK_BITS, N
from heliovision.hdl.pipeline import Pipeline
from heliovision.hdl.pixel import check_geometry, pixel_stream
from heliovision.hdl.window import WindowGenerator


class RankTransform(wiring.Component):
    """Per pixel, the number of the other 24 pixels of its 5×5 window darker than it (0..24).

    Pixels whose window is not inside the image (2-pixel border, or after a framing error) are 0.

    Parameters
    ----------
    width, height : int
        Frame geometry (at least 5 × 5).

    Attributes
    ----------
    i : In(pixel_stream(8))
    o : Out(pixel_stream(5))
    frames, frame_errors, dropped, error
        Input framing status (``docs/pixel_stream.md``).
    clear : In(1)
        Restarts ``frames``, ``frame_errors`` and ``dropped``: 0 in the next cycle (an event in
        ``clear``'s cycle is not counted).
    """

    def __init__(self, width=640, height=480):
        check_geometry(width, height, min_size=N)
        self.width, self.height = width, height
        super().__init__({
            "i": In(pixel_stream(8)), "o": Out(pixel_stream(RANK_BITS)),
            "frames": Out(32), "frame_errors": Out(32), "dropped": Out(32), "error": Out(1), "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.window = win = WindowGenerator(N, 8, self.width, self.height)
        connect(m, wiring.flipped(self.i), win.i)
        w = win.o.payload
        h = N // 2
        centre = w.taps[h][h]
        darker = Cat(*(w.taps[r][c] < centre for r in range(N) for c in range(N) if (r, c) != (h, h)))
        p = Pipeline(m, win.o, self.o)
        s1 = p.stage(darker=darker, inside=w.inside, sof=w.sof, eol=w.eol)
        bits = [s1.darker[k] for k in range(len(darker))]
        s2 = p.stage(lo=sum(bits[:12]), hi=sum(bits[12:]), inside=s1.inside, sof=s1.sof, eol=s1.eol)
        p.output(data=(s2.lo + s2.hi) & s2.inside.replicate(RANK_BITS), sof=s2.sof, eol=s2.eol)
        m.d.comb += [self.frames.eq(win.frames), self.frame_errors.eq(win.frame_errors),
                     self.dropped.eq(win.dropped), self.error.eq(win.error),
                     win.clear.eq(self.clear)]
        return m
