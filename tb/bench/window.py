"""3×3 and 5×5 window generators on one 640×480 frame, no stalls (Verilator)."""

from tb.bench.simulate import measure

FIGURES = {}
for _n in (3, 5):
    FIGURES[f"window{_n}.cycles_per_pixel"] = (
        f"{_n}x{_n}: cycles per pixel after pipeline fill, 640x480, no stalls (target 1.00)")
    FIGURES[f"window{_n}.latency_cycles"] = f"{_n}x{_n}: first pixel in to first window out, cycles"
    FIGURES[f"window{_n}.frame_cycles"] = f"{_n}x{_n}: cycles per 640x480 frame including the border flush"


def run():
    out = {}
    for n in (3, 5):
        r = measure("verilator", f"window{n}", "heliovision.hdl.window:WindowGenerator",
                    {"n": n, "width": 640, "height": 480}, "tb.test_window",
                    n=n, size=[640, 480], kinds=["texture"], pattern="none", seed=1)
        out[f"window{n}.cycles_per_pixel"] = r["cycles_per_pixel"]
        out[f"window{n}.latency_cycles"] = r["latency"]
        out[f"window{n}.frame_cycles"] = r["cycles"]
    return out
