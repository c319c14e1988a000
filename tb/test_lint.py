"""The lint (``make lint``) passes a clean core and fails one that ignores an input."""

import os

import pytest
from amaranth import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.sim import simulators
from heliovision.hdl.verilog import to_verilog
from tb import lint


class _Adder(wiring.Component):
    a: In(8)
    b: In(8)
    y: Out(9)

    def __init__(self, use_b):
        self.use_b = use_b
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        m.d.sync += self.y.eq(self.a + (self.b if self.use_b else 0))
        return m


def _problems(tmp_path, use_b):
    path = tmp_path / "adder.v"
    path.write_text(to_verilog(_Adder(use_b), "adder"))
    sim = simulators.verilator()
    return lint.lint(path, sim.binary, {**os.environ, **sim.env})


def test_lint_passes_a_clean_core(tmp_path):
    assert _problems(tmp_path, use_b=True) == []


def test_lint_fails_an_ignored_input(tmp_path):
    problems = _problems(tmp_path, use_b=False)
    assert len(problems) == 1 and "UNUSEDSIGNAL" in problems[0] and "'b'" in problems[0]


@pytest.mark.parametrize("core", ["matcher", "hsv", "harris"])
def test_lint_passes_a_core_with_ecp5_multiplier_blocks(tmp_path, core):
    """An instantiated MULT18X18D is linted against its model (``hdl/sim/mult18x18d.v``): the
    correlator's squares and linear part, HSV's and Harris's products."""
    from heliovision.hdl.harris import Harris
    from heliovision.hdl.hsv import RGBToHSV
    from heliovision.hdl.matcher import Matcher

    design = {"matcher": lambda: Matcher(squares="ecp5_dsp", products="ecp5_dsp"),
              "hsv": lambda: RGBToHSV(products="ecp5_dsp"), "harris": lambda: Harris(products="ecp5_dsp")}[core]()
    path = tmp_path / f"{core}_ecp5.v"
    path.write_text(to_verilog(design, f"{core}_ecp5"))
    sim = simulators.verilator()
    assert lint.lint(path, sim.binary, {**os.environ, **sim.env}) == []


def test_verilog_is_reproducible():
    from heliovision.hdl.cores import CORES

    assert to_verilog(CORES["window3"](), "window3") == to_verilog(CORES["window3"](), "window3")


def test_lint_passes_a_group_with_dsp48_differences(tmp_path):
    """An instantiated DSP48 is linted against its model (``hdl/sim/dsp48.v``): a correlator group
    forming its differences in the slices."""
    from heliovision.hdl.ssd_group import SSDGroup

    path = tmp_path / "ssd_group_dsp48.v"
    path.write_text(to_verilog(SSDGroup(4, "dsp48_table"), "ssd_group_dsp48"))
    sim = simulators.verilator()
    assert lint.lint(path, sim.binary, {**os.environ, **sim.env}) == []
