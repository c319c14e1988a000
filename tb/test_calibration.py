"""Checkerboard calibration of α1..α3 (heliovision.sw.calibration) on synthetic and rendered distortion."""

import numpy as np
import pytest

from heliovision.sw.calibration import BoardNotFound, board_grid, calibrate, find_corners
from heliovision.sw.undistort import RadialModel
from tb.render_board import board_homography, render_board, true_corners

BOARD = (9, 6)
SIZE = (640, 480)
TRUE = RadialModel((3e-4, 1.0, 0.0), *SIZE)
POSES = [(0.05, 0.0), (0.3, 0.06), (-0.25, -0.05)]


def synthetic_views(model, noise, seed=0):
    rng = np.random.default_rng(seed)
    return [true_corners(model, BOARD, board_homography(SIZE, BOARD, a, t)) + rng.normal(0, noise, (54, 2))
            for a, t in POSES]


@pytest.mark.parametrize("alpha", [(3e-4, 1.0, 0.0), (-1.5e-4, 1.0, 0.0), (2e-4, 1.0, 1.5)])
def test_recovers_known_coefficients_from_exact_corners(alpha):
    model = RadialModel(alpha, *SIZE)
    cal = calibrate(synthetic_views(model, 0.0), BOARD, SIZE)
    assert cal.model.alpha[0] == pytest.approx(alpha[0], rel=1e-3, abs=1e-8)
    assert cal.model.alpha[2] == pytest.approx(alpha[2], abs=1e-3)
    assert cal.residual_after_px < 1e-3 < cal.residual_before_px


def test_gauge_alpha2_is_one():
    """α2 = 1 is a gauge: a lens with α2 = 1.1 is recovered as α / 1.1 (same correction up to scale)."""
    model = RadialModel((2e-4, 1.1, 0.5), *SIZE)
    cal = calibrate(synthetic_views(model, 0.0), BOARD, SIZE)
    assert cal.model.alpha == pytest.approx((2e-4 / 1.1, 1.0, 0.5 / 1.1), rel=1e-3)


def test_noisy_fit_is_unbiased():
    """Residuals are taken in the image as taken; in corrected coordinates the magnified edges pulled
    α1 about 3 % low (found in review). Mean of 20 fits with 0.5 px corner noise."""
    fits = [calibrate(synthetic_views(TRUE, 0.5, seed), BOARD, SIZE).model.alpha[0] for seed in range(20)]
    assert np.mean(fits) == pytest.approx(3e-4, rel=0.025)


def test_noisy_corners():
    cal = calibrate(synthetic_views(TRUE, 0.2), BOARD, SIZE)
    assert cal.model.alpha[0] == pytest.approx(3e-4, rel=0.05)
    assert cal.residual_after_px == pytest.approx(0.2 * np.sqrt(2), rel=0.3)
    assert cal.residual_before_px > 5 * cal.residual_after_px


@pytest.fixture(scope="module")
def rendered():
    return [render_board(TRUE, BOARD, board_homography(SIZE, BOARD, a, t), noise=2.0, seed=k)
            for k, (a, t) in enumerate(POSES)]


def test_rendered_boards(rendered):
    views = [find_corners(img, BOARD) for img in rendered]
    for (a, t), v in zip(POSES, views, strict=True):
        truth = true_corners(TRUE, BOARD, board_homography(SIZE, BOARD, a, t))
        nearest = np.min(np.linalg.norm(v[:, None] - truth[None], axis=2), axis=1)
        assert np.sqrt(np.mean(nearest**2)) < 0.15  # sub-pixel corners
    cal = calibrate(views, BOARD, SIZE)
    assert cal.model.alpha[0] == pytest.approx(3e-4, rel=0.03)
    assert abs(cal.model.alpha[2]) < 0.3
    assert cal.residual_before_px > 1.0 and cal.residual_after_px < 0.15
    # The correction straightens the whole frame, not only the corners it was fitted on.
    pts = np.random.default_rng(0).uniform(0, SIZE, (500, 2))
    assert np.max(np.linalg.norm(cal.model.undistort(pts) - TRUE.undistort(pts), axis=1)) < 0.5


def test_single_view_is_enough(rendered):
    cal = calibrate([find_corners(rendered[1], BOARD)], BOARD, SIZE)
    assert cal.model.alpha[0] == pytest.approx(3e-4, rel=0.1)


def test_no_board():
    blank = np.full((480, 640), 128, np.uint8)
    with pytest.raises(BoardNotFound):
        find_corners(blank, BOARD)


def test_wrong_board_size_is_not_found(rendered):
    with pytest.raises(BoardNotFound):
        find_corners(rendered[0], (7, 7))


def test_bad_views():
    with pytest.raises(ValueError):
        calibrate([], BOARD, SIZE)
    with pytest.raises(ValueError):
        calibrate([board_grid((3, 3))], BOARD, SIZE)
