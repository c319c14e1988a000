"""RGB → gray on one 640×480 frame, no stalls (Verilator)."""

from tb.bench.simulate import measure

FIGURES = {
    "rgb2gray.cycles_per_pixel": "cycles per pixel after pipeline fill, 640x480, no stalls (target 1.00)",
    "rgb2gray.latency_cycles": "cycles from the first pixel in to the first pixel out",
}


def run():
    r = measure("verilator", "rgb2gray", "heliovision.hdl.rgb2gray:RGBToGray", {}, "tb.test_rgb2gray",
                size=[480, 640], kinds=["texture"], pattern="none", seed=1)
    return {"rgb2gray.cycles_per_pixel": r["cycles_per_pixel"], "rgb2gray.latency_cycles": r["latency"]}
