"""The sensor's register map, described once: the RTL register bank, ``docs/sensor.md`` and the C header
are generated from :data:`REGISTERS`, so the three cannot disagree.

Every register is 32 bits at a byte offset on the Wishbone bus (word-aligned). Kinds:

``ro``  read-only status; a write is ignored and counted (``BUS_RO_WRITES``).
``rw``  configuration; reads back what was written. Marked *next frame* in its doc when it takes effect
        with the next frame that enters the cores (``docs/sensor.md``).
``w1c`` pending bits: a 1 written clears the bit.
``pop`` a FIFO's data register: each read returns the oldest word and removes it (0 when empty,
        counted in ``BUS_EMPTY_READS``).
``w1p`` write 1 to pulse (commands); reads as 0.
"""

import dataclasses

from heliovision.hdl.model.colour_class import MAX_CLASSES
from heliovision.hdl.model.harris import CODE_MAX, DEFAULT_THRESHOLD, HIST_BINS, HIST_BITS, HIST_FRAME_BITS, hist_floor
from heliovision.hdl.model.matcher import (
    LINEAR_BITS,
    LINEAR_RANGE,
    NEIGHBOURS,
    OFFSET_X_BITS,
    OFFSET_X_RANGE,
    OFFSET_Y_BITS,
    OFFSET_Y_RANGE,
    SSD_BITS,
)

