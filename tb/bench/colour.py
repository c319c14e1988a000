"""Colour pipeline: RGB → HSV, the streak finder alone and the integrated pipeline (Verilator, no stalls)."""

from tb.bench.simulate import measure

#: The streak finder's test configuration (tb/test_streak.py), so that the bench reuses its build.
SIZE = [40, 24]
KINDS = ["discs", "full", "edges", "stripes", "empty", "discs"]

FIGURES = {
    "colour.hsv.cycles_per_pixel": "RGB->HSV: cycles per pixel after pipeline fill, no stalls (target 1.00)",
    "colour.hsv.latency_cycles": "RGB->HSV: first pixel in to first pixel out, cycles",
    "colour.pipeline.cycles_per_pixel": "RGB->streaks, 640x480 discs: input cycles per pixel (target 1.00)",
    "colour.pipeline.latency_cycles": "RGB->streaks: last pixel of a run in to its record out, cycles (min)",
    "colour.pipeline.latency_max_cycles": "RGB->streaks: the same, worst record of the frame (queued)",
    "colour.streak.latency_cycles": "streak finder alone: last mask pixel of a run to its record (min)",
    "colour.streak.latency_inner_cycles": "streak finder alone: the same, run ending inside its row (min)",
    "colour.streak.latency_max_cycles": "streak finder alone: the same, worst record (40x24 test frames)",
    "colour.records_per_frame": "records of the 640x480 disc test scene, eight classes",
}


def run():
    hsv = measure("verilator", "hsv", "heliovision.hdl.hsv:RGBToHSV", {}, "tb.test_hsv", pattern="none", seed=1)
    streak = measure("verilator", "streak", "heliovision.hdl.streak:StreakFinder",
                     {"width": SIZE[0], "height": SIZE[1]}, "tb.test_streak", size=SIZE, kinds=KINDS,
                     pattern="none", seed=1)
    pipe = measure("verilator", "colour_pipeline", "heliovision.hdl.colour_pipeline:ColourPipeline",
                   {"width": 640, "height": 480}, "tb.test_colour_pipeline",
                   size=[640, 480], frames=1, pattern="none", seed=1)
    return {
        "colour.hsv.cycles_per_pixel": hsv["cycles_per_pixel"],
        "colour.hsv.latency_cycles": hsv["latency"],
        "colour.pipeline.cycles_per_pixel": pipe["input_cycles"] / pipe["pixels"],
        "colour.pipeline.latency_cycles": pipe["record_latency_min"],
        "colour.pipeline.latency_max_cycles": pipe["record_latency_max"],
        "colour.streak.latency_cycles": streak["record_latency_min"],
        "colour.streak.latency_inner_cycles": streak["record_latency_inner_min"],
        "colour.streak.latency_max_cycles": streak["record_latency_max"],
        "colour.records_per_frame": pipe["records_per_frame"],
    }
