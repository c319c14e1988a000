"""Template-matching correlator: the dispatcher and its processing-element groups.

Spec: ``docs/matcher.md``; golden model ``hdl/model/matcher.py``; one group is ``hdl/ssd_group.py``.
"""

from types import SimpleNamespace

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.banked_fifo import BankedFIFO
from heliovision.hdl.ecp5_multiplier import check_products, ecp5_product
from heliovision.hdl.frame_store import PairLayout
from heliovision.hdl.harris import FeatureRecord
from heliovision.hdl.model.frame_store import slot_geometry
from heliovision.hdl.model.matcher import LINEAR_BITS, LINEAR_FRAC, OFFSET_X_BITS, OFFSET_Y_BITS, SH, SW, T_OFF, T
from heliovision.hdl.pixel import check_geometry
from heliovision.hdl.shift_add import times
from heliovision.hdl.sram import ADDR_BITS, client_port
from heliovision.hdl.ssd_group import TEMPLATE_WORDS, WORDS_PER_ROW, JobLayout, MatchLayout, SSDGroup


class BufferEntry(data.StructLayout):
    """A buffered feature and the number of the frame it belongs to."""

    def __init__(self):
        super().__init__({"x": 10, "y": 9, "frame": 16})


class Matcher(wiring.Component):
    """Match the features of frame k into frame k + 1 with SSD template matching.

    The dispatcher buffers every feature with its frame number (frames counted by the ``eof``
    records of ``features``, from 0 at reset). When the frame store offers a pair (k, k + 1) it
    takes it, discards buffered features of frames before k (``stale``), and for each feature of
    frame k in order: skips it if its template leaves the frame (``skipped``), otherwise reads its
    template from slot k and its search area from slot k + 1 (centred at the feature moved by the
    search offset the pair was taken with) through ``mem`` into the next group in rotation
    (waiting until that group is free). Matches leave in feature order. When the
    first feature of a later frame, or the ``eof`` of frame k, is reached and every group is done,
    ``pair_done`` and ``done`` pulse and ``frame_matches`` holds the frame's number of matches.

    Parameters
    ----------
    width, height : int
        Frame geometry, at least 64 × 32 (the search area).
    groups : int
        Processing-element groups working on different features at once.
    lanes : int
        Template positions per group and cycle (4: the paper's four processing elements).
    squares : str or sequence of str
        How the groups square differences, for all groups or one entry per group: ``"table"``
        (block RAM), ``"multiplier"`` (DSP48s) or ``"ecp5_dsp"`` (ECP5 multiplier blocks); see
        :class:`heliovision.hdl.ssd_group.SSDGroup`.
        Mixing them spends both resources where one alone would run out.
    products : str
        How the search offset's linear part is multiplied (four products per feature):
        ``"fabric"`` (``*``, a DSP48 each on the Virtex-4) or ``"ecp5_dsp"`` (ECP5 multiplier blocks
        with their registers inside, :class:`heliovision.hdl.ecp5_multiplier.ECP5Multiplier`; for
        the ECP5 flow). Same values and cycles.
    buffer_depth : int
        Features the dispatcher holds. It must hold a frame's features while the next frame is
        stored and the frame's own while its pair is matched: 8,192 for two of the paper's 2,636.
    addr_bits : int

    Attributes
    ----------
    features : In(stream.Signature(FeatureRecord()))
        Harris features; always ready.
    pair : In(stream.Signature(PairLayout()))
        Frame pairs from :class:`heliovision.hdl.frame_store.FrameStore`.
    search_dx, search_dy : In(signed(11)), In(signed(10))
        Search offset (guided search, ``docs/matcher.md``): sampled when a pair is taken, and used
        for every feature of that pair.
    search_p, search_q : In(signed(16))
        The offset's linear part, in units of 2⁻¹⁵, sampled with it: a feature at (u, v) from the
        frame's centre is moved by (p·u − q·v, q·u + p·v) more.
    pair_done : Out(1)
        Pulse: the pair taken last is finished; the frame store may reuse its slots.
    mem : Out(client_port())
        Reads through a port of :class:`heliovision.hdl.sram.SRAMController`.
    matches : Out(stream.Signature(MatchLayout()))
    done : Out(1)
        Pulse (interrupt), the cycle after ``pair_done``: the matches of frame ``template_frame``
        are complete, and ``template_frame`` and ``frame_matches`` describe them.
    template_frame, frame_matches : Out(16)
        The frame whose features were matched last, and its number of matches.
    matched, skipped, stale, overflow : Out(32)
        Matches output; features skipped because their template leaves the frame; features
        discarded because their frame's pair was never offered; features lost to a full buffer.
    clear : In(1)
        Restarts ``matched``, ``skipped``, ``stale`` and ``overflow``: 0 in the next cycle (an event
        in ``clear``'s cycle is not counted).
    """

    def __init__(self, width=640, height=480, groups=1, lanes=4, buffer_depth=8192, addr_bits=ADDR_BITS,
                 squares="table", products="fabric"):
        check_geometry(width, height)
        if width < SW or height < SH:
            raise ValueError(f"frames must be at least {SW} × {SH}, the search area")
        if groups < 1:
            raise ValueError("at least one group is needed")
        self.width, self.height, self.groups, self.lanes = width, height, groups, lanes
        self.buffer_depth, self.addr_bits = buffer_depth, addr_bits
        self.words_per_row, _ = slot_geometry(width, height, 8, addr_bits)
        check_products(products)
        self.products = products
        self.squares = (squares,) * groups if isinstance(squares, str) else tuple(squares)
        if len(self.squares) != groups:
            raise ValueError(f"squares: one entry per group expected, {groups} group(s), {len(self.squares)} given")
        self._groups = [SSDGroup(lanes, kind) for kind in self.squares]
        super().__init__({
            "features": In(stream.Signature(FeatureRecord())),
            "pair": In(stream.Signature(PairLayout(addr_bits))), "pair_done": Out(1),
            "search_dx": In(signed(OFFSET_X_BITS)), "search_dy": In(signed(OFFSET_Y_BITS)),
            "search_p": In(signed(LINEAR_BITS)), "search_q": In(signed(LINEAR_BITS)),
            "mem": Out(client_port(addr_bits)),
            "matches": Out(stream.Signature(MatchLayout())), "done": Out(1),
            "template_frame": Out(16), "frame_matches": Out(16),
            "matched": Out(32), "skipped": Out(32), "stale": Out(32), "overflow": Out(32), "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        for j, grp in enumerate(self._groups):
            m.submodules[f"group{j}"] = grp
        buf = self._buffer(m)
        head = self._head(m, buf)
        frame_count = self._collect(m)
        self._dispatch(m, buf, head, frame_count)
        with m.If(self.clear):                       # last: it wins over the counts
            m.d.sync += [self.matched.eq(0), self.skipped.eq(0), self.stale.eq(0), self.overflow.eq(0)]
        return m

    def _buffer(self, m):
        """The feature buffer: features tagged with their frame; eof records only advance the count.
        One entry of the buffer is the head register (:meth:`_head`)."""
        m.submodules.buffer = fifo = BankedFIFO(width=BufferEntry().size, depth=self.buffer_depth - 1)
        in_frame = Signal(16)
        rec = self.features.payload
        m.d.comb += [self.features.ready.eq(1), fifo.w_data.eq(Cat(rec.word.x, rec.word.y, in_frame)),
                     fifo.w_en.eq(self.features.valid & ~rec.eof & fifo.w_rdy)]
        with m.If(self.features.valid):
            with m.If(rec.eof):
                m.d.sync += in_frame.eq(in_frame + 1)
            with m.Elif(~fifo.w_rdy):
                m.d.sync += self.overflow.eq(self.overflow + 1)
        return SimpleNamespace(fifo=fifo, in_frame=in_frame)

    def _head(self, m, buf):
        """The head feature out of the buffer, with its template test and search-area corner.

        The head feature is taken out of the buffer into registers (`loaded`), moved by the linear
        part of its offset in registered steps (`turned`: the four products; `multiplied`: their
        sums; `summed`: those rounded and added to x and y), and its template test and search-area
        corner computed in the next cycle (`moved`, valid in `head_valid`); the buffer is read again
        only once the head is used: no decision of SCAN feeds the buffer's read logic, and no
        arithmetic follows the buffer's block-RAM output, in the same cycle: the buffer gives an
        entry the cycle after it is taken (`fetched`), from registers (timing).
        """
        W, H, fifo = self.width, self.height, buf.fifo
        # The pair's search offset as clamp bounds, registered when the pair is taken:
        # x + dx − 32 < 0 is x < lo_x and x + dx − 32 > W − 64 is x > hi_x, so the head stage below
        # compares x with two registers and subtracts one, in parallel, as it did with constants:
        # no adder in front of the clamp (timing).
        lo_x, hi_x = Signal(signed(12), init=SW // 2), Signal(signed(12), init=W - SW // 2)
        lo_y, hi_y = Signal(signed(11), init=SH // 2), Signal(signed(11), init=H - SH // 2)
        p, q = Signal(signed(LINEAR_BITS)), Signal(signed(LINEAR_BITS))
        taking = Signal()                            # a pair is taken in this cycle
        with m.If(taking):
            m.d.sync += [lo_x.eq(SW // 2 - self.search_dx), hi_x.eq(W - SW // 2 - self.search_dx),
                         lo_y.eq(SH // 2 - self.search_dy), hi_y.eq(H - SH // 2 - self.search_dy),
                         p.eq(self.search_p), q.eq(self.search_q)]

        stages = ("loaded", "turned", "multiplied", "summed", "moved", "head_valid")
        head = Signal(BufferEntry(), name="head")
        loaded, turned, multiplied, summed, moved, head_valid = (Signal(name=n) for n in stages)
        fetched = Signal()
        fits, sx, sy = Signal(), Signal(10), Signal(9)
        busy = loaded | turned | multiplied | summed | moved | head_valid
        m.d.comb += fifo.r_en.eq(~busy & ~fetched)
        m.d.sync += fetched.eq(fifo.r_en & fifo.r_rdy)
        u, v = Signal(signed(11)), Signal(signed(10))            # the head's position from the centre
        entry = data.View(BufferEntry(), fifo.r_data)
        with m.If(fetched):
            m.d.sync += [head.eq(fifo.r_data), loaded.eq(1), u.eq(entry.x - (W >> 1)), v.eq(entry.y - (H >> 1))]
        x, y = head.x, head.y
        mx, my = Signal(signed(13)), Signal(signed(12))          # the feature moved by the linear part
        # The four products are registered on both sides (operands at `loaded`, products at `turned`),
        # so that no route to or from a multiplier shares a cycle with the multiplication (timing).
        pu, qv, qu, pv = self._products(m, [(p, u), (q, v), (q, u), (p, v)], loaded, turned)
        with m.If(loaded):
            m.d.sync += [loaded.eq(0), turned.eq(1)]
        with m.If(turned):
            m.d.sync += [turned.eq(0), multiplied.eq(1)]
        # The products' sums have a cycle of their own: from a multiplier block placed far away
        # through the sum and the rounded add to x or y was the whole ECP5 sensor's slowest path.
        half = 1 << (LINEAR_FRAC - 1)
        lin_x, lin_y = Signal(signed(len(pu) + 1)), Signal(signed(len(qu) + 1))
        with m.If(multiplied):
            m.d.sync += [multiplied.eq(0), summed.eq(1), lin_x.eq(pu - qv), lin_y.eq(qu + pv)]
        with m.If(summed):
            m.d.sync += [summed.eq(0), moved.eq(1),
                         mx.eq(x + ((lin_x + half) >> LINEAR_FRAC)), my.eq(y + ((lin_y + half) >> LINEAR_FRAC))]
        with m.If(moved):
            m.d.sync += [
                moved.eq(0), head_valid.eq(1),
                fits.eq((x >= T_OFF) & (x + T - T_OFF <= W) & (y >= T_OFF) & (y + T - T_OFF <= H)),
                sx.eq(Mux(mx < lo_x, 0, Mux(mx > hi_x, W - SW, mx - lo_x))[:10] & ~3),
                sy.eq(Mux(my < lo_y, 0, Mux(my > hi_y, H - SH, my - lo_y))[:9]),
            ]
        # A head loaded before its pair was taken has its corner from the previous pair's offset:
        # taking a pair sends it through the head stage again (five cycles per pair, none per feature).
        with m.If(taking & busy):
            m.d.sync += [loaded.eq(1), turned.eq(0), multiplied.eq(0), summed.eq(0), moved.eq(0),
                         head_valid.eq(0)]
        empty = ~busy & ~fetched & ~fifo.r_rdy
        return SimpleNamespace(entry=head, valid=head_valid, loaded=loaded, fits=fits, sx=sx, sy=sy, taking=taking,
                               empty=empty)

    def _products(self, m, pairs, first, second):
        """``a · b`` of each of ``pairs``: the operands registered where ``first`` is high, the
        products where ``second`` is (in fabric registers, or those of ECP5 multiplier blocks with
        ``products="ecp5_dsp"``); returns the products' registers."""
        out = []
        for k, (a, b) in enumerate(pairs):
            if self.products == "ecp5_dsp":
                out.append(ecp5_product(m, f"linear_{k}", a, b, first, second)[:len(a) + len(b)].as_signed())
                continue
            ra, rb = Signal.like(a, name=f"linear_a{k}"), Signal.like(b, name=f"linear_b{k}")
            prod = Signal(signed(len(a) + len(b)), name=f"linear_p{k}")
            with m.If(first):
                m.d.sync += [ra.eq(a), rb.eq(b)]
            with m.If(second):
                m.d.sync += prod.eq(ra * rb)
            out.append(prod)
        return out

    def _align(self, m, job, out):
        """Register into ``out`` each SRAM word for the groups, template rows aligned to the feature.

        Of a template row's 3 words, its 8 pixels (from byte ``(x − T_OFF) % 4``) are sent as 2 words,
        with the row's second and third; search words as they are. Here once, not in every group (a
        64-bit multiplexer each). Returns the template rows still expected and the word's place in
        its row (both set when a job is taken) and whether the word in the response goes to a group.
        """
        resp = self.mem.resp
        prev = Signal(32, name="resp_prev")
        t_rows, t_col = Signal(range(T + 1), name="t_rows"), Signal(range(TEMPLATE_WORDS), name="t_col")
        in_template = t_rows != 0
        pair = Cat(prev, resp.payload)
        m.d.sync += out.eq(Mux(in_template, pair.bit_select((job.x - T_OFF)[:2] * 8, 32), resp.payload))
        with m.If(resp.valid):
            m.d.sync += prev.eq(resp.payload)
            with m.If(in_template):
                m.d.sync += t_col.eq(Mux(t_col == TEMPLATE_WORDS - 1, 0, t_col + 1))
                with m.If(t_col == TEMPLATE_WORDS - 1):
                    m.d.sync += t_rows.eq(t_rows - 1)
        return t_rows, t_col, resp.valid & ~(in_template & (t_col == 0))

    def _collect(self, m):
        """Matches leave in dispatch order, one group after the other: the count of the pair's matches."""
        G, grps, matches = self.groups, self._groups, self.matches
        out = Signal(range(max(G, 2)))               # group whose match leaves next
        frame_count = Signal(16)
        m.d.comb += [matches.valid.eq(_select(out, [grp.result.valid for grp in grps])),
                     matches.payload.eq(_select(out, [grp.result.payload.as_value() for grp in grps]))]
        m.d.comb += [grp.result.ready.eq(matches.ready & (out == j)) for j, grp in enumerate(grps)]
        with m.If(matches.valid & matches.ready):
            m.d.sync += [out.eq(Mux(out == G - 1, 0, out + 1)), self.matched.eq(self.matched + 1),
                         frame_count.eq(frame_count + 1)]
        with m.If(self.pair_done):
            m.d.sync += frame_count.eq(0)
        return frame_count

    def _dispatch(self, m, buf, head, frame_count):
        """The pair's states: scan the head features, send each to the next group (its job, then its
        template and search words from the SRAM), drain."""
        G, WPR = self.groups, self.words_per_row
        t_frame = Signal(16)
        t_base, s_base = Signal(self.addr_bits), Signal(self.addr_bits)
        # The frame compares are registered: a 16-bit subtraction and compare in front of the SCAN
        # decision would lie on one path with the group's busy flag and the SRAM slice's ready.
        # `older`/`same` are the head's, computed as it is loaded (a pair taken reloads the head,
        # after t_frame has its new value); `ended` weighs the buffer's frame count of the cycle
        # before, with the new pair's frame when one is taken, so it can only be late.
        age = Signal(16)                             # head's frame minus the pair's, modulo 2¹⁶
        produced = Signal(16)                        # frames whose eof has arrived, minus the pair's
        older, same, ended = Signal(), Signal(), Signal()
        m.d.comb += [age.eq(head.entry.frame - t_frame),
                     produced.eq(buf.in_frame - Mux(head.taking, self.pair.payload.template_frame, t_frame))]
        with m.If(head.loaded):
            m.d.sync += [older.eq(age[15]), same.eq(age == 0)]
        m.d.sync += ended.eq((produced != 0) & ~produced[15])
        x, y = head.entry.x, head.entry.y

        nxt = Signal(range(max(G, 2)))               # group the next feature goes to (1 bit at least)
        job = Signal(JobLayout())
        grps = self._groups
        free = _select(nxt, [grp.free for grp in grps])           # of group `nxt`
        loading = _select(nxt, [grp.loading for grp in grps])
        # The SRAM's words reach the groups through a register, with the choice of group: from `nxt`
        # through each group's word decision into its template memory's write was the whole ECP5
        # sensor's slowest path. A group's `loading` then falls a cycle later, and `nxt` moves after it.
        group_word, word_for = Signal(32, name="group_word"), Signal(G, name="group_word_for")
        t_rows, t_col, forward = self._align(m, job, group_word)
        m.d.sync += word_for.eq(Cat(*(forward & (nxt == j) for j in range(G))))
        for j, grp in enumerate(grps):
            m.d.comb += [grp.job.eq(job), grp.word.eq(group_word), grp.word_valid.eq(word_for[j])]
        m.d.comb += self.mem.resp.ready.eq(1)

        # Request addresses: 8 template rows of 3 words, then 32 search rows of 16 words.
        req = self.mem.req
        in_search = Signal()
        row, word = Signal(range(SH)), Signal(range(WORDS_PER_ROW))
        row_addr, search_addr = Signal(self.addr_bits), Signal(self.addr_bits)   # search_addr: first search row
        t_row, s_row = Signal(self.addr_bits), Signal(self.addr_bits)
        t_y = Signal(range(512))                     # the template's first row, y − T_OFF (it fits)
        m.d.comb += [req.payload.addr.eq(row_addr + word), req.payload.we.eq(0)]

        all_idle = Cat(*(grp.busy for grp in grps)) == 0

        head_ok = head.valid & ~older & same
        stale_now, skip_now, take_now = head.valid & older, head_ok & ~head.fits, head_ok & head.fits & free
        with m.FSM() as fsm:
            with m.State("IDLE"):
                with m.If(self.pair.valid):
                    m.d.sync += [t_frame.eq(self.pair.payload.template_frame),
                                 t_base.eq(self.pair.payload.template_base),
                                 s_base.eq(self.pair.payload.search_base)]
                    m.next = "SCAN"
            with m.State("SCAN"):
                with m.If(stale_now):
                    m.d.sync += self.stale.eq(self.stale + 1)
                with m.Elif(skip_now):
                    m.d.sync += self.skipped.eq(self.skipped + 1)
                with m.Elif(take_now):
                    m.d.sync += [job.x.eq(x), job.y.eq(y), job.sx.eq(head.sx), job.sy.eq(head.sy),
                                 t_y.eq(y - T_OFF), in_search.eq(0), row.eq(0), word.eq(0),
                                 t_rows.eq(T), t_col.eq(0)]
                    m.next = "START"
                with m.Elif((head.valid & ~older & ~same) | (head.empty & ended)):
                    m.next = "DRAIN"
            # The first template and search rows' addresses from the registered job, the products in
            # START and the sums in ADDRESS: a multiply and its adds do not fit one cycle, nor one with
            # the buffer read or the SRAM's ready. The products by the constant row pitch are shifts
            # and adds (for 640 pixels, 160 = 128 + 32: one adder), not a multiplier block, the far
            # end of the whole ECP5 sensor's slowest path.
            with m.State("START"):
                m.d.sync += [t_row.eq(times(t_y, WPR)), s_row.eq(times(job.sy, WPR))]
                m.next = "ADDRESS"
            with m.State("ADDRESS"):
                m.d.sync += [row_addr.eq(t_base + t_row + ((job.x - T_OFF) >> 2)),
                             search_addr.eq(s_base + s_row + (job.sx >> 2))]
                m.next = "FETCH"
            with m.State("FETCH"):
                last_word = Mux(in_search, WORDS_PER_ROW - 1, TEMPLATE_WORDS - 1)
                last_row = Mux(in_search, SH - 1, T - 1)
                with m.If(req.ready):
                    m.d.sync += word.eq(word + 1)
                    with m.If(word == last_word):
                        m.d.sync += [word.eq(0), row.eq(row + 1), row_addr.eq(row_addr + WPR)]
                        with m.If(row == last_row):
                            m.d.sync += row.eq(0)
                            with m.If(~in_search):
                                m.d.sync += [in_search.eq(1), row_addr.eq(search_addr)]
                            with m.Else():
                                m.next = "WAIT"
            with m.State("WAIT"):                    # the group has all its words before the next job
                with m.If(~loading):
                    m.d.sync += nxt.eq(Mux(nxt == G - 1, 0, nxt + 1))
                    m.next = "SCAN"
            with m.State("DRAIN"):
                with m.If(all_idle):
                    # Every group is idle, so no match is being taken now.
                    m.d.sync += [self.frame_matches.eq(frame_count), self.template_frame.eq(t_frame)]
                    m.next = "IDLE"

        # Plain expressions of the state, not comb statements in the FSM (see hdl/ssd_group.py).
        scan = fsm.ongoing("SCAN")
        m.d.comb += [
            self.pair.ready.eq(fsm.ongoing("IDLE")),
            head.taking.eq(fsm.ongoing("IDLE") & self.pair.valid),
            req.valid.eq(fsm.ongoing("FETCH")),
            self.pair_done.eq(fsm.ongoing("DRAIN") & all_idle),
        ]
        with m.If(scan & (stale_now | skip_now | take_now)):
            m.d.sync += head.valid.eq(0)
        # One cycle after pair_done, so that template_frame and frame_matches are already updated.
        m.d.sync += self.done.eq(self.pair_done)
        m.d.comb += [grp.start.eq(fsm.ongoing("START") & (nxt == j)) for j, grp in enumerate(grps)]


def _select(index, values):
    """``values[index]`` as one OR of masked terms (an expression, so never X under Icarus at time 0)."""
    result = 0
    for j, value in enumerate(values):
        result = result | Mux(index == j, value, 0)
    return result
