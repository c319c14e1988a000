"""The distribution and the layering: what a wheel installs, and which way the imports go."""

import ast
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _imports(path):
    """Top two levels of every module ``path`` imports, e.g. ``heliovision.sw`` or ``tb``."""
    tree = ast.parse(path.read_text(), str(path))
    names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    names += [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module and not n.level]
    return {".".join(name.split(".")[:2]) for name in names}


@pytest.mark.parametrize("folder,forbidden", [
    ("hdl", {"tb", "heliovision.sw", "hdl", "sw"}),
    ("hdl/model", {"tb", "heliovision.sw", "amaranth"}),
    ("sw", {"tb", "hdl", "sw"}),
])
def test_imports_follow_the_data_flow(folder, forbidden):
    """Gateware never imports software or tests, golden models never import Amaranth or software,
    software never imports tests; nothing imports the folders by their old top-level names."""
    bad = {str(p.relative_to(ROOT)): sorted(_imports(p) & forbidden) for p in (ROOT / folder).rglob("*.py")}
    assert not {k: v for k, v in bad.items() if v}


def test_commands_import_no_amaranth_at_start():
    """The command line starts without Amaranth: the RTL backends import it when they run."""
    code = "import sys, heliovision.sw.cli as c; c._parser(); print('amaranth' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/")
    assert out.stdout.strip() == "False"


def test_wheel_installs_one_namespace_with_its_verilog(tmp_path):
    """A wheel holds ``heliovision/hdl`` (with the SRAM model's Verilog) and ``heliovision/sw`` and
    no top-level ``hdl``, ``sw`` or ``tb`` package."""
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path), str(ROOT)],
                   check=True, capture_output=True)
    (wheel,) = tmp_path.glob("heliovision-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    shipped = {"heliovision/hdl/sim/zbt_sram.v", "heliovision/hdl/sim/mult18x18d.v",
               "heliovision/hdl/sim/dsp48.v", "heliovision/sw/data/classes.json"}
    assert shipped <= set(names)
    assert "heliovision/hdl/sim/freerun.py" in names and "heliovision/sw/cli.py" in names
    tops = {n.split("/")[0] for n in names if not n.startswith("heliovision-")}
    assert tops == {"heliovision"}, tops
