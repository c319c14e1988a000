"""Harris detector and rank transform on one textured 640×480 frame (Verilator), and model speed."""

import time

from heliovision.hdl.model import harris as harris_model
from heliovision.hdl.model import rank as rank_model
from tb import images
from tb.bench.simulate import measure

FIGURES = {
    "harris.cycles_per_pixel": "cycles per pixel after pipeline fill, 640x480, no stalls (target 1.00)",
    "harris.latency_cycles": "first pixel in to first response pixel out, cycles",
    "harris.features_per_frame": "features (default threshold, NMS) on the textured 640x480 test scene",
    "harris.model_ms_per_frame": "golden model, response and features of one 640x480 frame, ms",
    "rank.cycles_per_pixel": "rank transform: cycles per pixel after pipeline fill, 640x480 (target 1.00)",
    "rank.latency_cycles": "rank transform: first pixel in to first rank out, cycles",
    "rank.model_ms_per_frame": "rank golden model, one 640x480 frame, ms",
}


def _model_ms(fn, frame, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(frame)
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def run():
    size = [640, 480]
    h = measure("verilator", "harris", "heliovision.hdl.harris:Harris",
                {"width": 640, "height": 480, "nms": True, "fifo_depth": 4096}, "tb.test_harris",
                size=size, nms=True, threshold=harris_model.DEFAULT_THRESHOLD, histogram=True, kinds=["texture"],
                pattern="none", seed=1)
    r = measure("verilator", "rank", "heliovision.hdl.rank:RankTransform", {"width": 640, "height": 480},
                "tb.test_rank", size=size, kinds=["texture"], pattern="none", seed=1)
    frame = images.make("texture", 480, 640, 1)
    return {
        "harris.cycles_per_pixel": h["cycles_per_pixel"], "harris.latency_cycles": h["latency"],
        "harris.features_per_frame": h["features"],
        "harris.model_ms_per_frame": _model_ms(harris_model.features, frame),
        "rank.cycles_per_pixel": r["cycles_per_pixel"], "rank.latency_cycles": r["latency"],
        "rank.model_ms_per_frame": _model_ms(rank_model.rank, frame),
    }
