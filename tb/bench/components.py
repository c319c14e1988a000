"""Connected components from the streaks of a realistic 640x480 frame."""

import time

import numpy as np

from heliovision.hdl.model.streak import streaks_from_mask
from heliovision.sw.components import connected_components

REPEATS = 50

FIGURES = {
    "components.frame_ms": "heliovision.sw.components.connected_components per 640x480 frame, median ms",
    "components.streaks": "streaks in that frame (two dots of radius 20 px + speckle noise in two classes)",
}


def frame_streaks(seed=0):
    """Red and cyan dots of radius 20 px and 300 speckles of 1-3 px per class."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:480, 0:640]
    parts = []
    for cls, (cx, cy) in enumerate([(250.0, 200.0), (330.0, 260.0)]):
        mask = (xx - cx) ** 2 + (yy - cy) ** 2 <= 20**2
        px, py = rng.integers(0, 637, 300), rng.integers(0, 480, 300)
        for x, y, n in zip(px, py, rng.integers(1, 4, 300), strict=True):
            mask[y, x : x + n] = True
        parts.append(streaks_from_mask(mask, cls))
    return np.concatenate(parts)


def run():
    streaks = frame_streaks()
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        connected_components(streaks, min_mass=20)
        times.append(time.perf_counter() - t0)
    return {"components.frame_ms": float(np.median(times)) * 1e3, "components.streaks": int(len(streaks))}
