"""``make ise`` (``heliovision.hdl.helios``): the ISE build tree of the sensor on an XC4VFX60 board,
written without ISE. One small sensor is converted; every file of the tree is checked."""

import re

import pytest

from heliovision.hdl import helios
from heliovision.sw import cli

PIN_FILE = "constraints/helios_pins.toml"


def _filled(tmp_path, section, name, locations):
    """The shipped pin file with ``[section] name`` given ``locations``."""
    text = open(PIN_FILE).read()
    value = f'"{locations[0]}"' if len(locations) == 1 else "[" + ", ".join(f'"{v}"' for v in locations) + "]"
    head, _, rest = text.partition(f"[{section}]")
    rest = re.sub(rf"^{name} = .*?(?=^\w|\n\[|\Z)", f"{name} = {value}\n", rest, count=1, flags=re.M | re.S)
    path = tmp_path / "pins.toml"
    path.write_text(head + f"[{section}]" + rest)
    return path


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ise")
    pins = _filled(tmp, "sram", "a", [f"P{k}" for k in range(20)])
    out = tmp / "build"
    files, unplaced = helios.write_ise_tree(pins, out, width=64, height=32, groups=1)
    return out, files, unplaced


def test_tree_has_every_file(tree):
    out, files, _ = tree
    assert {"heliovision.v", "heliovision.prj", "heliovision.xst", "heliovision.ucf", "build_heliovision.sh",
            "processor_subsystem.v"} <= set(files)
    prj = (out / "heliovision.prj").read_text()
    assert "verilog work processor_subsystem.v" in prj and "verilog work heliovision.v" in prj
    assert "-p xc4vfx60ff1152-10" in (out / "heliovision.xst").read_text()
    script = (out / "build_heliovision.sh").read_text()
    for step in ("xst", "ngdbuild", "-pr b", "par", "bitgen"):      # I/O-block registers: map -pr b
        assert step in script


def test_ucf_has_the_periods_the_crossings_and_every_pin(tree):
    out, _, unplaced = tree
    ucf = (out / "heliovision.ucf").read_text()
    assert re.search(r'PERIOD "PRDclk100_0__io" 10(\.0)? ns', ucf)
    assert re.search(r'PERIOD "PRDcamera_0__pclk__io" 10(\.0)? ns', ucf)
    assert ucf.count("DATAPATHONLY") == 2
    for k in range(20):                                         # the filled pins are placed
        assert f'NET "sram_0__a__io<{k}>" LOC=P{k};' in ucf
    assert 'UNPLACED: NET "sram_0__dq__io<31>" LOC=?' in ucf   # the others are marked for the user
    assert "sram.a" not in unplaced and "sram.dq" in unplaced and "camera.pclk" in unplaced
    nets = set(re.findall(r'NET "([^"]+)" IOSTANDARD=LVCMOS33;', ucf))
    assert len(nets) == 1 + 3 + 24 + 20 + 32 + 4 + 4 + 2        # clock, camera, SRAM (4 controls, 4 BW), UART


def test_verilog_is_the_board_top(tree):
    out, _, _ = tree
    v = (out / "heliovision.v").read_text()
    assert re.search(r"^module heliovision\(", v, re.M)
    assert re.search(r"^\s*processor_subsystem\s", v, re.M)
    assert "inout [31:0] sram_0__dq__io" in v


@pytest.mark.parametrize("section, name, locations, message", [
    ("sram", "dq", ["A1", "A2"], r"\[sram\] dq must be 32 strings"),
    ("clock", "clk", ["A1", "A2"], r"\[clock\] clk must be a string"),
])
def test_bad_pin_file_is_refused(tmp_path, section, name, locations, message):
    with pytest.raises(ValueError, match=message):
        helios.read_pins(_filled(tmp_path, section, name, locations))


def test_command_refuses_a_missing_pin_file(tmp_path, capsys):
    assert cli.main(["ise", "--pins", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) != 0
    assert "cannot read the pin file" in capsys.readouterr().err
