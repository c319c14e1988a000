"""Rendered checkerboard photos with a known radial distortion, for calibration tests."""

import cv2
import numpy as np

from heliovision.sw.calibration import board_grid


def board_homography(size, board, angle=0.0, tilt=0.0, fill=0.9):
    """Homography from board units (inner corner (0, 0) at the origin, unit squares) to an image of
    ``size = (W, H)``: centred, rotated by ``angle`` (rad), with perspective ``tilt`` (1/square)."""
    w, h = size
    cols, rows = board
    s = fill * min(w / (cols + 2), h / (rows + 2))
    c, sn = np.cos(angle), np.sin(angle)
    centre = np.array([[1, 0, -(cols - 1) / 2], [0, 1, -(rows - 1) / 2], [0, 0, 1.0]])
    persp = np.array([[1, 0, 0], [0, 1, 0], [tilt, 0, 1.0]])
    rot = np.array([[s * c, -s * sn, w / 2], [s * sn, s * c, h / 2], [0, 0, 1.0]])
    return rot @ persp @ centre


def render_board(model, board, hom, supersample=2, noise=0.0, seed=0):
    """8-bit image of a checkerboard seen through homography ``hom`` and the lens distortion whose
    correction is ``model``: pixel p shows the board at ``model.undistort(p)``."""
    w, h = model.width, model.height
    ys, xs = np.mgrid[0:h, 0:w]
    acc = np.zeros((h, w))
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    hinv = np.linalg.inv(hom)
    for dy in offsets:
        for dx in offsets:
            pu = model.undistort(np.stack([(xs + dx).ravel(), (ys + dy).ravel()], axis=1))
            q = cv2.perspectiveTransform(pu.reshape(-1, 1, 2), hinv).reshape(-1, 2)
            gx, gy = np.floor(q[:, 0]), np.floor(q[:, 1])
            inside = (gx >= -1) & (gx < board[0]) & (gy >= -1) & (gy < board[1])
            acc += np.where(inside & ((gx + gy) % 2 == 0), 0.0, 1.0).reshape(h, w)
    img = acc / supersample**2 * 190 + 35
    if noise:
        img += np.random.default_rng(seed).normal(0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def true_corners(model, board, hom):
    """Distorted image positions of the board's inner corners."""
    ideal = cv2.perspectiveTransform(board_grid(board).reshape(-1, 1, 2), hom).reshape(-1, 2)
    return model.distort(ideal)
