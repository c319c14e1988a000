"""Hostile and edge inputs of issue 16, one test per case: each feeds the input to the commands and
asserts the documented outcome (exit 2 and one line on stderr, or the result the input rules of
``docs/cli.md`` define)."""

import json
import struct
import zlib

import cv2
import numpy as np
import pytest

from heliovision.hdl.model.colour_class import threshold_table
from heliovision.sw import imageio
from heliovision.sw.cli import main
from tb import images
from tb.render_board import board_homography, render_board
from tb.test_cli_sw import TRUE


def run(capfd, *argv):
    """``(status, stdout, stderr)`` of one command; capfd also sees what native libraries print."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:               # argparse's usage errors
        code = exc.code
    out, err = capfd.readouterr()
    return code, out, err


def assert_error(result, command, *needles):
    """Exit 2, nothing on stdout, exactly one line on stderr of the command's form, with ``needles``."""
    code, out, err = result
    assert code == 2, (code, err)
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, f"not one line: {err!r}"
    assert err.startswith(f"heliovision {command}: error: "), err
    for needle in needles:
        assert needle in err, (needle, err)


def ok_json(result):
    code, out, err = result
    assert code == 0 and err == "", err
    return json.loads(out)


def png_claiming(width, height):
    """A tiny PNG whose header claims ``width`` × ``height`` gray pixels (the data are a few bytes)."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    idat = zlib.compress(b"\0" * 64)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", idat) + chunk(b"IEND", b""))


def with_orientation(jpeg, orientation):
    """A JPEG with an EXIF APP1 segment (big-endian TIFF, one IFD entry: Orientation)."""
    tiff = b"MM\0*" + struct.pack(">I", 8) + struct.pack(">H", 1) \
        + struct.pack(">HHIHH", 0x0112, 3, 1, orientation, 0) + struct.pack(">I", 0)
    app1 = b"Exif\0\0" + tiff
    return jpeg[:2] + b"\xff\xe1" + struct.pack(">H", len(app1) + 2) + app1 + jpeg[2:]


@pytest.fixture
def scene(tmp_path):
    """A 64 × 48 colour image every image command takes (the correlator's minimum is 64 × 32)."""
    path = tmp_path / "scene.png"
    cv2.imwrite(str(path), images.colour_discs(48, 64, 3)[..., ::-1])
    return path


# --- 1: classes files ----------------------------------------------------------------------------

@pytest.mark.parametrize("classes,message", [
    ([{"h": [115, 128, 142], "s": [110, 255], "v": [60]}], "h must be [lo, hi]"),   # was h 115..128, s 142..110
    ([{"h": 5, "s": [0, 1], "v": [0, 1]}], "h must be [lo, hi]"),
    ([{"h": [True, False], "s": [0, 1], "v": [0, 1]}], "h must be [lo, hi]"),
    ([{"h": [0, 1], "s": [0.5, 1], "v": [0, 1]}], "s must be [lo, hi]"),
    ([{"h": [0, 1], "s": [0, 1], "v": [0, 1], "name": {"a": 1}}], "name must be a non-empty string"),
    ([{"h": [0, 1], "s": [0, 1], "v": [0, 1], "hue": [3, 4]}], "unknown key(s) hue"),
])
def test_classes_wrong_shapes_are_refused(capfd, scene, tmp_path, classes, message):
    path = tmp_path / "classes.json"
    path.write_text(json.dumps({"classes": classes}))
    assert_error(run(capfd, "segment", scene, "--classes", path), "segment", "class 0", message)


def test_threshold_table_checks_each_channel_on_its_own():
    good = {"h": [235, 15], "s": [110, 255], "v": [60, 255]}
    assert threshold_table([good])[0][0].tolist() == [235, 15, 110, 255, 60, 255]
    for bad in ({"h": [115, 128, 142], "s": [110, 255], "v": [60]}, {**good, "v": [True, 255]},
                {**good, "h": 5}, {**good, "s": "ab"}, {**good, "v": None}):
        with pytest.raises(ValueError, match="must be"):
            threshold_table([bad])


@pytest.mark.parametrize("text,message", [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"classes": [{"h": [0, 1], "h": [2, 3], "s": [0, 1], "v": [0, 1]}]}', "duplicate key 'h'"),
    ('{"classes": [{"h": [0, NaN], "s": [0, 1], "v": [0, 1]}]}', "h must be [lo, hi]"),
    ('{"classes": [{"h": [0, 1], "s": [0, 1], "v": [0, 1]}], "comment": 1}', "unknown key(s) comment"),
])
def test_classes_files_that_are_not_of_the_format(capfd, scene, tmp_path, text, message):
    path = tmp_path / "classes.json"
    path.write_text(text)
    assert_error(run(capfd, "segment", scene, "--classes", path), "segment", message)


