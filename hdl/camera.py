"""Camera ingress: the camera's pixel clock and valid signals into the system's pixel stream.

Spec: ``docs/camera.md``; model: ``hdl/model/camera.py``.
"""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import cdc, wiring
from amaranth.lib.fifo import AsyncFIFO
from amaranth.lib.wiring import In, Out

from heliovision.hdl.pipeline import counter_moved
from heliovision.hdl.pixel import PixelLayout, RGBLayout, check_geometry, pixel_stream

#: Counters kept in the camera domain and brought to the system domain.
COUNTERS = ("lost", "frames", "bad_lines", "bad_frames")


class CameraIngress(wiring.Component):
    """The camera port (``cam`` clock domain) to a pixel stream, never stalling the camera.

    Parameters
    ----------
    width, height : int
        Expected frame geometry: lines and frames of other sizes are counted (and passed on).
    depth : int
        AsyncFIFO words between the domains.

    Attributes
    ----------
    frame_valid, line_valid : In(1), ``cam`` domain
    rgb : In(RGBLayout()), ``cam`` domain
    o : Out(pixel_stream(RGBLayout()))
    clear : In(1)
        Restart the counters and lower ``overflow``.
    lost, frames, bad_lines, bad_frames : Out(32)
    overflow : Out(1)
        Sticky since the last ``clear``: a pixel was lost to a full FIFO.
    """

    def __init__(self, width=640, height=480, depth=64):
        check_geometry(width, height)
        self.width, self.height, self.depth = width, height, depth
        super().__init__({
            "frame_valid": In(1), "line_valid": In(1), "rgb": In(RGBLayout()),
            "o": Out(pixel_stream(RGBLayout())), "clear": In(1), "overflow": Out(1),
            **{name: Out(32) for name in COUNTERS},
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.fifo = fifo = AsyncFIFO(width=PixelLayout(RGBLayout()).size, depth=self.depth,
                                             r_domain="sync", w_domain="cam")
        counts = self._camera_side(m, fifo)
        m.d.comb += [self.o.valid.eq(fifo.r_rdy), self.o.payload.eq(fifo.r_data), fifo.r_en.eq(self.o.ready)]
        self._system_side(m, counts)
        return m

    def _camera_side(self, m, fifo):
        """Markers, drop rule and counters, all in the ``cam`` domain; returns the counters (binary)."""
        pixel = self.frame_valid & self.line_valid
        fv_last = Signal()
        new_frame = Signal()                  # frame_valid rose; the next pixel is the first
        held = Signal(PixelLayout(RGBLayout()))
        held_valid = Signal()
        dropping = Signal()
        x = Signal(range(self.width + 1))
        lines = Signal(range(self.height + 2))
        started = Signal()                    # the frame had a pixel
        counts = {name: Signal(32, name=f"cam_{name}") for name in COUNTERS}
        m.d.cam += fv_last.eq(self.frame_valid)
        with m.If(self.frame_valid & ~fv_last):
            m.d.cam += [new_frame.eq(1), lines.eq(0), started.eq(0)]

        # The held pixel leaves now: with eol when this cycle carries no pixel. A loss is counted
        # the cycle after (timing: the FIFO's full flag reached the 32-bit counter's enable across
        # the chip in one cycle, the camera clock's longest path in the 1-group sensor).
        lost = Signal()
        m.d.cam += lost.eq(0)
        with m.If(lost):
            m.d.cam += counts["lost"].eq(counts["lost"] + 1)
        out = Signal(PixelLayout(RGBLayout()))
        m.d.comb += [out.eq(held), out.eol.eq(~pixel)]
        with m.If(held_valid):
            keep = ~dropping | out.sof
            with m.If(keep & fifo.w_rdy):
                m.d.comb += [fifo.w_en.eq(1), fifo.w_data.eq(out)]
                m.d.cam += dropping.eq(0)
            with m.Else():
                m.d.cam += [dropping.eq(1), lost.eq(1)]
            with m.If(~pixel):
                m.d.cam += [x.eq(0), lines.eq(lines + 1)]
                with m.If(x + 1 != self.width):
                    m.d.cam += counts["bad_lines"].eq(counts["bad_lines"] + 1)
            with m.Else():
                m.d.cam += x.eq(x + 1)
        m.d.cam += held_valid.eq(pixel)
        with m.If(pixel):
            m.d.cam += [held.data.eq(self.rgb), held.sof.eq(new_frame), new_frame.eq(0)]
            with m.If(new_frame):
                m.d.cam += [started.eq(1), counts["frames"].eq(counts["frames"] + 1)]

        # A frame ends when frame_valid falls; its last line ended by then (held pixel pushed). The
        # verdict is registered and counted the cycle after (timing: the line count's compare and the
        # 32-bit increment in one cycle were the camera clock's longest path in the sensor).
        bad_frame = Signal()
        m.d.cam += bad_frame.eq(0)
        with m.If(~self.frame_valid & fv_last & started):
            m.d.cam += [started.eq(0), bad_frame.eq(lines + (held_valid & ~pixel) != self.height)]
        with m.If(bad_frame):
            m.d.cam += counts["bad_frames"].eq(counts["bad_frames"] + 1)
        return counts

    def _system_side(self, m, counts):
        """The counters' crossing (a snapshot handshake), their restart at ``clear`` and the sticky
        overflow flag.

        The camera side copies all four counters into a snapshot and toggles a request; the system
        side, seeing the request through two flip-flops, copies the snapshot (unchanged since, and
        until it answers) and toggles its acknowledgement back, which lets the camera side take the
        next. No arithmetic crosses, unlike a Gray code's encoding and decoding per counter (about 80
        LUT each). ``clear`` crosses too, as a toggle: the camera side restarts its counters when it
        sees it and tags its snapshots with the last toggle seen; the system side shows 0 from the
        cycle after ``clear`` until a snapshot tagged with its toggle arrives (no base to subtract:
        32 LUT per counter). A ``clear`` while one is crossing is the same restart.
        """
        snap = Signal(32 * len(counts) + 1, name="cam_snapshot")
        req, ack = Signal(name="cam_request"), Signal(name="snapshot_ack")
        clr, clr_cam, clr_seen = Signal(name="clear_toggle"), Signal(name="cam_clear_sync"), Signal(name="cam_cleared")
        req_sync, ack_sync = Signal(name="request_sync"), Signal(name="cam_ack_sync")
        m.submodules.request_cdc = cdc.FFSynchronizer(req, req_sync)
        m.submodules.ack_cdc = cdc.FFSynchronizer(ack, ack_sync, o_domain="cam")
        m.submodules.clear_cdc = cdc.FFSynchronizer(clr, clr_cam, o_domain="cam")
        with m.If(clr_cam != clr_seen):             # last: it wins over the counts' increments
            m.d.cam += [clr_seen.eq(clr_cam), *(count.eq(0) for count in counts.values())]
        with m.If(ack_sync == req):
            m.d.cam += [snap.eq(Cat(*counts.values(), clr_seen)), req.eq(~req)]
        values = Signal(len(snap), name="snapshot")
        with m.If(req_sync != ack):
            m.d.sync += [values.eq(snap), ack.eq(~ack)]
        current = values[-1] == clr                 # the snapshot counts from the last clear
        crossing = Signal()                         # a clear has not come back in a snapshot yet
        m.d.sync += crossing.eq(Mux(self.clear, 1, crossing & ~current))
        with m.If(self.clear & ~crossing):
            m.d.sync += clr.eq(~clr)
        for k, name in enumerate(counts):
            # Registered: the values fed the register bank's read multiplexer and the sensor's fault
            # detection (timing).
            m.d.sync += getattr(self, name).eq(Mux(self.clear | crossing | ~current, 0, values.word_select(k, 32)))
        # Between two snapshots `lost` grows by far less than 256 pixels: its low byte shows every
        # change. It is watched on the output, which restarts at 0 with `clear`.
        lost_moved = counter_moved(m, "lost_last", self.lost, self.clear)
        with m.If(self.clear):
            m.d.sync += self.overflow.eq(0)
        with m.Elif(lost_moved):
            m.d.sync += self.overflow.eq(1)
