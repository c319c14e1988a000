"""A group of SSD processing elements: one feature's template against its search area.

Spec: ``docs/matcher.md``; golden model ``hdl/model/matcher.py``; the dispatcher that feeds groups
is ``hdl/matcher.py``.
"""

from functools import partial
from types import SimpleNamespace

from amaranth import Cat, Const, Module, Mux, Signal, signed
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from heliovision.hdl.dsp48 import LANES as DSP48_LANES
from heliovision.hdl.dsp48 import DSP48Differences
from heliovision.hdl.ecp5_multiplier import ECP5Multiplier
from heliovision.hdl.model.matcher import NEIGHBOURS, NU, NV, SH, SSD_BITS, SSD_NONE, SW, T_OFF, T
from heliovision.hdl.pipeline import registered

WORDS_PER_ROW = SW // 4          # 16 SRAM words per search-area row
TEMPLATE_WORDS = 3               # SRAM words an 8-pixel template row spans at most
ROW_WORDS = T // 4               # words of a template row aligned to its first pixel, as a group takes it


class JobLayout(data.StructLayout):
    """A feature to match and the top-left corner of its search area."""

    def __init__(self):
        super().__init__({"x": 10, "y": 9, "sx": 10, "sy": 9})


class MatchLayout(data.StructLayout):
    """A match record: feature (x, y) of frame k at (x2, y2) in frame k+1, with its quality fields."""

    def __init__(self):
        fields = {"x": 10, "y": 9, "x2": 10, "y2": 9}
        fields.update({name: SSD_BITS for name in ("ssd", "second", *NEIGHBOURS)})
        super().__init__(fields)


#: ways of forming a squared difference (``SSDGroup(squares=…)``)
SQUARES = ("table", "multiplier", "ecp5_dsp", "dsp48_table")