def test_classes_file_with_a_byte_order_mark_is_read_as_the_csv_is(capfd, scene, tmp_path):
    text = json.dumps({"classes": [{"name": "cyan", "h": [115, 142], "s": [110, 255], "v": [60, 255]}]})
    plain, bom = tmp_path / "plain.json", tmp_path / "bom.json"
    plain.write_text(text, encoding="utf-8")
    bom.write_text(text, encoding="utf-8-sig")
    a = ok_json(run(capfd, "segment", scene, "--classes", plain, "--json"))
    b = ok_json(run(capfd, "segment", scene, "--classes", bom, "--json"))
    assert a == b and a["count"] > 0


# --- 2: sizes from the header, before decoding ---------------------------------------------------

@pytest.mark.parametrize("argv,message", [
    (["features", "{big}"], "image is 100000x100000; the detector takes"),
    (["match", "{big}", "{big}"], "frames are 100000x100000; the correlator takes"),
    (["segment", "{big}"], "image 100000x100000 outside the pipeline"),
    (["calibrate", "{big}", "--board", "9x6"], "is 100000x100000; images of 1..16384"),
])
def test_header_over_the_limits_is_refused_before_decoding(capfd, tmp_path, monkeypatch, argv, message):
    big = tmp_path / "big.png"
    big.write_bytes(png_claiming(100_000, 100_000))         # 10^10 pixels claimed in 100 bytes

    def no_decode(*args):
        raise AssertionError("decoded although the header is over the limit")

    monkeypatch.setattr(cv2, "imdecode", no_decode)
    argv = [str(big) if a == "{big}" else a for a in argv]
    assert_error(run(capfd, *argv), argv[0], message)


def test_segment_refuses_a_real_large_image_from_its_header(capfd, tmp_path, monkeypatch):
    """A well-formed 4096 × 4096 PNG (16 Mpixel, within the general limit) is over the pipeline's
    1024 × 512: refused without decoding it (it cost 2.4 GB and 24 s before)."""
    path = tmp_path / "large.png"
    path.write_bytes(cv2.imencode(".png", np.zeros((4096, 4096), np.uint8))[1].tobytes())
    monkeypatch.setattr(cv2, "imdecode", lambda *a: pytest.fail("decoded"))
    assert_error(run(capfd, "segment", path), "segment", "4096x4096 outside the pipeline")


# --- 3: float images with NaN or inf -------------------------------------------------------------