#: Image-tap sources in TAP.SOURCE order (code k + 1; 0 is off): the images of the paper's Fig. 2 the
#: sensor makes (``hdl/tap.py``).
TAP_SOURCES = ("gray", "hsv", "mask", "rank", "harris")
#: Interrupt causes in IRQ_PENDING (bits 0 up).
IRQ_CAUSES = 5
SENSOR_ID = 0x48564953          # "HVIS"
#: 1.3.0 (1.1: SEARCH_OFFSET, 1.2: HARRIS_HIST_k, 1.3: SEARCH_LINEAR): major, minor, patch bytes.
VERSION = 0x00010300
#: Byte offset of HARRIS_HIST_0; HARRIS_HIST_k follows at 4k (the Harris candidate histogram).
HARRIS_HIST_BASE = 0x200
#: A match record (``MatchLayout``: x, y, x2, y2, then ssd, second and the neighbours) in 32-bit
#: words of the match FIFO, least significant first.
MATCH_WORDS = -(-(10 + 9 + 10 + 9 + SSD_BITS * (2 + len(NEIGHBOURS))) // 32)


@dataclasses.dataclass(frozen=True)
class Field:
    """Bits ``lsb`` … ``lsb + width − 1`` of a register."""

    name: str
    lsb: int
    width: int
    doc: str

    def get(self, word):
        """The field's value in register value ``word``."""
        return word >> self.lsb & ((1 << self.width) - 1)

    def put(self, value):
        """``value`` (two's complement if negative) in the field's bits of a register value."""
        return (value & ((1 << self.width) - 1)) << self.lsb


@dataclasses.dataclass(frozen=True)
class Register:
    """One 32-bit register: ``name`` (C-style), byte ``offset``, ``kind`` (module docstring),
    reset value ``init`` (``rw`` only), ``fields`` (empty: one 32-bit value) and ``doc``.

    ``ro`` registers with the same ``table`` (and consecutive offsets) are one array read through an
    index: a memory of the core, not registers of the bank (``hdl/wishbone.py``)."""

    name: str
    offset: int
    kind: str
    doc: str
    fields: tuple = ()
    init: int = 0
    table: str = ""

    @property
    def mask(self):
        return sum(((1 << f.width) - 1) << f.lsb for f in self.fields) if self.fields else 0xFFFFFFFF


#: Status counters read from the cores, in register order: (register name, port path, doc).
STATUS = [
    ("CAM_FRAMES", "camera.frames", "frames started at the camera port"),
    ("CAM_LOST", "camera.lost", "pixels lost to a full camera FIFO (dropped until the next frame)"),
    ("CAM_BAD_LINES", "camera.bad_lines", "camera lines whose length is not the frame width"),
    ("CAM_BAD_FRAMES", "camera.bad_frames", "camera frames whose line count is not the frame height"),
    ("HARRIS_FRAMES", "harris.frames", "frames completed by the Harris detector"),
    ("HARRIS_FRAME_ERRORS", "harris.frame_errors", "framing errors seen by the Harris detector"),
    ("HARRIS_OVERFLOW", "harris.overflow", "features lost to the Harris feature FIFO"),
    ("HARRIS_FRAME_FEATURES", "harris.frame_features", "features of the last complete frame"),
    ("STORE_STORED", "store.stored", "frames written to SRAM"),
    ("STORE_SKIPPED", "store.skipped", "frame pairs replaced before the matcher took them"),
    ("STORE_FRAME_ERRORS", "store.frame_errors", "framing errors seen by the frame store"),
    ("MATCH_MATCHED", "matcher.matched", "matches made"),
    ("MATCH_SKIPPED", "matcher.skipped", "features whose template leaves the frame"),
    ("MATCH_STALE", "matcher.stale", "features of frames whose pair was skipped"),
    ("MATCH_OVERFLOW", "matcher.overflow", "features lost to the dispatcher's buffer"),
    ("MATCH_FRAME", "matcher.template_frame", "frame number k of the last pair (k, k+1) matched"),
    ("MATCH_FRAME_MATCHES", "matcher.frame_matches", "matches of that pair"),
    ("COLOUR_FRAMES", "colour.frames", "frames completed by the colour pipeline"),
    ("COLOUR_FRAME_ERRORS", "colour.frame_errors", "framing errors seen by the colour pipeline"),
    ("COLOUR_COUNT", "colour.count", "streak records of the last complete frame"),
    ("COLOUR_OVERFLOW", "colour.overflow", "streak records lost to the streak finder's queue"),
    ("SRAM_A_STALLS", "sram.a_stalls", "cycles the frame store waited for the SRAM"),
    ("SRAM_B_STALLS", "sram.b_stalls", "cycles the matcher waited for the SRAM"),
    ("RANK_FRAME_ERRORS", "rank.frame_errors", "framing errors seen by the rank transform"),
    ("FRAME_PADDED", "reframe.padded", "pixels (0) added to complete camera lines and frames cut short"),
    ("FRAME_CUT", "reframe.cut", "camera pixels outside the frame geometry (long lines and frames, before a "
     "frame start), dropped"),
]


def _registers():
    regs = [
        Register("ID", 0x000, "ro", f"sensor identifier, 0x{SENSOR_ID:08X} (\"HVIS\")"),
        Register("VERSION", 0x004, "ro", "register-map version: major (bits 23:16), minor (15:8), patch (7:0)"),
        Register("CONTROL", 0x008, "rw", "control (next frame)", (
            Field("ENABLE", 0, 1, "frames enter the cores (0: camera frames are discarded whole)"),
            Field("SRAM_LATENCY", 4, 3, "read latency of the SRAM part, 1..4 cycles (3 on Helios)"),
        ), init=1 | 3 << 4),
        Register("COMMAND", 0x00C, "w1p", "commands", (
            Field("CLEAR", 0, 1, "write 1: every status counter and overflow flag restarts from 0"),
        )),
        Register("THRESHOLD", 0x010, "rw", "Harris minimum strength code, 0..8191 (docs/harris.md; reset: "
                 "R >= 1,024) (next frame)",
                 (Field("STRENGTH", 0, 13, "features below it are not reported"),), init=DEFAULT_THRESHOLD),
        Register("TAP", 0x014, "rw", "image tap: the internal image sent on the tap port (from the next whole "
                 "frame of that image)",
                 (Field("SOURCE", 0, 3, "0 off, " + ", ".join(f"{k + 1} {n}" for k, n in enumerate(TAP_SOURCES))
                        + "; other codes are off"),)),
        Register("CLASS_ENABLE", 0x018, "rw", "colour classes in use, bit k = class k (next frame)",
                 (Field("MASK", 0, MAX_CLASSES, "enabled classes"),)),
        Register("IRQ_PENDING", 0x01C, "w1c", "interrupt causes (irq = PENDING & ENABLE)", (
            Field("MATCHES", 0, 1, "the matches of a pair are all in the match FIFO"),
            Field("STREAKS", 1, 1, "the streak records of a frame are all in the streak FIFO"),
            Field("ERROR", 2, 1, "a framing error, a lost pixel or a lost feature, match or record"),
            Field("MATCH_HALF", 3, 1, "the match FIFO has filled to half its depth: drain it before it overflows"),
            Field("STREAK_HALF", 4, 1, "the streak FIFO has filled to half its depth"),
        )),
        Register("IRQ_ENABLE", 0x020, "rw", "interrupt enables, bits as IRQ_PENDING",
                 (Field("MASK", 0, IRQ_CAUSES, "enabled causes"),)),
        Register("MATCH_DATA", 0x024, "pop", "match FIFO: MATCH_WORDS words per record, least significant first"),
        Register("MATCH_LEVEL", 0x028, "ro", "words in the match FIFO"),
        Register("MATCH_LOST", 0x02C, "ro", "match records lost to a full match FIFO"),
        Register("STREAK_DATA", 0x030, "pop", "streak FIFO: one word per record (StreakLayout)"),
        Register("STREAK_LEVEL", 0x034, "ro", "words in the streak FIFO"),
        Register("STREAK_LOST", 0x038, "ro", "streak records lost to a full streak FIFO"),
        Register("BUS_UNMAPPED", 0x03C, "ro", "accesses to unmapped addresses (answered: reads give 0)"),
        Register("BUS_RO_WRITES", 0x040, "ro", "writes to read-only registers (ignored)"),
        Register("BUS_EMPTY_READS", 0x044, "ro", "reads of an empty FIFO's data register (gave 0)"),
        Register("FRAMES_IN", 0x048, "ro", "frames admitted to the cores"),
        Register("FRAMES_DISCARDED", 0x04C, "ro", "frames discarded while ENABLE was 0"),
        Register("TAP_LOST", 0x050, "ro", "tap pixels dropped because the tap port was not ready (the rest of "
                 "their frame is dropped too)"),
        Register("GATE_TIMEOUTS", 0x054, "ro", "frames admitted after the cores failed to finish the previous "
                 "one within the frame gate's timeout"),
        Register("SEARCH_OFFSET", 0x058, "rw", "correlator search offset (guided search, docs/matcher.md): each "
                 "feature's search area is centred at (x + DX, y + DY), then clamped into the frame (next pair: "
                 "sampled when the correlator takes a pair, as frame k is stored for pair (k-1, k))", (
                     Field("DX", 0, OFFSET_X_BITS, "horizontal offset, two's complement, {}..{}".format(
                         *OFFSET_X_RANGE)),
                     Field("DY", 16, OFFSET_Y_BITS, "vertical offset, two's complement, {}..{}".format(
                         *OFFSET_Y_RANGE)))),
        Register("SEARCH_LINEAR", 0x05C, "rw", "the search offset's linear part (docs/matcher.md): a feature at "
                 "(u, v) from the frame's centre is moved by (P*u - Q*v, Q*u + P*v) / 2^15 more, rounded half up "
                 "(sampled with SEARCH_OFFSET)", (
                     Field("P", 0, LINEAR_BITS, "scale - 1 (a * cos(turn) - 1 of the similarity), units of 2^-15, "
                           "two's complement, {}..{}".format(*LINEAR_RANGE)),
                     Field("Q", 16, LINEAR_BITS, "a * sin(turn), units of 2^-15, two's complement, {}..{}".format(
                         *LINEAR_RANGE)))),
    ]
    for k in range(MAX_CLASSES):
        base = 0x080 + 8 * k
        regs += [
            Register(f"CLASS{k}_HS", base, "rw", f"colour class {k}: hue and saturation box (next frame)", (
                Field("H_LO", 0, 8, "lowest hue (a box with H_LO > H_HI wraps through 0)"),
                Field("H_HI", 8, 8, "highest hue"), Field("S_LO", 16, 8, "lowest saturation"),
                Field("S_HI", 24, 8, "highest saturation"))),
            Register(f"CLASS{k}_V", base + 4, "rw", f"colour class {k}: value box (next frame)", (
                Field("V_LO", 0, 8, "lowest value"), Field("V_HI", 8, 8, "highest value"))),
        ]
    regs += [Register(name, 0x100 + 4 * j, "ro", doc) for j, (name, _, doc) in enumerate(STATUS)]
    for k in range(HIST_BINS):
        lo, hi = hist_floor(k), hist_floor(k + 1) - 1 if k + 1 < HIST_BINS else CODE_MAX
        regs.append(Register(
            f"HARRIS_HIST_{k}", HARRIS_HIST_BASE + 4 * k, "ro",
            f"Harris candidate histogram, bin {k}: the last complete frame's candidates (features at threshold 1) "
            f"with 2^{k} <= R < 2^{k + 1}, strength code {lo}..{hi} (docs/harris.md)", (
                Field("COUNT", 0, HIST_BITS, "candidates"),
                Field("FRAME", 24, HIST_FRAME_BITS, "the frame they are of: frames the detector completed, modulo "
                      "256 (1: the first after reset; 0: none yet)")), table="harris_hist"))
    return regs


REGISTERS = _registers()
BY_NAME = {r.name: r for r in REGISTERS}


def tables(registers=REGISTERS):
    """``{table: registers}`` of the registers read through an index, in index order."""
    out = {}
    for r in registers:
        if r.table:
            out.setdefault(r.table, []).append(r)
    for name, regs in out.items():
        regs.sort(key=lambda r: r.offset)
        span = 4 << (len(regs) - 1).bit_length()
        if any(r.kind != "ro" for r in regs) or regs[0].offset % span or any(
                r.offset != regs[0].offset + 4 * k for k, r in enumerate(regs)):
            raise ValueError(f"table {name}: its registers must be ro, consecutive and start at a multiple of "
                             f"0x{span:x}")
    return out


def check(registers=REGISTERS):
    """Offsets are word-aligned and unique, fields fit and do not overlap, tables are well formed."""
    tables(registers)
    seen = set()
    for r in registers:
        if r.offset % 4 or r.offset in seen:
            raise ValueError(f"{r.name}: offset 0x{r.offset:03x} is unaligned or taken")
        seen.add(r.offset)
        bits = 0
        for f in r.fields:
            m = ((1 << f.width) - 1) << f.lsb
            if f.lsb + f.width > 32 or bits & m:
                raise ValueError(f"{r.name}.{f.name} overlaps or leaves the register")
            bits |= m


def c_header(registers=REGISTERS):
    """The register map as a C header for processor firmware."""
    out = ["/* heliovision sensor registers: generated by `heliovision regs --c-header`; do not edit. */",
           "#ifndef HELIOVISION_REGS_H", "#define HELIOVISION_REGS_H", "",
           f"#define HV_ID_VALUE 0x{SENSOR_ID:08X}u", f"#define HV_VERSION_VALUE 0x{VERSION:08X}u",
           f"#define HV_MATCH_WORDS {MATCH_WORDS}u", ""]
    for r in registers:
        out.append(f"#define HV_{r.name} 0x{r.offset:03X}u  /* {r.kind}: {r.doc} */")
        for f in r.fields:
            mask = ((1 << f.width) - 1) << f.lsb
            out += [f"#define HV_{r.name}_{f.name}_SHIFT {f.lsb}u",
                    f"#define HV_{r.name}_{f.name}_MASK 0x{mask:08X}u  /* {f.doc} */"]
    out += ["", "#endif", ""]
    return "\n".join(out)


def markdown(registers=REGISTERS):
    """The register map as the Markdown table of ``docs/sensor.md``."""
    rows = ["| offset | name | kind | reset | meaning |", "| --- | --- | --- | --- | --- |"]
    for r in registers:
        fields = "; ".join(f"`{f.name}` [{f.lsb + f.width - 1}:{f.lsb}] {f.doc}" for f in r.fields)
        init = f"0x{r.init:X}" if r.kind == "rw" else ""
        rows.append(f"| 0x{r.offset:03X} | `{r.name}` | {r.kind} | {init} | {r.doc}"
                    + (f": {fields}" if fields else "") + " |")
    return "\n".join(rows)
