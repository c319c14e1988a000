"""Offline calibration of the radial correction α1..α3 (Eq. 7) from checkerboard images.

Corners are found with OpenCV; α is fitted so that the corrected corners of every image lie on an
ideal board grid seen through a plane-to-image homography (the board may be tilted). The scale of
the corrected image is fixed by α2 = 1 (the correction is the identity to first order at the image
centre), because any common scale is absorbed by the homographies. The spec is
``docs/undistort.md``.
"""

from dataclasses import dataclass

import cv2
import numpy as np

from heliovision.sw.undistort import RadialModel

# Detection runs on images no larger than this (pixels, longer side); corners are then refined at
# full resolution. Phone photos are several thousand pixels wide and the detectors slow down badly.
DETECT_MAX_SIDE = 1280


class BoardNotFound(Exception):
    """No checkerboard of the requested size in an image."""


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`.

    Attributes
    ----------
    model : RadialModel
    residual_before_px, residual_after_px : float
        RMS distance in pixels, in the image as taken, of the corners from their best-fitting ideal
        grids seen through the lens: without the correction, and with it.
    corners : int
        Corners used.
    """

    model: RadialModel
    residual_before_px: float
    residual_after_px: float
    corners: int


def board_grid(board):
    """Ideal corner coordinates (unit squares) of a ``(cols, rows)`` inner-corner board, row-major
    in the order OpenCV reports corners."""
    cols, rows = board
    gx, gy = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def find_corners(image, board):
    """Sub-pixel corners ``(cols·rows, 2)`` of a checkerboard with ``board = (cols, rows)`` inner
    corners in a grey or BGR image.

    Tries ``cv2.findChessboardCornersSB`` and then ``cv2.findChessboardCorners`` +
    ``cv2.cornerSubPix``, on a copy downscaled to :data:`DETECT_MAX_SIDE`; corners are refined at
    full resolution.

    Raises
    ------
    BoardNotFound
    """
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if gray.dtype != np.uint8:
        gray = cv2.normalize(gray, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    factor = min(1.0, DETECT_MAX_SIDE / max(gray.shape))
    small = gray
    if factor < 1.0:
        small = cv2.resize(gray, None, fx=factor, fy=factor, interpolation=cv2.INTER_AREA)
    size = tuple(int(v) for v in board)
    if min(gray.shape) < 8 or min(size) < 3:
        raise BoardNotFound(f"no {size[0]}x{size[1]} checkerboard found (image or board too small)")
    found, corners = cv2.findChessboardCornersSB(small, size, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        found, corners = cv2.findChessboardCorners(small, size, flags=flags)
    if not found:
        raise BoardNotFound(f"no {size[0]}x{size[1]} checkerboard found")
    corners = corners.reshape(-1, 1, 2).astype(np.float32)
    # Scale back to full resolution (pixel centres: x_full + 0.5 = (x_small + 0.5) / factor).
    corners = (corners + 0.5) / factor - 0.5
    # The refinement window spans about a third of the smallest square side.
    spacing = _min_spacing(corners.reshape(-1, 2), size)
    win = int(np.clip(spacing / 3, 2, 30))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
    corners = cv2.cornerSubPix(gray, corners, (win, win), (-1, -1), criteria)
    return corners.reshape(-1, 2).astype(float)


def _min_spacing(corners, size):
    grid = corners.reshape(size[1], size[0], 2)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=2).min() if size[0] > 1 else np.inf
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=2).min() if size[1] > 1 else np.inf
    return float(min(dx, dy))


def _grid_residuals(model, views, grid):
    res = []
    for corners in views:
        und = model.undistort(corners)
        h, _ = cv2.findHomography(grid, und, 0)
        if h is None:
            return None
        proj = cv2.perspectiveTransform(grid.reshape(-1, 1, 2), h).reshape(-1, 2)
        # Measured in the image as taken: in corrected coordinates the edges are magnified, which
        # would bias the fit towards weaker correction and mix two pixel scales in the report.
        res.append((model.distort(proj) - corners).ravel())
    res = np.concatenate(res)
    return res if np.all(np.isfinite(res)) else None


def _rms(res):
    return float(np.sqrt(np.mean(res.reshape(-1, 2) ** 2, axis=0).sum()))


def calibrate(views, board, image_size, iterations=30):
    """Fit α1, α3 (α2 = 1) to corner sets of one or more images.

    Gauss–Newton (Levenberg–Marquardt damped) on the two free coefficients; for each trial α the
    ideal grid of every view is re-fitted by ``cv2.findHomography`` (least squares, refined), so
    the residual is the distance of the corrected corners from their best ideal grid.

    Parameters
    ----------
    views : list of numpy.ndarray
        ``(cols·rows, 2)`` corners of each image, as from :func:`find_corners`.
    board : tuple of int
        ``(cols, rows)`` inner corners.
    image_size : tuple of int
        ``(W, H)`` of the images.
    iterations : int
        Maximum Gauss–Newton steps.

    Returns
    -------
    Calibration

    Raises
    ------
    ValueError
        With no views, or views whose corner count does not match the board.
    """
    if min(board) < 3:
        raise ValueError(f"a {board[0]}x{board[1]} board is too small: at least 3x3 inner corners")
    grid = board_grid(board)
    views = [np.asarray(v, dtype=float) for v in views]
    if not views:
        raise ValueError("no views to calibrate from")
    if any(v.shape != grid.shape for v in views):
        raise ValueError(f"every view must have {len(grid)} corners of a {board[0]}x{board[1]} board")
    w, h = image_size

    def model_of(p):
        return RadialModel((p[0], 1.0, p[1]), w, h)

    # α1 is in 1/pixel: work in units where α1·R and α3/R are of order one (R = half diagonal).
    half_diag = float(np.hypot(w, h) / 2)
    units = np.array([1 / half_diag, half_diag])
    p = np.zeros(2)
    before = _grid_residuals(model_of(p), views, grid)
    if before is None:
        raise ValueError("degenerate corner sets: no homography")
    res, lam = before, 1e-3
    for _ in range(iterations):
        jac = np.empty((len(res), 2))
        for k in range(2):
            step = np.zeros(2)
            step[k] = 1e-6
            jac[:, k] = (_grid_residuals(model_of((p + step) * units), views, grid) - res) / 1e-6
        grad, hess = jac.T @ res, jac.T @ jac
        improved = False
        while lam < 1e8:
            delta = -np.linalg.solve(hess + lam * np.diag(np.diag(hess) + 1e-12), grad)
            trial = _grid_residuals(model_of((p + delta) * units), views, grid)
            if trial is not None and trial @ trial < res @ res:
                p, res, lam, improved = p + delta, trial, lam / 10, True
                break
            lam *= 10
        if not improved or np.max(np.abs(delta)) < 1e-10:
            break
    model = model_of(p * units)
    return Calibration(model, _rms(before), _rms(res), int(len(grid) * len(views)))
