"""The backends of the commands: the golden models, or the RTL simulated by ``heliovision.hdl.sim``.

An RTL backend returns what the simulated gateware produced, never a comparison: when the RTL and
the model differ, the user sees the RTL's output. Simulator output never reaches stdout (``--json``
keeps it for its one object); progress goes to stderr.
"""

import contextlib
import os
import sys

BACKENDS = ("model", "icarus", "verilator")


@contextlib.contextmanager
def stdout_to_stderr():
    """Send everything written to file descriptor 1 (tools included) to stderr."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def run_rtl(backend, function, *args, **kwargs):
    """``heliovision.hdl.sim.capture.<function>(backend, ...)`` as a command runs it.

    Returns the :class:`~heliovision.hdl.sim.capture.Capture`; a missing simulator, a failed build
    or a run that did not finish is a :class:`~heliovision.sw.cli.CommandError`.
    """
    from heliovision.hdl.sim import capture, freerun, simulators
    from heliovision.sw.cli import CommandError

    try:
        simulators.get(backend)
        with stdout_to_stderr():
            result = getattr(capture, function)(backend, *args, **kwargs)
        result.check_finished(f"{function} on {backend}")
    except (simulators.SimulatorMissing, freerun.SimulationError) as exc:
        raise CommandError(str(exc).splitlines()[0]) from None
    return result


def simulation_report(capture):
    """The figures of an RTL run a command reports next to its results."""
    return {"cycles": capture.counters["cycles"], "seconds": round(capture.seconds, 3),
            "protocol_violations": capture.counters["violations"]}
