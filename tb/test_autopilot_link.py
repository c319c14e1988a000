"""Autopilot packets (heliovision.sw.autopilot_link): format, CRC, and a decoder fuzzed with hypothesis."""

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heliovision.sw.autopilot_link import (
    SYNC,
    TYPE_DRIFT,
    TYPE_TARGET,
    Decoder,
    DriftReport,
    TargetReport,
    crc16,
    encode,
)
from heliovision.sw.similarity import estimate_similarity
from heliovision.sw.target import TargetTracker

f32 = st.floats(-1e6, 1e6, width=32)
u16 = st.integers(0, 65535)
drift = st.builds(DriftReport, st.booleans(), f32, f32, f32, f32, u16, u16)
target = st.builds(TargetReport, st.booleans(), st.integers(0, 255), f32, f32, f32, f32, f32, f32, f32, f32)
reports = st.lists(st.one_of(drift, target), min_size=1, max_size=8)


def test_crc_check_value():
    assert crc16(b"123456789") == 0x29B1  # CRC-16/CCITT-FALSE


def test_layout():
    pkt = encode(DriftReport(True, 1.5, -0.25, 3.0, 4.0, 7, 9), 300)
    assert pkt[:2] == SYNC and pkt[2] == TYPE_DRIFT and pkt[3] == 300 % 256 and pkt[4] == len(pkt) - 7
    assert struct.unpack("<B4fHH", pkt[5:-2]) == (1, 1.5, -0.25, 3.0, 4.0, 7, 9)
    assert struct.unpack("<H", pkt[-2:])[0] == crc16(pkt[2:-2])
    assert encode(TargetReport(False, 0, *[0.0] * 8), 0)[2] == TYPE_TARGET


def test_encode_rejects():
    with pytest.raises(ValueError):
        encode("drift", 0)
    with pytest.raises(ValueError):
        encode(DriftReport(True, 1, 0, 0, 0, 70000, 0), 0)


@settings(max_examples=50, deadline=None)
@given(reps=reports, chunks=st.lists(st.integers(1, 40), min_size=1, max_size=20))
def test_round_trip_in_any_chunking(reps, chunks):
    stream = b"".join(encode(r, k) for k, r in enumerate(reps))
    d, got, pos, i = Decoder(), [], 0, 0
    while pos < len(stream):
        n = chunks[i % len(chunks)]
        got += d.feed(stream[pos : pos + n])
        pos, i = pos + n, i + 1
    assert [p.sequence for p in got] == list(range(len(reps)))
    for p, r in zip(got, reps, strict=True):
        want = type(r)(*[np.float32(v) if isinstance(v, float) else v for v in r.__dict__.values()])
        assert p.report == want
    assert d.crc_errors == d.header_errors == d.skipped == d.lost == 0


@settings(max_examples=50, deadline=None)
@given(data=st.binary(max_size=600), chunk=st.integers(1, 64))
def test_never_raises_on_any_bytes(data, chunk):
    d = Decoder()
    for k in range(0, len(data), chunk):
        d.feed(data[k : k + chunk])
    d.feed(bytearray(data[:3]))
    d.feed(memoryview(data))


@settings(max_examples=50, deadline=None)
@given(reps=reports, garbage=st.lists(st.binary(max_size=30), min_size=9, max_size=9))
def test_resynchronises_after_garbage(reps, garbage):
    # Arbitrary garbage, false sync words included: every packet must still come through. The
    # zero padding lets a false header at the end be refuted by its CRC instead of waiting for data.
    parts = [g + encode(r, k) for k, (g, r) in enumerate(zip(garbage, reps, strict=False))]
    stream = b"".join(parts) + garbage[-1] + bytes(300)
    got = Decoder().feed(stream)
    assert [p.sequence for p in got] == list(range(len(reps)))


@settings(max_examples=50, deadline=None)
@given(reps=st.lists(drift, min_size=3, max_size=8), data=st.data())
def test_corrupted_and_truncated_packets_are_dropped_only(reps, data):
    pkts = [encode(r, k) for k, r in enumerate(reps)]
    bad = data.draw(st.integers(1, len(pkts) - 2))  # lost is counted between received packets
    if data.draw(st.booleans()):
        pos = data.draw(st.integers(2, len(pkts[bad]) - 1))
        bit = data.draw(st.integers(0, 7))
        pkts[bad] = pkts[bad][:pos] + bytes([pkts[bad][pos] ^ (1 << bit)]) + pkts[bad][pos + 1 :]
    else:
        pkts[bad] = pkts[bad][: data.draw(st.integers(1, len(pkts[bad]) - 1))]
    d = Decoder()
    got = d.feed(b"".join(pkts))
    assert [p.sequence for p in got] == [k for k in range(len(reps)) if k != bad]
    assert d.lost == 1


def test_false_sync_in_garbage_does_not_hide_the_next_packet():
    pkt = encode(DriftReport(True, 1.0, 0.0, 0.0, 0.0, 1, 1), 5)
    fake = SYNC + bytes([TYPE_DRIFT, 0, len(pkt) - 7])  # a plausible header that fails its CRC
    d = Decoder()
    got = d.feed(fake + pkt + pkt)
    assert [p.sequence for p in got] == [5, 5] and d.crc_errors >= 1


def test_sync_split_across_chunks():
    pkt = encode(TargetReport(True, 5, *[1.0] * 8), 1)
    d = Decoder()
    assert d.feed(b"\x00" + pkt[:1]) == []
    (p,) = d.feed(pkt[1:])
    assert p.report.status == 5 and p.report.valid is True


def test_reports_from_results():
    src = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    rep = DriftReport.from_result(estimate_similarity(src, src * 2 + 1))
    assert rep.valid and rep.scale == pytest.approx(2.0) and (rep.inliers, rep.matches) == (3, 3)
    invalid = DriftReport.from_result(estimate_similarity(src[:1], src[:1]))
    assert invalid == DriftReport(False, 0, 0, 0, 0, 0, 1)
    tracker = TargetTracker(reference=[[10.0, 0.0], [0.0, 0.0]])
    rep = TargetReport.from_estimate(tracker.step(None, (5.0, 6.0)))
    assert not rep.valid and rep.status == 2 and (rep.red_x, rep.cyan_x, rep.cyan_y) == (0.0, 5.0, 6.0)
    rep = TargetReport.from_estimate(tracker.step((25.0, 6.0), (5.0, 6.0)))
    assert rep.valid and rep.status == 0 and rep.scale == pytest.approx(2.0)
    (pkt,) = Decoder().feed(encode(rep, 3))
    assert pkt.report == rep


def test_repeated_sequence_is_a_duplicate_not_255_lost():
    from heliovision.sw.autopilot_link import DriftReport

    report = DriftReport(True, 1.0, 0.0, 0.0, 0.0, 10, 12)
    d = Decoder()
    d.feed(encode(report, 7) + encode(report, 7) + encode(report, 8))
    assert (d.packets, d.duplicates, d.lost) == (3, 1, 0)


def test_float_overflow_is_a_value_error():
    from heliovision.sw.autopilot_link import DriftReport

    with pytest.raises(ValueError, match="out of range"):
        encode(DriftReport(True, 1e39, 0.0, 0.0, 0.0, 10, 12), 0)
