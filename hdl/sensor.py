"""The integrated vision sensor: camera port → cores → SRAM pins and a Wishbone register bank.

Spec: ``docs/sensor.md``; model: ``hdl/model/sensor.py``; tests: ``tb/test_sensor.py``.
"""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.fifo import SyncFIFOBuffered
from amaranth.lib.wiring import In, Out, connect

from heliovision.hdl import regs
from heliovision.hdl.broadcast import Broadcast
from heliovision.hdl.camera import CameraIngress
from heliovision.hdl.colour_pipeline import ColourPipeline
from heliovision.hdl.frame_store import FrameStore
from heliovision.hdl.harris import Harris
from heliovision.hdl.matcher import Matcher
from heliovision.hdl.model.colour_class import MAX_CLASSES
from heliovision.hdl.model.frame_store import slot_geometry
from heliovision.hdl.model.matcher import GROUPS
from heliovision.hdl.pipeline import counter_moved, registered, registered_below
from heliovision.hdl.pixel import PixelLayout, RGBLayout, pixel_stream
from heliovision.hdl.rank import RankTransform
from heliovision.hdl.reframe import Reframer
from heliovision.hdl.rgb2gray import RGBToGray
from heliovision.hdl.skid import SkidBuffer
from heliovision.hdl.sram import ADDR_BITS, SRAMController, sram_bus
from heliovision.hdl.ssd_group import MatchLayout
from heliovision.hdl.tap import TAP_BITS, ImageTap
from heliovision.hdl.wishbone import RegisterBank, wishbone_bus

