"""Similarity-constrained homography (Eq. 4) by RANSAC, as in §IV.C, with least-squares refinement.

Convention: a :class:`Similarity` maps points of frame k to frame k+1,
``[x', y'] = s·R(θ)·[x, y] + [Tx, Ty]``, in pixel coordinates with the origin at the top-left pixel,
x to the right and y down; the same as ``cv2.estimateAffinePartial2D(src_k, dst_k1)``. The spec is
``docs/similarity.md``.

Internally a point is the complex number ``x + iy`` and a similarity is ``z' = a·z + b`` with
``a = s·e^{iθ}``, ``b = Tx + i·Ty``; two correspondences determine ``a`` and ``b`` exactly.
"""

import cmath
import math
from dataclasses import dataclass, field

import numpy as np

# Points closer than this (pixels) count as coincident: a hypothesis through them is undefined.
COINCIDENT_PX = 1e-9
#: Hypotheses in the first batch; later batches hold as many as were drawn before, up to ``batch``.
FIRST_BATCH = 8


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
        return cls(float(abs(a)), cmath.phase(a), float(b.real), float(b.imag))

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
    return arr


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
    src, dst = np.asarray(src, complex), np.asarray(dst, complex)
    if len(src) == 0:
        return complex(np.nan), complex(np.nan)
    ms, md = src.mean(), dst.mean()
    cx, cy = src.real - ms.real, src.imag - ms.imag
    dx, dy = dst.real - md.real, dst.imag - md.imag
    den = cx @ cx + cy @ cy
    if den <= COINCIDENT_PX**2:
        return complex(np.nan), complex(np.nan)
    a = complex(cx @ dx + cy @ dy, cx @ dy - cy @ dx) / den      # Σ conj(p − p̄)(q − q̄) / Σ |p − p̄|²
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
    return int(math.ceil(math.log1p(-confidence) / math.log1p(-w2)))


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
        The most hypotheses scored together: the first batch holds ``FIRST_BATCH``, each later one as
        many as were drawn before, up to ``batch`` (capped so that a batch scores at most about a
        million point transfers). Batch sizes change which hypotheses a seed draws, not the rule.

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
    src, dst = _as_points("src", src), _as_points("dst", dst)
    n = len(src)
    if len(dst) != n:
        raise ValueError(f"src and dst differ in length ({n} vs {len(dst)})")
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
    cols = np.empty((4, n))                      # x, y, x', y' in rows: reductions run along N
    cols[:2], cols[2:] = src.T, dst.T
    high, low = cols.max(axis=1).tolist(), cols.min(axis=1).tolist()
    if not all(map(math.isfinite, high + low)):  # a NaN or an infinity reaches the maximum or minimum
        return _invalid("non-finite coordinates", n)
    if (high[0] - low[0]) + (high[1] - low[1]) <= COINCIDENT_PX or \
            (high[2] - low[2]) + (high[3] - low[3]) <= COINCIDENT_PX:
        return _invalid("coincident points: fewer than two distinct points", n)

    # Vote over distinct correspondences; `back` maps them onto the rows as given (None: the same).
    cols, back = _distinct(cols)
    n = cols.shape[1]
    if n < 2:
        return _invalid("fewer than two distinct correspondences", given)
    need = min(n, max(min_inliers, math.ceil(min_ratio * n)))
    batch = min(int(batch), max(1, (1 << 20) // n))

    rng = np.random.default_rng(seed)
    thr2 = float(threshold) ** 2
    # Everything is computed on centred points (a is the same, b moves by a·p̄ − q̄): squared errors
    # are then sums of terms of the size of the spread squared, which cancel on small numbers.
    centre = cols.mean(axis=1)
    cen = cols - centre[:, None]
    zc, wc = complex(centre[0], centre[1]), complex(centre[2], centre[3])
    terms = _error_terms(cen)
    best_votes, best_ab, drawn, budget = -1, None, 0, int(iterations)
    while drawn < budget:
        # Batches grow from FIRST_BATCH: an easy pair stops after a few hypotheses, a hard one
        # soon scores `batch` at a time.
        m = min(batch, max(FIRST_BATCH, drawn), budget - drawn)
        i = rng.integers(0, n, m)
        j = (i + rng.integers(1, n, m)) % n  # j != i
        drawn += m
        hyps = _hypotheses(cen[:, np.concatenate([i, j])].tolist(), m, threshold)
        if not hyps:
            continue
        near = _products(_error_coefficients(hyps), terms) <= thr2
        votes = np.count_nonzero(near, axis=1)
        k = int(np.argmax(votes))
        if votes[k] > best_votes:
            best_votes, best_ab, best_near = int(votes[k]), hyps[k], near[k]
            if adaptive:
                budget = int(min(iterations, max(drawn, required_iterations(best_votes / n, confidence))))
    if best_ab is None:
        return _invalid("degenerate samples: no two correspondences define a similarity", given, drawn)
    if best_votes < need:
        return _invalid(f"no consensus: best hypothesis has {best_votes} of {n} votes, {need} needed",
                        given, drawn)

    a, b = best_ab                               # centred: w − q̄ = a·(z − p̄) + b
    inliers = best_near
    for _ in range(2 if refine else 0):
        a2, b2 = _least_squares(terms, inliers)
        if not math.isfinite(abs(a2)) or abs(a2) <= COINCIDENT_PX:
            break
        new = _squared_errors(a2, b2, terms) <= thr2
        if np.count_nonzero(new) < max(2, need):
            break
        same = np.array_equal(new, inliers)
        a, b, inliers = a2, b2, new
        if same:
            break                                # the same inliers give the same least squares again
    rms = _rms(a, b, terms, inliers)
    return SimilarityResult(True, "ok", Similarity.from_complex(a, b - a * zc + wc),
                            inliers if back is None else inliers[back], given, rms, drawn)


def _hypotheses(samples, m, threshold):
    """The two-point similarities ``(a, b)`` (complex) of ``m`` sample pairs; ``samples`` holds the
    rows x, y, x', y' of the first points then of the second points (lists of 2m numbers). Pairs
    whose source points are closer than the threshold, or whose ``|a|`` is at most COINCIDENT_PX,
    give none. Plain Python: a batch is a few dozen pairs, where numpy costs more per call than the
    arithmetic."""
    x, y, u, v = samples
    out = []
    for k in range(m):
        p0, p1 = complex(x[k], y[k]), complex(x[m + k], y[m + k])
        q0, q1 = complex(u[k], v[k]), complex(u[m + k], v[m + k])
        dp = p1 - p0
        if abs(dp) <= threshold:
            continue                     # no usable rotation or scale from points this close
        a = (q1 - q0) / dp
        if math.isfinite(abs(a)) and abs(a) > COINCIDENT_PX:
            out.append((a, q0 - a * p0))
    return out


def _error_terms(cols):
    """``(9, N)`` per correspondence ``z → w`` (``cols``: x, y, x', y'): |z|², |w|², x, y, x', y',
    Re(z·conj(w)), Im(z·conj(w)) and 1, the terms of which every hypothesis's squared transfer error
    is a linear combination (:func:`_error_coefficients`), and its error itself (:func:`_rms`)."""
    out = np.empty((9, cols.shape[1]))
    sq = cols * cols
    np.add(sq[0], sq[1], out=out[0])
    np.add(sq[2], sq[3], out=out[1])
    out[2:6] = cols
    p = cols[:2, None] * cols[None, 2:]          # [[x u, x v], [y u, y v]]
    np.add(p[0, 0], p[1, 1], out=out[6])
    np.subtract(p[1, 0], p[0, 1], out=out[7])
    out[8] = 1.0
    return out


def _coefficients(a, b):
    """The row of :func:`_error_coefficients` for one hypothesis."""
    c = a * b.conjugate()
    return [a.real * a.real + a.imag * a.imag, 1.0, 2 * c.real, -2 * c.imag, -2 * b.real, -2 * b.imag,
            -2 * a.real, 2 * a.imag, b.real * b.real + b.imag * b.imag]


def _error_coefficients(hyps):
    """``(M, 9)`` coefficients of hypotheses ``z' = a·z + b``: with :func:`_error_terms`,
    ``|a·z + b − w|² = |a|²|z|² + |w|² + 2 Re(a·conj(b)·z) − 2 Re(b·conj(w)) − 2 Re(a·z·conj(w)) + |b|²``.
    """
    return np.array([_coefficients(a, b) for a, b in hyps])


#: Multiply-adds per matrix product below which OpenBLAS stays on the calling thread (65,536 times
#: its GEMM_MULTITHREAD_THRESHOLD, 4). Above, it wakes its other threads, which on a machine shared
#: with other jobs wait for a core: a 64-hypothesis batch took 30 ms instead of 1.
_SERIAL_MACS = 1 << 18


def _products(coeff, terms):
    """``coeff @ terms`` in blocks of rows small enough to stay on this thread (:data:`_SERIAL_MACS`)."""
    rows = max(1, _SERIAL_MACS // terms.size)
    if len(coeff) <= rows:
        return coeff @ terms
    return np.concatenate([coeff[i:i + rows] @ terms for i in range(0, len(coeff), rows)])


def _squared_errors(a, b, terms):
    """``|a·z + b − w|²`` of one hypothesis over every correspondence (:func:`_error_terms`)."""
    return np.array(_coefficients(a, b)) @ terms


def _rms(a, b, terms, mask):
    """RMS transfer error over ``mask``, from the error vectors themselves (the expansion of
    :func:`_squared_errors` rounds to about 1e-10 px², which would show in a tiny RMS)."""
    rows = np.array([[0, 0, a.real, -a.imag, -1, 0, 0, 0, b.real], [0, 0, a.imag, a.real, 0, -1, 0, 0, b.imag]])
    e = rows @ terms
    e *= e
    return math.sqrt(float((e @ mask).sum()) / np.count_nonzero(mask))


def _least_squares(terms, mask):
    """:func:`least_squares_similarity` of the correspondences in ``mask``, from sums of
    :func:`_error_terms`: ``a = Σ conj(p − p̄)(q − q̄) / Σ |p − p̄|²``."""
    count = float(np.count_nonzero(mask))
    if count == 0:
        return complex(np.nan), complex(np.nan)
    zz, _, sx, sy, su, sv, re, im, _ = (terms @ mask).tolist()
    sz, sw = complex(sx, sy), complex(su, sv)
    den = zz - (sx * sx + sy * sy) / count
    if den <= COINCIDENT_PX**2:
        return complex(np.nan), complex(np.nan)
    a = (complex(re, -im) - sz.conjugate() * sw / count) / den
    return a, (sw - a * sz) / count


def _distinct(cols):
    """The distinct correspondences of ``cols`` (``(4, N)``: x, y, x', y') in order of first
    appearance, and per row as given the index of its distinct one: ``(cols, back)``, ``back`` None
    when every row is distinct. Rows are equal when their bytes are."""
    # Equal rows have equal source points, so equal x and equal keys: when no two of them are equal
    # (the usual case) every row is distinct and no sort of whole rows is needed.
    for key in (cols[0], cols[0] * 1.6180339887498949 + cols[1]):
        key = np.sort(key)
        if not (key[1:] == key[:-1]).any():
            return cols, None
    rows = np.ascontiguousarray(cols.T)
    _, first, back = np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize * 4))).ravel(),
                               return_index=True, return_inverse=True)
    order = np.sort(first)
    rank = np.empty(len(first), int)
    rank[np.argsort(first)] = np.arange(len(first))
    return cols[:, order], rank[back.ravel()]
