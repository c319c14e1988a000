"""The whole sensor free-running (``heliovision.sw.sensor``, ``heliovision.hdl.sim.harness.SensorRun``)
against the sensor model: matches, streaks and every tap image, with seeded idle cycles on the pixel
stream and back-pressure on the processor and the tap port."""

import json

import numpy as np
import pytest

from heliovision.hdl.model import sensor as model
from heliovision.hdl.regs import TAP_SOURCES
from heliovision.sw import sensor
from tb.scoreboard import compare_records
from tb.test_sensor import CLASSES, THRESHOLD, scene

#: A frame period (in cycles) long enough for the correlator (one group) to match a pair of the scene.
PERIOD = 160_000
MATCH_FIELDS = list(model.matcher.PAIR_DTYPE.names)


def _check(got, want, what=""):
    for g, w in zip(got.frames, want.frames, strict=True):
        compare_records(f"{what}matches of pair ({w.k - 1}, {w.k})", w.matches, g.matches, MATCH_FIELDS)
        compare_records(f"{what}streaks of frame {w.k}", w.streaks, g.streaks, ["class", "row", "first", "last"])
        # The Harris histogram as the software reader has it from HARRIS_HIST_k: every frame's from
        # the MATCHES service of the pair it closes (Harris has finished it then); the first frame's
        # only when its STREAKS service came after Harris finished it.
        assert (g.histogram is None and w.k == 0) or g.histogram.tolist() == w.histogram.tolist(), \
            f"{what}histogram of frame {w.k}: {g.histogram} read, {w.histogram} in the model"
    assert got.simulation["protocol_violations"] == 0


@pytest.mark.parametrize("tap", TAP_SOURCES)
def test_sensor_freerun_equals_model(sim, tap):
    """Four frames; the tap image, the matches and the streaks equal the model's, bit for bit, with
    a search offset and its linear part written to SEARCH_OFFSET and SEARCH_LINEAR (13 of the 41
    matches differ from those of the offset alone, 4 from the unguided ones)."""
    frames = scene(4, 71)
    cfg = sensor.Config(THRESHOLD, CLASSES, search_offset=(-6, 7, -9000, 12000))
    want = sensor.run(frames, cfg, tap=tap)
    got = sensor.run(frames, cfg, sim, groups=1, tap=tap, fps=sensor.CLOCK_HZ / PERIOD,
                     pause={"i": 40, "reads": 60, "tap": 30}, seed=5)
    _check(got, want)
    assert len(got.tap) == len(frames)
    for k, (g, w) in enumerate(zip(got.tap, want.tap)):
        assert g.shape == w.shape and np.array_equal(g, np.asarray(w).astype(g.dtype)), f"tap {tap}, frame {k}"
    assert all(len(f.matches) for f in got.frames[1:]) and got.frames[-1].counters["TAP_LOST"] == 0


def test_sensor_freerun_skips_pairs_when_frames_outrun_the_correlator(sim):
    """Frames back to back and one correlator group: the frame store skips pairs; each skip is
    counted, the skipped frames carry no matches, and every pair that was matched is right."""
    frames = scene(4, 71)
    cfg = sensor.Config(THRESHOLD, CLASSES)
    want = sensor.run(frames, cfg)
    got = sensor.run(frames, cfg, sim, groups=1, fps=0)
    skipped = got.frames[-1].counters["STORE_SKIPPED"]
    assert skipped > 0
    empty = [f.k for f in got.frames[1:] if len(f.matches) == 0]
    assert len(empty) == skipped
    for g, w in zip(got.frames, want.frames):
        if g.k not in empty:
            compare_records(f"matches of pair ({w.k - 1}, {w.k})", w.matches, g.matches, MATCH_FIELDS)


def test_sensor_freerun_tap_never_stalls_the_sensor(sim):
    """A tap port that is rarely ready: tap pixels are lost and counted, and the matches and streaks
    are still right; the tap frames that did come out whole are right."""
    frames = scene(4, 71)
    cfg = sensor.Config(THRESHOLD, CLASSES)
    want = sensor.run(frames, cfg, tap="gray")
    got = sensor.run(frames, cfg, sim, groups=1, tap="gray", fps=sensor.CLOCK_HZ / PERIOD,
                     pause={"tap": 250}, seed=3)
    _check(got, want)
    assert got.frames[-1].counters["TAP_LOST"] > 0
    assert len(got.tap) < len(frames)
    for g in got.tap:
        assert any(np.array_equal(g, w) for w in want.tap)


def test_sensor_command_model_and_rtl(sim, tmp_path, capsys):
    """``heliovision sensor`` on image files: the RTL's JSON equals the model's; ``--tap`` writes
    one PNG per frame that reads back as the model's image."""
    import cv2

    from heliovision.sw.cli import main

    frames = scene(3, 71)
    for k, f in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"f{k}.png"), f[..., ::-1])
    out = tmp_path / "tap"
    out.mkdir()
    results = {}
    for backend in ("model", sim):
        argv = ["sensor", str(tmp_path / "f*.png"), "--threshold", str(THRESHOLD), "--backend", backend,
                "--groups", "1", "--fps", str(sensor.CLOCK_HZ / PERIOD), "--json"]
        assert main(argv + (["--tap", "mask", "--out", str(out)] if backend == sim else [])) == 0
        results[backend] = json.loads(capsys.readouterr().out)
    for m, r in zip(results["model"]["frames"], results[sim]["frames"]):
        assert m["matches"] == r["matches"] and m["streaks"] == r["streaks"]
    cfg = sensor.Config(THRESHOLD).model_config()
    for k, path in enumerate(results[sim]["tap"]["files"]):
        assert np.array_equal(cv2.imread(path, cv2.IMREAD_UNCHANGED), model.tap_image(frames[k], cfg, "mask"))
    assert any(r["streak_count"] for r in results[sim]["frames"])


