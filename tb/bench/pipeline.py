"""The whole model pipeline (sensor models + processor loop) at 640×480, and ``heliovision demo``.

Targets of issue 14: ≥ 15 frames/s on one core with ≈2,000 features per frame; the demo in ≤ 3 min
with accumulated errors ≤ 0.3 % and a re-entry error ≤ 4 px; RANSAC no slower than OpenCV's.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from heliovision.hdl.model import harris, matcher
from heliovision.hdl.model.colour_class import classify
from heliovision.hdl.model.hsv import rgb2hsv
from heliovision.hdl.model.rgb2gray import rgb2gray
from heliovision.hdl.model.streak import streaks
from heliovision.sw import processor, scenes, sensor
from heliovision.sw.budget import FeatureBudget

FRAMES = 16
#: Issue 14's load: about 2,000 features a frame, held by the feature budget as `drift` holds its own.
BUDGET = 2000

FIGURES = {
    "pipeline.model_fps": "sensor models + processor loop, 640x480 zoomed-out ground, one process, frames/s",
    "pipeline.model_fps_cpu": "  the same per second of the process's CPU time (what a core of its own gives)",
    "pipeline.features_per_frame": "  Harris features per frame in that run (default threshold), median",
    "pipeline.budget_fps": f"the same through processor.process with a budget of {BUDGET:,} features (drift's path), "
                           "frames/s",
    "pipeline.budget_fps_cpu": "  the same per CPU second",
    "pipeline.budget_features_per_frame": "  features per frame in that run, median after the budget's first 3 frames",
    "pipeline.harris_ms": "  of which Harris model (rgb2gray + detector), ms per frame",
    "pipeline.matcher_ms": "  correlator model, ms per frame pair",
    "pipeline.colour_ms": "  HSV + classes + streaks models, ms per frame",
    "pipeline.loop_ms": "  processor loop (gating, RANSAC, components, tracker, packets), ms per frame",
    "pipeline.ransac_over_opencv": "RANSAC 2,636 pairs / 30 % outliers: our time over cv2.estimateAffinePartial2D's "
                                   "(each the best of 5 runs), median over 10 seeds",
    "pipeline.demo_s": "heliovision demo (640x480, all experiments, default --jobs), wall-clock s",
    "pipeline.demo_cpu_s": "  the same, CPU time of all its processes, s",
    "pipeline.demo_rotation_err_pct": "  accumulated rotation error, % (paper 6.29)",
    "pipeline.demo_scale_err_pct": "  accumulated scale-change error, % (paper 2.69)",
    "pipeline.demo_translation_err_pct": "  accumulated translation error, % (paper 2.0)",
    "pipeline.demo_invalid_pairs": "  invalid drift pairs over the three tests",
    "pipeline.demo_reentry_px": "  red dot's estimate at re-entry vs truth, px (paper ≈12)",
}


def _frames():
    # The scale test's first frames: the ground zoomed out ~2x, the most features our ground gives.
    return scenes.drift_sequence("scale", scenes.ground(seed=0), count=FRAMES - 1).frames


def _stage_times(frames):
    # The sensor's default configuration, as in the pipeline run (the threshold is a strength code:
    # 1 would select every positive response, several times the features the run has).
    cfg = sensor.Config().model_config()
    t_h = t_m = t_c = 0.0
    prev = None
    for rgb in frames:
        t0 = time.perf_counter()
        gray = rgb2gray(rgb)
        feats = harris.features(gray, cfg.threshold)
        t1 = time.perf_counter()
        if prev is not None:
            matcher.match(prev[0], gray, prev[1])
        t2 = time.perf_counter()
        streaks(classify(rgb2hsv(rgb), cfg.table, cfg.enable))
        t3 = time.perf_counter()
        t_h, t_m, t_c = t_h + t1 - t0, t_m + t2 - t1, t_c + t3 - t2
        prev = (gray, feats)
    n = len(frames)
    return 1e3 * t_h / n, 1e3 * t_m / (n - 1), 1e3 * t_c / n


def _ransac_ratio():
    from tb.bench.ransac import times

    return float(np.median([ours / cv for ours, cv, *_ in (times(seed) for seed in range(10))]))


def _demo():
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        before = os.times()
        subprocess.run([sys.executable, "-m", "heliovision.sw.cli", "demo", "--out", out, "--quiet"], check=True,
                       stdout=subprocess.DEVNULL)
        after = os.times()
        wall = time.perf_counter() - t0
        cpu = (after.children_user + after.children_system) - (before.children_user + before.children_system)
        with open(os.path.join(out, "results.json")) as f:
            return wall, cpu, json.load(f)


def run():
    frames = _frames()
    c0, t0 = time.process_time(), time.perf_counter()
    out = sensor.run(frames).frames
    t1 = time.perf_counter()
    loop = processor.Processor(frames[0].shape[1], frames[0].shape[0])
    results = [loop.step(f) for f in out]
    t2, c2 = time.perf_counter(), time.process_time()
    c3, t3 = time.process_time(), time.perf_counter()
    budgeted = list(processor.process(frames, budget=FeatureBudget(BUDGET)))
    t4, c4 = time.perf_counter(), time.process_time()
    t_h, t_m, t_c = _stage_times(frames)
    feats = [r.drift.features for r in results[1:]]
    wall, cpu, demo = _demo()
    d = demo["drift"]
    return {
        "pipeline.model_fps": len(frames) / (t2 - t0),
        "pipeline.model_fps_cpu": len(frames) / (c2 - c0),
        "pipeline.features_per_frame": int(np.median(feats)),
        "pipeline.budget_fps": len(frames) / (t4 - t3),
        "pipeline.budget_fps_cpu": len(frames) / (c4 - c3),
        "pipeline.budget_features_per_frame": int(np.median([r.drift.features for r in budgeted[3:]])),
        "pipeline.harris_ms": t_h,
        "pipeline.matcher_ms": t_m,
        "pipeline.colour_ms": t_c,
        "pipeline.loop_ms": 1e3 * (t2 - t1) / len(frames),
        "pipeline.ransac_over_opencv": _ransac_ratio(),
        "pipeline.demo_s": wall,
        "pipeline.demo_cpu_s": cpu,
        "pipeline.demo_rotation_err_pct": d["rotation"]["error_pct"],
        "pipeline.demo_scale_err_pct": d["scale"]["error_pct"],
        "pipeline.demo_translation_err_pct": d["translation"]["error_pct"],
        "pipeline.demo_invalid_pairs": sum(d[n]["invalid_pairs"] for n in d),
        "pipeline.demo_reentry_px": demo["target"].get("reentry_error_px") or float("nan"),
    }
