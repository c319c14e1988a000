"""Harris feature detector, 1 pixel per clock. Spec: ``docs/harris.md``; model ``hdl/model/harris.py``.

Three stages, each behind a 3×3 window generator: gradient products, the response from the summed
products, and non-maximum suppression with the feature output.
"""

import functools
import operator

from amaranth import Cat, Const, Module, Mux, Signal, signed
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out, connect

from heliovision.hdl.banked_fifo import BankedFIFO
from heliovision.hdl.ecp5_multiplier import check_products, ecp5_product
from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
from heliovision.hdl.model import harris as spec
from heliovision.hdl.pipeline import Pipeline, registered_below
from heliovision.hdl.pixel import check_geometry, pixel_stream
from heliovision.hdl.skid import SkidBuffer
from heliovision.hdl.window import WindowGenerator, WindowLayout

#: Width of ``frame_features``: it holds the pixel count of the largest frame (1024 × 512 = 2^19, so
#: 20 bits), so it cannot wrap even without NMS, where every pixel may be a feature (16 bits wrapped
#: at 65,536 of the up to 508k features of such a frame).
FRAME_FEATURES_BITS = (MAX_WIDTH * MAX_HEIGHT).bit_length()


class ProductLayout(data.StructLayout):
    """Reduced gradient products of one pixel and whether they are defined there."""

    def __init__(self):
        super().__init__({"xx": 12, "yy": 12, "xy": signed(13), "valid": 1})


class FeatureLayout(data.StructLayout):
    """The paper's 32-bit feature word: ``strength[31:19] | x[18:9] | y[8:0]``."""

    def __init__(self):
        super().__init__({"y": 9, "x": 10, "strength": spec.STRENGTH_BITS})


class FeatureRecord(data.StructLayout):
    """A feature, or with ``eof`` set (and a zero word) the end of a frame's features."""

    def __init__(self):
        super().__init__({"word": FeatureLayout(), "eof": 1})


def _signed(v):
    """An unsigned value as a non-negative signed one, one bit wider."""
    return Cat(v, Const(0, 1)).as_signed()


class HarrisProducts(wiring.Component):
    """Gradients (Eqs. 1, 2) of each 3×3 window, reduced, squared and multiplied.

    With ``products="ecp5_dsp"`` its three products are ECP5 multiplier blocks whose input registers
    are stage 2's operands and whose output registers are stage 3's products, as in
    :class:`HarrisResponse`."""

    def __init__(self, width, height, products="fabric"):
        self.products = products
        super().__init__({
            "i": In(stream.Signature(WindowLayout(8, 3, width, height))),
            "o": Out(pixel_stream(ProductLayout())),
        })

    def elaborate(self, platform):
        m = Module()
        p = Pipeline(m, self.i, self.o)
        w = self.i.payload
        t = [[_signed(w.taps[r][c]) for c in range(3)] for r in range(3)]
        gv_sum, gh_sum = sum(t[r][2] - t[r][0] for r in range(3)), sum(t[0][c] - t[2][c] for c in range(3))
        # Three stages: the gradients, the operands, the products. The gradients are registered
        # before the operands (timing: in the whole ECP5 sensor, with the gradients' adders in front
        # of the multiplier blocks' input registers, the route to a block 33 columns away made the
        # slowest path, 96.4 MHz).
        s1 = p.stage(gv=gv_sum, gh=gh_sum, valid=w.inside, sof=w.sof, eol=w.eol)
        gv, gh = s1.gv >> spec.GRAD_SHIFT, s1.gh >> spec.GRAD_SHIFT
        if self.products == "ecp5_dsp":
            # The blocks' input registers are stage 2's operands, their output registers stage 3's
            # products: in the whole ECP5 sensor a block placed 42 columns from fabric registers on
            # either side of it was the slowest path.
            xx, yy, xy = (ecp5_product(m, f"{n}_product", a, b, p.en, p.en)
                          for n, a, b in (("xx", gv, gv), ("yy", gh, gh), ("xy", gv, gh)))
            s2 = p.stage(valid=s1.valid, sof=s1.sof, eol=s1.eol)
            s3 = p.stage(valid=s2.valid, sof=s2.sof, eol=s2.eol)
        else:
            s2 = p.stage(gv=gv, gh=gh, valid=s1.valid, sof=s1.sof, eol=s1.eol)
            s3 = p.stage(xx=s2.gv * s2.gv, yy=s2.gh * s2.gh, xy=s2.gv * s2.gh, valid=s2.valid, sof=s2.sof,
                         eol=s2.eol)
            xx, yy, xy = s3.xx, s3.yy, s3.xy
        keep = s3.valid.replicate(16)
        p.output(data=Cat((xx >> spec.PROD_SHIFT)[:12] & keep[:12],
                          (yy >> spec.PROD_SHIFT)[:12] & keep[:12],
                          (xy >> spec.PROD_SHIFT)[:13] & keep[:13], s3.valid),
                 sof=s3.sof, eol=s3.eol)
        return m