def group_geometry(lanes):
    """``(groups of positions per row, search words read per cycle)`` for ``lanes`` positions per cycle."""
    if lanes not in (4, 8, 16):
        raise ValueError("lanes must be 4, 8 or 16")
    return -(-NU // lanes), lanes // 4 + 2


def _halfway(lanes):
    """The level registered in a ``lanes``-wide tree of minima: its levels split 1+1, 2+1, 2+2."""
    return ((lanes - 1).bit_length() - 1) // 2


def _argmin(m, items, name, register_level=None):
    """Tree minimum of ``(value, valid, index)`` triples; of equal values the earlier item wins.

    Every node is a named signal: nested expressions would be emitted again at each use. The nodes of
    level ``register_level`` (0 = the first compares), if given, are registers: the tree takes one cycle
    more and that much less logic per cycle.
    """
    level = 0
    while len(items) > 1:
        domain = m.d.sync if level == register_level else m.d.comb
        paired = []
        for k, (a, b) in enumerate(zip(items[0::2], items[1::2])):
            at = f"{name}_{level}_{k}"
            node = (Signal.like(a[0], name=f"{at}_min"), Signal(name=f"{at}_valid"),
                    Signal.like(a[2], name=f"{at}_index"))
            take_b = b[1] & (~a[1] | (b[0] < a[0]))
            domain += [node[0].eq(Mux(take_b, b[0], a[0])), node[1].eq(a[1] | b[1]),
                       node[2].eq(Mux(take_b, b[2], a[2]))]
            paired.append(node)
        items = paired + ([items[-1]] if len(items) % 2 else [])
        level += 1
    return items[0]


class SSDGroup(wiring.Component):
    """``lanes`` processing elements sharing one template and one search area.

    Each cycle the group reads one search-area row segment, ``lanes + 7`` pixels from a word
    boundary, from ``lanes/4 + 2`` copies of the search memory (one block RAM each), and adds one
    template row's 8 squared differences to each of ``lanes`` horizontally adjacent positions.
    Pass 1 visits rows of positions v = 0…24, groups of ``lanes`` positions, template rows 0…7:
    ``25 · ⌈57/lanes⌉ · 8`` cycles (3,000 for 4 lanes, the paper's figure), keeping the running
    minimum (first in raster order) and storing every SSD. Pass 2 reads the stored surface back,
    ``lanes`` SSDs per cycle, for the second-best score; pass 3 reads the minimum's eight neighbours.
    Template and search area are double-buffered: the next job loads while one is computed, so a
    group takes its passes' time per feature, not the load's as well.

    Parameters
    ----------
    lanes : int
        Template positions computed per cycle: 4 (the paper's group of four), 8 or 16.
    squares : str
        How the ``8 · lanes`` squared differences per cycle are formed: ``"table"``, read from
        block-RAM tables of the 511 squares of a difference, two per table (its two ports); or
        ``"multiplier"``, one multiplier (DSP48) each, registered on both sides (2 cycles more per
        feature); or ``"ecp5_dsp"``, the same cycles with the three registers inside an ECP5
        ``MULT18X18D`` (``hdl/ecp5_multiplier.py``; for the ECP5 flow); or ``"dsp48_table"``,
        tables as ``"table"`` with the differences formed four at a time in Virtex-4 DSP48 slices
        (``hdl/dsp48.py``; for the Virtex-4 flow: 2 slices per lane instead of 72 LUTs). Same values.

    Attributes
    ----------
    job : In(JobLayout())
        Taken at ``start``.
    start : In(1)
        Pulse while ``free``: take ``job`` and load its template and search area from ``word``.
    word, word_valid : In(32), In(1)
        The words of the job, in order: 8 template rows of 2 words, pixels ``x − 4 … x + 3`` of
        the row (aligned by the dispatcher, once for all groups), then the search area's 32 rows of
        16 SRAM words from word ``sx / 4``.
    loading : Out(1)
        Words of the job are still expected.
    free : Out(1)
        A job may start: the loader is idle and a bank is free (the job before may still be
        computed).
    busy : Out(1)
        A job is loading, loaded, being computed, or its result is not taken yet.
    result : Out(stream.Signature(MatchLayout()))
    """

    def __init__(self, lanes=4, squares="table"):
        if squares not in SQUARES:
            raise ValueError(f"squares must be one of {', '.join(SQUARES)}, not {squares!r}")
        self.lanes, self.squares = lanes, squares
        self.n_groups, self.ports = group_geometry(lanes)
        super().__init__({
            "job": In(JobLayout()), "start": In(1), "word": In(32), "word_valid": In(1),
            "loading": Out(1), "free": Out(1), "busy": Out(1), "result": Out(stream.Signature(MatchLayout())),
        })

    def elaborate(self, platform):
        m = Module()
        job = Signal(JobLayout())                   # the job being computed
        mem = self._memories(m)
        load = self._loader(m, mem)
        p1 = self._pass1(m, mem)
        p2 = self._pass2(m, mem, p1)
        p3 = self._neighbours(m, mem, p1, p2)
        computing = self._compute_control(m, job, mem, p1, p2, p3, load)
        self._load_control(m, load, computing)
        res = self.result
        m.d.comb += [
            res.payload.x.eq(job.x), res.payload.y.eq(job.y),
            res.payload.x2.eq(job.sx + p1.bu + T_OFF), res.payload.y2.eq(job.sy + p1.bv + T_OFF),
            res.payload.ssd.eq(p1.best), res.payload.second.eq(p2.second),
        ]
        m.d.comb += [getattr(res.payload, k).eq(reg) for k, reg in zip(NEIGHBOURS, p3.nb)]
        return m

    def _memories(self, m):
        """The template, the search area (one block RAM per read port) and the SSD surface."""
        # Template and search area twice (banks selected by the top address bit): one job loads while
        # the one before is computed.
        m.submodules.template = tmem = Memory(shape=8 * T, depth=2 * T, init=[])
        m.submodules.search = smem = Memory(shape=32, depth=2 * SH * WORDS_PER_ROW, init=[])
        m.submodules.surface = fmem = Memory(shape=self.lanes * SSD_BITS, depth=NV * self.n_groups, init=[])
        # Local names first: Amaranth names a port's signals (and a signal) after the variable it is
        # assigned to, and the waveforms should show them.
        t_wr, s_wr, f_wr = tmem.write_port(), smem.write_port(), fmem.write_port()
        t_rd, f_rd = tmem.read_port(), fmem.read_port()
        s_rd = [smem.read_port() for _ in range(self.ports)]     # the byte-window copies of the search area
        f_addr = Signal(range(NV * self.n_groups))
        bank = Signal()                             # the bank being computed; the other one loads
        return SimpleNamespace(t_wr=t_wr, s_wr=s_wr, f_wr=f_wr, t_rd=t_rd, f_rd=f_rd, s_rd=s_rd, f_addr=f_addr,
                               bank=bank)

    def _loader(self, m, mem):
        """Loading into the bank not computed: a template row's two words into one entry, search words
        as they are."""
        ld = SimpleNamespace(job=Signal(JobLayout(), name="ld_job"),
                             row=Signal(range(SH), name="ld_row"), word=Signal(range(WORDS_PER_ROW), name="ld_word"),
                             search=Signal(name="ld_search"), t_acc=Signal(32, name="t_acc"),
                             s_addr=Signal(range(SH * WORDS_PER_ROW), name="s_addr"), full=Signal(name="ld_full"))
        m.d.comb += [
            mem.t_wr.addr.eq(Cat(ld.row[:3], ~mem.bank)), mem.s_wr.addr.eq(Cat(ld.s_addr, ~mem.bank)),
            mem.s_wr.data.eq(self.word),
            mem.t_wr.data.eq(Cat(ld.t_acc, self.word)),
            mem.t_wr.en.eq(self.loading & self.word_valid & ~ld.search & (ld.word == ROW_WORDS - 1)),
            mem.s_wr.en.eq(self.loading & self.word_valid & ld.search),
        ]
        return ld

    def _pass1(self, m, mem):
        """Pass 1: every SSD of the search area into the surface memory, and the first minimum."""
        L, G = self.lanes, self.n_groups
        lane_shift = L.bit_length() - 1
        delayed = partial(registered, m)
        # Stage 0: the position counters address the memories.
        v, g, r = Signal(range(NV)), Signal(range(G)), Signal(range(T))
        issuing = Signal()
        rows = Signal(range(SH + T))
        m.d.comb += rows.eq(v + r)
        for j, port in enumerate(mem.s_rd):
            m.d.comb += port.addr.eq(Cat(((rows << 4) + (g << (lane_shift - 2)) + j)[:9], mem.bank))
        m.d.comb += mem.t_rd.addr.eq(Cat(r, mem.bank))

        s0 = [delayed(f"s0_{n}", val) for n, val in (("valid", issuing), ("v", v), ("g", g), ("r", r))]
        # Stage 0b: the row segment and template row are out of the memories and registered (a block
        # RAM's output is slow); stage 1: their differences are registered, and squared in stage 1b.
        # The square of the signed difference needs no absolute value.
        seg, row = Signal(8 * (L + 7), name="segment"), Signal(8 * T, name="template_row")
        with m.If(s0[0]):                    # idle stages hold still: less switching (and simulating)
            m.d.sync += [seg.eq(Cat(*(port.data for port in mem.s_rd))), row.eq(mem.t_rd.data)]
        s1 = [delayed(f"s1_{n}", val) for n, val in zip(("valid", "v", "g", "r"), s0)]
        ad = [[Signal(signed(9), name=f"d_{ln}_{c}") for c in range(T)] for ln in range(L)]
        sq = [[Signal(16, name=f"sq_{ln}_{c}") for c in range(T)] for ln in range(L)]
        s1b = [delayed(f"s1b_{n}", val) for n, val in zip(("valid", "v", "g", "r"), s1)]
        self._differences(m, [(seg.word_select(ln + c, 8), row.word_select(c, 8)) for ln in range(L) for c in range(T)],
                          [d for lane in ad for d in lane], s1[0])
        sq_stage, sq_valids = self._squares(m, [d for lane in ad for d in lane], [q for lane in sq for q in lane], s1b)
        s2 = [delayed(f"s2_{n}", val) for n, val in zip(("valid", "v", "g", "r"), sq_stage)]
        # Stage 2: the squares are registered once more (a block RAM's or a multiplier's output and
        # an adder tree do not fit one cycle); stage 2b: one template row's contribution per lane.
        sq2 = [[Signal(16, name=f"sq2_{ln}_{c}") for c in range(T)] for ln in range(L)]
        with m.If(s2[0]):
            m.d.sync += [dst.eq(src) for lane2, lane in zip(sq2, sq) for dst, src in zip(lane2, lane)]
        s2b = [delayed(f"s2b_{n}", val) for n, val in zip(("valid", "v", "g", "r"), s2)]
        row_sum = [Signal(19, name=f"row_sum_{ln}") for ln in range(L)]
        for ln in range(L):
            with m.If(s2b[0]):
                m.d.sync += row_sum[ln].eq(sum(sq2[ln]))
        s3_valid, s3_v, s3_g, s3_r = (delayed(f"s3_{n}", val) for n, val in zip(("valid", "v", "g", "r"), s2b))
        # Stage 3: accumulate over the template rows; after row 7 the lane's SSD is complete.
        acc = [Signal(SSD_BITS, name=f"acc_{ln}") for ln in range(L)]
        done4, v4, g4 = Signal(), Signal(range(NV)), Signal(range(G))
        ssd4 = [Signal(SSD_BITS, name=f"ssd4_{ln}") for ln in range(L)]
        m.d.sync += done4.eq(s3_valid & (s3_r == T - 1))
        with m.If(s3_valid):
            m.d.sync += [v4.eq(s3_v), g4.eq(s3_g)]
            for ln in range(L):
                total = Mux(s3_r == 0, 0, acc[ln]) + row_sum[ln]
                m.d.sync += [acc[ln].eq(total), ssd4[ln].eq(total)]
        # Stage 4: store the surface and keep the first minimum in raster order.
        best, bu, bv = Signal(SSD_BITS), Signal(range(NU)), Signal(range(NV))
        lane_ok = [Signal(name=f"lane_ok_{ln}") for ln in range(L)]
        m.d.comb += [ok.eq(((g4 << lane_shift) + ln) < NU) for ln, ok in enumerate(lane_ok)]
        lanes = [(ssd4[ln], lane_ok[ln], Const(ln, range(L))) for ln in range(L)]
        m.d.comb += [mem.f_wr.data.eq(Cat(*ssd4)), mem.f_wr.en.eq(done4)]
        with m.If(done4):
            m.d.sync += mem.f_addr.eq(mem.f_addr + 1)
        # Stage 5: the lanes' tree of minima is registered halfway down (4b) and at its minimum (5)
        # before it meets the running minimum (timing).
        tree = _argmin(m, lanes, "pass1", _halfway(L))
        done4b, v4b, g4b, addr4b = (delayed(f"pass1b_{n}", val) for n, val in
                                    zip(("done", "v", "g", "addr"), (done4, v4, g4, mem.f_addr)))
        done5, lmin, lvalid, lidx, v5, g5, addr5 = (
            delayed(f"pass1_{n}", val) for n, val in zip(("done", "min", "valid", "index", "v", "g", "addr"),
                                                         (done4b, *tree, v4b, g4b, addr4b)))
        best_addr = Signal.like(mem.f_addr, name="best_addr")         # the surface word of the minimum
        with m.If(done5 & lvalid & (lmin < best)):
            m.d.sync += [best.eq(lmin), bu.eq((g5 << lane_shift) | lidx), bv.eq(v5), best_addr.eq(addr5)]
        # The last SSDs have left stage 5 when every stage is idle.
        drained = ~issuing & ~s0[0] & ~s1[0] & ~s1b[0] & ~s2[0] & ~s2b[0] & ~s3_valid & ~done4 & ~done4b & ~done5
        for valid in sq_valids:
            drained &= ~valid
        return SimpleNamespace(v=v, g=g, r=r, issuing=issuing, best=best, bu=bu, bv=bv, best_addr=best_addr,
                               drained=drained)

    def _pass2(self, m, mem, p1):
        """Pass 2: the stored surface, one word (lanes SSDs) per cycle, for ``second``.

        Which lanes lie outside the minimum's 3 × 3 neighbourhood depends only on the position
        counters: it is decided in the cycle of the read and follows the word down the pipeline. The
        word is registered out of the RAM (q2), the lanes' tree of minima halfway down (q3) and its
        minimum (q4) before it meets `second` (timing).
        """
        L, G = self.lanes, self.n_groups
        lane_shift = L.bit_length() - 1
        delayed = partial(registered, m)
        v2, g2 = Signal(range(NV)), Signal(range(G))
        # The read position relative to the minimum is counted, not subtracted: lane 0's column
        # offset pu = (g2 << lane_shift) − bu and the row offset pv = v2 − bv, so every distance
        # decision below is a comparison with a constant (timing).
        pu, pv = Signal(signed(8)), Signal(signed(7))
        reading = Signal()
        q1_valid = delayed("q1_valid", reading)
        q2_valid = delayed("q2_valid", q1_valid)
        q3_valid = delayed("q3_valid", q2_valid)
        q4_valid = delayed("q4_valid", q3_valid)
        m.d.comb += [mem.f_wr.addr.eq(mem.f_addr), mem.f_rd.addr.eq(mem.f_addr)]
        word = Signal.like(mem.f_rd.data, name="surface_word")
        word_load = Signal()                        # the word out of the RAM is pass 2's or pass 3's
        with m.If(q1_valid | word_load):
            m.d.sync += word.eq(mem.f_rd.data)
        second = Signal(SSD_BITS)
        cands = []
        for ln in range(L):
            inside = g2 <= (NU - 1 - ln) >> lane_shift                  # (g2 << lane_shift) + ln < NU
            ok = delayed(f"ok_{ln}", inside)
            far = delayed(f"far_{ln}", (pu < -1 - ln) | (pu > 1 - ln) | (pv < -1) | (pv > 1))
            val = word.word_select(ln, SSD_BITS)
            cands.append((val, delayed(f"cand_{ln}", ok & far), Const(0, 1)))
        smin, svalid, _ = (delayed(f"pass2_{n}", val) for n, val in zip(("min", "valid", "index"),
                                                                         _argmin(m, cands, "pass2", _halfway(L))))
        with m.If(q4_valid & svalid & (smin < second)):
            m.d.sync += second.eq(smin)
        drained = ~reading & ~q1_valid & ~q2_valid & ~q3_valid & ~q4_valid
        return SimpleNamespace(v2=v2, g2=g2, pu=pu, pv=pv, reading=reading, second=second, word=word,
                               word_load=word_load, drained=drained)

    def _neighbours(self, m, mem, p1, p2):
        """Pass 3: the minimum's eight neighbours, one surface read each, in ``NEIGHBOURS`` order.

        Each neighbour's word address and lane follow from the minimum's word and lane; its SSD,
        or ``SSD_NONE`` where it lies outside the search area, is shifted into a chain of registers
        that holds the eight in order after the last: one lane multiplexer for all of them, not one
        per neighbour register (most of pass 2's logic when it kept them).
        """
        L, G = self.lanes, self.n_groups
        lane_shift = L.bit_length() - 1
        delayed = partial(registered, m)
        k = Signal(range(len(NEIGHBOURS)), name="nb_k")
        issuing = Signal(name="nb_issuing")
        # A constant table indexed by k, an expression (a comb Switch stays X under Icarus until k moves)
        eu, ev = (Cat(*(Const(d[axis], signed(2)) for d in NEIGHBOURS.values())).word_select(k, 2).as_signed()
                  for axis in (0, 1))
        col, row = p1.bu + eu, p1.bv + ev
        lane_at = p1.bu[:lane_shift] + eu            # −1 … L: the word before, this word, the word after
        lane, inside = Signal(range(L), name="nb_lane"), Signal(name="nb_inside")
        sent = Signal(name="nb_sent")               # mem.f_addr holds neighbour k − 1's word
        with m.If(issuing):
            m.d.sync += [mem.f_addr.eq(p1.best_addr + Mux(ev == 0, 0, Mux(ev[1], -G, G)) + (lane_at >> lane_shift)),
                         lane.eq(lane_at[:lane_shift]),
                         inside.eq((col >= 0) & (col < NU) & (row >= 0) & (row < NV)), k.eq(k + 1)]
            with m.If(k == len(NEIGHBOURS) - 1):
                m.d.sync += issuing.eq(0)
        m.d.sync += sent.eq(issuing)
        m.d.comb += p2.word_load.eq(delayed("nb_out", sent))        # the RAM's output, registered
        shift = delayed("nb_shift", p2.word_load)
        lane2, inside2 = (delayed(f"nb_{n}2", delayed(f"nb_{n}1", val))
                          for n, val in (("lane", lane), ("inside", inside)))
        nb = [Signal(SSD_BITS, name=name) for name in NEIGHBOURS]
        with m.If(shift):
            m.d.sync += [a.eq(b) for a, b in zip(nb, nb[1:])]
            m.d.sync += nb[-1].eq(Mux(inside2, p2.word.word_select(lane2, SSD_BITS), SSD_NONE))
        drained = ~issuing & ~sent & ~p2.word_load & ~shift
        return SimpleNamespace(k=k, issuing=issuing, nb=nb, drained=drained)

    def _load_control(self, m, ld, computing):
        """The loader's states: take a job, load it into the free bank, hand it to the computing side."""
        with m.FSM(name="fsm_load") as fsm:
            with m.State("IDLE"):
                with m.If(self.start):
                    m.d.sync += [ld.job.eq(self.job), ld.row.eq(0), ld.word.eq(0), ld.search.eq(0), ld.s_addr.eq(0)]
                    m.next = "LOAD"
            with m.State("LOAD"):
                with m.If(self.word_valid):
                    m.d.sync += ld.word.eq(ld.word + 1)
                    with m.If(~ld.search):
                        m.d.sync += ld.t_acc.eq(self.word)
                        with m.If(ld.word == ROW_WORDS - 1):
                            m.d.sync += [ld.word.eq(0), ld.row.eq(ld.row + 1)]
                            with m.If(ld.row == T - 1):
                                m.d.sync += [ld.search.eq(1), ld.row.eq(0)]
                    with m.Else():
                        m.d.sync += ld.s_addr.eq(ld.s_addr + 1)
                        with m.If(ld.s_addr == SH * WORDS_PER_ROW - 1):
                            m.next = "FULL"
            with m.State("FULL"):                   # until the computing side takes the bank
                with m.If(~computing):
                    m.next = "IDLE"
        # Plain expressions of registers, never comb statements inside the FSM: Icarus does not
        # evaluate those at time 0, and they stay X until an input of theirs changes.
        m.d.comb += [ld.full.eq(fsm.ongoing("FULL")), self.loading.eq(fsm.ongoing("LOAD")),
                     self.free.eq(fsm.ongoing("IDLE"))]

    def _compute_control(self, m, job, mem, p1, p2, p3, ld):
        """The computing side's states: take a loaded bank, pass 1, pass 2, the neighbours, offer the
        result. Returns its flag of a job in hand."""
        L, G = self.lanes, self.n_groups
        res = self.result
        with m.FSM(name="fsm_compute") as fsm:
            with m.State("IDLE"):
                with m.If(ld.full):
                    m.d.sync += [job.eq(ld.job), mem.bank.eq(~mem.bank),
                                 p1.issuing.eq(1), p1.v.eq(0), p1.g.eq(0), p1.r.eq(0), mem.f_addr.eq(0),
                                 p1.best.eq(SSD_NONE), p1.bu.eq(0), p1.bv.eq(0)]
                    m.next = "PASS1"
            with m.State("PASS1"):
                with m.If(p1.issuing):
                    m.d.sync += p1.r.eq(p1.r + 1)
                    with m.If(p1.r == T - 1):
                        m.d.sync += [p1.r.eq(0), p1.g.eq(p1.g + 1)]
                        with m.If(p1.g == G - 1):
                            m.d.sync += [p1.g.eq(0), p1.v.eq(p1.v + 1)]
                            with m.If(p1.v == NV - 1):
                                m.d.sync += p1.issuing.eq(0)
                with m.If(p1.drained):
                    m.d.sync += [p2.reading.eq(1), mem.f_addr.eq(0), p2.v2.eq(0), p2.g2.eq(0),
                                 p2.second.eq(SSD_NONE), p2.pu.eq(-p1.bu), p2.pv.eq(-p1.bv)]
                    m.next = "PASS2"
            with m.State("PASS2"):
                with m.If(p2.reading):
                    m.d.sync += [mem.f_addr.eq(mem.f_addr + 1), p2.g2.eq(p2.g2 + 1), p2.pu.eq(p2.pu + L)]
                    with m.If(p2.g2 == G - 1):
                        m.d.sync += [p2.g2.eq(0), p2.v2.eq(p2.v2 + 1), p2.pu.eq(-p1.bu), p2.pv.eq(p2.pv + 1)]
                        with m.If(p2.v2 == NV - 1):
                            m.d.sync += p2.reading.eq(0)
                with m.If(p2.drained):
                    m.d.sync += [p3.issuing.eq(1), p3.k.eq(0)]
                    m.next = "NEIGHBOURS"
            with m.State("NEIGHBOURS"):
                with m.If(p3.drained):
                    m.d.sync += res.valid.eq(1)
                    m.next = "RESULT"
            with m.State("RESULT"):
                with m.If(res.ready):
                    m.d.sync += res.valid.eq(0)
                    m.next = "IDLE"
        computing = Signal()
        m.d.comb += [computing.eq(~fsm.ongoing("IDLE")), self.busy.eq(computing | ~self.free)]
        return computing

    def _differences(self, m, pairs, diffs, en):
        """Register ``diffs[k] = a − b`` of each of the ``pairs`` of bytes where ``en`` is high: in the
        fabric, or with ``"dsp48_table"`` as ``a − b + 256`` (the top bit inverted) in DSP48 slices."""
        if self.squares != "dsp48_table":
            with m.If(en):
                m.d.sync += [d.eq(a - b) for d, (a, b) in zip(diffs, pairs)]
            return
        for k in range(0, len(pairs), DSP48_LANES):
            m.submodules[f"differences_{k // DSP48_LANES}"] = block = DSP48Differences()
            m.d.comb += [block.en.eq(en), *(d.eq(block.d[j]) for j, d in enumerate(diffs[k:k + DSP48_LANES]))]
            for j, (a, b) in enumerate(pairs[k:k + DSP48_LANES]):
                m.d.comb += [block.a[j].eq(a), block.b[j].eq(b)]

    def _squares(self, m, diffs, squares, stage):
        """Register ``squares[k] = diffs[k]²`` from the ``diffs`` of pipeline stage ``stage`` (its
        ``(valid, v, g, r)``); returns the stage whose cycle the squares are registered in and the valid
        flags of the stages added here.

        A table's read is that register: the squares are registered as ``stage`` ends. A multiplier
        (a DSP site, away from the group's logic) gets a register on each side, so that neither route
        shares a cycle with the multiplication: two stages more (timing).
        """
        if self.squares in ("multiplier", "ecp5_dsp"):
            sc = [registered(m, f"s1c_{n}", val) for n, val in zip(("valid", "v", "g", "r"), stage)]
            sd = [registered(m, f"s1d_{n}", val) for n, val in zip(("valid", "v", "g", "r"), sc)]
            if self.squares == "ecp5_dsp":            # the same three registers, inside the block
                for k, (d, sq) in enumerate(zip(diffs, squares)):
                    m.submodules[f"square_{k}"] = block = ECP5Multiplier()
                    m.d.comb += [block.a.eq(d), block.b.eq(d), block.en.eq(Cat(stage[0], sc[0], sd[0])),
                                 sq.eq(block.p[:16])]
                return sd, [sc[0], sd[0]]
            near = [Signal.like(d, name=f"mul_in_{k}") for k, d in enumerate(diffs)]
            product = [Signal.like(sq, name=f"mul_out_{k}") for k, sq in enumerate(squares)]
            with m.If(stage[0]):
                m.d.sync += [dst.eq(d) for dst, d in zip(near, diffs)]
            with m.If(sc[0]):
                m.d.sync += [p.eq(d * d) for p, d in zip(product, near)]
            with m.If(sd[0]):
                m.d.sync += [sq.eq(p) for sq, p in zip(squares, product)]
            return sd, [sc[0], sd[0]]
        en = stage[0]
        # The table is addressed by the difference's 9 bits (two's complement, or biased by 256 from the
        # DSP48s): 511 squares, 8 kbit. A block RAM has two read ports, so one table serves two
        # differences; "block" keeps synthesis from building the table out of LUTs.
        init = [d * d for d in range(256)] + [0] + [d * d for d in range(255, 0, -1)]   # −256 cannot occur
        if self.squares == "dsp48_table":
            init = init[256:] + init[:256]           # entry i is (i − 256)²: i = 0 cannot occur
        for k in range(0, len(diffs), 2):
            table = Memory(shape=16, depth=512, init=init, attrs={"ram_style": "block"})
            m.submodules[f"squares_{k // 2}"] = table
            for d, sq in zip(diffs[k:k + 2], squares[k:k + 2]):
                port = table.read_port()
                m.d.comb += [port.addr.eq(d.as_unsigned()), port.en.eq(en), sq.eq(port.data)]
        return stage, []
