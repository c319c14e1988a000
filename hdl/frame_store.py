"""Image address manager: grayscale frames into eight rotating SRAM slots. Spec: ``docs/frame_store.md``."""

from amaranth import Const, Module, Mux, Signal
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.framing import FramingCheck
from heliovision.hdl.model.frame_store import slot_geometry
from heliovision.hdl.pixel import check_geometry, pixel_stream
from heliovision.hdl.sram import ADDR_BITS, SRAMRequest


class PairLayout(data.StructLayout):
    """A frame pair ready for matching: template frame k − 1 and search frame k, by slot base."""

    def __init__(self, addr_bits=ADDR_BITS):
        super().__init__({"template_base": addr_bits, "search_base": addr_bits,
                          "template_frame": 16, "search_frame": 16})


class FrameStore(wiring.Component):
    """Write every frame of a grayscale stream into SRAM and offer consecutive pairs for matching.

    Pixels are packed four to a 32-bit word, pixel ``x`` in byte ``x % 4``, rows word-aligned.
    Each frame goes to the next free slot in rotation. A slot is busy while it holds the pair on
    offer or taken (until ``pair_done``), the pair pending behind it, or the last complete frame (the
    next pair's template), and neither the frame being written nor the one just finished is reused
    at once: at most seven of eight, so a free slot always exists and no frame is lost.
    When two consecutive frames are complete their pair becomes pending; it is offered on ``pair``
    once no pair is on offer or taken, so an offer is never withdrawn and the matcher gets the
    newest pair when it is free. A newer pair replaces a pending one, which counts in ``skipped``.

    Parameters
    ----------
    width, height : int
    slots : int
        Slots in rotation (8 in the paper, and at least 8).
    addr_bits : int

    Attributes
    ----------
    i : In(pixel_stream(8))
    mem : Out(stream.Signature(SRAMRequest()))
        Write requests for the ``req`` stream of an :class:`heliovision.hdl.sram.SRAMController` port.
    pair : Out(stream.Signature(PairLayout()))
    pair_done : In(1)
        Pulse: the matcher has finished with the pair it took last; its slots are released.
    stored : Out(32)
        Frames completely written.
    skipped : Out(32)
        Pending pairs replaced by a newer one before they were offered.
    frame : Out(16)
        Number of the frame being written (frames are numbered from 0 at reset).
    frames, frame_errors, dropped, error
        Framing status (``docs/pixel_stream.md``); ``frames`` counts frames started.
    clear : In(1)
        Restarts ``stored``, ``skipped``, ``frame_errors`` and ``dropped``: 0 in the next cycle (an
        event in ``clear``'s cycle is not counted). ``frames``, which numbers the frames, goes on.
    """

    def __init__(self, width=640, height=480, slots=8, addr_bits=ADDR_BITS):
        check_geometry(width, height)
        if width * height < 2:
            raise ValueError("frames of at least 2 pixels are needed (the free slot is chosen a cycle ahead)")
        if slots < 8:
            raise ValueError("at least 8 slots are needed so that a free slot always exists")
        self.width, self.height, self.slots, self.addr_bits = width, height, slots, addr_bits
        self.words_per_row, self.slot_shift = slot_geometry(width, height, slots, addr_bits)
        super().__init__({
            "i": In(pixel_stream(8)), "mem": Out(stream.Signature(SRAMRequest(addr_bits))),
            "pair": Out(stream.Signature(PairLayout(addr_bits))), "pair_done": In(1),
            "stored": Out(32), "skipped": Out(32), "frame": Out(16),
            "frames": Out(32), "frame_errors": Out(32), "dropped": Out(32), "error": Out(1), "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        W, H, S = self.width, self.height, self.slots
        i, req = self.i, self.mem

        in_frame = Signal()
        x, y = Signal(range(W)), Signal(range(H))
        cur = Signal(range(S))                       # slot being written
        row_addr = Signal(self.addr_bits)            # word address of the current row
        acc = Signal(32)                             # the word being assembled (byte 3 comes last)

        # Slot bookkeeping. A pair is offered only while none is taken, so one pair of registers
        # holds the slots of the pair on offer and then, from the transfer to pair_done, of the
        # pair taken. The newest pair waits in `pend` until the stream is free: an offer may not
        # be withdrawn or changed, so a newer pair can only replace the pending one.
        offer_t, offer_s, taken = Signal(range(S)), Signal(range(S)), Signal()
        pend_t, pend_s, pend_valid = Signal(range(S)), Signal(range(S)), Signal()
        pend_tf, pend_sf = Signal(16), Signal(16)
        last_slot, last_frame, last_valid = Signal(range(S)), Signal(16), Signal()
        held = self.pair.valid | taken
        # A frame's completion takes effect a cycle after the controller accepts its last write
        # (timing: that acceptance, a slice's ready, enabled some 80 registers and a 16-bit compare
        # across the chip). In that cycle `done` is up, the frame's slot is `cur_d` (`cur` may
        # already be the next frame's) and `number`, `before` are still its own (they change two
        # cycles after the next frame's first pixel, which comes at the earliest at the acceptance).
        done, cur_d = Signal(), Signal(range(S))
        m.d.sync += cur_d.eq(cur)

        def busy(s):
            return ((held & ((offer_t == s) | (offer_s == s)))
                    | (pend_valid & ((pend_t == s) | (pend_s == s)))
                    | (last_valid & (last_slot == s))
                    | (done & (cur_d == s)))

        # The first free slot after `cur` in rotation, never `cur` itself: the frame just finished
        # there may become the last complete frame. It is a register, a cycle old where it is used
        # (timing: its compares lay in front of the row address): a slot becomes busy only as `cur`
        # or as the completing frame (`cur_d` while `done`, then the last frame), which was `cur`,
        # so a slot free a cycle ago is still free — given that `cur` changed at least a cycle ago,
        # i.e. frames of two pixels or more. In `done`'s cycle up to seven slots are busy or `cur`
        # (a pair on offer, a pair pending, the last frame, the completing one and the next): hence
        # eight slots.
        free = Signal(range(S), init=1)              # after reset: the slot after cur = 0
        for step in reversed(range(1, S)):
            cand = (cur + step) % S
            with m.If(~busy(cand)):
                m.d.sync += free.eq(cand)

        can_issue = ~req.valid | req.ready
        waiting = Signal()                           # a frame ended by a misplaced eol; sof is due
        # x == W − 1, kept as a register beside x: its compare (a carry chain) lay at the start of
        # the path through `take` into the frame counter, the whole ECP5 sensor's slowest.
        line_end = Signal(init=W == 1)
        f = FramingCheck(m, i, active=1, at_start=~in_frame, line_end=line_end, status=self, stuck=waiting)
        take = f.good & can_issue
        m.d.comb += i.ready.eq(take | f.drop)

        px = i.payload.data
        start = ~in_frame                            # a good pixel here carries sof
        row = Mux(start, free << self.slot_shift, row_addr)
        # A frame's first pixel (x = 0) ends no word and no row unless W = 1; after it `row_addr`
        # holds the row, so the additions below need no slot choice in front of them (timing:
        # `free`'s comparisons, then an adder).
        base = row if W == 1 else row_addr
        addr, next_row = base + (x >> 2), base + self.words_per_row
        row_y = Mux(start, 0, y) if W == 1 else y    # y is the last frame's until its first pixel
        byte = x[:2]
        word_done = (byte == 3) | line_end
        final = line_end & (row_y == H - 1)
        final_pending = Signal()                     # the frame's last write is in the request register
        number = Signal(16)                          # number of the frame being written
        before = Signal(16)                          # number − 1 (wrapping), kept with it (timing)
        m.d.comb += self.frame.eq(number)
        m.d.sync += done.eq(req.valid & req.ready & final_pending)
        with m.If(req.ready):
            m.d.sync += [req.valid.eq(0), final_pending.eq(0)]
        # A frame starts with every sof at the start, also one dropped for its eol (it ends at once).
        # Its number is counted a cycle later, from a register: the start decision lay at the end of
        # the path through `take` into the enables of these 64 flip-flops (timing). No use of the
        # number comes sooner: `done` follows a frame's last write by a cycle, so at least 3 cycles
        # after its first pixel (frames of 2 pixels or more), and the frame before's `done` comes at
        # the latest in the cycle after that pixel.
        started = Signal()
        m.d.sync += started.eq(start & ((take & i.payload.sof) | (f.eol_bad & i.payload.sof)))
        with m.If(started):
            m.d.sync += [number.eq(self.frames), before.eq(self.frames - 1), self.frames.eq(self.frames + 1)]
        with m.If(take):
            m.d.sync += [x.eq(x + 1), line_end.eq(x == W - 2)]
            with m.If(start):
                m.d.sync += [cur.eq(free), in_frame.eq(1), y.eq(0), waiting.eq(0)]
            with m.If(~word_done):
                m.d.sync += acc.word_select(byte, 8).eq(px)
            with m.Else():
                m.d.sync += [
                    req.valid.eq(1), req.payload.we.eq(1),
                    req.payload.addr.eq(addr),
                    # Bytes above `byte` in acc are stale at a row's end: keep only those below it.
                    req.payload.data.eq((acc & ((Const(1, 32) << (byte * 8)) - 1)) | (px << (byte * 8))),
                    req.payload.be.eq(((2 << byte) - 1)[:4]),       # bytes 0..byte
                    final_pending.eq(final),
                ]
            with m.If(line_end):
                m.d.sync += [x.eq(0), line_end.eq(W == 1), y.eq(row_y + 1), row_addr.eq(next_row)]
                with m.If(row_y == H - 1):
                    m.d.sync += in_frame.eq(0)
            with m.Else():
                m.d.sync += row_addr.eq(row)
        with m.If(f.sof_early | f.eol_bad):          # the frame ends incomplete; its slot is not used
            m.d.sync += [in_frame.eq(0), x.eq(0), line_end.eq(W == 1)]
        with m.If(f.eol_bad):
            m.d.sync += waiting.eq(1)

        # Pair on offer and pair taken (model: hdl/model/frame_store.py, PairStream).
        pair = self.pair
        m.d.comb += [
            pair.payload.template_base.eq(offer_t << self.slot_shift),
            pair.payload.search_base.eq(offer_s << self.slot_shift),
        ]
        with m.If(pair.valid & pair.ready):
            m.d.sync += [pair.valid.eq(0), taken.eq(1)]
        with m.Elif(self.pair_done):
            m.d.sync += taken.eq(0)
        # Offer the pending pair once the stream is free. Waiting for pair_done, not only for the
        # transfer, is what lets a slow matcher take the newest pair instead of one queued behind it.
        move = pend_valid & ~held
        with m.If(move):
            m.d.sync += [pair.valid.eq(1), offer_t.eq(pend_t), offer_s.eq(pend_s), pend_valid.eq(0),
                         pair.payload.template_frame.eq(pend_tf), pair.payload.search_frame.eq(pend_sf)]
        with m.If(done):
            m.d.sync += [self.stored.eq(self.stored + 1), last_slot.eq(cur_d), last_frame.eq(number),
                         last_valid.eq(1)]
            with m.If(last_valid & (last_frame == before)):    # frame numbers wrap
                # The newest pair becomes pending; one still pending is lost to it.
                m.d.sync += [pend_t.eq(last_slot), pend_s.eq(cur_d), pend_tf.eq(last_frame),
                             pend_sf.eq(number), pend_valid.eq(1)]
                with m.If(pend_valid & ~move):
                    m.d.sync += self.skipped.eq(self.skipped + 1)
        with m.If(self.clear):                       # last: it wins over the counts above
            m.d.sync += [self.stored.eq(0), self.skipped.eq(0), self.frame_errors.eq(0), self.dropped.eq(0)]
        return m
