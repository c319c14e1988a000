"""pytest glue: every test taking a ``sim`` argument runs once per selected simulator (``HV_SIM``)."""

import pytest
from hypothesis import settings

from heliovision.hdl.sim import simulators

# Property tests draw the same examples on every run, so that CI results are reproducible.
settings.register_profile("heliovision", derandomize=True)
settings.load_profile("heliovision")


def pytest_generate_tests(metafunc):
    if "sim" in metafunc.fixturenames:
        metafunc.parametrize("sim", simulators.selected())


def pytest_collection_modifyitems(items):
    for item in items:
        if "sim" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.sim)
            # A full 640x480 frame costs 1-4 minutes under Icarus but 15-60 s under Verilator:
            # `make test` runs it on Verilator, `make sim` on both.
            # The integrated sensor, the free-running long runs and the tests marked slow_on_icarus
            # (the correlator's wide groups) likewise: Icarus simulates them at a few thousand cycles
            # per second.
            slow = ("vga", "sensor", "freerun")
            if ((any(s in item.name for s in slow) or item.get_closest_marker("slow_on_icarus"))
                    and item.callspec.params.get("sim") == "icarus"):
                item.add_marker(pytest.mark.long)
            # A cocotb bench that drives a whole VGA frame from Python, a pixel per edge, takes a
            # minute on either simulator; `make test` covers the same line buffers with its
            # largest-geometry tests (1024 wide, 512 tall), `make sim` runs the frame.
            if item.originalname == "test_rtl_full_vga_frame":
                item.add_marker(pytest.mark.long)


def pytest_report_header(config):
    lines = []
    for name in simulators.selected():
        try:
            lines.append(f"simulator: {simulators.get(name)}")
        except simulators.SimulatorMissing as exc:
            lines.append(f"simulator {name}: MISSING ({exc})")
    return lines
