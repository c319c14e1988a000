"""Deterministic test images: noise, natural-looking texture, edges, checkerboards, flat frames, and
photographs of real ground (:func:`photo`).

Every generator takes ``(height, width, seed)`` and returns a uint8 array; :func:`make` builds one by
name so that tests can parametrise over kinds.
"""

from pathlib import Path

import cv2
import numpy as np

#: The photographs of real ground shipped with the tests (``tb/data/photos/README.md``).
PHOTOS = ("gravel", "grass")


def _rng(seed):
    return np.random.default_rng(seed)


def noise(h, w, seed):
    return _rng(seed).integers(0, 256, (h, w), dtype=np.uint8)


def texture(h, w, seed):
    """A natural-looking scene: multi-octave value noise (clouds), tilted rectangles (corners and
    edges at every orientation), flat discs, sensor noise and a saturated patch."""
    rng = _rng(seed)
    acc = np.zeros((h, w))
    for octave in range(1, 8):
        cells = 2 ** octave
        coarse = rng.random((cells + 1, cells + 1))
        ys = np.linspace(0, cells, h, endpoint=False)
        xs = np.linspace(0, cells, w, endpoint=False)
        y0, x0 = ys.astype(int), xs.astype(int)
        fy, fx = (ys - y0)[:, None], (xs - x0)[None, :]
        a = coarse[y0][:, x0]
        b = coarse[y0][:, x0 + 1]
        c = coarse[y0 + 1][:, x0]
        d = coarse[y0 + 1][:, x0 + 1]
        acc += (a * (1 - fx) * (1 - fy) + b * fx * (1 - fy) + c * (1 - fx) * fy + d * fx * fy) / octave ** 0.5
    acc = (acc - acc.min()) / (np.ptp(acc) or 1.0)
    img = acc * 230 + rng.normal(0, 4, (h, w))
    scale = min(h, w)
    for _ in range(max(1, h * w // 3000)):                # man-made structure: tilted rectangles
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        a, b = rng.uniform(0.01, 0.08, 2) * scale + 1
        t = rng.uniform(0, np.pi)
        rot = [[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]]
        corners = np.array([[-a, -b], [a, -b], [a, b], [-a, b]]) @ rot
        poly = np.round(corners + [cx, cy]).astype(np.int32)
        cv2.fillPoly(img, [poly], float(rng.uniform(0, 255)) + rng.normal(0, 8))
    for _ in range(4):                                    # flat bright and dark discs
        centre = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        cv2.circle(img, centre, int(rng.integers(2, max(3, scale // 5))), rng.choice([10.0, 250.0]), -1)
    img[: max(1, h // 8), : max(1, w // 8)] = 300                # saturated corner patch
    return np.clip(img, 0, 255).astype(np.uint8)


def checkerboard(h, w, seed):
    size = int(_rng(seed).integers(3, 9))
    yy, xx = np.mgrid[0:h, 0:w]
    return np.where(((yy // size) + (xx // size)) % 2, 230, 20).astype(np.uint8)


def edges(h, w, seed):
    """Step edges at a random orientation through the centre and a rotated square: every orientation."""
    rng = _rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    theta = rng.uniform(0, np.pi)
    img = np.where(np.cos(theta) * (xx - w / 2) + np.sin(theta) * (yy - h / 2) > 0, 200, 40)
    phi = rng.uniform(0, np.pi / 2)
    u = np.cos(phi) * (xx - w / 3) + np.sin(phi) * (yy - h / 3)
    v = -np.sin(phi) * (xx - w / 3) + np.cos(phi) * (yy - h / 3)
    img = np.where((abs(u) < min(h, w) / 6) & (abs(v) < min(h, w) / 6), 120, img)
    return img.astype(np.uint8)


def flat(h, w, seed):
    return np.full((h, w), int(_rng(seed).integers(1, 255)), dtype=np.uint8)


def black(h, w, seed):
    return np.zeros((h, w), dtype=np.uint8)


def white(h, w, seed):
    return np.full((h, w), 255, dtype=np.uint8)


KINDS = {f.__name__: f for f in (noise, texture, checkerboard, edges, flat, black, white)}


def make(kind, h, w, seed=0):
    """Grayscale image of the named kind."""
    return KINDS[kind](h, w, seed)


def make_rgb(kind, h, w, seed=0):
    """Colour image: three independently seeded planes of the named kind (flat kinds stay grey)."""
    return np.stack([make(kind, h, w, seed * 3 + c) for c in range(3)], axis=-1)


#: Saturated RGB colours for the discs of :func:`colour_discs`: the paper's red and cyan first.
DISC_COLOURS = ((220, 30, 40), (30, 200, 210), (40, 190, 50), (40, 60, 220), (230, 210, 40),
                (210, 40, 200), (240, 130, 20), (235, 25, 120))


def colour_discs(h, w, seed):
    """RGB scene of a target-tracking test: coloured discs (some cut by the image edges) on a
    dull textured background, with a sprinkling of saturated noise pixels."""
    rng = _rng(seed)
    grey = texture(h, w, seed).astype(float)
    tint = rng.uniform(0.8, 1.0, 3)                       # a weakly coloured, low-saturation scene
    img = grey[..., None] * tint * 0.8 + 20
    yy, xx = np.mgrid[0:h, 0:w]
    for k in range(len(DISC_COLOURS) + 2):
        colour = np.array(DISC_COLOURS[k % len(DISC_COLOURS)], float)
        r = rng.uniform(0.08, 0.25) * min(h, w) + 1
        cy, cx = rng.uniform(-r / 2, h + r / 2), rng.uniform(-r / 2, w + r / 2)
        shade = rng.uniform(0.7, 1.1)                     # lighting varies; the hue stays
        img[(yy - cy) ** 2 + (xx - cx) ** 2 < r * r] = colour * shade
    img += rng.normal(0, 3, img.shape)
    noise = rng.random((h, w)) < 0.01
    img[noise] = np.array(DISC_COLOURS)[rng.integers(0, len(DISC_COLOURS), int(noise.sum()))]
    return np.clip(img, 0, 255).astype(np.uint8)


def photo(name, scale=1.0):
    """Photograph ``name`` of :data:`PHOTOS`, gray uint8, enlarged ``scale`` times (bicubic)."""
    img = cv2.imread(str(Path(__file__).parent / "data" / "photos" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise FileNotFoundError(f"tb/data/photos/{name}.png is missing")
    return img if scale == 1.0 else cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