class HarrisResponse(wiring.Component):
    """Harris strength of each pixel from the 3×3 sums of its neighbours' products.

    With ``products="ecp5_dsp"`` its three products are ECP5 multiplier blocks whose input and output
    registers are the stages on either side of them (``hdl/ecp5_multiplier.py``): the same values and
    latency, no route to or from a block in the cycle of its multiplication."""

    def __init__(self, width, height, products="fabric"):
        self.products = products
        super().__init__({
            "i": In(stream.Signature(WindowLayout(ProductLayout(), 3, width, height))),
            "o": Out(pixel_stream(spec.STRENGTH_BITS)),
        })

    def elaborate(self, platform):
        m = Module()
        # The stages move only when the output may move (they do not fill a bubble while it is
        # stalled): the stall then comes from the next slice's register alone, not through the
        # output's valid, on its way to the sum window's step (timing: with that window not reading
        # ahead, the path on into its line buffer's address was the ECP5 sensor's slowest, 87.6 MHz).
        p = Pipeline(m, self.i, self.o, hold=~self.o.ready)
        w = self.i.payload
        cells = [w.taps[r][c] for r in range(3) for c in range(3)]
        defined = w.inside
        for cell in cells:
            defined = defined & cell.valid
        # Nine-term sums in two stages (three row sums, then their sum): one adder tree of nine
        # 12-bit terms does not fit a 100 MHz cycle.
        rows = {f"{k}{r}": sum(getattr(w.taps[r][c], k) for c in range(3))
                for k in ("xx", "yy", "xy") for r in range(3)}
        s1 = p.stage(**rows, defined=defined, sof=w.sof, eol=w.eol)
        sums = {k: sum(getattr(s1, f"{k}{r}") for r in range(3)) >> spec.SUM_SHIFT for k in ("xx", "yy", "xy")}
        s2 = p.stage(**{f"s{k}": v for k, v in sums.items()}, defined=s1.defined, sof=s1.sof, eol=s1.eol)
        if self.products == "ecp5_dsp":
            # Each block's input registers load what stage 2 (and 3) registers, its output register
            # is stage 3's (and 4's) product.
            a, b = (ecp5_product(m, f"{n}_product", x, y, p.en, p.en)
                    for n, x, y in (("a", sums["xx"], sums["yy"]), ("b", sums["xy"], sums["xy"])))
            s3 = p.stage(defined=s2.defined, sof=s2.sof, eol=s2.eol)
            t2 = ecp5_product(m, "t2_product", s2.sxx + s2.syy, s2.sxx + s2.syy, p.en, p.en)
            s4 = p.stage(det=_signed(a) - _signed(b), defined=s3.defined, sof=s3.sof, eol=s3.eol)
        else:
            s3 = p.stage(a=s2.sxx * s2.syy, b=s2.sxy * s2.sxy, trace=s2.sxx + s2.syy,
                         defined=s2.defined, sof=s2.sof, eol=s2.eol)
            s4 = p.stage(det=_signed(s3.a) - _signed(s3.b), t2=s3.trace * s3.trace,
                         defined=s3.defined, sof=s3.sof, eol=s3.eol)
            t2 = s4.t2
        r = Signal(signed(32))
        m.d.comb += r.eq(s4.det - _signed(t2 >> spec.K_SHIFT))
        # The code's leading-one search and shift get a stage of their own, after the subtraction.
        s5 = p.stage(r=r, defined=s4.defined, sof=s4.sof, eol=s4.eol)
        p.output(data=Mux(s5.defined, strength_code(m, s5.r), 0), sof=s5.sof, eol=s5.eol)
        return m


