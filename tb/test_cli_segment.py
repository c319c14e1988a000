"""``heliovision segment``: model and RTL backends agree, output keys, classes file errors."""

import json

import cv2
import numpy as np
import pytest

from heliovision.sw.cli import main
from heliovision.sw.commands.segment import DEFAULT_CLASSES
from tb import images
from tb.references import opencv_streaks


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def scene(tmp_path):
    """A 40×24 disc scene (the size the pipeline tests build, so the RTL runs need no new build)."""
    rgb = images.colour_discs(24, 40, 5)
    path = tmp_path / "scene.png"
    cv2.imwrite(str(path), rgb[..., ::-1])
    return path, rgb


def test_model_json_is_opencv_inrange_with_the_default_classes(capsys, scene, tmp_path):
    path, rgb = scene
    code, out, err = run(capsys, "segment", path, "--json", "--mask", tmp_path / "m.png")
    assert code == 0 and err == ""
    res = json.loads(out)
    assert res["backend"] == "model" and res["classes"] == ["red", "cyan"] and res["overflow"] == 0
    classes = json.loads(DEFAULT_CLASSES.read_text())["classes"]
    ref = opencv_streaks(rgb, classes)
    assert res["streaks"] == [{"class": int(c), "row": int(y), "first": int(a), "last": int(b)}
                              for c, y, a, b in ref[["class", "row", "first", "last"]]]
    assert res["count"] == len(ref) > 0 and sum(res["per_class"]) == len(ref)
    assert min(res["per_class"]) > 0, "the scene must show both of the paper's colours"
    mask = cv2.imread(str(tmp_path / "m.png"), cv2.IMREAD_UNCHANGED)
    assert mask.shape == (24, 40) and set(np.unique(mask)) <= {0, 1, 2, 3}


def test_rtl_backend_output_identical_to_model(capsys, scene, tmp_path, sim):
    path, _ = scene
    model = json.loads(run(capsys, "segment", path, "--json", "--mask", tmp_path / "a.png")[1])
    code, out, _ = run(capsys, "segment", path, "--json", "--backend", sim, "--mask", tmp_path / "b.png")
    rtl = json.loads(out)
    assert code == 0 and rtl["backend"] == sim
    # Only the RTL reports its simulation (docs/cli.md); everything else must be identical.
    assert "simulation" not in model and rtl.pop("simulation")["protocol_violations"] == 0
    for r in (model, rtl):
        del r["backend"], r["mask"]
    assert rtl == model
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_text_output(capsys, scene):
    code, out, _ = run(capsys, "segment", scene[0])
    assert code == 0 and "streaks in 40x24 (model)" in out and " red row " in out


@pytest.mark.parametrize("content,message", [
    ("{", "not JSON"),
    ('{"classes": []}', "non-empty list"),
    ('{"classes": [{"h": [0, 1], "s": [0, 1]}]}', "needs"),
    ('{"classes": [{"h": [0, 300], "s": [0, 1], "v": [0, 1]}]}', "0..255"),
    (json.dumps({"classes": [{"h": [0, 1], "s": [0, 1], "v": [0, 1]}] * 9}), "at most 8"),
])
def test_bad_classes_files(capsys, scene, tmp_path, content, message):
    bad = tmp_path / "classes.json"
    bad.write_text(content)
    code, out, err = run(capsys, "segment", scene[0], "--classes", bad)
    assert code == 2 and out == "" and message in err


def test_bad_images(capsys, tmp_path):
    (tmp_path / "junk.png").write_bytes(b"not an image")
    assert "cannot read image" in run(capsys, "segment", tmp_path / "junk.png")[2]
    assert "cannot read image" in run(capsys, "segment", tmp_path / "missing.png")[2]
    cv2.imwrite(str(tmp_path / "wide.png"), np.zeros((4, 1100, 3), np.uint8))
    assert "outside the pipeline" in run(capsys, "segment", tmp_path / "wide.png")[2]
