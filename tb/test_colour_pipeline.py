"""The integrated colour pipeline: RGB → HSV → classes → streaks, against the models and OpenCV."""

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model.colour_class import classify, threshold_table
from heliovision.hdl.model.hsv import rgb2hsv
from heliovision.hdl.model.streak import streaks
from tb import images, runner
from tb.references import opencv_streaks
from tb.scoreboard import compare_records, compare_values
from tb.stimulus import TEST_CLASSES, threshold_word


def model_streaks(rgb, classes=TEST_CLASSES):
    """Records of one RGB frame through the three golden models."""
    return streaks(classify(rgb2hsv(rgb), *threshold_table(classes)))


@pytest.mark.parametrize("h,w,seed", [(24, 40, 51), (480, 640, 52)])
def test_model_pipeline_equals_opencv_inrange_rle(h, w, seed):
    rgb = images.colour_discs(h, w, seed)
    ours, ref = model_streaks(rgb), opencv_streaks(rgb)
    # HSV agrees with OpenCV exactly (docs/hsv.md), so no pixel near a threshold can flip: the
    # records must be identical, not merely close.
    assert np.array_equal(ours, ref)
    assert set(ours["class"].tolist()) == set(range(8)), "every class must occur in the test image"


# --- RTL -----------------------------------------------------------------------------------------

async def _run(dut):
    from heliovision.hdl.model.pixel import split_frames
    from heliovision.hdl.sim.payload import pack_rgb_pixels
    from tb.coretb import config
    from tb.faults import transfers
    from tb.streak_check import check_records

    cfg = config()
    w, h = cfg["size"]
    frames = [images.colour_discs(h, w, cfg["seed"] + j) for j in range(cfg["frames"])]
    table, enable = threshold_table(TEST_CLASSES)
    # With cfg["faults"] the transfers carry framing faults (tb/faults.py), junk pixels included.
    data, sof, eol = transfers(cfg, frames)
    data = data.reshape(-1, 3).astype(np.uint8)
    words = pack_rgb_pixels(data, sof, eol)
    dut.thresholds.value = threshold_word(table)
    dut.enable.value = int(enable)
    # The records the RTL must produce: the class mask of every transfer, framed as the RTL sees it
    # (the pipeline classifies pixel by pixel, so a junk pixel has the class of its colour).
    masks = classify(rgb2hsv(data), table, enable)
    framing = split_frames(masks, sof, eol, w, h)
    await check_records(dut, cfg, words, framing)


run_pipeline = cocotb.test()(_run)


def run_pipeline_rtl(sim, width, height, **cfg):
    """Run the cocotb bench on ``ColourPipeline(width, height)``; returns the simulation seconds."""
    return runner.run(sim, "colour_pipeline", "heliovision.hdl.colour_pipeline:ColourPipeline",
                      {"width": width, "height": height}, "tb.test_colour_pipeline",
                      env={"size": [width, height], **cfg}, seed=cfg.get("seed"))


def test_rtl_matches_model_under_stalls(sim):
    run_pipeline_rtl(sim, 40, 24, frames=4, pattern="random", seed=53)


def test_rtl_resynchronises_after_frame_errors(sim):
    """Every framing fault of tb/faults.py through the integrated pipeline: the HSV and class stages
    must carry sof/eol so that the streak finder resynchronises exactly as the model says."""
    faults = [None, "short", "bad_eol", "junk", "long", "bad_start", "long_line", None]
    run_pipeline_rtl(sim, 40, 24, frames=len(faults), faults=faults, pattern="random", seed=55)


def test_freerun_vga_frames(sim):
    """Two 640 × 480 frames through the free-running harness, with idle cycles and back-pressure."""
    from heliovision.hdl.sim import capture
    from tb.streak_check import FIELDS

    frames = [images.colour_discs(480, 640, 54 + j) for j in range(2)]
    table, enable = threshold_table(TEST_CLASSES)
    cap = capture.colour_pipeline(sim, frames, table, enable, pause={"i": 20, "o": 40}, seed=54)
    exp = np.concatenate([model_streaks(f) for f in frames])
    compare_records("streaks", exp, {f: cap.records["o"][k] for k, f in FIELDS.items()}, list(FIELDS.values()))
    compare_values("overflow", 0, cap.counters["overflow"])
    compare_values("stream-rule violations", 0, cap.counters["violations"])