def strength_code(m, r):
    """The 13-bit strength code of a signed response ``r`` (``docs/harris.md``; model
    ``strength_code``): 0 for R ≤ 0, R below 2^9, else exponent ``n − 8`` and the 8 bits after the
    leading one at bit ``n − 1``.

    The leading one is found in parallel (bit ``n − 1`` set and none above it, for each ``n``) and
    its field selected by an OR of masked terms: a chain of 22 priority multiplexers, one per bit,
    did not fit a 100 MHz cycle.
    """
    lead, top = spec.MANTISSA_BITS + 1, len(r) - 1       # bit `top` is the sign
    code = Signal(spec.STRENGTH_BITS)
    terms = [Mux(r[lead:top].any(), 0, r[:lead])]        # R < 2^9: itself
    for n in range(lead + 1, top + 1):
        first = r[n - 1] if n == top else r[n - 1] & ~r[n:top].any()
        terms.append(Mux(first, Cat(r[n - lead:n - 1], Const(n - spec.MANTISSA_BITS, spec.STRENGTH_BITS - 8)), 0))
    m.d.comb += code.eq(Mux(r > 0, functools.reduce(operator.or_, terms), 0))
    return code


class HistogramBin(data.StructLayout):
    """One published bin: its ``count`` and the ``frame`` it counts (the detector's completed frames
    then, modulo 256: 1 for the first frame after reset, 0 for none yet)."""

    def __init__(self):
        super().__init__({"count": spec.HIST_BITS, "frame": spec.HIST_FRAME_BITS})