@pytest.mark.parametrize("argv, message", [
    (["--tap", "gray"], "--tap and --out go together"),
    (["--threshold", "9000"], "--threshold must be"),
    (["--fps", "-1"], "--fps must be 0 or more"),
])
def test_sensor_command_refuses_bad_options(tmp_path, capsys, argv, message):
    import cv2

    from heliovision.sw.cli import main

    cv2.imwrite(str(tmp_path / "a.png"), scene(1, 71)[0])
    assert main(["sensor", str(tmp_path / "a.png"), *argv]) != 0
    assert message in capsys.readouterr().err


def test_sensor_command_refuses_frames_of_two_sizes(tmp_path, capsys):
    import cv2

    from heliovision.sw.cli import main

    cv2.imwrite(str(tmp_path / "a.png"), scene(1, 71)[0])
    cv2.imwrite(str(tmp_path / "b.png"), scene(1, 71)[0][:, :-1])
    assert main(["sensor", str(tmp_path)]) != 0
    assert "first frame is 70x40" in capsys.readouterr().err


@pytest.mark.parametrize("half", [True, False])
def test_sensor_freerun_half_full_interrupt_keeps_a_small_fifo_whole(sim, half):
    """A match FIFO of 64 words (7 records) against pairs of 30+ matches: served at MATCH_HALF, it
    loses nothing and every pair is right; with that cause disabled, records are lost and counted,
    and those kept are whole: each pair's are an ordered subsequence of the model's."""
    from heliovision.hdl.sim import capture
    from heliovision.sw.backend import run_rtl

    frames = scene(4, 71)
    cfg = sensor.Config(THRESHOLD, CLASSES)
    want = sensor.run(frames, cfg)
    writes = [(n, v & ~(0 if half else 0b1000) if n == "IRQ_ENABLE" else v) for n, v in sensor.writes(cfg)]
    cap = run_rtl(sim, "sensor", frames, writes, groups=1, frame_cycles=PERIOD, match_fifo=64)
    assert isinstance(cap, capture.Capture)
    got = sensor.served(cap.records["reads"], len(frames), *frames[0].shape[1::-1])
    lost = got[-1].counters["MATCH_LOST"]
    if half:
        assert lost == 0
        for g, w in zip(got, want.frames):
            compare_records(f"matches of pair ({w.k - 1}, {w.k})", w.matches, g.matches, MATCH_FIELDS)
    else:
        assert lost > 0
        served = 0
        for g, w in zip(got, want.frames):
            remaining = iter(w.matches[MATCH_FIELDS].tolist())
            kept = g.matches[MATCH_FIELDS].tolist()
            assert all(record in remaining for record in kept), f"pair ({w.k - 1}, {w.k}): a record not the model's"
            served += len(kept)
        # The last snapshot of MATCH_LOST may miss the last pair's losses (counted after it).
        assert served + lost <= sum(len(w.matches) for w in want.frames)


def test_sensor_freerun_unknown_tap_code_is_off(sim):
    """TAP.SOURCE codes above the last image select nothing: the tap port stays silent."""
    from heliovision.sw.backend import run_rtl

    frames = scene(2, 71)
    writes = [(n, 7 if n == "TAP" else v) for n, v in sensor.writes(sensor.Config(THRESHOLD, CLASSES), "gray")]
    cap = run_rtl(sim, "sensor", frames, writes, groups=1, frame_cycles=PERIOD)
    assert len(cap.records["tap"]["sof"]) == 0


@pytest.mark.long
def test_sensor_freerun_vga(sim):
    """Three full 640×480 frames through the default sensor (3 × 4 correlator) at 30 fps, with the
    paper's feature count: matches and streaks equal the model (``make sim``: a VGA build and about
    ten million cycles)."""
    from tb.bench.sensor import scene as vga_scene

    frames, threshold = vga_scene()
    cfg = sensor.Config(threshold, CLASSES)
    want = sensor.run(frames, cfg)
    got = sensor.run(frames, cfg, sim, fps=30)
    _check(got, want, "VGA ")
    assert all(len(f.matches) > 1000 for f in got.frames[1:])


@pytest.mark.parametrize("frames, message", [
    ([], "no frames"),
    ([np.zeros((40, 70, 3), np.uint8), np.zeros((40, 71, 3), np.uint8)], "frame 1"),
    ([np.zeros((40, 70), np.uint8)], "frame 0"),
    ([np.zeros((40, 70, 3), np.float32)], "frame 0"),
])
def test_sensor_api_refuses_bad_frames(frames, message):
    with pytest.raises(ValueError, match=message):
        sensor.run(frames)
