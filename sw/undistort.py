"""Radial distortion correction, Eqs. (6)–(11) of §V.B.

Pixel coordinates have their origin at the top-left pixel, x right and y down. Eq. (6) moves the
origin to the image centre ``(W/2, H/2)`` with y up; Eq. (7) maps the distorted radius ``r_d`` to
the undistorted radius ``r = α1·r_d² + α2·r_d + α3``; Eqs. (8)–(10) keep the direction of the point;
Eq. (11) moves the origin back. The spec is ``docs/undistort.md``.
"""

import json
from dataclasses import dataclass

import numpy as np

IDENTITY = (0.0, 1.0, 0.0)


@dataclass(frozen=True)
class RadialModel:
    """The correction polynomial of Eq. (7) for images of ``width`` × ``height`` pixels.

    Attributes
    ----------
    alpha : tuple of float
        ``(α1, α2, α3)``; α1 in 1/pixel, α2 dimensionless, α3 in pixels. ``(0, 1, 0)`` is the identity.
    width, height : int
        Image size W, H in pixels; the distortion centre is ``(W/2, H/2)``.
    """

    alpha: tuple = IDENTITY
    width: int = 640
    height: int = 480

    def __post_init__(self):
        alpha = tuple(float(a) for a in self.alpha)
        if len(alpha) != 3 or not all(np.isfinite(alpha)):
            raise ValueError(f"alpha must be three finite numbers, got {self.alpha}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        object.__setattr__(self, "alpha", alpha)

    def undistort(self, points):
        """Undistorted ``(N, 2)`` points of distorted points, Eqs. (6)–(11).

        A point on the vertical axis (``x_d = 0``, where Eq. (8) divides by zero) gets θ = ±90°, so
        it stays on the axis: ``x_u = 0``, ``y_u = r·sign(y_d)``. The centre itself (``r_d = 0``)
        has no direction and is returned unchanged.
        """
        xd, yd = self._centred(points)
        rd = np.hypot(xd, yd)
        a1, a2, a3 = self.alpha
        r = a1 * rd**2 + a2 * rd + a3  # Eq. (7)
        on_axis = xd == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            theta = np.where(on_axis, np.copysign(np.pi / 2, yd), np.arctan(yd / np.where(on_axis, 1, xd)))
        sign = np.where(xd >= 0, 1.0, -1.0)  # Eqs. (9), (10): arctan only covers |θ| < 90°
        xu = np.where(on_axis, 0.0, sign * r * np.cos(theta))
        yu = sign * r * np.sin(theta)
        centre = rd == 0
        xu, yu = np.where(centre, 0.0, xu), np.where(centre, 0.0, yu)
        return self._uncentred(xu, yu)

    def distort(self, points):
        """Inverse of :meth:`undistort`: distorted points whose correction gives ``points``.

        Solves Eq. (7) for ``r_d`` (the root nearest to the identity). Used to synthesise distorted
        data; NaN where no non-negative root exists.
        """
        xu, yu = self._centred(points)
        r = np.hypot(xu, yu)
        a1, a2, a3 = self.alpha
        disc = a2**2 + 4 * a1 * (r - a3)
        # Stable form of the quadratic's root that tends to (r - α3)/α2 as α1 → 0.
        with np.errstate(invalid="ignore", divide="ignore"):
            rd = 2 * (r - a3) / (a2 + np.copysign(np.sqrt(disc), a2))
        rd = np.where(rd >= 0, rd, np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(r > 0, rd / r, 1.0)
        return self._uncentred(xu * f, yu * f)

    def _centred(self, points):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (N, 2), got {pts.shape}")
        return pts[:, 0] - self.width / 2, self.height / 2 - pts[:, 1]  # Eq. (6)

    def _uncentred(self, xu, yu):
        return np.stack([self.width / 2 + xu, self.height / 2 - yu], axis=1)  # Eq. (11)

    def to_dict(self):
        """JSON-ready dict (``alpha``, ``image_size``)."""
        return {"alpha": list(self.alpha), "image_size": [self.width, self.height]}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; extra keys (e.g. residuals) are ignored."""
        try:
            w, h = data["image_size"]
            return cls(tuple(data["alpha"]), int(w), int(h))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"not a calibration: {exc}") from None

    @classmethod
    def load(cls, path):
        """Read a calibration JSON file as written by ``heliovision calibrate``."""
        with open(path) as f:
            return cls.from_dict(json.load(f))