class HarrisSuppress(wiring.Component):
    """Threshold and 3×3 non-maximum suppression; emits the response image and the feature words,
    and with ``histogram`` counts the frame's candidates by strength bin."""

    def __init__(self, width, height, nms=True, fifo_depth=4096, histogram=True):
        self.width, self.height, self.nms, self.fifo_depth = width, height, nms, fifo_depth
        self.histogram = histogram
        members = {
            "i": In(stream.Signature(WindowLayout(spec.STRENGTH_BITS, 3, width, height))),
            "response": Out(pixel_stream(spec.STRENGTH_BITS)),
            "features": Out(stream.Signature(FeatureRecord())),
            "threshold": In(spec.STRENGTH_BITS),
            "frame_features": Out(FRAME_FEATURES_BITS),
            "overflow": Out(32), "clear": In(1),
        }
        if histogram:
            members.update(hist_bin=In(range(spec.HIST_BINS)), hist=Out(HistogramBin()))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        W, H, B = self.width, self.height, spec.BORDER
        m.submodules.fifo = fifo = BankedFIFO(width=FeatureRecord().size, depth=self.fifo_depth)
        # The end-of-frame record is never dropped: the pipeline waits for room for it.
        eof_blocked = Signal()
        p = Pipeline(m, self.i, self.response, hold=eof_blocked)
        w = self.i.payload
        c = w.taps[1][1]
        earlier = [w.taps[0][0], w.taps[0][1], w.taps[0][2], w.taps[1][0]]
        later = [w.taps[1][2], w.taps[2][0], w.taps[2][1], w.taps[2][2]]
        peak = Const(1)
        if self.nms:
            for n in earlier:
                peak = peak & (c > n)
            for n in later:
                peak = peak & (c >= n)
        thr = Mux(self.threshold == 0, 1, self.threshold)
        in_border = (w.x >= B) & (w.x < W - B) & (w.y >= B) & (w.y < H - B)
        hist = {"candidate": peak & in_border & (c != 0), "bin": hist_bin(m, c)} if self.histogram else {}
        eof = (w.x == W - 1) & (w.y == H - 1)
        s1 = p.stage(strength=c, x=w.x, y=w.y, sof=w.sof, eol=w.eol, feature=peak & in_border & (c >= thr),
                     eof=eof, **hist)
        # Whether the end-of-frame record in stage 1 must wait, judged by the last cycle's level: it
        # grows by one a cycle at most, so below depth − 2 then, the FIFO has room now (the record
        # waits for two free entries, not one). The decision is a register, computed a cycle ahead
        # from what stage 1 will hold: the whole detector's stall starts at one flip-flop (timing: in
        # the whole sensor the gate of the level's register and stage 1's, the stall and the last
        # window's step were placed across Harris).
        crowded = fifo.level >= self.fifo_depth - 2
        m.d.sync += eof_blocked.eq(Mux(p.en, self.i.valid & eof, p.valid_at(s1) & s1.eof) & crowded)
        p.output(data=s1.strength, sof=s1.sof, eol=s1.eol)

        # Keep the last FIFO entry for the end-of-frame record: room is level < depth − 1, kept as a
        # register from the level and this cycle's write and read (exact; the compare on the level
        # decided the write enable, which moves the level, in one cycle: the 1-group sensor's worst
        # path).
        room = registered_below(m, "room", fifo.level, fifo.w_en & fifo.w_rdy, fifo.r_en & fifo.r_rdy,
                                self.fifo_depth - 1)
        step = p.en & p.valid_at(s1)
        record = Signal(FeatureRecord())
        m.d.comb += [
            record.word.strength.eq(s1.strength), record.word.x.eq(s1.x), record.word.y.eq(s1.y),
            fifo.w_data.eq(Mux(s1.eof, Cat(Const(0, 32), Const(1, 1)), record.as_value())),
            fifo.w_en.eq(step & ((s1.feature & room) | s1.eof)),
        ]
        count = Signal(FRAME_FEATURES_BITS)
        with m.If(step & s1.feature):
            with m.If(room):
                m.d.sync += count.eq(count + 1)
            with m.Else():
                m.d.sync += self.overflow.eq(self.overflow + 1)
        with m.If(self.clear):
            m.d.sync += self.overflow.eq(0)
        with m.If(step & s1.eof):
            m.d.sync += [self.frame_features.eq(count), count.eq(0)]
        if self.histogram:
            self._histogram(m, step & s1.candidate, s1.bin, step & s1.eof)
        # The FIFO's block-RAM output is registered twice before it leaves the detector (timing: the
        # RAM's output is slow, 5.8 ns from the clock on the ECP5, and in the sensor the consumer is
        # far from it). First in the banked FIFO, a register per block RAM with nothing between them
        # (a FIFO of one memory stacks its RAMs in depth and multiplexes their outputs before any
        # register), then a slice, at which the consumer's ready ends.
        ram_valid = Signal()
        m.submodules.features_out = out = SkidBuffer(FeatureRecord())
        m.d.comb += [fifo.r_en.eq(~ram_valid | out.i.ready), out.i.valid.eq(ram_valid), out.i.payload.eq(fifo.r_data)]
        with m.If(fifo.r_en):
            m.d.sync += ram_valid.eq(fifo.r_rdy)
        connect(m, out.o, wiring.flipped(self.features))
        return m

    def _histogram(self, m, hit, bin_, eof):
        """Count candidates by bin (``hit`` in a cycle the pipeline steps, ``bin_`` registered), and
        publish the counts after ``eof``, read through ``hist_bin`` → ``hist``.

        The counts are two 16 × 20 memories of LUTs (even and odd bins) with asynchronous reads: a
        candidate's count is read, incremented and written back in its own cycle, so a candidate of the
        same bin in the next cycle reads the written value without forwarding, and the detector never
        waits. One incrementer per memory serves its bins (a shared one put a multiplexer of the two
        memories' outputs on the slowest path of the ECP5 sensor, 98.5 MHz), and the memories' own
        decoders replace the 31-way multiplexer and 31 enables of counters in flip-flops (a 16-deep
        LUT memory is one LUT a bit).
        After the end of a frame a sweep of 16 cycles copies bins 2i and 2i + 1, with the frame's
        number, into two more 16 × 28 LUT memories, the published histogram, and clears them, in the
        (i + 1)-th cycle after ``eof``; two memories halve the sweep, so that it ends before the next
        frame's first candidate, which is ``BORDER·(width + 1) ≥ 24`` pixels after that frame's start.
        The published bins are read like registers, asynchronously at ``hist_bin``: 31 registers of
        868 flip-flops needed a 31-way multiplexer behind them (in the sensor, 671 LUTs more of the
        register bank's). After a reset the same sweep clears both (the memories have no reset).
        """
        half = (spec.HIST_BINS + 1) // 2
        assert spec.BORDER * (self.width + 1) >= half, "the sweep would meet the next frame's candidates"
        sweep = Signal(range(half + 1), init=0)             # half: idle; from reset, a clearing sweep
        publish = Signal()                                  # the sweep publishes (else only clears)
        # sweep != half, kept as a register: the compare selected the memories' address and data on the
        # detector's slowest path (the count's read, increment and write in one cycle)
        sweeping = Signal(init=1)
        # Frames completed, modulo 256: each published bin carries the frame it counts, so that a
        # reader who reads the bins one by one can tell a histogram that changed while it read.
        completed = Signal(spec.HIST_FRAME_BITS)
        published = []
        for parity in (0, 1):
            m.submodules[f"hist{parity}"] = mem = Memory(shape=spec.HIST_BITS, depth=half, init=[])
            rd, wr = mem.read_port(domain="comb"), mem.write_port()
            m.d.comb += [rd.addr.eq(Mux(sweeping, sweep, bin_[1:])), wr.addr.eq(rd.addr),
                         wr.data.eq(Mux(sweeping, 0, rd.data + 1)), wr.en.eq(sweeping | (hit & (bin_[0] == parity)))]
            m.submodules[f"published{parity}"] = pub = Memory(shape=HistogramBin(), depth=half, init=[])
            prd, pwr = pub.read_port(domain="comb"), pub.write_port()
            m.d.comb += [pwr.addr.eq(sweep), pwr.en.eq(sweeping), prd.addr.eq(self.hist_bin[1:]),
                         pwr.data.count.eq(Mux(publish, rd.data, 0)), pwr.data.frame.eq(Mux(publish, completed, 0))]
            published.append(prd)
        m.d.comb += self.hist.eq(Mux(self.hist_bin[0], published[1].data, published[0].data))
        with m.If(sweeping):
            m.d.sync += sweep.eq(sweep + 1)
            with m.If(sweep == half - 1):
                m.d.sync += sweeping.eq(0)
        with m.If(eof):
            m.d.sync += [sweep.eq(0), sweeping.eq(1), publish.eq(1), completed.eq(completed + 1)]


