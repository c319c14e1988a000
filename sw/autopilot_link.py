"""Binary packets from the sensor to the autopilot over a serial line. The spec is
``docs/autopilot_link.md``.

Frame layout (multi-byte fields little-endian)::

    offset  size  field
    0       2     sync 0xA5 0x5A
    2       1     type (TYPE_DRIFT, TYPE_TARGET)
    3       1     sequence number, modulo 256
    4       1     payload length L (fixed per type)
    5       L     payload
    5+L     2     CRC-16/CCITT-FALSE over bytes 2 .. 4+L (type, sequence, length, payload)

CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR
(check value of ``b"123456789"`` is 0x29B1).
"""

import struct
from dataclasses import dataclass

SYNC = b"\xa5\x5a"
TYPE_DRIFT = 0x01
TYPE_TARGET = 0x02
HEADER = 5  # sync, type, sequence, length
TRAILER = 2  # CRC


def _crc_table():
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data, crc=0xFFFF):
    """CRC-16/CCITT-FALSE of ``data`` (polynomial 0x1021, init 0xFFFF, MSB first, no final XOR)."""
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ _CRC_TABLE[(crc >> 8) ^ byte]
    return crc


@dataclass(frozen=True)
class DriftReport:
    """Frame-to-frame similarity for drift correction (payload of ``TYPE_DRIFT``).

    ``valid`` (u8), ``scale``, ``theta`` (rad), ``tx``, ``ty`` (px) as float32, ``inliers`` and
    ``matches`` as u16. Invalid estimates are sent with their numbers zero.
    """

    valid: bool
    scale: float
    theta: float
    tx: float
    ty: float
    inliers: int
    matches: int

    FORMAT = "<B4fHH"

    @classmethod
    def from_result(cls, result):
        """Report of a :class:`heliovision.sw.similarity.SimilarityResult`."""
        sim = result.similarity
        numbers = (sim.scale, sim.theta, sim.tx, sim.ty) if result.valid else (0.0,) * 4
        return cls(result.valid, *numbers, min(result.inlier_count, 0xFFFF), min(result.matches, 0xFFFF))


@dataclass(frozen=True)
class TargetReport:
    """Target similarity against the reference pair and the dot positions (payload of
    ``TYPE_TARGET``).

    ``valid`` (u8), ``status`` (u8: bits 0–1 red, bits 2–3 cyan; 0 inlier, 1 outlier, 2 missing),
    ``scale``, ``theta`` (rad), ``tx``, ``ty``, ``red_x``, ``red_y``, ``cyan_x``, ``cyan_y`` as float32.
    """

    valid: bool
    status: int
    scale: float
    theta: float
    tx: float
    ty: float
    red_x: float
    red_y: float
    cyan_x: float
    cyan_y: float

    FORMAT = "<BB8f"

    STATUS_CODES = {"inlier": 0, "outlier": 1, "missing": 2}

    @classmethod
    def from_estimate(cls, estimate):
        """Report of a :class:`heliovision.sw.target.TargetEstimate` (positions not yet known are sent as 0)."""
        status = cls.STATUS_CODES[estimate.status["red"]] | cls.STATUS_CODES[estimate.status["cyan"]] << 2
        sim = estimate.similarity
        numbers = (sim.scale, sim.theta, sim.tx, sim.ty) if estimate.valid else (0.0,) * 4
        dots = [v for d in ("red", "cyan") for v in (estimate.positions[d] or (0.0, 0.0))]
        return cls(estimate.valid, status, *numbers, *dots)


REPORTS = {TYPE_DRIFT: DriftReport, TYPE_TARGET: TargetReport}
_LENGTH = {t: struct.calcsize(r.FORMAT) for t, r in REPORTS.items()}


@dataclass(frozen=True)
class Packet:
    """A decoded packet: its ``type``, ``sequence`` number and parsed ``report``."""

    type: int
    sequence: int
    report: object


def encode(report, sequence):
    """Frame a :class:`DriftReport` or :class:`TargetReport` with sequence number ``sequence``
    (taken modulo 256).

    Raises
    ------
    ValueError
        For another object, or fields that do not fit their types.
    """
    kind = next((t for t, r in REPORTS.items() if isinstance(report, r)), None)
    if kind is None:
        raise ValueError(f"cannot encode {type(report).__name__}")
    fields = [getattr(report, name) for name in report.__dataclass_fields__]
    try:
        payload = struct.pack(report.FORMAT, *fields)
    except (struct.error, OverflowError) as exc:     # OverflowError: a float beyond float32
        raise ValueError(f"field out of range: {exc}") from None
    body = bytes([kind, sequence & 0xFF, len(payload)]) + payload
    return SYNC + body + struct.pack("<H", crc16(body))


class Decoder:
    """Streaming decoder: feed it any bytes, get back the complete, CRC-checked packets.

    It resynchronises after garbage, corrupted or truncated packets: a candidate packet that fails
    (unknown type, wrong length, bad CRC) is dropped by one byte only and the search for the sync
    pattern resumes, so a good packet hidden behind a false start is still found. It never raises
    on any byte sequence.

    Attributes
    ----------
    packets, crc_errors, header_errors, skipped, lost, duplicates : int
        Packets delivered; candidates rejected by CRC; by type/length; bytes discarded while
        searching for sync; packets missing according to the sequence numbers; packets whose
        sequence number repeats the previous one (delivered all the same).
    """

    def __init__(self):
        self._buf = bytearray()
        self._last_seq = None
        self.packets = self.crc_errors = self.header_errors = self.skipped = self.lost = 0
        self.duplicates = 0

    def feed(self, data):
        """Add received bytes (any bytes-like object); return the :class:`Packet` list they complete."""
        self._buf.extend(memoryview(data).cast("B"))
        out = []
        while True:
            start = self._buf.find(SYNC)
            if start < 0:
                # Keep a trailing first sync byte: its partner may be in the next chunk.
                keep = 1 if self._buf[-1:] == SYNC[:1] else 0
                self.skipped += len(self._buf) - keep
                del self._buf[: len(self._buf) - keep]
                return out
            self.skipped += start
            del self._buf[:start]
            if len(self._buf) < HEADER:
                return out
            kind, seq, length = self._buf[2], self._buf[3], self._buf[4]
            if _LENGTH.get(kind) != length:
                self.header_errors += 1
                self._drop_one()
                continue
            end = HEADER + length + TRAILER
            if len(self._buf) < end:
                return out
            body = bytes(self._buf[2 : HEADER + length])
            (crc,) = struct.unpack_from("<H", self._buf, HEADER + length)
            if crc != crc16(body):
                self.crc_errors += 1
                self._drop_one()
                continue
            del self._buf[:end]
            valid, *rest = struct.unpack(REPORTS[kind].FORMAT, body[3:])
            report = REPORTS[kind](bool(valid), *rest)
            if self._last_seq is not None and seq == self._last_seq:
                self.duplicates += 1                  # a repeated packet, not 255 lost ones
            elif self._last_seq is not None:
                self.lost += (seq - self._last_seq - 1) % 256
            self._last_seq = seq
            self.packets += 1
            out.append(Packet(kind, seq, report))

    def _drop_one(self):
        del self._buf[:1]
        self.skipped += 1
