"""Similarity-constrained homography (Eq. 4) by RANSAC, as in §IV.C, with least-squares refinement.

Convention: a :class:`Similarity` maps points of frame k to frame k+1,
``[x', y'] = s·R(θ)·[x, y] + [Tx, Ty]``, in pixel coordinates with the origin at the top-left pixel,
x to the right and y down; the same as ``cv2.estimateAffinePartial2D(src_k, dst_k1)``. The spec is
``docs/similarity.md``.

Internally a point is the complex number ``x + iy`` and a similarity is ``z' = a·z + b`` with
``a = s·e^{iθ}``, ``b = Tx + i·Ty``; two correspondences determine ``a`` and ``b`` exactly.
"""

from dataclasses import dataclass, field

import numpy as np

# Points closer than this (pixels) count as coincident: a hypothesis through them is undefined.
COINCIDENT_PX = 1e-9


@dataclass(frozen=True)
class Similarity:
    """Scale ``s``, rotation ``theta`` and translation ``(tx, ty)`` mapping frame k to frame k+1.

    ``theta`` is in radians; positive turns +x towards +y, which is clockwise on screen because y
    points down. ``tx``, ``ty`` are in pixels.
    """

    scale: float
    theta: float
    tx: float
    ty: float

    @classmethod
    def from_complex(cls, a, b):
        """The similarity ``z' = a·z + b``."""
        return cls(float(abs(a)), float(np.angle(a)), float(b.real), float(b.imag))

    @property
    def rotation_deg(self):
        """Rotation in degrees."""
        return float(np.degrees(self.theta))

    def matrix(self):
        """The 2×3 matrix ``[[s·cos, -s·sin, tx], [s·sin, s·cos, ty]]`` (cv2 layout)."""
        c, s = self.scale * np.cos(self.theta), self.scale * np.sin(self.theta)
        return np.array([[c, -s, self.tx], [s, c, self.ty]])

    def apply(self, points):
        """Map an ``(N, 2)`` array of points."""
        points = np.asarray(points, dtype=float)
        return points @ self.matrix()[:, :2].T + [self.tx, self.ty]


@dataclass(frozen=True)
class SimilarityResult:
    """Outcome of :func:`estimate_similarity`.

    Attributes
    ----------
    valid : bool
        Whether ``similarity`` is a real estimate. When False, ``similarity`` is None and ``reason``
        says why.
    reason : str
        ``"ok"`` or the cause of failure.
    similarity : Similarity or None
    inliers : numpy.ndarray
        Boolean mask over the correspondences (all False when invalid).
    matches : int
        Number of correspondences given.
    rms_px : float
        Root-mean-square transfer error of the inliers in pixels (NaN when invalid).
    iterations : int
        RANSAC hypotheses drawn.
    """

    valid: bool
    reason: str
    similarity: Similarity | None
    inliers: np.ndarray = field(repr=False)
    matches: int
    rms_px: float
    iterations: int

    @property
    def inlier_count(self):
        """Number of inliers."""
        return int(self.inliers.sum())


def _as_points(name, value):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (N, 2) array of numbers: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    z = np.empty(len(arr), complex)
    z.real, z.imag = arr[:, 0], arr[:, 1]  # no arithmetic: inf must not turn into nan warnings
    return z


