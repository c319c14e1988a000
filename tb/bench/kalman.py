"""Two-dot tracker step (SORT + two Kalman filters + target similarity)."""

import time

import numpy as np

from heliovision.sw.kalman import DotFilter
from heliovision.sw.target import TargetTracker

STEPS = 3000

FIGURES = {
    "kalman.tracker_step_us": "heliovision.sw.target.TargetTracker.step, both dots seen, mean µs per frame",
    "kalman.filter_step_us": "heliovision.sw.kalman.DotFilter predict + update + commit, mean µs",
}


def run():
    rng = np.random.default_rng(0)
    t = np.arange(STEPS) / 90 * 2 * np.pi
    centre = np.stack([320 + 100 * np.cos(t), 240 + 80 * np.sin(t)], axis=1)
    red, cyan = centre + [40, 0] + rng.normal(0, 0.7, centre.shape), centre - [40, 0]
    tracker = TargetTracker(reference=[[360.0, 240.0], [280.0, 240.0]])
    t0 = time.perf_counter()
    for r, c in zip(red, cyan, strict=True):
        tracker.step(r, c)
    t1 = time.perf_counter()
    f = DotFilter()
    for r in red:
        f.predict(f.velocity())
        f.update(r, 4.0)
        f.commit()
    t2 = time.perf_counter()
    return {
        "kalman.tracker_step_us": (t1 - t0) / STEPS * 1e6,
        "kalman.filter_step_us": (t2 - t1) / STEPS * 1e6,
    }
