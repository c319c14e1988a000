"""The streak-record check shared by the streak finder's and the colour pipeline's cocotb benches."""

import numpy as np

from heliovision.hdl.model.streak import streaks

FIELDS = {"cls": "class", "row": "row", "first": "first", "last": "last"}


def model_records(framing):
    """The model's records of every frame of a resynchronised input, one array per frame."""
    return [streaks(f, r) for f, r in zip(framing.frames, framing.received)]


async def check_records(dut, cfg, words, framing):
    """Stream ``words`` through a records-producing DUT and compare everything with the model.

    ``framing`` is the resynchronised view of the input (:func:`heliovision.hdl.model.pixel.split_frames`) of
    class masks. Without overflow the records must be equal; with ``cfg["overflow"]`` they must be
    an ordered subsequence whose shortfall the overflow counter accounts for exactly. Reports the
    latency from each record's last pixel to the record when the input has no faults.
    """
    from heliovision.hdl.streak import StreakLayout
    from tb.coretb import CoreTB, report
    from tb.scoreboard import compare_records, compare_values

    w, h = cfg["size"]
    per_frame = model_records(framing)
    expected = np.concatenate(per_frame)
    heavy = cfg.get("overflow", False)
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"])
    await tb.reset()
    # With overflow the number of records depends on the stalls: collect until the FIFO drains.
    got = (await tb.stream({"i": words}, {"o": (StreakLayout(w, h), None if heavy else len(expected))},
                           timeout=20 * (len(words) + len(expected)) + 2000,
                           settle=40 * w if heavy else 32))["o"]
    if cfg.get("corrupt"):
        got["first"][len(expected) // 2] ^= 1
    got = {f: got[k] for k, f in FIELDS.items()}
    if heavy:
        lost = int(dut.overflow.value)
        assert lost > 0, "the overflow test did not overflow"
        compare_values("records received + overflow", len(expected), len(got["row"]) + lost)
        table = np.stack([got[f] for f in FIELDS.values()], -1)
        ref = np.stack([expected[f].astype(np.int64) for f in FIELDS.values()], -1)
        pos = 0
        for r in table:                                   # an ordered subsequence of the model's
            while pos < len(ref) and not np.array_equal(ref[pos], r):
                pos += 1
            assert pos < len(ref), f"record {r.tolist()} is not in the model's output (in order)"
            pos += 1
    else:
        compare_records("streaks", expected, got, list(FIELDS.values()))
        compare_values("overflow", 0, int(dut.overflow.value))
        compare_values("count of the last frame", len(per_frame[-1]), int(dut.count.value))
    compare_values("frames", len(framing.frames), int(dut.frames.value))
    compare_values("frame_errors", framing.errors, int(dut.frame_errors.value))
    compare_values("dropped", framing.dropped, int(dut.dropped.value))
    compare_values("error after a good last frame", 0, int(dut.error.value))
    if not cfg.get("faults") and not heavy:
        frame = np.concatenate([np.full(len(r), j) for j, r in enumerate(per_frame)])
        last_pixel = frame * w * h + got["row"] * w + got["last"]
        cycles = tb.transfer_cycles
        lat = np.asarray(cycles["o"]) - np.asarray(cycles["i"])[last_pixel]
        inner = got["last"] != w - 1
        report(tb, pixels=len(per_frame) * w * h, records=len(expected),
               records_per_frame=len(expected) / len(per_frame),
               record_latency_min=int(lat.min()) if len(lat) else None,
               record_latency_max=int(lat.max()) if len(lat) else None,
               # Runs that end inside their row wait for the next pixel to show the end.
               record_latency_inner_min=int(lat[inner].min()) if inner.any() else None,
               input_cycles=int(cycles["i"][-1] - cycles["i"][0] + 1))
    return tb
