"""The open place-and-route flow (``tb/pnr.py``, ``make pnr``): per core of ``make pnr``'s default list
(the ECP5's sensor is ``sensor_ecp5``), the best fmax over the seeds on an ECP5-85F speed 6 out
of context, and the cells it uses.

The group runs the flow for every core whose stored result in ``build/pnr/results.json`` was made from
other inputs (Verilog, constraints, seeds, tool versions) and reads the others, so ``make pnr`` and
``make bench`` share one set of results and a bench run after ``make pnr`` costs only the Verilog
generation.
"""

from tb import pnr

FIGURES = {}
for _name in pnr.default_targets():
    FIGURES[f"pnr.{_name}.fmax_mhz"] = f"{_name}: fmax after routing, best seed, slowest clock (MHz; target 100)"
    FIGURES[f"pnr.{_name}.lut4"] = "  LUT4 (Yosys synth_ecp5)"
    FIGURES[f"pnr.{_name}.ff"] = "  flip-flops"
    FIGURES[f"pnr.{_name}.dp16kd"] = "  DP16KD block RAMs"
    FIGURES[f"pnr.{_name}.mult18x18d"] = "  MULT18X18D multipliers"
FIGURES["pnr.below_100mhz"] = "cores whose fmax is below the 100 MHz constraint"


def run():
    import json

    path = pnr.OUT / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {}
    out, below = {}, 0
    for name, factory in pnr.default_targets().items():
        r = pnr.place_and_route(name, factory(), pnr.env_seeds(), previous=results.get(name), log=lambda line: None)
        results[name] = {k: v for k, v in r.items() if k != "cached"}
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
        out[f"pnr.{name}.fmax_mhz"] = min(r["fmax"].values())
        for k in ("lut4", "ff", "dp16kd", "mult18x18d"):
            out[f"pnr.{name}.{k}"] = r[k]
        below += not r["meets"]
    out["pnr.below_100mhz"] = below
    return out
