"""The sequence commands: ``heliovision drift``, ``track`` and ``demo`` (docs/cli.md), and the match and
help fixes of issue 14, on small rendered sequences."""

import functools
import json

import cv2
import numpy as np
import pytest

from heliovision.sw import autopilot_link, scenes
from heliovision.sw.cli import main
from tb import images

W, H = 160, 120


def run(capfd, *argv):
    code = main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


@functools.lru_cache(maxsize=None)
def _ground():
    return scenes.ground(512, seed=11)


def _write(folder, frames):
    folder.mkdir(exist_ok=True)
    for i, f in enumerate(frames):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.ascontiguousarray(f[..., ::-1]))
    return folder


@pytest.fixture
def rotation(tmp_path):
    seq = scenes.drift_sequence("rotation", _ground(), scenes.Camera(seed=2), 4, W, H, seed=2)
    return _write(tmp_path / "rot", seq.frames)


@pytest.fixture
def target(tmp_path):
    path = scenes.fig6_path() * [W / scenes.WIDTH, H / scenes.HEIGHT]
    path = path[np.round(np.linspace(0, len(path) - 1, 60)).astype(int)]
    seq = scenes.target_sequence(_ground(), scenes.Camera(seed=3), path, W, H, seed=3, radius=4)
    return _write(tmp_path / "target", seq.frames), seq


@pytest.mark.parametrize("name", images.PHOTOS)
def test_drift_finds_soft_photographed_ground_by_default(capfd, tmp_path, name):
    """A real photograph, blurred (σ 1.5 px of the photo) and at half its contrast: the default feature
    budget lowers the threshold after the first frame, which a fixed threshold finds nothing in."""
    g = cv2.GaussianBlur(images.photo(name, 2.0).astype(np.float32), (0, 0), 3)
    g = np.clip(128 + (g - g.mean()) * 0.5, 0, 255).astype(np.uint8)
    seq = scenes.drift_sequence("translation", np.repeat(g[..., None], 3, 2), scenes.Camera(seed=2), 5, W, H, seed=2)
    folder = _write(tmp_path / name, seq.frames)
    fixed = json.loads(run(capfd, "drift", folder, "--json", "--features", "0")[1])
    assert fixed["valid_pairs"] == 0 and all(p["reason"].startswith("too few features") for p in fixed["pairs"])
    code, out, _ = run(capfd, "drift", folder, "--json")
    pairs = json.loads(out)["pairs"]
    assert code == 0 and not pairs[0]["valid"] and all(p["valid"] for p in pairs[1:])
    for p, truth in zip(pairs[1:], seq.truth[1:]):
        assert p["features"] > 200 and abs(p["tx"] - truth.tx) < 0.25 and abs(p["ty"] - truth.ty) < 0.25


def test_drift_json_csv_plot_packets(capfd, rotation, tmp_path):
    outs = [tmp_path / n for n in ("d.csv", "d.png", "d.bin")]
    code, out, err = run(capfd, "drift", rotation, "--json", "--csv", outs[0], "--plot", outs[1],
                         "--packets", outs[2])
    assert code == 0 and err == "", err             # short: no progress line
    res = json.loads(out)
    assert (res["frames"], res["width"], res["height"], res["backend"]) == (5, W, H, "model")
    assert res["valid_pairs"] == 4 and res["invalid_pairs"] == 0 and len(res["pairs"]) == 4
    p = res["pairs"][0]
    assert {"k", "valid", "reason", "scale", "rotation_deg", "tx", "ty", "dx", "dy", "features", "matches",
            "used", "inliers", "gates", "accumulated"} <= set(p)
    assert p["valid"] and abs(p["rotation_deg"] - 3.0) < 0.1 and p["used"] <= p["matches"] <= p["features"]
    assert res["accumulated"]["rotation_deg"] == pytest.approx(12.0, abs=0.2)
    assert res["pairs"][-1]["accumulated"]["rotation_deg"] == pytest.approx(res["accumulated"]["rotation_deg"],
                                                                           abs=1e-5)
    lines = outs[0].read_text().splitlines()
    assert lines[0].startswith("k,valid,reason,scale") and len(lines) == 5
    assert outs[1].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    packets = autopilot_link.Decoder().feed(outs[2].read_bytes())
    assert [p.type for p in packets] == [autopilot_link.TYPE_DRIFT] * 4
    assert packets[0].report.theta == pytest.approx(np.radians(res["pairs"][0]["rotation_deg"]), abs=1e-6)
    code, out, _ = run(capfd, "drift", rotation)
    assert code == 0 and "accumulated: rotation" in out


