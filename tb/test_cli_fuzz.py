"""Property: no input file makes a command crash. Random bytes and random small images (every format
the input rules name, every sample type, damaged or not) go to every command on the model backend;
each run must end with status 0 and an empty stderr, or status 2 and exactly one error line."""

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from heliovision.sw.cli import main

FUZZ = settings(max_examples=40, deadline=None,
                # capfd is read out after every example, so sharing it between examples is safe.
                suppress_health_check=[HealthCheck.function_scoped_fixture])

EXTS = [".png", ".jpg", ".bmp", ".tiff", ".pgm", ".ppm", ".pfm", ".webp"]
DTYPES = ["uint8", "uint16", "float32"]


@st.composite
def image_files(draw):
    """Bytes of a small image in a random format and sample type, sometimes truncated or flipped."""
    h, w = draw(st.integers(1, 70)), draw(st.integers(1, 80))
    channels = draw(st.sampled_from([1, 3, 4]))
    dtype = draw(st.sampled_from(DTYPES))
    ext = draw(st.sampled_from(EXTS))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    shape = (h, w) if channels == 1 else (h, w, channels)
    if dtype == "float32":
        img = rng.uniform(-0.5, 1.5, shape).astype(np.float32)
        if draw(st.booleans()):
            img.flat[rng.integers(img.size)] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    else:
        img = rng.integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype)
    try:
        ok, buf = cv2.imencode(ext, img)
    except cv2.error:                          # a format that cannot hold this type: try it as 8-bit
        ok, buf = cv2.imencode(ext, (img if dtype == "uint8" else np.zeros(shape, np.uint8)))
    data = bytearray(buf.tobytes() if ok else b"")
    damage = draw(st.sampled_from(["none", "truncate", "flip"]))
    if damage == "truncate" and data:
        data = data[:draw(st.integers(0, len(data) - 1))]
    elif damage == "flip" and data:
        for _ in range(draw(st.integers(1, 8))):
            data[rng.integers(len(data))] ^= 1 << int(rng.integers(8))
    return bytes(data)


inputs = st.one_of(st.binary(max_size=300), image_files())


def check(capfd, argv):
    capfd.readouterr()                          # drop what the generator's own cv2.imencode printed
    code = main([str(a) for a in argv])
    out, err = capfd.readouterr()
    assert code in (0, 2), (argv, code, err)
    if code == 0:
        assert err == "", err
    else:
        assert out == "" and err.count("\n") == 1 and err.endswith("\n"), err
        assert err.startswith(f"heliovision {argv[0]}: error: "), err
    assert "Traceback" not in err


@pytest.fixture
def path(tmp_path):
    return tmp_path / "input"


@FUZZ
@given(data=inputs)
def test_features_never_crashes(capfd, path, data):
    path.write_bytes(data)
    check(capfd, ["features", path, "--json"])


@FUZZ
@given(a=inputs, b=inputs)
def test_match_never_crashes(capfd, tmp_path, a, b):
    (tmp_path / "a").write_bytes(a)
    (tmp_path / "b").write_bytes(b)
    check(capfd, ["match", tmp_path / "a", tmp_path / "b", "--json"])


@FUZZ
@given(data=inputs, classes=st.one_of(st.none(), st.binary(max_size=200), st.from_regex(
    r'\{"classes": \[\{"h": \[-?\d{1,3}(, \d{1,3})*\], "s": \[\d{1,3}, \d{1,3}\], "v": \[\d{1,3}\]\}\]\}',
    fullmatch=True)))
def test_segment_never_crashes(capfd, tmp_path, data, classes):
    (tmp_path / "img").write_bytes(data)
    argv = ["segment", tmp_path / "img", "--mask", tmp_path / "m.png", "--json"]
    if classes is not None:
        (tmp_path / "c.json").write_bytes(classes if isinstance(classes, bytes) else classes.encode())
        argv += ["--classes", tmp_path / "c.json"]
    check(capfd, argv)


@FUZZ
@given(data=inputs)
def test_calibrate_never_crashes(capfd, tmp_path, data):
    (tmp_path / "img").write_bytes(data)
    check(capfd, ["calibrate", tmp_path / "img", "--board", "4x3", "--out", tmp_path / "c.json", "--json"])


@FUZZ
@given(data=st.one_of(st.binary(max_size=300), st.lists(
    st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=4)),
             min_size=3, max_size=5).map(",".join), max_size=8).map("\n".join).map(str.encode)))
def test_similarity_never_crashes(capfd, path, data):
    path.write_bytes(data)
    check(capfd, ["similarity", path, "--json"])


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.text(max_size=12), out=st.sampled_from(["file", "file/sub", "dir/x"]))
def test_verilog_never_crashes(capfd, tmp_path, name, out):
    """Core names are random (so nothing is elaborated unless a name is real); --out is hostile."""
    (tmp_path / "file").write_text("x")
    # Never no name at all: that would write every core (a minute), not fuzz anything.
    argv = ["verilog", "x" + name, "--out", tmp_path / out, "--json"]
    try:
        check(capfd, argv)
    except SystemExit as exc:                   # argparse usage error: still one line, status 2
        _, err = capfd.readouterr()
        assert exc.code == 2 and err.count("\n") == 1, err
