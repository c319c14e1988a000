"""SRAM controller under saturating load from both ports, and the frame store's frame rate."""

from heliovision.hdl.sim import ZBT_SRAM
from tb.bench.simulate import measure

FIGURES = {
    "sram.accesses_per_cycle": "both ports always requesting (half reads), latency 3: accesses per cycle",
    "sram.a_read_latency_mean": "port a: cycles from read request accepted to data returned, mean",
    "sram.a_read_latency_max": "port a: the same, worst case observed",
    "sram.b_read_latency_mean": "port b: cycles from read request accepted to data returned, mean",
    "sram.b_read_latency_max": "port b: the same, worst case observed",
    "frame_store.cycles_per_pixel": "frame store writing 640x480 frames through the controller, no stalls",
    "frame_store.frames_per_s_100mhz": "640x480 frames stored per second at 100 MHz",
}


def run():
    s = measure("verilator", "sram_system", "heliovision.hdl.sim.harness:SRAMSystem", {"addr_bits": 16}, "tb.test_sram",
                span=4096, writes=0.5, count=20000, pattern="none", latency=3, seed=1,
                extra_sources=[ZBT_SRAM])
    f = measure("verilator", "frame_store_system", "heliovision.hdl.sim.harness:FrameStoreSystem",
                {"width": 640, "height": 480, "addr_bits": 20}, "tb.test_frame_store",
                size=[640, 480], addr_bits=20, kinds=["texture", "noise"], pattern="none",
                matcher_delay=0, seed=1, extra_sources=[ZBT_SRAM])
    out = {"sram.accesses_per_cycle": s["accesses_per_cycle"]}
    for p in "ab":
        out[f"sram.{p}_read_latency_mean"] = s[f"{p}_read_latency_mean"]
        out[f"sram.{p}_read_latency_max"] = s[f"{p}_read_latency_max"]
    cpp = f["cycles"] / f["pixels"]
    out["frame_store.cycles_per_pixel"] = cpp
    out["frame_store.frames_per_s_100mhz"] = 100e6 / (cpp * 640 * 480)
    return out
