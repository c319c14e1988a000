"""RANSAC similarity (heliovision.sw.similarity) against ground truth and cv2.estimateAffinePartial2D."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heliovision.sw.similarity import (
    Similarity,
    estimate_similarity,
    least_squares_similarity,
    two_point_similarity,
)


def scene(n, scale, theta, tx, ty, outlier_frac, noise, seed):
    """Correspondences of a 640x480 frame under a similarity, with noise and uniform outliers."""
    rng = np.random.default_rng(seed)
    truth = Similarity(scale, theta, tx, ty)
    src = rng.uniform([0, 0], [640, 480], (n, 2))
    dst = truth.apply(src) + rng.normal(0, noise, (n, 2))
    out = rng.permutation(n)[: int(round(outlier_frac * n))]
    dst[out] = rng.uniform([0, 0], [640, 480], (len(out), 2))
    is_out = np.zeros(n, bool)
    is_out[out] = True
    return truth, src, dst, is_out


def corner_error(sim, truth):
    """Largest displacement between the two models over the frame corners, in pixels."""
    corners = np.array([[0, 0], [640, 0], [0, 480], [640, 480]], float)
    m = sim.matrix() if isinstance(sim, Similarity) else sim
    return float(np.max(np.linalg.norm(corners @ m[:, :2].T + m[:, 2] - truth.apply(corners), axis=1)))


def test_convention_matches_opencv():
    truth, src, dst, _ = scene(50, 1.1, np.radians(10), 12.0, -7.0, 0.0, 0.0, 1)
    m, _ = cv2.estimateAffinePartial2D(src, dst)
    np.testing.assert_allclose(truth.matrix(), m, atol=1e-6)
    r = estimate_similarity(src, dst)
    assert r.valid and r.reason == "ok"
    np.testing.assert_allclose(r.similarity.matrix(), m, atol=1e-6)
    assert r.similarity.rotation_deg == pytest.approx(10.0)


def test_two_point_exact():
    truth = Similarity(0.8, -0.4, 3.0, 4.0)
    p = np.array([[10.0, 20.0], [200.0, 50.0]])
    q = truth.apply(p)
    a, b = two_point_similarity(complex(*p[0]), complex(*p[1]), complex(*q[0]), complex(*q[1]))
    got = Similarity.from_complex(complex(a), complex(b))
    np.testing.assert_allclose(got.matrix(), truth.matrix(), atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    scale=st.floats(0.7, 1.4),
    deg=st.floats(-45, 45),
    tx=st.floats(-60, 60),
    ty=st.floats(-60, 60),
    outliers=st.floats(0.0, 0.6),
    noise=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**31),
)
def test_property_accuracy_vs_opencv(scale, deg, tx, ty, outliers, noise, seed):
    truth, src, dst, is_out = scene(300, scale, np.radians(deg), tx, ty, outliers, noise, seed)
    r = estimate_similarity(src, dst, threshold=3.0, seed=seed)
    assert r.valid
    ours = corner_error(r.similarity, truth)
    m, _ = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC, ransacReprojThreshold=3.0)
    theirs = corner_error(m, truth)
    # Least squares over ~100+ inliers: a few tenths of a pixel at the frame corners for σ ≤ 1.
    assert ours <= 0.5 + 1.5 * noise
    assert ours <= theirs + 0.25 + 0.5 * noise
    # The inlier set is the true one apart from outliers that happen to land near their match.
    assert np.mean(r.inliers[~is_out]) > 0.95


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(2, 40))
def test_property_exact_data_exact_result(seed, n):
    truth, src, dst, _ = scene(n, 1.05, 0.2, 5.0, -3.0, 0.0, 0.0, seed)
    r = estimate_similarity(src, dst, seed=seed)
    assert r.valid
    assert corner_error(r.similarity, truth) < 1e-6
    assert r.inlier_count == n and r.rms_px < 1e-6


def test_reproducible_with_seed():
    _, src, dst, _ = scene(500, 1.0, 0.1, 1.0, 2.0, 0.5, 0.5, 3)
    a = estimate_similarity(src, dst, seed=7, refine=False, adaptive=False, iterations=50)
    b = estimate_similarity(src, dst, seed=7, refine=False, adaptive=False, iterations=50)
    assert a.similarity == b.similarity and np.array_equal(a.inliers, b.inliers)
    assert a.iterations == 50


def test_adaptive_stops_early_and_fixed_does_not():
    _, src, dst, _ = scene(500, 1.0, 0.1, 1.0, 2.0, 0.1, 0.3, 4)
    assert estimate_similarity(src, dst, iterations=2000).iterations < 200
    assert estimate_similarity(src, dst, iterations=2000, adaptive=False).iterations == 2000


def test_refinement_beats_two_point_hypothesis():
    truth, src, dst, _ = scene(1000, 1.02, 0.05, 4.0, 1.0, 0.3, 0.8, 5)
    raw = estimate_similarity(src, dst, refine=False, seed=1)
    fine = estimate_similarity(src, dst, refine=True, seed=1)
    assert corner_error(fine.similarity, truth) < corner_error(raw.similarity, truth)
    assert fine.rms_px == pytest.approx(0.8 * np.sqrt(2), rel=0.15)


@pytest.mark.parametrize(
    "src,dst,reason",
    [
        ([], [], "fewer than two"),
        ([[1, 2]], [[3, 4]], "fewer than two"),
        ([[1, 2], [np.nan, 4]], [[1, 2], [3, 4]], "non-finite"),
        ([[1, 2], [3, np.inf]], [[1, 2], [3, 4]], "non-finite"),
        ([[5, 5]] * 10, [[1, 2]] * 10, "coincident"),
        ([[0, 0], [10, 0], [20, 0]], [[4, 4]] * 3, "coincident"),
        # Distinct points, but every pair closer than the 3 px threshold: no usable hypothesis.
        ([[0, 0], [0.5, 0], [0, 0.5]], [[1, 1], [2, 1], [1, 2]], "degenerate samples"),
        # A thousand copies of one match and one other: two distinct correspondences, too close.
        ([[1, 1]] * 1000 + [[2, 2]], [[2, 2]] * 1000 + [[3, 3]], "degenerate samples"),
    ],
)
def test_degenerate_inputs_are_invalid_with_reason(src, dst, reason):
    src, dst = (np.reshape(np.asarray(v, float), (-1, 2)) for v in (src, dst))
    r = estimate_similarity(src, dst, iterations=3, adaptive=False, seed=0)
    assert not r.valid and r.similarity is None
    assert reason in r.reason
    assert r.inlier_count == 0 and np.isnan(r.rms_px)


def test_all_outliers_is_no_consensus():
    rng = np.random.default_rng(0)
    src, dst = rng.uniform(0, 640, (200, 2)), rng.uniform(0, 640, (200, 2))
    r = estimate_similarity(src, dst, threshold=0.01, min_inliers=3)
    assert not r.valid and "no consensus" in r.reason


def test_two_correspondences_are_exact():
    r = estimate_similarity([[0, 0], [10, 0]], [[5, 5], [5, 25]])
    assert r.valid
    assert r.similarity.scale == pytest.approx(2.0)
    assert r.similarity.rotation_deg == pytest.approx(90.0)
    assert (r.similarity.tx, r.similarity.ty) == pytest.approx((5.0, 5.0))


@pytest.mark.parametrize(
    "src,dst,kwargs",
    [
        ([1, 2, 3], [1, 2, 3], {}),
        ([[1, 2, 3]], [[1, 2, 3]], {}),
        ([["a", "b"]], [[1, 2]], {}),
        ([[1, 2], [3, 4]], [[1, 2]], {}),
        ([[1, 2], [3, 4]], [[1, 2], [3, 4]], {"threshold": 0}),
        ([[1, 2], [3, 4]], [[1, 2], [3, 4]], {"iterations": 0}),
        ([[1, 2], [3, 4]], [[1, 2], [3, 4]], {"confidence": 1.0}),
    ],
)
def test_bad_types_and_shapes_raise_value_error(src, dst, kwargs):
    with pytest.raises(ValueError):
        estimate_similarity(src, dst, **kwargs)


def test_least_squares_closed_form_matches_opencv_lmeds_free_fit():
    truth, src, dst, _ = scene(200, 0.9, -0.3, 2.0, 8.0, 0.0, 0.5, 9)
    a, b = least_squares_similarity(src[:, 0] + 1j * src[:, 1], dst[:, 0] + 1j * dst[:, 1])
    m, _ = cv2.estimateAffinePartial2D(src, dst, method=cv2.LMEDS)  # refined on all points
    assert corner_error(Similarity.from_complex(a, b), truth) < 0.5
    np.testing.assert_allclose(Similarity.from_complex(a, b).matrix(), m, atol=2e-3, rtol=1e-3)


@pytest.mark.parametrize("n", [50, 300, 2636])
def test_pure_noise_is_no_consensus_at_the_default_threshold(n):
    rng = np.random.default_rng(n)
    r = estimate_similarity(rng.uniform(0, 640, (n, 2)), rng.uniform(0, 480, (n, 2)))
    assert not r.valid and "no consensus" in r.reason


def test_a_reflection_is_no_similarity():
    rng = np.random.default_rng(7)
    src = rng.uniform(0, 640, (100, 2))
    dst = src * [-1, 1] + [640, 0]
    assert not estimate_similarity(src, dst).valid


def test_copies_of_one_match_are_one_vote():
    rng = np.random.default_rng(8)
    noise = rng.uniform(0, 640, (20, 2)), rng.uniform(0, 640, (20, 2))
    src = np.concatenate([np.tile([[100.0, 100.0]], (100, 1)), noise[0]])
    dst = np.concatenate([np.tile([[150.0, 90.0]], (100, 1)), noise[1]])
    r = estimate_similarity(src, dst)
    assert not r.valid and r.matches == 120


def test_bad_batch_is_a_value_error():
    with pytest.raises(ValueError, match="batch"):
        estimate_similarity([[0, 0], [1, 1]], [[0, 0], [1, 1]], batch=0)