def test_drift_guided_follows_20_px_per_frame(capfd, tmp_path):
    """``drift --guided``: 20 px down per frame at 320x240 (beyond the search area's ±12 rows);
    guided, every pair is valid and right and the pairs after the first are searched 20 rows down;
    unguided, the pairs after the first are wrong or invalid."""
    w, h = 320, 240
    truth = [scenes.about_centre(ty=20.0, width=w, height=h)] * 3
    seq = scenes.motion_sequence(truth, scenes.ground(1024, seed=5), scenes.Camera(seed=5), w, h, seed=5)
    folder = _write(tmp_path / "down", seq.frames)
    code, out, _ = run(capfd, "drift", folder, "--guided", "--json", "--csv", tmp_path / "g.csv")
    res = json.loads(out)
    assert code == 0 and res["guided"] and res["valid_pairs"] == 3
    assert [p["search_offset"][:2] for p in res["pairs"]] == [[0, 0], [0, 20], [0, 20]]
    lines = [line.split(",")[-4:] for line in (tmp_path / "g.csv").read_text().splitlines()]
    assert lines[0] == ["search_dx", "search_dy", "search_p", "search_q"]
    assert [row[:2] for row in lines[1:]] == [["0", "0"], ["0", "20"], ["0", "20"]]
    assert [row[2:] for row in lines[1:]] == [[str(v) for v in p["search_offset"][2:]] for p in res["pairs"]]
    assert all(abs(p["dy"] - 20) < 0.1 and abs(p["dx"]) < 0.1 for p in res["pairs"])
    assert res["accumulated"]["dy"] == pytest.approx(60, abs=0.2)
    code, out, _ = run(capfd, "drift", folder, "--json")
    res = json.loads(out)
    assert code == 0 and not res["guided"]
    assert all(not p["valid"] or abs(p["dy"] - 20) > 5 for p in res["pairs"][1:])
    code, out, _ = run(capfd, "drift", folder, "--guided")
    assert code == 0 and "(model, guided search): 3 valid pairs" in out


def test_drift_reports_invalid_pairs_with_their_reason(capfd, tmp_path):
    flat = [np.full((H, W, 3), 100, np.uint8)] * 3
    code, out, _ = run(capfd, "drift", _write(tmp_path / "flat", flat), "--json")
    res = json.loads(out)
    assert code == 0 and res["invalid_pairs"] == 2
    assert res["pairs"][0]["reason"].startswith("too few features: 0 in frame 0")
    code, out, _ = run(capfd, "drift", tmp_path / "flat")
    assert "invalid: too few features" in out


@pytest.mark.parametrize("extra,message", [
    ([], "No such file"),
    (["--plot", "x.jpg"], "the name must end in .png"),
    (["--csv", "/nonexistent/x.csv"], "folder /nonexistent does not exist"),
    (["--ransac-threshold", "0"], "--ransac-threshold must be"),
    (["--threshold", "9000"], "--threshold must be 0..8191"),
])
def test_drift_bad_input_is_one_line(capfd, tmp_path, rotation, extra, message):
    source = tmp_path / "missing" if not extra else rotation
    code, out, err = run(capfd, "drift", source, *extra)
    assert code == 2 and out == "" and len(err.splitlines()) == 1 and message in err, err


def test_drift_needs_two_frames_of_one_size(capfd, tmp_path, rotation):
    code, _, err = run(capfd, "drift", rotation / "000.png")
    assert code == 2 and "a sequence needs at least two" in err
    cv2.imwrite(str(rotation / "999.png"), np.zeros((H + 2, W, 3), np.uint8))
    code, _, err = run(capfd, "drift", rotation)
    assert code == 2 and "but the first frame is" in err