@pytest.mark.parametrize("ext", [".pfm", ".tiff"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("command", ["features", "match", "segment", "calibrate"])
def test_float_image_with_nan_or_inf_is_refused(capfd, tmp_path, ext, value, command):
    img = np.full((48, 64, 3), 0.5, np.float32)
    img[10, 20, 1] = value
    path = tmp_path / f"f{ext}"
    assert cv2.imwrite(str(path), img)
    argv = {"match": [path, path], "calibrate": [path, "--board", "9x6"]}.get(command, [path])
    assert_error(run(capfd, command, *argv), command, "1 NaN or infinite sample(s)")


def test_finite_float_image_follows_the_float_rule(capfd, tmp_path):
    """Floats: round(255 v), clipped to 0..255. features on the float file equals features on the
    8-bit file of that rule."""
    rng = np.random.default_rng(5)
    img = rng.uniform(-0.2, 1.2, (48, 64)).astype(np.float32)
    cv2.imwrite(str(tmp_path / "f.pfm"), img)
    cv2.imwrite(str(tmp_path / "g.png"), np.clip(np.rint(img * 255.0), 0, 255).astype(np.uint8))
    a = ok_json(run(capfd, "features", tmp_path / "f.pfm", "--json"))
    b = ok_json(run(capfd, "features", tmp_path / "g.png", "--json"))
    assert a == b and a["count"] > 0


# --- 4: segment --mask ---------------------------------------------------------------------------

@pytest.mark.parametrize("target,message", [
    ("mask.xyz", "give a file name ending in .png"),
    ("mask", "give a file name ending in .png"),
    ("mask.jpg", "give a file name ending in .png"),           # lossy: 26 of 8,192 pixels were wrong
    ("dir.png", "is a directory"),
    ("nowhere/mask.png", "does not exist"),
])
def test_segment_mask_targets_that_are_refused(capfd, scene, tmp_path, target, message):
    (tmp_path / "dir.png").mkdir()
    assert_error(run(capfd, "segment", scene, "--mask", tmp_path / target), "segment", message)
    assert not (tmp_path / "mask.jpg").exists()


def test_segment_mask_is_exact_png(capfd, scene, tmp_path):
    res = ok_json(run(capfd, "segment", scene, "--mask", tmp_path / "m.PNG", "--json"))
    mask = cv2.imread(str(tmp_path / "m.PNG"), cv2.IMREAD_UNCHANGED)
    painted = np.zeros_like(mask)
    for s in res["streaks"]:
        painted[s["row"], s["first"]:s["last"] + 1] |= 1 << s["class"]
    assert np.array_equal(mask, painted) and mask.any()


# --- 5: verilog --out ----------------------------------------------------------------------------

@pytest.mark.parametrize("target,message", [
    ("file", "exists and is not a directory"),
    ("file/sub", "Not a directory"),
    ("/proc/heliovision-test", "cannot create --out"),
])
def test_verilog_out_that_cannot_be_a_directory(capfd, tmp_path, target, message):
    (tmp_path / "file").write_text("x")
    out = target if target.startswith("/") else tmp_path / target
    assert_error(run(capfd, "verilog", "rank", "--out", out), "verilog", message)


# --- 6: one loader, one rule ---------------------------------------------------------------------

@pytest.mark.parametrize("orientation", range(1, 9))
def test_exif_orientation_is_applied_as_opencv_displays_it(tmp_path, orientation):
    """Our orientation against OpenCV's own (IMREAD_COLOR applies EXIF), for all eight values."""
    rgb = images.colour_discs(40, 56, 7)
    jpeg = with_orientation(cv2.imencode(".jpg", rgb[..., ::-1])[1].tobytes(), orientation)
    path = tmp_path / "o.jpg"
    path.write_bytes(jpeg)
    ref = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
    got = imageio.load(str(path))
    assert got.shape == ref.shape == ((56, 40, 3) if orientation >= 5 else (40, 56, 3))
    assert np.array_equal(got, ref)


def test_phone_photo_orientation_is_the_same_for_every_command(capfd, tmp_path):
    """A board photographed 'sideways': stored 480 × 640 with EXIF orientation 6 (rotate 90° to
    show), so it shows as 640 × 480. Every command sees 640 × 480; features and segment used to see
    480 × 640 (over the detector's and the pipeline's 512 rows) while calibrate saw 640 × 480."""
    shown = render_board(TRUE, (9, 6), board_homography((640, 480), (9, 6), 0.1, 0.02), noise=2.0, seed=3)
    stored = np.rot90(shown, 1)                         # orientation 6 turns it back clockwise
    path = tmp_path / "photo.jpg"
    path.write_bytes(with_orientation(cv2.imencode(".jpg", stored)[1].tobytes(), 6))
    feats = ok_json(run(capfd, "features", path, "--json"))
    seg = ok_json(run(capfd, "segment", path, "--json"))
    pairs = ok_json(run(capfd, "match", path, path, "--json"))
    cal = ok_json(run(capfd, "calibrate", path, "--board", "9x6", "--out", tmp_path / "c.json", "--json"))
    sizes = {(r["width"], r["height"]) for r in (feats, seg, pairs)} | {tuple(cal["image_size"])}
    assert sizes == {(640, 480)}
    assert cal["images_used"] == [str(path)]


def test_sixteen_bit_rule_is_the_high_byte_for_every_command(capfd, tmp_path):
    """A 12-bit frame in 16 bits gives every command the same 8-bit image, v >> 8, whatever the
    content (features used to stretch by the image's own maximum, segment and calibrate shifted)."""
    rng = np.random.default_rng(6)
    rgb16 = (images.colour_discs(48, 64, 8).astype(np.uint16) << 8) | rng.integers(0, 256, (48, 64, 3), np.uint16)
    cv2.imwrite(str(tmp_path / "c16.png"), rgb16[..., ::-1])
    cv2.imwrite(str(tmp_path / "c8.png"), (rgb16 >> 8).astype(np.uint8)[..., ::-1])
    twelve = rng.integers(0, 4096, (48, 64), np.uint16)
    cv2.imwrite(str(tmp_path / "g16.png"), twelve)
    cv2.imwrite(str(tmp_path / "g8.png"), (twelve >> 8).astype(np.uint8))
    for name in ("c", "g"):
        a16, a8 = tmp_path / f"{name}16.png", tmp_path / f"{name}8.png"
        for argv in (["features"], ["segment"], ["match"]):
            extra = [a16] if argv == ["match"] else []
            r16 = ok_json(run(capfd, *argv, a16, *extra, "--json"))
            r8 = ok_json(run(capfd, *argv, a8, *([a8] if extra else []), "--json"))
            r16.pop("image", None), r8.pop("image", None)
            assert r16 == r8, (name, argv)
        assert np.array_equal(imageio.load_gray(str(a16)), imageio.load_gray(str(a8)))


# --- 7: messages, warnings, one line -------------------------------------------------------------

def test_truncated_png_says_truncated(capfd, scene, tmp_path):
    data = scene.read_bytes()
    (tmp_path / "cut.png").write_bytes(data[:len(data) // 2])
    (tmp_path / "head.png").write_bytes(data[:20])
    for command in ("features", "segment", "calibrate"):
        argv = [tmp_path / "cut.png"] + (["--board", "9x6"] if command == "calibrate" else [])
        assert_error(run(capfd, command, *argv), command, "PNG data truncated or corrupt")
    assert_error(run(capfd, "features", tmp_path / "head.png"), "features", "PNG file truncated within its header")


def test_libpng_warning_does_not_reach_stderr(capfd, scene, tmp_path):
    """An ancillary chunk with a bad CRC: libpng warns and skips it; the image is fine."""
    data = scene.read_bytes()
    bad_text = struct.pack(">I", 5) + b"tEXtab\0cd" + b"\0\0\0\0"       # wrong CRC
    (tmp_path / "warn.png").write_bytes(data[:33] + bad_text + data[33:])
    a = ok_json(run(capfd, "features", tmp_path / "warn.png", "--json"))
    assert a == ok_json(run(capfd, "features", scene, "--json"))


def test_numpy_overflow_and_inf_threshold(capfd, tmp_path):
    path = tmp_path / "big.csv"
    path.write_text("1e300,1e300,1e300,1e300\n-1e300,5,1e300,3\n0,1e300,4,-1e300\n")
    assert_error(run(capfd, "similarity", path), "similarity", "big.csv:1: coordinates must be within")
    path.write_text("0,0,1,1\n10,0,11,1\nnan,1,2,3\n")
    assert_error(run(capfd, "similarity", path), "similarity", ":3: NaN or infinite")
    path.write_text("0,0,1,1\n10,0,11,1\n0,10,1,11\n")
    for value in ("inf", "nan", "1e308", "-1"):             # inf said "degenerate samples", 1e308 crashed
        assert_error(run(capfd, "similarity", path, "--threshold", value), "similarity", "--threshold must be")


def test_usage_errors_are_one_line(capfd, scene):
    assert_error(run(capfd, "features", scene, "--threshold", "x"), "features", "invalid int value")
    assert_error(run(capfd, "segment"), "segment", "required")


@pytest.mark.parametrize("content,message", [
    (b"", "not an image file of a supported format"),
    (b"GIF89a" + b"\0" * 20, "not an image file of a supported format"),
    (b"P5\n# only a comment", "PBM/PGM/PPM file truncated within its header"),
    (b"BM" + b"\0" * 10, "BMP file truncated within its header"),
])
def test_unsupported_or_headless_files(capfd, tmp_path, content, message):
    path = tmp_path / "x.img"
    path.write_bytes(content)
    assert_error(run(capfd, "features", path), "features", message)
