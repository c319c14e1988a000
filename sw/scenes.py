"""Rendered camera sequences for the paper's experiments (Fig. 5 drift, Fig. 6 target), made here.

The ground is procedural (:func:`ground`), so the demo needs no download: multi-scale noise (a 1/f
spectrum like terrain), soft blobs (bushes, stones), straight and curved edges (tracks, field
borders) and a few dark patches, in low-saturation earth colours and low contrast — the soft,
noisy scene an onboard camera sees, not crisp synthetic noise. Any photograph may replace it.

A view is a similarity from frame pixels to ground pixels (``M``, 2×3). The motion of a sequence is
given as the similarity ``S_k`` taking frame k to frame k+1 (the convention of
:mod:`heliovision.sw.similarity`), so ``M_{k+1} = M_k · S_k⁻¹``. Each frame is the ground sampled
through ``M`` (pre-blurred where the view minifies, so that it does not alias), then the camera:
Gaussian optical blur, shot and read noise, 8-bit quantisation.
"""

import dataclasses

import cv2
import numpy as np

from heliovision.sw.similarity import Similarity

#: Frame size of the paper's camera mode.
WIDTH, HEIGHT = 640, 480


def _octave_noise(rng, size, octaves=7, persistence=0.62):
    """Sum of smoothed white noise at halving scales: a 1/f-like terrain height field in 0..1."""
    out = np.zeros((size, size), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = max(4, size >> (octaves - o))
        layer = rng.standard_normal((cells, cells)).astype(np.float32)
        out += amp * cv2.resize(layer, (size, size), interpolation=cv2.INTER_CUBIC)
        total += amp
        amp *= persistence
    out /= total
    return (out - out.min()) / (np.ptp(out) + 1e-9)


def ground(size=2048, seed=0):
    """A procedural ground texture, ``(size, size, 3)`` uint8 RGB.

    Parameters
    ----------
    size : int
        Side in pixels (at least 256).
    seed : int
        Equal seeds give equal images.
    """
    if size < 256:
        raise ValueError("the ground needs at least 256 pixels a side")
    rng = np.random.default_rng(seed)
    g = 0.45 * _octave_noise(rng, size)
    # Blobs: bushes and stones, soft-edged, of many sizes (the corners Harris finds on real ground).
    blobs = np.zeros((size, size), np.float32)
    n = size * size // 300
    for x, y, r, v in zip(rng.uniform(0, size, n), rng.uniform(0, size, n),
                          np.exp(rng.uniform(np.log(1.5), np.log(12), n)), rng.uniform(-1, 1, n), strict=True):
        cv2.ellipse(blobs, (int(x), int(y)), (int(r), int(r * rng.uniform(0.5, 1.0))),
                    float(rng.uniform(0, 180)), 0, 360, float(v), -1, cv2.LINE_AA)
    g += 0.35 * cv2.GaussianBlur(blobs, (0, 0), 0.7)
    # Gravel: small angular stones, the fine texture of bare ground seen from a few metres.
    stones = np.zeros((size, size), np.float32)
    n = size * size // 250
    centres = rng.uniform(0, size, (n, 2))
    for c, v, r in zip(centres, rng.uniform(-1, 1, n), rng.uniform(1.5, 4.5, n), strict=True):
        k = int(rng.integers(3, 6))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        pts = c + r * np.stack([np.cos(ang), np.sin(ang)], -1)
        cv2.fillConvexPoly(stones, (pts * 16).astype(np.int32), float(v), cv2.LINE_AA, 4)
    g += 0.25 * stones * cv2.resize(_octave_noise(rng, 64, octaves=3), (size, size))
    # Edges: tracks and field borders, straight and bent.
    edges = np.zeros((size, size), np.float32)
    for _ in range(size // 40):
        pts = np.cumsum(rng.normal(0, size / 12, (5, 2)), axis=0) + rng.uniform(0, size, 2)
        cv2.polylines(edges, [pts.astype(np.int32)], False, float(rng.uniform(-1, 1)),
                      int(rng.integers(2, 9)), cv2.LINE_AA)
    g += 0.15 * cv2.GaussianBlur(edges, (0, 0), 1.0)
    # Fields: large regions of different brightness with sharp borders.
    fields = np.zeros((size, size), np.float32)
    for _ in range(size // 128):
        c = rng.uniform(0, size, 2)
        corners = c + rng.normal(0, size / 10, (int(rng.integers(3, 7)), 2))
        cv2.fillPoly(fields, [corners.astype(np.int32)], float(rng.uniform(-1, 1)), cv2.LINE_AA)
    g += 0.15 * cv2.GaussianBlur(fields, (0, 0), 1.0)
    g = (g - g.min()) / (np.ptp(g) + 1e-9)
    # Earth colours: brown to olive, little saturation, mid-range brightness (low contrast).
    tint = _octave_noise(rng, size, octaves=4)
    r = 30 + 190 * g + 15 * tint
    gch = 28 + 180 * g + 20 * (1 - tint)
    b = 22 + 140 * g
    return np.clip(np.stack([r, gch, b], -1), 0, 255).astype(np.uint8)


def _compose(m, s):
    """``M · S⁻¹`` for a 2×3 view ``M`` and a similarity ``S``."""
    sm = np.vstack([s.matrix(), [0, 0, 1]])
    return (np.vstack([m, [0, 0, 1]]) @ np.linalg.inv(sm))[:2]


def about_centre(scale=1.0, rotation_deg=0.0, tx=0.0, ty=0.0, width=WIDTH, height=HEIGHT):
    """The similarity that scales and rotates a frame about its centre pixel, then translates it."""
    th = np.radians(rotation_deg)
    a = scale * np.exp(1j * th)
    c = complex((width - 1) / 2, (height - 1) / 2)
    b = c - a * c + complex(tx, ty)
    return Similarity.from_complex(a, b)


@dataclasses.dataclass
class Camera:
    """The camera model applied to each rendered view.

    Attributes
    ----------
    blur : float
        Optical blur, Gaussian σ in pixels.
    read_noise : float
        Additive Gaussian noise σ in grey levels.
    shot_noise : float
        Signal-dependent noise: σ = shot_noise · √level.
    seed : int
        Noise seed (each frame draws its own noise).
    """

    blur: float = 0.8
    read_noise: float = 1.5
    shot_noise: float = 0.25
    seed: int = 0


def render(texture, view, camera=None, width=WIDTH, height=HEIGHT, frame_index=0, overlay=None):
    """One RGB frame ``(height, width, 3)`` uint8: the ground through ``view`` and the camera.

    Parameters
    ----------
    texture : numpy.ndarray
        Ground, ``(H, W, 3)`` uint8.
    view : numpy.ndarray
        2×3 matrix from frame pixels to ground pixels.
    overlay : callable, optional
        ``overlay(image_float)`` draws onto the sharp frame before the camera (the target's dots).
    """
    camera = camera or Camera()
    m = np.asarray(view, float)
    minify = float(np.sqrt(abs(np.linalg.det(m[:, :2]))))
    src = texture
    if minify > 1.05:       # pre-filter the ground so that the view does not alias
        sigma = 0.5 * np.sqrt(minify**2 - 1)
        src, m = _blurred_window(texture, m, sigma, width, height)
    img = cv2.warpAffine(src, m, (width, height), flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_REFLECT101).astype(np.float32)
    if overlay is not None:
        overlay(img)
    if camera.blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), camera.blur)
    rng = np.random.default_rng((camera.seed, frame_index))
    # σ = √(read² + shot²·level), in place: the frame is a few million samples.
    sigma = np.maximum(img, 0)
    sigma *= camera.shot_noise**2
    sigma += camera.read_noise**2
    np.sqrt(sigma, out=sigma)
    noise = rng.standard_normal(img.shape, dtype=np.float32)
    noise *= sigma
    img += noise
    np.rint(img, out=img)
    np.clip(img, 0, 255, out=img)
    return img.astype(np.uint8)


def _blurred_window(texture, view, sigma, width, height):
    """The part of the ground blurred with ``sigma`` that a ``width × height`` view samples, and the
    view onto it: the same pixels as blurring the whole ground, at the cost of the window.

    The window holds every pixel that bicubic sampling reads (2 pixels around the frame's footprint)
    and the blur's support around those, so blurred values inside it are those of the whole ground;
    where the footprint leaves the ground the window reaches the ground's edge, so that reflection
    there is the same too. A footprint wider than the ground blurs the whole ground.
    """
    th, tw = texture.shape[:2]
    corners = np.array([[0, 0, 1], [width - 1, 0, 1], [0, height - 1, 1], [width - 1, height - 1, 1]], float)
    foot = corners @ view.T
    # cv2.GaussianBlur's kernel for 8-bit images reaches ⌈3σ⌉ pixels (plus one for rounding).
    reach = 2 + int(np.ceil(3 * sigma)) + 2
    x0, y0 = (int(np.floor(v)) - reach for v in foot.min(axis=0))
    x1, y1 = (int(np.ceil(v)) + reach + 1 for v in foot.max(axis=0))
    if x0 <= 0 or y0 <= 0 or x1 >= tw or y1 >= th:
        # Reflection at the ground's edge reads pixels mirrored back inside: take the whole ground
        # on that axis (rare; the demo's views stay inside).
        x0, x1 = (0, tw) if x0 <= 0 or x1 >= tw else (x0, x1)
        y0, y1 = (0, th) if y0 <= 0 or y1 >= th else (y0, y1)
    window = cv2.GaussianBlur(np.ascontiguousarray(texture[y0:y1, x0:x1]), (0, 0), sigma)
    moved = view.copy()
    moved[:, 2] -= (x0, y0)
    return window, moved


@dataclasses.dataclass
class Sequence:
    """A rendered drift experiment: frames and the true similarity of each pair."""

    name: str
    frames: list
    truth: list             # Similarity per pair k -> k+1


def motions(name):
    """The per-pair true motions of the paper's three drift experiments (Fig. 5).

    ``"rotation"``: 212 × 3° (636°); ``"scale"``: 68 × 1.02, 68 × 1/1.02, 68 × 1.02; ``"translation"``:
    2 × (45 × +2.5 px, 45 × −2.5 px) along x.
    """
    if name == "rotation":
        return [about_centre(rotation_deg=3.0)] * 212
    if name == "scale":
        up, down = about_centre(scale=1.02), about_centre(scale=1 / 1.02)
        return [up] * 68 + [down] * 68 + [up] * 68
    if name == "translation":
        right, left = about_centre(tx=2.5), about_centre(tx=-2.5)
        return ([right] * 45 + [left] * 45) * 2
    raise ValueError(f"unknown experiment {name!r}")


EXPERIMENTS = ("rotation", "scale", "translation")


def start_view(name, texture, width=WIDTH, height=HEIGHT):
    """Frame 0's view: centred on the ground. The scale run starts zoomed out by √(1.02⁶⁸) so that
    the ground is sampled about 1:1 halfway and neither end is far from it."""
    th, tw = texture.shape[:2]
    zoom = 1.02 ** 34 if name == "scale" else 1.0
    c = np.array([(tw - 1) / 2, (th - 1) / 2])
    m = np.array([[zoom, 0, 0], [0, zoom, 0]], float)
    m[:, 2] = c - zoom * np.array([(width - 1) / 2, (height - 1) / 2])
    return m


def drift_sequence(name, texture=None, camera=None, count=None, width=WIDTH, height=HEIGHT, seed=0):
    """Render one drift experiment: a :class:`Sequence` of ``count + 1`` frames (default: all pairs)."""
    truth = motions(name)[:count]
    # Motions are defined on the 640x480 frame; on another frame size about that frame's centre.
    if (width, height) != (WIDTH, HEIGHT):
        truth = [about_centre(s.scale, s.rotation_deg, *_centre_free_translation(s), width, height)
                 for s in truth]
    return motion_sequence(truth, texture, camera, width, height, seed, name)


def motion_sequence(truth, texture=None, camera=None, width=WIDTH, height=HEIGHT, seed=0, name="translation"):
    """Render frames that move by the similarities ``truth`` (frame k to k+1, on this frame size)
    from the start view of experiment ``name``: a :class:`Sequence` of ``len(truth) + 1`` frames."""
    texture = ground(seed=seed) if texture is None else texture
    camera = camera or Camera(seed=seed)
    view = start_view(name, texture, width, height)
    frames = [render(texture, view, camera, width, height, 0)]
    for k, s in enumerate(truth):
        view = _compose(view, s)
        frames.append(render(texture, view, camera, width, height, k + 1))
    return Sequence(name, frames, list(truth))


def _centre_free_translation(s):
    """The translation a similarity about the 640×480 centre adds after its rotation and scale."""
    a = s.scale * np.exp(1j * s.theta)
    c = complex((WIDTH - 1) / 2, (HEIGHT - 1) / 2)
    t = complex(s.tx, s.ty) - (c - a * c)
    return t.real, t.imag


# -- Fig. 6: the two-dot target ---------------------------------------------------------------------

#: Half the red-to-cyan offset: the dots are 100 px apart along x.
DOT_OFFSET = np.array([50.0, 0.0])
DOT_RADIUS = 7
RED, CYAN = (220.0, 40.0, 40.0), (40.0, 200.0, 220.0)


def fig6_path():
    """Target centre per frame: a full circle (A to C), then an arc that takes the red dot out of the
    right edge of the 640×480 image and back in lower down (D), then a leftward run (as the tracker's
    tests, ``tb/test_kalman.py``)."""
    t = np.arange(120) / 120 * 2 * np.pi
    circle = np.stack([320 + 120 * np.cos(t), 240 + 80 * np.sin(t)], axis=1)
    s = np.linspace(0, np.pi, 120)
    arc = np.stack([440 + 200 * np.sin(s), 240 + 70 * (1 - np.cos(s))], axis=1)
    run = arc[-1] + np.arange(1, 40)[:, None] * (arc[-1] - arc[-2])
    return np.concatenate([circle, arc, run])


@dataclasses.dataclass
class TargetSequence:
    """A rendered target run: frames and the true (undistorted) dot centres per frame."""

    frames: list
    red: np.ndarray
    cyan: np.ndarray


def target_sequence(texture=None, camera=None, path=None, width=WIDTH, height=HEIGHT, seed=0, step=1,
                    radius=None):
    """Render the Fig. 6 run: the two dots over a still ground, moving along ``path`` (default
    :func:`fig6_path`, every ``step``-th point; on another frame size the path, the dots' offset and
    their radius, unless given, scale with the width). A dot whose disc leaves the frame is not seen."""
    texture = ground(seed=seed) if texture is None else texture
    camera = camera or Camera(seed=seed)
    f = width / WIDTH
    if path is None:
        path = fig6_path() * [width / WIDTH, height / HEIGHT]
    path = np.asarray(path, float)[::step]
    red, cyan = path + f * DOT_OFFSET, path - f * DOT_OFFSET
    radius = max(2.0, DOT_RADIUS * f) if radius is None else float(radius)
    view = start_view("target", texture, width, height)
    frames = []
    for k in range(len(path)):
        def dots(img, k=k):
            for centre, colour in ((red[k], RED), (cyan[k], CYAN)):
                # 4 bits of sub-pixel precision, so that the disc moves smoothly
                cv2.circle(img, (int(round(centre[0] * 16)), int(round(centre[1] * 16))), int(round(radius * 16)),
                           colour, -1, cv2.LINE_AA, 4)
        frames.append(render(texture, view, camera, width, height, k, overlay=dots))
    return TargetSequence(frames, red, cyan)