def test_track_json_packets_and_calibration(capfd, target, tmp_path):
    folder, seq = target
    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"alpha": [0.0, 1.0, 0.0], "image_size": [W, H]}))
    code, out, err = run(capfd, "track", folder, "--json", "--calibration", calib, "--packets", tmp_path / "t.bin",
                         "--plot", tmp_path / "t.png", "--csv", tmp_path / "t.csv", "--quiet")
    assert code == 0 and err == ""
    res = json.loads(out)
    rows = res["per_frame"]
    assert res["frames"] == len(rows) == 60
    r = rows[15]            # the dots move ~7 px a frame; after a few frames the filter has their velocity
    assert r["valid"] and r["scale"] == pytest.approx(1.0, abs=0.02)
    assert set(r["red"]) == {"raw", "mass", "filtered", "status", "predicted", "lost", "rejected", "coasting"}
    assert np.hypot(*np.subtract(r["red"]["filtered"], seq.red[15])) < 1.5
    away = [r for r in rows if r["red"]["raw"] is None]
    assert away and all(r["red"]["predicted"] and r["red"]["status"] == "missing" for r in away)
    packets = autopilot_link.Decoder().feed((tmp_path / "t.bin").read_bytes())
    assert len(packets) == 2 * 60 - 1
    assert (tmp_path / "t.csv").read_text().count("\n") == 61
    code, out, _ = run(capfd, "track", folder)
    assert code == 0 and "target valid in" in out


def test_track_calibration_of_another_size_is_refused(capfd, target, tmp_path):
    folder, _ = target
    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"alpha": [0.0, 1.0, 0.0], "image_size": [640, 480]}))
    code, _, err = run(capfd, "track", folder, "--calibration", calib)
    assert code == 2 and "calibration of 640x480 images, frames are 160x120" in err
    calib.write_text("{")
    code, _, err = run(capfd, "track", folder, "--calibration", calib)
    assert code == 2 and "not a calibration file" in err and len(err.splitlines()) == 1


def test_progress_line_for_long_runs_and_quiet(capfd, rotation, monkeypatch):
    from heliovision.sw import progress

    monkeypatch.setattr(progress.Progress.__init__, "__defaults__", (None, False, 0.0, None))
    code, _, err = run(capfd, "drift", rotation)
    assert code == 0 and "drift: 5 frames in" in err
    code, _, err = run(capfd, "drift", rotation, "--quiet")
    assert code == 0 and err == ""


def test_demo_small(capfd, tmp_path):
    out = tmp_path / "demo"
    code, text, _ = run(capfd, "demo", "--size", "160x120", "--pairs", "6", "--out", out, "--jobs", "1", "--quiet")
    assert code == 0 and "| rotation, 6 pairs" in text and "6.29 %" in text
    res = json.loads((out / "results.json").read_text())
    for name in scenes.EXPERIMENTS:
        d = res["drift"][name]
        assert d["pairs"] == 6 and d["invalid_pairs"] == 0 and d["error_pct"] < 1.0, (name, d)
    assert res["drift"]["rotation"]["true_total"] == pytest.approx(18.0)
    report = (out / "report.md").read_text()
    assert "2.69 %" in report and "2.0 %" in report and "≈12 px" in report
    for fig in ("fig5.png", "fig6.png"):
        assert (out / fig).read_bytes()[:4] == b"\x89PNG"


def test_demo_bad_options(capfd, tmp_path):
    (tmp_path / "f").write_text("")
    for argv, message in ((["--size", "10x10"], "--size 10x10"), (["--size", "big"], "expected WxH"),
                          (["--out", tmp_path / "f"], "exists and is not a directory"),
                          (["--pairs", "1"], "--pairs must be at least 2")):
        code, _, err = run(capfd, "demo", *argv)
        assert code == 2 and message in err and len(err.splitlines()) == 1, err


def test_match_json_names_the_count_feature_count(capfd, rotation):
    code, out, _ = run(capfd, "match", rotation / "000.png", rotation / "001.png", "--json")
    res = json.loads(out)
    assert code == 0 and "features" not in res and res["feature_count"] >= res["count"] > 0


def test_top_level_help_is_plain_text(capfd):
    with pytest.raises(SystemExit):
        main(["--help"])
    out, _ = capfd.readouterr()
    assert "``" not in out and ":mod:" not in out and "demo" in out and "drift" in out