def two_point_similarity(p0, p1, q0, q1):
    """Exact similarity taking ``p0 → q0`` and ``p1 → q1`` (complex scalars or arrays).

    Returns ``(a, b)`` with ``z' = a·z + b``; ``a`` is NaN where ``p0`` and ``p1`` coincide.
    """
    dp = np.asarray(p1 - p0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(np.abs(dp) > COINCIDENT_PX, (q1 - q0) / np.where(dp == 0, 1, dp), np.nan)
    return a, q0 - a * p0


def least_squares_similarity(src, dst):
    """Least-squares similarity of complex point arrays (closed form, centred coordinates).

    Returns ``(a, b)``; ``a`` is NaN when the source points all coincide.
    """
    ms, md = src.mean(), dst.mean()
    cs = src - ms
    den = np.sum(np.abs(cs) ** 2)
    if den <= COINCIDENT_PX**2:
        return complex(np.nan), complex(np.nan)
    a = np.sum(np.conj(cs) * (dst - md)) / den
    return a, md - a * ms


def _invalid(reason, n, iterations=0):
    return SimilarityResult(False, reason, None, np.zeros(n, bool), n, float("nan"), iterations)


def required_iterations(inlier_ratio, confidence):
    """Hypotheses needed so that one all-inlier pair is drawn with probability ``confidence``."""
    w2 = inlier_ratio**2
    if w2 >= 1.0:
        return 1
    if w2 <= 0.0:
        return np.inf
    return int(np.ceil(np.log1p(-confidence) / np.log1p(-w2)))


def estimate_similarity(
    src,
    dst,
    threshold=3.0,
    iterations=500,
    adaptive=True,
    confidence=0.995,
    refine=True,
    min_inliers=3,
    min_ratio=0.1,
    seed=0,
    batch=64,
):
    """Estimate the similarity mapping ``src`` (frame k) to ``dst`` (frame k+1) by RANSAC.

    Each hypothesis is the exact similarity of two random correspondences; every correspondence
    votes for it when its transfer error ``|H(src) - dst|`` is at most ``threshold``; the hypothesis
    with most votes wins (the paper's real-time variant). Beyond the paper the winner is refined by
    least squares on its inliers (inliers re-selected, twice), and with ``adaptive`` the number of
    hypotheses stops early once ``confidence`` of having drawn an all-inlier pair is reached.

    Parameters
    ----------
    src, dst : array_like, shape (N, 2)
        Matched points ``(x, y)`` in pixels; sub-pixel values are welcome.
    threshold : float
        Inlier distance in pixels (> 0).
    iterations : int
        Number of hypotheses (the paper's fixed count), the maximum when ``adaptive``.
    adaptive : bool
        Stop early from the inlier ratio of the best hypothesis so far.
    confidence : float
        Target probability in (0, 1) for the adaptive stop.
    refine : bool
        Least-squares refinement on the inliers.
    min_inliers : int
        Consensus needed for a valid result when more than two correspondences are given (the two
        sample points always agree with their own hypothesis).
    min_ratio : float
        Consensus needed as a fraction of the distinct correspondences: chance agreement of
        unrelated points with some hypothesis reaches a handful of votes, never a tenth of them.
    seed : int or numpy.random.Generator
        Seed of the hypothesis sampling; equal seeds give equal results.
    batch : int
        Hypotheses scored together (speed only; results depend on it only through early stopping);
        capped so that a batch scores at most about a million point transfers.

    Returns
    -------
    SimilarityResult
        Invalid, with its reason, for fewer than two correspondences, non-finite coordinates,
        coincident points (fewer than two distinct points on either side) or no consensus.
        Repeated correspondences are counted once: copies of one match do not make a consensus.

    Raises
    ------
    ValueError
        For arrays that are not ``(N, 2)`` numbers, different lengths, or bad parameters.
    """
    src_z, dst_z = _as_points("src", src), _as_points("dst", dst)
    n = len(src_z)
    if len(dst_z) != n:
        raise ValueError(f"src and dst differ in length ({n} vs {len(dst_z)})")
    if not threshold > 0:
        raise ValueError(f"threshold must be > 0, got {threshold}")
    if int(iterations) != iterations or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if int(batch) != batch or batch < 1:
        raise ValueError(f"batch must be a positive integer, got {batch}")
    if not 0 <= min_ratio <= 1:
        raise ValueError(f"min_ratio must be in [0, 1], got {min_ratio}")
    if isinstance(seed, (int, np.integer)) and seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    given = n
    if n < 2:
        return _invalid("fewer than two correspondences", n)
    if not (np.all(np.isfinite(src_z)) and np.all(np.isfinite(dst_z))):
        return _invalid("non-finite coordinates", n)
    if np.ptp(src_z.real) + np.ptp(src_z.imag) <= COINCIDENT_PX or (
        np.ptp(dst_z.real) + np.ptp(dst_z.imag) <= COINCIDENT_PX
    ):
        return _invalid("coincident points: fewer than two distinct points", n)

    # Vote over distinct correspondences; `back` maps them onto the rows as given.
    rows = np.ascontiguousarray(np.stack([src_z.real, src_z.imag, dst_z.real, dst_z.imag], axis=1))
    _, first, back = np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize * 4))).ravel(),
                               return_index=True, return_inverse=True)
    order = np.sort(first)
    rank = np.empty(len(first), int)
    rank[np.argsort(first)] = np.arange(len(first))
    back = rank[back.ravel()]
    src_z, dst_z = src_z[order], dst_z[order]
    n = len(src_z)
    if n < 2:
        return _invalid("fewer than two distinct correspondences", given)
    need = min(n, max(min_inliers, int(np.ceil(min_ratio * n))))
    batch = min(int(batch), max(1, (1 << 20) // n))

    rng = np.random.default_rng(seed)
    thr2 = float(threshold) ** 2
    best_votes, best_ab, drawn, budget = -1, None, 0, int(iterations)
    while drawn < budget:
        m = min(batch, budget - drawn)
        i = rng.integers(0, n, m)
        j = (i + rng.integers(1, n, m)) % n  # j != i
        drawn += m
        a, b = two_point_similarity(src_z[i], src_z[j], dst_z[i], dst_z[j])
        # Samples closer together than the threshold define no usable rotation or scale.
        ok = np.isfinite(a) & (np.abs(a) > COINCIDENT_PX) & (np.abs(src_z[j] - src_z[i]) > threshold)
        if not ok.any():
            continue
        a, b = a[ok], b[ok]
        err = a[:, None] * src_z[None, :] + b[:, None] - dst_z[None, :]
        votes = np.count_nonzero(err.real**2 + err.imag**2 <= thr2, axis=1)
        k = int(np.argmax(votes))
        if votes[k] > best_votes:
            best_votes, best_ab = int(votes[k]), (a[k], b[k])
            if adaptive:
                budget = int(min(iterations, max(drawn, required_iterations(best_votes / n, confidence))))
    if best_ab is None:
        return _invalid("degenerate samples: no two correspondences define a similarity", given, drawn)
    if best_votes < need:
        return _invalid(f"no consensus: best hypothesis has {best_votes} of {n} votes, {need} needed",
                        given, drawn)

    a, b = best_ab
    inliers = _inliers(a, b, src_z, dst_z, thr2)
    for _ in range(2 if refine else 0):
        a2, b2 = least_squares_similarity(src_z[inliers], dst_z[inliers])
        if not np.isfinite(a2) or abs(a2) <= COINCIDENT_PX:
            break
        new = _inliers(a2, b2, src_z, dst_z, thr2)
        if new.sum() < max(2, need):
            break
        a, b, inliers = a2, b2, new
    err = a * src_z[inliers] + b - dst_z[inliers]
    rms = float(np.sqrt(np.mean(np.abs(err) ** 2)))
    return SimilarityResult(True, "ok", Similarity.from_complex(a, b), inliers[back], given, rms, drawn)


def _inliers(a, b, src_z, dst_z, thr2):
    err = a * src_z + b - dst_z
    return err.real**2 + err.imag**2 <= thr2
