"""pytest glue: every test taking a ``sim`` argument runs once per selected simulator (``HV_SIM``)."""

import pytest

from tb import simulators


def pytest_generate_tests(metafunc):
    if "sim" in metafunc.fixturenames:
        metafunc.parametrize("sim", simulators.selected())


def pytest_collection_modifyitems(items):
    for item in items:
        if "sim" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.sim)


def pytest_report_header(config):
    lines = []
    for name in simulators.selected():
        try:
            lines.append(f"simulator: {simulators.get(name)}")
        except simulators.SimulatorMissing as exc:
            lines.append(f"simulator {name}: MISSING ({exc})")
    return lines
