"""RANSAC similarity: ours against cv2.estimateAffinePartial2D on the same 2,636 correspondences."""

import time

import cv2
import numpy as np

from heliovision.sw.similarity import Similarity, estimate_similarity

N = 2636  # the paper's features per frame (§VI.A)
REPEATS = 20

FIGURES = {
    "ransac.ours_ms": "heliovision.sw.similarity.estimate_similarity, 2,636 matches, 30% outliers, median ms",
    "ransac.ours_fixed500_ms": "the paper's variant: exactly 500 two-point hypotheses, no early stop, ms",
    "ransac.opencv_ms": "cv2.estimateAffinePartial2D (RANSAC, 3 px) on the same data, median ms",
    "ransac.ours_err_px": "ours: worst corner displacement vs truth, 30% outliers, σ 0.5 px, median px",
    "ransac.opencv_err_px": "OpenCV: the same error on the same data, median px",
    "ransac.ours_rot_err_deg": "ours: |rotation error|, median deg",
    "ransac.opencv_rot_err_deg": "OpenCV: |rotation error|, median deg",
}


def _trial(seed):
    rng = np.random.default_rng(seed)
    truth = Similarity(rng.uniform(0.9, 1.1), np.radians(rng.uniform(-10, 10)), *rng.uniform(-20, 20, 2))
    src = rng.uniform([0, 0], [640, 480], (N, 2))
    dst = truth.apply(src) + rng.normal(0, 0.5, src.shape)
    out = rng.permutation(N)[: int(0.3 * N)]
    dst[out] = rng.uniform([0, 0], [640, 480], (len(out), 2))
    return truth, src, dst


def _corner_err(m, truth):
    c = np.array([[0, 0], [640, 0], [0, 480], [640, 480]], float)
    return float(np.max(np.linalg.norm(c @ m[:, :2].T + m[:, 2] - truth.apply(c), axis=1)))


def run():
    t_ours, t_fixed, t_cv, e_ours, e_cv, r_ours, r_cv = [], [], [], [], [], [], []
    for seed in range(REPEATS):
        truth, src, dst = _trial(seed)
        t0 = time.perf_counter()
        res = estimate_similarity(src, dst, threshold=3.0, seed=seed)
        t1 = time.perf_counter()
        m, _ = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC, ransacReprojThreshold=3.0)
        t2 = time.perf_counter()
        estimate_similarity(src, dst, threshold=3.0, seed=seed, iterations=500, adaptive=False)
        t3 = time.perf_counter()
        t_ours.append(t1 - t0)
        t_cv.append(t2 - t1)
        t_fixed.append(t3 - t2)
        e_ours.append(_corner_err(res.similarity.matrix(), truth))
        e_cv.append(_corner_err(m, truth))
        r_ours.append(abs(res.similarity.rotation_deg - truth.rotation_deg))
        r_cv.append(abs(np.degrees(np.arctan2(m[1, 0], m[0, 0])) - truth.rotation_deg))
    med = lambda v: float(np.median(v))  # noqa: E731
    return {
        "ransac.ours_ms": med(t_ours) * 1e3,
        "ransac.ours_fixed500_ms": med(t_fixed) * 1e3,
        "ransac.opencv_ms": med(t_cv) * 1e3,
        "ransac.ours_err_px": med(e_ours),
        "ransac.opencv_err_px": med(e_cv),
        "ransac.ours_rot_err_deg": med(r_ours),
        "ransac.opencv_rot_err_deg": med(r_cv),
    }