def hist_bin(m, code):
    """The histogram bin of a strength code ≥ 1 (``docs/harris.md``; model ``hist_bin``): the bit
    length − 1 of codes below 512 (a priority encoder of 9 bits), else the exponent field + 7."""
    low = Signal(4)
    for n in range(spec.MANTISSA_BITS + 1):                 # the highest set bit wins
        with m.If(code[n]):
            m.d.comb += low.eq(n)
    exponent = code[spec.MANTISSA_BITS:]
    return Mux(exponent < 2, low, exponent + spec.MANTISSA_BITS - 1)[:5]


class Harris(wiring.Component):
    """Harris feature detector over an 8-bit grayscale pixel stream.

    Parameters
    ----------
    width, height : int
        Frame geometry, up to 1024 × 512 (the 10-bit x and 9-bit y of the feature word).
    nms : bool
        3×3 non-maximum suppression (default). Off, every pixel at or above the threshold is a
        feature (the paper's mode).
    fifo_depth : int
        Feature FIFO entries, at least 4 (one is kept for the end-of-frame record). 4,096 holds more
        than the paper's 2,636 features of a frame even if the consumer takes none during the frame.
    histogram : bool
        The candidate histogram (default; ``hist_bin``/``hist``, ``docs/harris.md``): two 16 × 20-bit
        LUT memories of counts, an incrementer and two 16 × 28-bit LUT memories of published counts
        and frame numbers. False leaves it out (and the ports).
    products : str
        ``"fabric"`` (``*``: DSP48s on the Virtex-4) or ``"ecp5_dsp"``: the gradients' three products
        and the response's three in ECP5 multiplier blocks with their registers inside
        (:class:`HarrisProducts`, :class:`HarrisResponse`). Same values and latency.

    Attributes
    ----------
    i : In(pixel_stream(8))
    response : Out(pixel_stream(13))
        The Harris strength image (0 where undefined), full frames in raster order.
    features : Out(stream.Signature(FeatureRecord()))
        Feature words in raster order, then one ``eof`` record per frame.
    threshold : In(13)
        Minimum strength of a feature (0 acts as 1).
    frame_features : Out(FRAME_FEATURES_BITS)
        Features emitted in the last completed frame; wide enough for every pixel of the largest frame
        (it never wraps).
    overflow : Out(32)
        Features dropped because the feature FIFO was full.
    hist_bin : In(range(HIST_BINS)), hist : Out(HistogramBin()) (with ``histogram``)
        Bin ``hist_bin`` of the published histogram, in the same cycle (an asynchronous read): per
        octave of the response (bin b: 2^b ≤ R < 2^(b+1)), the candidates (features at threshold 1)
        of the last completed frame and that frame's number (modulo 256, from 1); bins 2i and 2i + 1
        are updated i + 1 cycles after that frame's end-of-frame record.
    frames, frame_errors, dropped, error
        Input framing status (``docs/pixel_stream.md``).
    clear : In(1)
        Restarts ``overflow``, ``frames``, ``frame_errors`` and ``dropped``: 0 in the next cycle (an
        event in ``clear``'s cycle is not counted). The histogram's frame numbers go on.
    """

    def __init__(self, width=640, height=480, nms=True, fifo_depth=4096, histogram=True, products="fabric"):
        check_geometry(width, height, min_size=2 * spec.BORDER + 1)
        check_products(products)
        self.products = products
        if fifo_depth < 4:
            raise ValueError(f"fifo_depth {fifo_depth}: at least 4 (the end-of-frame record's entry and "
                             "the two its wait is decided early by)")
        self.width, self.height, self.nms, self.fifo_depth = width, height, nms, fifo_depth
        self.histogram = histogram
        members = {
            "i": In(pixel_stream(8)),
            "response": Out(pixel_stream(spec.STRENGTH_BITS)),
            "features": Out(stream.Signature(FeatureRecord())),
            "threshold": In(spec.STRENGTH_BITS),
            "frame_features": Out(FRAME_FEATURES_BITS), "overflow": Out(32),
            "frames": Out(32), "frame_errors": Out(32), "dropped": Out(32), "error": Out(1), "clear": In(1),
        }
        if histogram:
            members.update(hist_bin=In(range(spec.HIST_BINS)), hist=Out(HistogramBin()))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        W, H = self.width, self.height
        # The windows' line buffers read ahead (prefetch): in the whole sensor the step decision
        # reached the first window's block RAM enable 54 rows away, and the last one's address 49
        # (timing).
        m.submodules.grad_window = gw = WindowGenerator(3, 8, W, H, prefetch=True)
        m.submodules.products_in = prod_in = SkidBuffer(gw.o.payload.shape())
        m.submodules.products = prod = HarrisProducts(W, H, self.products)
        # The stall runs back from the FIFO through every stage's ready: slices before the products
        # and the two last windows cut that chain in four (timing; one cycle of latency each). In
        # the whole sensor the products' ready reached the first window's line buffer across the chip.
        m.submodules.sum_in = sum_in = SkidBuffer(prod.o.payload.shape())
        m.submodules.sum_window = sw = WindowGenerator(3, ProductLayout(), W, H, prefetch=True)
        m.submodules.strength = resp = HarrisResponse(W, H, self.products)
        m.submodules.nms_in = nms_in = SkidBuffer(resp.o.payload.shape())
        m.submodules.nms_window = nw = WindowGenerator(3, spec.STRENGTH_BITS, W, H, prefetch=True)
        m.submodules.suppress = sup = HarrisSuppress(W, H, self.nms, self.fifo_depth, self.histogram)
        wiring.connect(m, wiring.flipped(self.i), gw.i)
        connect(m, gw.o, prod_in.i)
        connect(m, prod_in.o, prod.i)
        connect(m, prod.o, sum_in.i)
        connect(m, sum_in.o, sw.i)
        connect(m, sw.o, resp.i)
        connect(m, resp.o, nms_in.i)
        connect(m, nms_in.o, nw.i)
        connect(m, nw.o, sup.i)
        connect(m, sup.response, wiring.flipped(self.response))
        connect(m, sup.features, wiring.flipped(self.features))
        m.d.comb += [
            sup.threshold.eq(self.threshold), sup.clear.eq(self.clear), gw.clear.eq(self.clear),
            self.frame_features.eq(sup.frame_features), self.overflow.eq(sup.overflow),
            self.frames.eq(gw.frames), self.frame_errors.eq(gw.frame_errors),
            self.dropped.eq(gw.dropped), self.error.eq(gw.error),
        ]
        if self.histogram:
            m.d.comb += [sup.hist_bin.eq(self.hist_bin), self.hist.eq(sup.hist)]
        return m
