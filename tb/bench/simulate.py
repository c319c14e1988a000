"""Measure a core through its cocotb bench: one run, its report and the wall time of the simulation."""

import json
import tempfile

from tb import runner


def measure(sim, core, factory, params, test_module, extra_sources=(), **cfg):
    """Run one configured bench; its report plus the simulation's wall time (``seconds``)."""
    with tempfile.NamedTemporaryFile(suffix=".json") as fh:
        wall = runner.run(sim, core, factory, params, test_module, env={**cfg, "result": fh.name}, seed=1,
                          extra_sources=extra_sources)
        result = json.loads(open(fh.name).read())
    result["seconds"] = wall
    if "pixels" in result:
        result["cycles_per_pixel"] = (result["cycles"] - result["latency"]) / result["pixels"]
    return result
