"""Run a core's RTL on user data, through its cocotb bench, for the ``--backend`` of the commands.

The benches live in the source checkout's ``tb/`` (not installed with the package); they check the
RTL against the golden model as usual and also write what the RTL produced to a JSON file.
"""

import json
import pathlib
import sys
import tempfile

import numpy as np

BACKENDS = ("model", "icarus", "verilator")


def run_rtl(sim, core, factory, params, test_module, frames, cfg):
    """Simulate ``factory(**params)`` on ``frames`` (list of arrays) and return the bench's dump."""
    from sw.cli import CommandError

    checkout = pathlib.Path(__file__).resolve().parent.parent
    if (checkout / "tb" / "runner.py").exists() and str(checkout) not in sys.path:
        sys.path.insert(0, str(checkout))
    try:
        from tb import runner, simulators
    except ImportError as exc:
        raise CommandError(
            f"the {sim} backend runs the cocotb benches in tb/; run it from a source checkout "
            f"with the test extras installed (pip install -e '.[test]'): {exc}") from exc
    try:
        simulators.get(sim)
    except simulators.SimulatorMissing as exc:
        raise CommandError(str(exc)) from exc
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        np.save(tmp / "frames.npy", np.stack(frames))
        dump = tmp / "dump.json"
        env = {**cfg, "frame_file": str(tmp / "frames.npy"), "dump": str(dump)}
        try:
            runner.run(sim, core, factory, params, test_module, env=env, seed=1)
        except AssertionError as exc:
            raise CommandError(f"RTL simulation failed: {str(exc).splitlines()[0]}") from exc
        return json.loads(dump.read_text())
