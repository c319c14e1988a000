"""Run a core's RTL on user data, through its cocotb bench, for the ``--backend`` of the commands.

The benches live in the source checkout's ``tb/`` (not installed with the package); they check the
RTL against the golden model as usual and also write what the RTL produced to a file.
"""

import contextlib
import importlib
import json
import os
import pathlib
import sys
import tempfile

import numpy as np

BACKENDS = ("model", "icarus", "verilator")


def bench_module(name, sim):
    """Import ``tb.<name>`` from the checkout next to ``sw/``; CommandError when it is not there or
    the simulator is missing."""
    from heliovision.sw.cli import CommandError

    checkout = pathlib.Path(__file__).resolve().parent.parent
    if (checkout / "tb" / "runner.py").exists() and str(checkout) not in sys.path:
        sys.path.insert(0, str(checkout))
    try:
        module = importlib.import_module(f"tb.{name}")
        from tb import simulators
    except ImportError as exc:
        raise CommandError(
            f"the {sim} backend runs the cocotb benches in tb/; run it from a source checkout "
            f"with the test extras installed (pip install -e '.[test]'): {exc}") from exc
    try:
        simulators.get(sim)
    except simulators.SimulatorMissing as exc:
        raise CommandError(str(exc)) from exc
    return module


@contextlib.contextmanager
def stdout_to_stderr():
    """Send everything written to file descriptor 1 (tools included) to stderr: ``--json`` keeps
    stdout for its one object."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def run_rtl(sim, core, factory, params, test_module, frames, cfg, extra_sources=()):
    """Simulate ``factory(**params)`` on ``frames`` (list of arrays) and return the bench's dump.

    ``extra_sources``: hand-written Verilog the top level needs (``hdl/sim/``, e.g. the SRAM model).
    """
    from heliovision.sw.cli import CommandError

    runner = bench_module("runner", sim)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        np.save(tmp / "frames.npy", np.stack(frames))
        dump = tmp / "dump.json"
        env = {**cfg, "frame_file": str(tmp / "frames.npy"), "dump": str(dump)}
        try:
            with stdout_to_stderr():
                runner.run(sim, core, factory, params, test_module, env=env, seed=1,
                           extra_sources=extra_sources)
        except AssertionError as exc:
            raise CommandError(f"RTL simulation failed: {str(exc).splitlines()[0]}") from exc
        return json.loads(dump.read_text())
