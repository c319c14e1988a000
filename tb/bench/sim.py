"""Simulation speed: the same 640×480 RGB → gray frame on Icarus and on Verilator."""

from tb.bench.simulate import measure

FIGURES = {}
for _s in ("icarus", "verilator"):
    FIGURES[f"sim.{_s}.cycles_per_s"] = f"{_s}: simulated cycles per wall second, cocotb-driven stream"
    FIGURES[f"sim.{_s}.s_per_vga_frame"] = f"{_s}: wall seconds per 640x480 frame, incl. start-up and checks"


def run():
    out = {}
    for sim in ("icarus", "verilator"):
        r = measure(sim, "rgb2gray", "heliovision.hdl.rgb2gray:RGBToGray", {}, "tb.test_rgb2gray",
                    size=[480, 640], kinds=["texture"], pattern="none", seed=1)
        out[f"sim.{sim}.cycles_per_s"] = r["cycles"] / r["seconds"]
        out[f"sim.{sim}.s_per_vga_frame"] = r["seconds"]
    return out
