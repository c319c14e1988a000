"""RANSAC similarity: ours against cv2.estimateAffinePartial2D on the same 2,636 correspondences."""

import time

import cv2
import numpy as np

from heliovision.sw.similarity import Similarity, estimate_similarity

N = 2636  # the paper's features per frame (§VI.A)
REPEATS = 20
BEST_OF = 5  # runs per seed and method; the shortest counts (see _best)

FIGURES = {
    "ransac.ours_ms": "heliovision.sw.similarity.estimate_similarity, 2,636 matches, 30% outliers, median over seeds "
                      "of the best of 5 runs, ms",
    "ransac.ours_fixed500_ms": "the paper's variant: exactly 500 two-point hypotheses, no early stop, ms",
    "ransac.opencv_ms": "cv2.estimateAffinePartial2D (RANSAC, 3 px) on the same data, the same way, ms",
    "ransac.ours_over_opencv": "our time over OpenCV's, per seed, median",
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


def _best(fn, repeats=BEST_OF):
    """The shortest of ``repeats`` runs of ``fn()`` in seconds, and its result: on a shared machine a
    run the scheduler interrupted is only longer, so the shortest is the function's own time."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def times(seed):
    """``(ours, opencv)`` seconds on trial ``seed`` (each the best of BEST_OF runs), with the truth
    and both results."""
    truth, src, dst = _trial(seed)
    t_ours, res = _best(lambda: estimate_similarity(src, dst, threshold=3.0, seed=seed))
    t_cv, (m, _) = _best(lambda: cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC, ransacReprojThreshold=3.0))
    return t_ours, t_cv, truth, res, m


def run():
    t_ours, t_fixed, t_cv, e_ours, e_cv, r_ours, r_cv = [], [], [], [], [], [], []
    for seed in range(REPEATS):
        a, b, truth, res, m = times(seed)
        _, src, dst = _trial(seed)
        t_ours.append(a)
        t_cv.append(b)
        t_fixed.append(_best(lambda s=src, d=dst, k=seed: estimate_similarity(s, d, threshold=3.0, seed=k,
                                                                              iterations=500, adaptive=False), 1)[0])
        e_ours.append(_corner_err(res.similarity.matrix(), truth))
        e_cv.append(_corner_err(m, truth))
        r_ours.append(abs(res.similarity.rotation_deg - truth.rotation_deg))
        r_cv.append(abs(np.degrees(np.arctan2(m[1, 0], m[0, 0])) - truth.rotation_deg))
    med = lambda v: float(np.median(v))  # noqa: E731
    return {
        "ransac.ours_ms": med(t_ours) * 1e3,
        "ransac.ours_fixed500_ms": med(t_fixed) * 1e3,
        "ransac.opencv_ms": med(t_cv) * 1e3,
        "ransac.ours_over_opencv": med(np.array(t_ours) / np.array(t_cv)),
        "ransac.ours_err_px": med(e_ours),
        "ransac.opencv_err_px": med(e_cv),
        "ransac.ours_rot_err_deg": med(r_ours),
        "ransac.opencv_rot_err_deg": med(r_cv),
    }
