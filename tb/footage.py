"""Footage of a hovering camera over the shipped photographs of real ground, and OpenCV's tracking
pipeline as the independent reference our drift estimates are compared with (issue 13's last target).

The camera hovers: each frame moves by a small random similarity about the frame centre (scale σ 0.3 %,
rotation σ 0.5°, translation σ 2 px per axis), seen through :class:`heliovision.sw.scenes.Camera`'s
blur and noise, over a photograph enlarged 2× (so the ground is soft before the camera blurs it).
"""

import cv2
import numpy as np

from heliovision.hdl.model import matcher
from heliovision.sw import drift, processor, scenes, sensor
from heliovision.sw.budget import PAPER_FEATURES, FeatureBudget
from heliovision.sw.similarity import Similarity
from tb import images

W, H = 320, 240


def hover_sequence(photo, pairs, seed=1, blur=2.0, contrast=1.0, width=W, height=H, patch=False):
    """A :class:`heliovision.sw.scenes.Sequence` of ``pairs + 1`` frames over photograph ``photo``
    (:data:`tb.images.PHOTOS`), its contrast about its mean scaled by ``contrast``. With ``patch``
    the ground's top-left quarter keeps its contrast and the rest is also blurred by 3 px: one
    textured patch, the frame's top-left quarter, where a global threshold's features gather."""
    rng = np.random.default_rng(seed)
    g = images.photo(photo, 2.0).astype(np.float32)
    dull = np.clip(128 + (g - g.mean()) * contrast, 0, 255)
    if patch:
        h, w = g.shape
        sharp = np.zeros_like(g)
        sharp[: h // 2, : w // 2] = 1
        sharp = cv2.GaussianBlur(sharp, (0, 0), 10)
        dull = sharp * np.clip(g, 0, 255) + (1 - sharp) * cv2.GaussianBlur(dull, (0, 0), 3)
    g = dull.astype(np.uint8)
    truth = [scenes.about_centre(1 + rng.normal(0, 0.003), rng.normal(0, 0.5), *rng.normal(0, 2, 2), width, height)
             for _ in range(pairs)]
    return scenes.motion_sequence(truth, np.repeat(g[..., None], 3, 2), scenes.Camera(blur=blur, seed=seed),
                                  width, height, seed)


def lk_similarity(a, b):
    """OpenCV's pipeline for the similarity from RGB frame ``a`` to ``b``: ``goodFeaturesToTrack`` (500,
    quality 0.01, 5 px apart), pyramidal Lucas–Kanade (21 × 21, 3 levels), ``estimateAffinePartial2D``
    (RANSAC, 1 px). None when it is not valid: fewer than 8 corners, tracks or inliers."""
    ga, gb = (cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in (a, b))
    p = cv2.goodFeaturesToTrack(ga, 500, 0.01, 5)
    if p is None or len(p) < 8:
        return None
    q, status, _ = cv2.calcOpticalFlowPyrLK(ga, gb, p, None, winSize=(21, 21), maxLevel=3)
    ok = status.ravel() == 1
    if ok.sum() < 8:
        return None
    m, inliers = cv2.estimateAffinePartial2D(p[ok], q[ok], method=cv2.RANSAC, ransacReprojThreshold=1.0)
    if m is None or inliers.sum() < 8:
        return None
    return Similarity.from_complex(complex(m[0, 0], m[1, 0]), complex(m[0, 2], m[1, 2]))


def compare(frames, truth=None, target=PAPER_FEATURES):
    """Our drift (the model sensor and ``drift``'s defaults: a feature budget of ``target``) against
    :func:`lk_similarity` over RGB ``frames``: a dict of the pairs OpenCV has valid (``lk_valid``), the
    share of those our drift has valid (``valid_share``), the median distance between the two
    estimates of the frame centre's motion over the pairs both have (``median_diff_px``), and with
    the true similarities ``truth`` (one per pair) each one's median error against them
    (``ours_err_px``, ``lk_err_px``) and median rotation error in degrees (``ours_rot_err_deg``,
    ``lk_rot_err_deg``)."""
    h, w = frames[0].shape[:2]
    ours = [r.drift for r in processor.process(frames, sensor.Config(), processor.Settings(target=False),
                                               budget=FeatureBudget(target))][1:]
    refs = [lk_similarity(a, b) for a, b in zip(frames, frames[1:])]

    def dist(s, t):
        return float(np.hypot(*np.subtract(drift.centre_shift(s, w, h), drift.centre_shift(t, w, h))))

    def turn(s, t):
        return abs(s.rotation_deg - t.rotation_deg)

    def median(values):
        return float(np.median(values)) if values else None

    both = [(o, r, t) for o, r, t in zip(ours, refs, truth or [None] * len(refs)) if r is not None]
    valid = [(o, r, t) for o, r, t in both if o.valid]
    out = {
        "lk_valid": len(both),
        "valid_share": len(valid) / max(len(both), 1),
        "median_diff_px": median([dist(o.similarity, r) for o, r, _ in valid]),
        "invalid_reasons": sorted({o.reason for o, _, _ in both if not o.valid}),
    }
    if truth is not None:
        out.update(ours_err_px=median([dist(o.similarity, t) for o, _, t in valid]),
                   lk_err_px=median([dist(r, t) for _, r, t in both]),
                   ours_rot_err_deg=median([turn(o.similarity, t) for o, _, t in valid]),
                   lk_rot_err_deg=median([turn(r, t) for _, r, t in both]))
    return out


def user_footage(source, width=W, height=H, limit=300):
    """The frames of a video, directory or glob (``heliovision.sw.sensor.read_frames``), at most
    ``limit``, each made to fit ``width × height`` (area interpolation) if larger: the issue's real
    footage was 320×240."""
    frames = sensor.read_frames([source], limit)
    h, w = frames[0].shape[:2]
    scale = min(1.0, width / w, height / h)
    if scale < 1:
        size = (max(matcher.SW, round(w * scale)), max(matcher.SH, round(h * scale)))
        frames = [cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in frames]
    return frames
