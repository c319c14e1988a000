"""The ``similarity`` and ``calibrate`` commands through sw.cli.main."""

import json

import cv2
import numpy as np
import pytest

from heliovision.sw.cli import main
from heliovision.sw.similarity import Similarity
from heliovision.sw.undistort import RadialModel
from tb.render_board import board_homography, render_board


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def pairs_csv(tmp_path):
    rng = np.random.default_rng(0)
    src = rng.uniform(0, [640, 480], (300, 2))
    dst = Similarity(1.05, np.radians(3.0), 4.0, -2.0).apply(src) + rng.normal(0, 0.3, src.shape)
    dst[:60] = rng.uniform(0, [640, 480], (60, 2))
    path = tmp_path / "pairs.csv"
    rows = np.hstack([src, dst])
    lines = ["x,y,x2,y2"] + [",".join(f"{v:.3f}" for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_similarity_json(capsys, pairs_csv):
    code, out, err = run(capsys, "similarity", str(pairs_csv), "--json")
    assert code == 0 and err == ""
    res = json.loads(out)
    assert res["valid"] is True and res["reason"] == "ok"
    assert res["scale"] == pytest.approx(1.05, abs=2e-3)
    assert res["rotation_deg"] == pytest.approx(3.0, abs=0.1)
    assert (res["tx"], res["ty"]) == pytest.approx((4.0, -2.0), abs=0.5)
    assert res["matches"] == 300 and 235 <= res["inliers"] <= 245


def test_similarity_text_and_flags(capsys, pairs_csv):
    code, out, _ = run(capsys, "similarity", str(pairs_csv), "--threshold", "2", "--iterations", "40",
                       "--fixed")
    assert code == 0
    assert "scale 1.05" in out and "40 hypotheses" in out


def test_similarity_header_in_other_order_and_no_header(capsys, tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("x2,y2,x,y\n10,0,0,0\n10,20,0,10\n")
    res = json.loads(run(capsys, "similarity", str(path), "--json")[1])
    assert (res["scale"], res["tx"], res["ty"]) == pytest.approx((2.0, 10.0, 0.0))
    path.write_text("0,0,10,0\n0,10,10,20\n")
    assert json.loads(run(capsys, "similarity", str(path), "--json")[1])["scale"] == pytest.approx(2.0)


def test_similarity_invalid_result_is_not_an_error(capsys, tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("x,y,x2,y2\n1,2,3,4\n")
    code, out, _ = run(capsys, "similarity", str(path), "--json")
    res = json.loads(out)
    assert code == 0 and res["valid"] is False and "fewer than two" in res["reason"]
    assert res["scale"] is None and res["inliers"] == 0
    assert "no similarity" in run(capsys, "similarity", str(path))[1]


@pytest.mark.parametrize(
    "content,message",
    [(None, "cannot read"), ("x,y,x2,y2\n1,2,3\n", ":2: expected four numbers"),
     ("a,b,c,d\n1,2,3,4\n", "header must name"), ("1,2,3,4\n1,2,x,4\n", ":2: expected four numbers"),
     (b"\xff\xfe\x00garbage", "not a CSV")],
)
def test_similarity_bad_input(capsys, tmp_path, content, message):
    path = tmp_path / "bad.csv"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    code, out, err = run(capsys, "similarity", str(path))
    assert code == 2 and out == ""
    assert err.startswith("heliovision similarity: error:") and message in err
    assert "Traceback" not in err


def test_similarity_bad_threshold(capsys, pairs_csv):
    code, _, err = run(capsys, "similarity", str(pairs_csv), "--threshold", "0")
    assert code == 2 and "--threshold" in err


TRUE = RadialModel((3e-4, 1.0, 0.0), 640, 480)


@pytest.fixture(scope="module")
def board_images(tmp_path_factory):
    folder = tmp_path_factory.mktemp("boards")
    paths = []
    for k, (a, t) in enumerate([(0.05, 0.0), (0.3, 0.06), (-0.25, -0.05)]):
        img = render_board(TRUE, (9, 6), board_homography((640, 480), (9, 6), a, t), noise=2.0, seed=k)
        paths.append(str(folder / f"board{k}.png"))
        cv2.imwrite(paths[-1], img)
    blank = str(folder / "blank.png")
    cv2.imwrite(blank, np.full((480, 640), 90, np.uint8))
    return paths, blank


def test_calibrate_json_and_file(capsys, tmp_path, board_images):
    paths, blank = board_images
    out_path = tmp_path / "calib.json"
    code, out, err = run(capsys, "calibrate", *paths, blank, "--board", "9x6", "--out", str(out_path),
                         "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["alpha"][0] == pytest.approx(3e-4, rel=0.03) and res["alpha"][1] == 1.0
    assert res["residual_before_px"] > 1.0 > 0.15 > res["residual_after_px"]
    assert res["images_used"] == paths and res["images_skipped"] == [blank]
    assert RadialModel.load(out_path).alpha == tuple(res["alpha"])
    code, out, _ = run(capsys, "calibrate", *paths, "--board", "9x6", "--out", str(out_path))
    assert code == 0 and "px after correction" in out


def photo(model, size, seed):
    """A photograph-like board: large, tilted, uneven light, blur, noise, JPEG."""
    img = render_board(model, (9, 6), board_homography(size, (9, 6), 0.2, 0.04, fill=0.7), supersample=1)
    h, w = img.shape
    light = np.linspace(0.6, 1.1, w)[None, :] * np.linspace(1.05, 0.8, h)[:, None]
    img = cv2.GaussianBlur(img.astype(float) * light, (0, 0), 2.5)
    img += np.random.default_rng(seed).normal(0, 4, img.shape)
    ok, jpeg = cv2.imencode(".jpg", np.clip(img, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 85])
    return jpeg


def test_calibrate_large_photo(capsys, tmp_path):
    # Distortion of the same lens at 4x the sensor resolution: α1 scales by 1/4.
    model = RadialModel((3e-4 / 4, 1.0, 0.0), 2560, 1920)
    path = tmp_path / "photo.jpg"
    path.write_bytes(photo(model, (2560, 1920), 0).tobytes())
    code, out, err = run(capsys, "calibrate", str(path), "--board", "9x6", "--out", str(tmp_path / "c.json"),
                         "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["image_size"] == [2560, 1920]
    assert res["alpha"][0] == pytest.approx(3e-4 / 4, rel=0.1)
    assert res["residual_after_px"] < res["residual_before_px"] / 5


@pytest.mark.parametrize("board,message", [("9-6", "COLSxROWS"), ("1x6", "COLSxROWS"), ("2x6", ">= 3")])
def test_calibrate_bad_board(capsys, board_images, board, message):
    code, _, err = run(capsys, "calibrate", board_images[0][0], "--board", board)
    assert code == 2 and message in err


def test_calibrate_errors(capfd, tmp_path, board_images):
    # capfd: OpenCV writes its warnings to file descriptor 2, which capsys does not see.
    paths, blank = board_images
    code, _, err = run(capfd, "calibrate", blank, "--board", "9x6", "--out", str(tmp_path / "c.json"))
    assert code == 2 and "no 9x6 checkerboard found in any image" in err
    code, _, err = run(capfd, "calibrate", str(tmp_path / "missing.png"), "--board", "9x6")
    assert code == 2 and "cannot read image" in err and "WARN" not in err
    (tmp_path / "text.png").write_text("not an image")
    code, _, err = run(capfd, "calibrate", str(tmp_path / "text.png"), "--board", "9x6")
    assert code == 2 and "not an image file of a supported format" in err
    small = str(tmp_path / "small.png")
    cv2.imwrite(small, np.zeros((100, 100), np.uint8))
    out_path = str(tmp_path / "c.json")
    code, _, err = run(capfd, "calibrate", paths[0], small, "--board", "9x6", "--out", out_path)
    assert code == 2 and "one camera mode" in err
    bad_out = str(tmp_path / "no" / "c.json")
    code, _, err = run(capfd, "calibrate", paths[0], "--board", "9x6", "--out", bad_out)
    assert code == 2 and "cannot write" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("content,args,message", [
    ("\ufeffx,y,x2,y2\n0,0,1,1\n10,0,11,1\n0,10,1,11\n", [], None),           # BOM before the header
    ("0,0,1,1,\n10,0,11,1\n", [], "expected four numbers"),                   # trailing comma
    ("0;0;1;1\n10;0;11;1\n", [], "separated by commas"),                      # wrong separator
    ("0,0,1,1\n10,0,11,1\n", ["--seed", "-1"], "seed"),
])
def test_similarity_input_edge_cases(capsys, tmp_path, content, args, message):
    path = tmp_path / "pairs.csv"
    path.write_text(content, encoding="utf-8")
    code, _, err = run(capsys, "similarity", str(path), *args)
    assert (code == 0) if message is None else (code == 2 and message in err and "Traceback" not in err)
