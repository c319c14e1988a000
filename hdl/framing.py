"""The framing rule of ``docs/pixel_stream.md`` as logic, shared by every frame-aware core."""

from amaranth import Signal


class FramingCheck:
    """Classify the pixel offered on ``i`` against the expected frame position and count errors.

    Parameters
    ----------
    m : Module
    i : stream interface carrying a :class:`heliovision.hdl.pixel.PixelLayout` payload
    active : Value
        The core is taking pixels of a frame (false while it flushes or finishes one).
    at_start : Value
        The next pixel is the first of a frame.
    line_end : Value
        The next pixel would be the last of its line (column ``width − 1``); a register in the
        window generator (timing: its column compare lay in front of every register its step enables).
    status : object with ``frame_errors``, ``dropped`` and ``error`` signals (the core's ports)
    stuck : Value
        Extra error state to report on ``error`` (e.g. a frame being completed after an error).

    Attributes
    ----------
    good : Value
        The pixel belongs at the expected position; the core takes it when it can.
    sof_bad, sof_early, eol_bad : Value
        The three violations: no ``sof`` at the start (drop it), ``sof`` inside a frame (end the
        frame; the pixel stays for the next one), ``eol`` in the wrong column (drop it, end the frame).
    drop : Value
        The core must accept and discard the pixel now.
    """

    def __init__(self, m, i, active, at_start, line_end, status, stuck=0):
        px = i.payload
        offered = active & i.valid
        self.sof_bad = offered & at_start & ~px.sof
        self.sof_early = offered & ~at_start & px.sof
        self.eol_bad = offered & ~self.sof_bad & ~self.sof_early & (px.eol != line_end)
        self.good = offered & ~self.sof_bad & ~self.sof_early & ~self.eol_bad
        self.drop = self.sof_bad | self.eol_bad
        self._m, self._status = m, status
        self.dropping = dropping = Signal()          # inside a run of pixels without sof
        m.d.comb += status.error.eq(dropping | stuck)
        with m.If(self.sof_bad):
            m.d.sync += [dropping.eq(1), status.dropped.eq(status.dropped + 1)]
            with m.If(~dropping):
                m.d.sync += status.frame_errors.eq(status.frame_errors + 1)
        with m.If(self.sof_early | self.eol_bad):
            m.d.sync += status.frame_errors.eq(status.frame_errors + 1)
        with m.If(self.eol_bad):
            m.d.sync += status.dropped.eq(status.dropped + 1)
        with m.If(offered & at_start & px.sof):      # a sof ends a run of junk, whatever its eol
            m.d.sync += dropping.eq(0)