MATCH_WORDS = regs.MATCH_WORDS
assert MATCH_WORDS == -(-MatchLayout().size // 32), "hdl/regs.py disagrees with MatchLayout"
BUS_ADDR_BITS = 8
#: The correlator that sustains the paper's 2,636 features per frame at 60 fps (``docs/matcher.md``):
#: six 4-lane groups, two squaring with DSP48s and four from block-RAM tables, so that neither
#: the XC4VFX60's 128 DSP48s nor its 232 RAMB16s run out.
PAPER_60FPS = {"groups": 6, "lanes": 4, "squares": ("multiplier",) * 2 + ("table",) * 4}
#: The default sensor as built for the Virtex-4 (``make synth``'s ``sensor_fx60``, ``make ise``): the
#: correlator's byte differences four to a DSP48 slice (24 of them) instead of carry chains in the
#: fabric (about 250 LUT per group), squares from block-RAM tables.
VIRTEX4 = {"squares": "dsp48_table"}
#: Cycles the frame gate waits for the cores to finish a frame before it admits the next anyway.
GATE_TIMEOUT = 1 << 20
#: Width of the frame gate's counts of frames admitted and finished (compared modulo its power of two).
GATE_COUNT_BITS = 8


class VisionSensor(wiring.Component):
    """The sensor of the paper as one design (§III, Figs. 2–4).

    Pixels enter once, through the camera ingress; a frame gate admits whole frames (and applies the
    configuration written since the last one); gray pixels feed the Harris detector and the frame
    store, RGB pixels the colour pipeline; Harris features and frame-store pairs feed the correlator,
    which reads the stored frames back; frame store and correlator share the SRAM controller, whose
    pins are ports. Match records and streak records wait in FIFOs for the processor, which reads
    them and every status counter through the Wishbone register bank (``hdl/regs.py``).

    Parameters
    ----------
    width, height : int
        Frame geometry.
    groups, lanes, squares : int, int, str or sequence of str
        Correlator organisation (:class:`heliovision.hdl.matcher.Matcher`, ``docs/matcher.md``); the
        default sustains the paper's 2,636 features per frame at 30 fps and 100 MHz, its squares
        from block-RAM tables. :data:`PAPER_60FPS` sustains them at 60 fps.
    camera : bool
        True: the camera port (``frame_valid``, ``line_valid``, ``rgb`` in the ``cam`` domain).
        False: a pixel stream ``i`` in the system domain instead (for simulating the system alone).
    addr_bits : int
        SRAM word-address bits.
    match_fifo, streak_fifo : int
        Words of the result FIFOs.
    tap_fifo : int
        Pixels of the image tap's FIFO.
    histogram : bool
        Harris's candidate histogram (default), read in ``HARRIS_HIST_0..30`` (``docs/harris.md``);
        False leaves it out of the detector, and those registers read 0.
    products : str
        How HSV's two products, Harris's three and the dispatcher's four (the search offset's linear
        part) are formed: ``"fabric"`` (a DSP48 each on the Virtex-4) or ``"ecp5_dsp"`` (ECP5 multiplier
        blocks with their registers inside, for the ECP5 flow; ``hdl/ecp5_multiplier.py``). Same
        values and cycles.

    Attributes
    ----------
    frame_valid, line_valid, rgb : In, ``cam`` domain (with ``camera``)
    i : In(pixel_stream(RGBLayout())) (without ``camera``)
    sram : Out(sram_bus(addr_bits))
    wb : In(wishbone_bus(8))
    irq : Out(1)
    tap : Out(pixel_stream(24))
        The image chosen by register TAP (``hdl/tap.py``), whole frames; never stalls the sensor.
    """

    def __init__(self, width=640, height=480, groups=GROUPS, lanes=4, camera=True, addr_bits=ADDR_BITS,
                 match_fifo=4096, streak_fifo=2048, tap_fifo=512, squares="table", histogram=True,
                 products="fabric"):
        self.width, self.height, self.groups, self.lanes = width, height, groups, lanes
        self.histogram = histogram
        self.squares, self.products = squares, products
        self.camera, self.addr_bits = camera, addr_bits
        self.match_fifo, self.streak_fifo, self.tap_fifo = match_fifo, streak_fifo, tap_fifo
        slot_geometry(width, height, 8, addr_bits)              # raises when the SRAM is too small
        if match_fifo < MATCH_WORDS:
            raise ValueError(f"match_fifo {match_fifo}: at least {MATCH_WORDS} words, one match record")
        members = {"sram": Out(sram_bus(addr_bits)), "wb": In(wishbone_bus(BUS_ADDR_BITS)), "irq": Out(1),
                   "tap": Out(pixel_stream(TAP_BITS))}
        if camera:
            members.update({"frame_valid": In(1), "line_valid": In(1), "rgb": In(RGBLayout())})
        else:
            members["i"] = In(pixel_stream(RGBLayout()))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        m.submodules.bank = bank = RegisterBank(regs.REGISTERS, BUS_ADDR_BITS)
        connect(m, wiring.flipped(self.wb), bank.bus)
        m.d.comb += [bank.id.eq(regs.SENSOR_ID), bank.version.eq(regs.VERSION)]
        clear = self._clear = bank.command[0]
        source, status = self._ingress(m, clear)
        # The gate decides from the sof on offer whether to take it: from a register, not from the
        # camera FIFO's block RAM through the reframer, and its ready stops there too.
        admitted = self._gate(m, _slice(m, "gate", source), bank, status)
        cores = self._cores(m, admitted, bank)
        status.update(cores)
        self._results(m, bank, status)
        self._status(m, bank, status, clear)
        return m

    def _ingress(self, m, clear):
        """The camera ingress (or the stream port) and the reframer; returns the pixel stream of whole
        frames and the counters."""
        m.submodules.reframe = reframe = Reframer(self.width, self.height)
        m.d.comb += reframe.clear.eq(clear)
        status = {"reframe.padded": reframe.padded, "reframe.cut": reframe.cut}
        if not self.camera:
            connect(m, wiring.flipped(self.i), reframe.i)
            return reframe.o, status
        m.submodules.camera = cam = CameraIngress(self.width, self.height)
        m.d.comb += [cam.frame_valid.eq(self.frame_valid), cam.line_valid.eq(self.line_valid),
                     cam.rgb.eq(self.rgb), cam.clear.eq(clear)]
        connect(m, _slice(m, "reframe", cam.o), reframe.i)
        # A wrong-size frame or lost pixels: the camera's frame is over, pad it now, in the blanking.
        # The counters' compares are registered beside them, a cycle before the reframer hears of
        # it: in one cycle they and the route across the chip to the reframer were the 1-group
        # sensor's worst path.
        changed = [registered(m, f"reframe_fault{k}", counter_moved(m, f"reframe_fault_last{k}", count))
                   for k, count in enumerate((cam.lost, cam.bad_frames))]
        m.d.comb += reframe.ended.eq(changed[0] | changed[1])
        status.update({f"camera.{n}": getattr(cam, n) for n in ("frames", "lost", "bad_lines", "bad_frames")})
        return reframe.o, status

    def _gate(self, m, source, bank, status):
        """Admit whole frames: a ``sof`` waits until the cores have finished every earlier frame, then
        the configuration is latched and the frame is admitted (ENABLE set) or discarded."""
        out = pixel_stream(RGBLayout()).create()
        self._active = {"threshold": Signal(13, init=regs.BY_NAME["THRESHOLD"].init),
                        "classes": Signal(MAX_CLASSES * 48), "enable": Signal(MAX_CLASSES)}
        admit = Signal()
        entered, discarded = Signal(32), Signal(32)
        # The gate weighs frames admitted against frames finished, in counts of their own that CLEAR
        # does not restart, modulo 2**GATE_COUNT_BITS: the cores are behind by one frame at most,
        # or by one more per timeout, so only a core that has finished none of 256 admitted frames
        # would look idle (it gets the next frame without the timeout's wait).
        admitted = Signal(GATE_COUNT_BITS)
        self._done_frames = {"harris": Signal(GATE_COUNT_BITS), "colour": Signal(GATE_COUNT_BITS)}
        idle = Signal()
        waited = Signal(range(GATE_TIMEOUT + 1))
        self._gate_timeouts = Signal(32)
        # The release weighs the counters of the cycle before (the two compares and the timeout's
        # are registered): in the same cycle they would lie on the path from the gate into every
        # core's input (timing). A sof waits one cycle more; the next sof is a frame away.
        m.d.sync += idle.eq((self._done_frames["harris"] == admitted) & (self._done_frames["colour"] == admitted))
        # `waited` counts up from 0 and is reset at the release, so reaching the timeout is passing it: a
        # power of two, one bit.
        timed_out = registered(m, "timed_out", waited >= GATE_TIMEOUT)
        sof = source.valid & source.payload.sof
        opened = Signal()                    # the sof on offer was released and waits to transfer
        release = Signal()
        m.d.comb += release.eq(sof & ~opened & (idle | timed_out))
        with m.If(sof & ~opened & ~release):
            m.d.sync += waited.eq(waited + 1)
        with m.If(release):
            m.d.sync += [opened.eq(1), waited.eq(0), admit.eq(bank.control[0])]
            with m.If(bank.control[0]):
                m.d.sync += [entered.eq(entered + 1), admitted.eq(admitted + 1)]
            with m.Else():
                m.d.sync += discarded.eq(discarded + 1)
        # The cores' configuration is latched a cycle after the release, from a register: its ~400
        # enables pulled `release` across the chip, away from the gate (timing). The frame's first
        # pixel reaches a core that reads them 7 cycles after the release at the earliest (the
        # colour path's slice and HSV stages).
        with m.If(registered(m, "config_latch", release)):
            m.d.sync += [self._active["threshold"].eq(bank.threshold[:13]),
                         self._active["enable"].eq(bank.class_enable[:MAX_CLASSES]),
                         self._active["classes"].eq(Cat(*(Cat(getattr(bank, f"class{k}_hs"),
                                                              getattr(bank, f"class{k}_v")[:16])
                                                          for k in range(MAX_CLASSES))))]
        # Pixels of an admitted frame pass, those of a discarded one are taken and dropped; the
        # configuration latched at the release applies to the whole frame (its sof included).
        hold = sof & ~opened & ~release
        passing = Signal()
        m.d.comb += passing.eq(Mux(release, bank.control[0], admit))
        m.d.comb += [out.payload.eq(source.payload), out.valid.eq(source.valid & passing & ~hold),
                     source.ready.eq(~hold & (~passing | out.ready))]
        with m.If(source.valid & source.ready & source.payload.sof):
            m.d.sync += opened.eq(0)
        m.d.comb += [bank.frames_in.eq(entered), bank.frames_discarded.eq(discarded)]
        with m.If(self._clear):
            m.d.sync += [entered.eq(0), discarded.eq(0)]
        _count(m, self._gate_timeouts, release & ~idle, self._clear)
        status["gate.timeouts"] = self._gate_timeouts
        return out

    def _cores(self, m, admitted, bank):
        """Gray and colour paths, Harris, frame store, correlator and SRAM; returns their counters."""
        m.submodules.rgb_fork = rgb_fork = Broadcast(PixelLayout(RGBLayout()), 2)
        connect(m, admitted, rgb_fork.i)
        m.submodules.gray = gray = RGBToGray()
        connect(m, _slice(m, "gray", rgb_fork.o0), gray.i)
        m.submodules.gray_fork = gray_fork = Broadcast(PixelLayout(8), 3)
        connect(m, gray.o, gray_fork.i)
        m.submodules.harris = harris = Harris(self.width, self.height, histogram=self.histogram,
                                              products=self.products)
        connect(m, _slice(m, "harris", gray_fork.o0), harris.i)
        m.d.comb += [harris.response.ready.eq(1), harris.threshold.eq(self._active["threshold"])]
        if self.histogram:               # read from Harris's memory: a frame's value, never cleared
            count, frame = regs.BY_NAME["HARRIS_HIST_0"].fields
            m.d.comb += [harris.hist_bin.eq(bank.harris_hist_index),
                         bank.harris_hist.bit_select(count.lsb, count.width).eq(harris.hist.count),
                         bank.harris_hist.bit_select(frame.lsb, frame.width).eq(harris.hist.frame)]
        m.submodules.store = store = FrameStore(self.width, self.height, 8, self.addr_bits)
        connect(m, _slice(m, "store", gray_fork.o1), store.i)
        m.submodules.matcher = matcher = Matcher(self.width, self.height, self.groups, self.lanes,
                                                 addr_bits=self.addr_bits, squares=self.squares,
                                                 products=self.products)
        connect(m, harris.features, matcher.features)     # registered at Harris's FIFO (timing)
        connect(m, store.pair, matcher.pair)
        # The matcher samples the offset as it takes a pair, not at the frame gate: a processor that
        # writes it after the MATCHES of pair (k-2, k-1), while frame k is stored, guides pair (k-1, k).
        m.d.comb += store.pair_done.eq(matcher.pair_done)
        for reg, ports in (("SEARCH_OFFSET", ("search_dx", "search_dy")), ("SEARCH_LINEAR", ("search_p", "search_q"))):
            for field, port in zip(regs.BY_NAME[reg].fields, ports):
                m.d.comb += getattr(matcher, port).eq(getattr(bank, reg.lower()).bit_select(field.lsb, field.width))
        m.submodules.sram = sram = SRAMController(self.addr_bits)
        # The requests reach the arbiter through slices: its grant, which weighs both ports' valid,
        # would otherwise feed each port's ready back into the frame store's and the matcher's
        # request logic in the same cycle (timing); a read's response comes a cycle later.
        connect(m, _slice(m, "store_mem", store.mem), sram.a.req)
        m.d.comb += [sram.a.resp.ready.eq(1), sram.latency.eq(bank.control[4:7])]
        connect(m, _slice(m, "matcher_mem", matcher.mem.req), sram.b.req)
        connect(m, sram.b.resp, matcher.mem.resp)
        connect(m, sram.bus, wiring.flipped(self.sram))
        m.submodules.colour = colour = ColourPipeline(self.width, self.height, products=self.products)
        connect(m, _slice(m, "colour", rgb_fork.o1), colour.i)
        m.d.comb += [colour.thresholds.eq(self._active["classes"]), colour.enable.eq(self._active["enable"])]
        m.submodules.rank = rank = RankTransform(self.width, self.height)
        connect(m, _slice(m, "rank", gray_fork.o2), rank.i)
        m.d.comb += rank.o.ready.eq(1)
        self._tap(m, bank, {"gray": gray.o, "hsv": colour.seen_hsv, "mask": colour.seen_mask, "rank": rank.o,
                            "harris": harris.response})
        # Frames the cores have finished, for the frame gate.
        with m.If(harris.features.valid & harris.features.ready & harris.features.payload.eof):
            m.d.sync += self._done_frames["harris"].eq(self._done_frames["harris"] + 1)
        m.d.comb += self._done_frames["colour"].eq(colour.frames[:GATE_COUNT_BITS])
        self._matcher, self._colour, self._sram = matcher, colour, sram
        units = {"harris": harris, "store": store, "matcher": matcher, "colour": colour, "sram": sram,
                 "rank": rank}
        m.d.comb += [unit.clear.eq(self._clear) for unit in units.values()]
        return {path: getattr(units[path.split(".")[0]], path.split(".")[1])
                for _, path, _ in regs.STATUS if path.split(".")[0] in units}

    def _tap(self, m, bank, images):
        """The image tap on the images named in ``hdl/regs.py`` (streams are observed as they transfer)."""
        m.submodules.tap = tap = ImageTap(self.height, self.tap_fifo)
        for k, name in enumerate(regs.TAP_SOURCES):
            image, seen = images[name], tap.sources[k]
            if isinstance(image, stream.Interface):              # a stream: its transfers
                m.d.comb += [seen.valid.eq(image.valid & image.ready), seen.pixel.sof.eq(image.payload.sof),
                             seen.pixel.eol.eq(image.payload.eol), seen.pixel.data.eq(image.payload.data)]
            else:
                m.d.comb += seen.eq(image)
        m.d.comb += [tap.select.eq(bank.tap[:3]), tap.clear.eq(self._clear)]
        connect(m, tap.o, wiring.flipped(self.tap))
        self._tap_lost = tap.lost

    def _results(self, m, bank, status):
        """Match records (serialised into words) and streak records into the processor's FIFOs; a
        full FIFO drops whole records and counts them."""
        m.submodules.match_fifo = mf = SyncFIFOBuffered(width=32, depth=self.match_fifo)
        matches = self._matcher.matches
        word = Signal(range(MATCH_WORDS))
        record = Signal(MATCH_WORDS * 32)
        busy = Signal()
        lost = Signal(32)
        # Room for a record (level ≤ depth − MATCH_WORDS) as a register: the level's compare fed the
        # lost counter's enable across the chip in one cycle (the 1-group sensor's worst path).
        room = registered_below(m, "match_room", mf.level, mf.w_en & mf.w_rdy, mf.r_en & mf.r_rdy,
                                self.match_fifo - MATCH_WORDS + 1)
        m.d.comb += matches.ready.eq(~busy)
        with m.If(matches.valid & ~busy & room):
            m.d.sync += [busy.eq(1), record.eq(matches.payload.as_value()), word.eq(0)]
        self._lost = {"match.lost": Signal(name="match_lost_now"), "streak.lost": Signal(name="streak_lost_now")}
        m.d.comb += self._lost["match.lost"].eq(matches.valid & ~busy & ~room)
        _count(m, lost, self._lost["match.lost"], self._clear)
        # Plain expressions, not comb statements under an If: Icarus never runs such blocks at time 0 (X).
        m.d.comb += [mf.w_en.eq(busy), mf.w_data.eq(Mux(busy, record.word_select(word, 32), 0))]
        with m.If(busy):
            m.d.sync += word.eq(word + 1)
            with m.If(word == MATCH_WORDS - 1):
                m.d.sync += busy.eq(0)
        match_level = _to_bank(m, bank, "match", mf)
        status["match.lost"] = lost
        # The matches of a pair are complete once `done` was seen and the serialiser is idle.
        done_seen = Signal()
        self._irq_matches = Signal()
        m.d.comb += self._irq_matches.eq(~self._matcher.done & done_seen & ~busy & ~matches.valid)
        with m.If(self._matcher.done):
            m.d.sync += done_seen.eq(1)
        with m.Elif(self._irq_matches):
            m.d.sync += done_seen.eq(0)

        m.submodules.streak_fifo = sf = SyncFIFOBuffered(width=32, depth=self.streak_fifo)
        streaks = self._colour.o
        slost = Signal(32)
        m.d.comb += [streaks.ready.eq(1), sf.w_en.eq(streaks.valid), sf.w_data.eq(streaks.payload.as_value())]
        m.d.comb += self._lost["streak.lost"].eq(streaks.valid & ~sf.w_rdy)
        _count(m, slost, self._lost["streak.lost"], self._clear)
        streak_level = _to_bank(m, bank, "streak", sf)
        status["streak.lost"] = slost
        # Half-full causes, on the rising edge: a processor draining at each pair or frame alone would
        # need a FIFO of a whole pair (2,636 records of the paper: 23,724 words).
        self._irq_half = []
        for level, depth in ((match_level, self.match_fifo), (streak_level, self.streak_fifo)):
            half, was = Signal(), Signal()
            m.d.comb += half.eq(level >= depth // 2)
            m.d.sync += was.eq(half)
            self._irq_half.append(half & ~was)
        # A frame's records are complete when the pipeline finished it and then stayed quiet.
        frames_seen, quiet = Signal(32), Signal(6)
        self._irq_streaks = Signal()
        with m.If(streaks.valid):
            m.d.sync += quiet.eq(0)
        with m.Elif(quiet != 63):
            m.d.sync += quiet.eq(quiet + 1)
        m.d.comb += self._irq_streaks.eq((frames_seen != self._colour.frames) & (quiet == 63))
        with m.If(self._irq_streaks):
            m.d.sync += frames_seen.eq(self._colour.frames)

    def _status(self, m, bank, status, clear):
        """Status registers and the interrupt. The cores restart their counters at CLEAR (the camera
        through its clock crossing), except ``COLOUR_FRAMES``: the streak finder's count goes on (the
        frame gate follows its low byte), and the register reads it from a base kept at CLEAR
        (``_since_clear``)."""
        error_sources = []
        for name, path, _ in regs.STATUS:
            if path not in status:                      # no camera: its counters read 0
                continue
            raw = status[path]
            value = _since_clear(m, name.lower(), raw, clear) if name == "COLOUR_FRAMES" else raw
            m.d.comb += getattr(bank, name.lower()).eq(value)
            if name in ("CAM_LOST", "CAM_BAD_LINES", "CAM_BAD_FRAMES", "HARRIS_FRAME_ERRORS",
                        "HARRIS_OVERFLOW", "STORE_FRAME_ERRORS", "MATCH_OVERFLOW", "COLOUR_FRAME_ERRORS",
                        "COLOUR_OVERFLOW", "RANK_FRAME_ERRORS", "FRAME_PADDED", "FRAME_CUT"):
                error_sources.append(raw)
        m.d.comb += [bank.match_lost.eq(status["match.lost"]), bank.streak_lost.eq(status["streak.lost"]),
                     bank.gate_timeouts.eq(status["gate.timeouts"]),
                     bank.tap_lost.eq(self._tap_lost)]
        error_sources.append(self._tap_lost)
        m.d.comb += [bank.clear.eq(clear), bank.bus_unmapped.eq(bank.unmapped),
                     bank.bus_ro_writes.eq(bank.ro_writes), bank.bus_empty_reads.eq(bank.empty_reads)]
        changed = list(self._lost.values())        # the losts counted here: the events themselves
        # A status counter moves by less than 256 in a cycle (by 1 in most cores, by a few records in
        # the streak finder, by a snapshot's few pixels or lines in the camera's): its low byte shows
        # every change. Cleared in the cycle after CLEAR: no change then.
        for k, raw in enumerate(error_sources):
            changed.append(counter_moved(m, f"error_last{k}", raw, clear))
        error = Signal()
        m.d.comb += error.eq(Cat(*changed).any())      # an expression: never X under Icarus at time 0
        # The causes reach IRQ_PENDING through a register (timing: the streak FIFO's level through the
        # colour pipeline's output and the OR of the error changes into the pending bits was the whole
        # ECP5 sensor's slowest path): a cause is pending a cycle after it happens.
        causes = Signal(regs.IRQ_CAUSES)
        m.d.sync += causes.eq(Cat(self._irq_matches, self._irq_streaks, error, *self._irq_half))
        m.d.comb += bank.irq_pending_set.eq(causes)
        m.d.comb += self.irq.eq((bank.irq_pending & bank.irq_enable)[:regs.IRQ_CAUSES].any())


def _count(m, counter, event, clear):
    """``counter`` counts ``event`` cycles, restarting at ``clear`` as the cores' counters do: 0 in
    the next cycle (an event in ``clear``'s cycle is not counted)."""
    with m.If(clear):
        m.d.sync += counter.eq(0)
    with m.Elif(event):
        m.d.sync += counter.eq(counter + 1)


def _since_clear(m, name, raw, clear):
    """Counter ``raw`` since the last ``clear``, through a register (the subtraction does not meet the
    bank's read multiplexer in one cycle: timing), counted as the cores count: its value a cycle
    after ``clear`` is the base, so an event in ``clear``'s cycle is not counted."""
    base, value = Signal(len(raw), name=f"{name}_base"), Signal(len(raw), name=f"{name}_since_clear")
    cleared = registered(m, f"{name}_cleared", clear)
    with m.If(cleared):
        m.d.sync += base.eq(raw)
    with m.If(clear | cleared):
        m.d.sync += value.eq(0)
    with m.Else():
        m.d.sync += value.eq(raw - base)
    return value


def _to_bank(m, bank, name, fifo):
    """``fifo``'s words to the register bank's ``<name>_data`` through a register fed by the FIFO's
    block RAM alone (``<name>_out``: no logic between them, so it can sit beside the RAM, whose
    output is slow) and a register slice beside the bank (``<name>_head``), so that no word crosses
    the chip or meets the bank's read multiplexer from the RAM in one cycle (timing); returns the
    words held in the FIFO and both, which ``<name>_level`` reads, registered (the sum of the
    levels in front of the read multiplexer was the 1-group sensor's slowest path)."""
    m.submodules[f"{name}_head"] = head = SkidBuffer(fifo.width)
    out, out_valid = Signal(fifo.width, name=f"{name}_out"), Signal(name=f"{name}_out_valid")
    m.d.comb += [fifo.r_en.eq(~out_valid | head.i.ready), head.i.valid.eq(out_valid), head.i.payload.eq(out)]
    with m.If(fifo.r_en):
        m.d.sync += [out.eq(fifo.r_data), out_valid.eq(fifo.r_rdy)]
    level = Signal(32, name=f"{name}_level")
    m.d.sync += level.eq(fifo.level + out_valid + head.held)
    m.d.comb += [getattr(bank, f"{name}_level").eq(level),
                 getattr(bank, f"{name}_data").eq(head.o.payload),
                 getattr(bank, f"{name}_data_valid").eq(head.o.valid),
                 head.o.ready.eq(getattr(bank, f"{name}_data_pop"))]
    return level


def _slice(m, name, source):
    """``source`` through a :class:`heliovision.hdl.skid.SkidBuffer` (``<name>_in``), whose output
    this returns: a chain of ready logic ends there instead of running on into ``source``'s producer
    with every other consumer's (timing)."""
    m.submodules[f"{name}_in"] = buf = SkidBuffer(source.payload.shape())
    connect(m, source, buf.i)
    return buf.o
