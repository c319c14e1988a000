"""Drift: the camera's motion over the ground from the correlator's pairs (§IV.C). Spec: ``docs/processor.md``.

Per frame pair, the matches are *gated* before RANSAC sees them, because a match that is on the
edge of its search area, ambiguous or not refinable is often wrong in a way that agrees with other
wrong matches (edge matches of a turn all sit on the same edge) and biases the estimate — feeding
them all gave 2.8 % rotation error where the gated pairs give 0.04 % (issue 13):

- ``edge``: the minimum lies on the border of the 57 × 25 template positions of the search area (as
  the pair's search offset placed it), so the true minimum may lie outside it;
- ``ambiguous``: ``ssd`` is not below ``max_ratio`` times ``second``, the best SSD outside the 3 × 3
  neighbourhood (repeated texture);
- ``unrefinable``: the quadratic fit of :func:`heliovision.sw.subpixel.refine` has no minimum.

The pairs left go to :func:`heliovision.sw.similarity.estimate_similarity` with their sub-pixel
positions in frame k+1. A consensus is then *verified* against every pair (:func:`support`): the
features whose position the similarity predicts inside their search area must mostly have been
found there, or the consensus is a chance agreement of wrong matches (a motion beyond the search
area leaves every interior match wrong, and a few of them agree). :class:`Accumulator` composes the
per-pair similarities into the camera's motion since frame 0 and sums the path lengths that the
paper's Fig. 5 reports. :func:`guide_offset` turns a pair's similarity into the correlator's search
offset for the next pair (guided search).
"""

import dataclasses

import numpy as np

from heliovision.hdl.model import matcher
from heliovision.sw.similarity import Similarity, estimate_similarity
from heliovision.sw.subpixel import refine

#: Gate codes, in the order they are tested (a pair gets the first that applies).
OK, EDGE, AMBIGUOUS, UNREFINABLE = 0, 1, 2, 3
GATE_NAMES = ("ok", "edge", "ambiguous", "unrefinable")


@dataclasses.dataclass(frozen=True)
class Settings:
    """Parameters of the drift estimate.

    Attributes
    ----------
    max_ratio : float
        A match is ambiguous unless ``ssd < max_ratio · second``.
    min_features : int
        Fewer features in frame k-1 than this: the pair is invalid, "too few features".
    min_matches : int
        Fewer gated matches than this: the pair is invalid, "too few matches".
    threshold : float
        RANSAC inlier distance in pixels (sub-pixel positions are good to about 0.1 px, so 1 px
        separates wrong matches sharply).
    min_support : float
        A consensus is invalid, "unsupported", when fewer than this share of the pairs whose
        predicted position lies inside their search area were found there (:func:`support`).
    iterations : int
        RANSAC's maximum hypotheses.
    seed : int
        RANSAC's seed (equal seeds give equal results).
    """

    max_ratio: float = 0.8
    min_features: int = 8
    min_matches: int = 6
    threshold: float = 1.0
    min_support: float = 0.4
    iterations: int = 500
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class Gated:
    """Pairs after gating: positions and a gate code per pair (:data:`GATE_NAMES`)."""

    x: np.ndarray
    y: np.ndarray
    x2: np.ndarray          # sub-pixel where refined, else the integer match
    y2: np.ndarray
    gate: np.ndarray

    @property
    def used(self):
        """Mask of the pairs that pass every gate."""
        return self.gate == OK

    def counts(self):
        """``{gate name: count}`` over every gate."""
        return {name: int(np.count_nonzero(self.gate == code)) for code, name in enumerate(GATE_NAMES)}


def gate(pairs, width, height, max_ratio=0.8, offset=(0, 0)):
    """Gate correlator pairs (:data:`heliovision.hdl.model.matcher.PAIR_DTYPE`) of a frame ``width × height``
    matched with the search ``offset`` (dx, dy) or (dx, dy, p, q).

    Returns
    -------
    Gated
    """
    pairs = np.asarray(pairs, matcher.PAIR_DTYPE)
    x, y = pairs["x"].astype(np.int64), pairs["y"].astype(np.int64)
    sx, sy = matcher.search_origin(x, y, width, height, offset)
    u = pairs["x2"].astype(np.int64) - matcher.T_OFF - sx
    v = pairs["y2"].astype(np.int64) - matcher.T_OFF - sy
    edge = (u <= 0) | (u >= matcher.NU - 1) | (v <= 0) | (v >= matcher.NV - 1)
    x2, y2, refined = refine(pairs, max_ratio)
    ambiguous = ~(pairs["ssd"] < max_ratio * pairs["second"].astype(np.float64))
    code = np.where(edge, EDGE, np.where(ambiguous, AMBIGUOUS, np.where(refined, OK, UNREFINABLE)))
    return Gated(x.astype(float), y.astype(float), x2, y2, code.astype(np.uint8))


def support(similarity, pairs, width, height, offset=(0, 0)):
    """How well a similarity explains the correlator's pairs: ``(found, expected)``.

    ``expected`` counts the pairs whose feature the similarity moves, rounded to the nearest pixel,
    strictly inside the template positions of its search area, where the correlator would have found
    it were the motion true (on the area's edge the minimum may lie beyond); ``found`` those of them
    whose match lies within one pixel of that position in x and in y. A true motion gives ``found``
    close to ``expected`` (0.85 to 1.0 measured on soft photographs); a chance consensus of wrong
    matches predicts many features inside their areas that were matched elsewhere
    (0.07 to 0.17 measured, ``docs/processor.md``).
    """
    pairs = np.asarray(pairs, matcher.PAIR_DTYPE)
    x, y = pairs["x"].astype(np.int64), pairs["y"].astype(np.int64)
    pred = np.floor(similarity.apply(np.stack([x, y], -1).astype(float)) + 0.5).astype(np.int64)
    sx, sy = matcher.search_origin(x, y, width, height, offset)
    u, v = pred[:, 0] - matcher.T_OFF - sx, pred[:, 1] - matcher.T_OFF - sy
    expected = (u >= 1) & (u <= matcher.NU - 2) & (v >= 1) & (v <= matcher.NV - 2)
    x2, y2 = pairs["x2"].astype(np.int64), pairs["y2"].astype(np.int64)
    near = (np.abs(x2 - pred[:, 0]) <= 1) & (np.abs(y2 - pred[:, 1]) <= 1)
    return int(np.count_nonzero(expected & near)), int(np.count_nonzero(expected))


@dataclasses.dataclass(frozen=True)
class PairResult:
    """The drift estimate of one frame pair ``k-1 → k``.

    Attributes
    ----------
    k : int
        Index of the later frame.
    valid : bool
        Whether ``similarity`` is an estimate.
    reason : str
        ``"ok"``, or why not: ``"too few features: ..."``, ``"too few matches: ..."`` (with the gate
        counts), RANSAC's reason, or ``"unsupported: ..."`` (:func:`support`).
    similarity : Similarity or None
        Frame k-1 to frame k (:mod:`heliovision.sw.similarity` convention).
    features : int
        Features detected in frame k-1 (the correlator's templates).
    matches : int
        Pairs the correlator reported.
    gates : dict
        Pairs per gate (``ok``, ``edge``, ``ambiguous``, ``unrefinable``).
    inliers : int
        RANSAC inliers among the ``ok`` pairs.
    rms_px : float or None
        RMS transfer error of the inliers.
    support : tuple or None
        ``(found, expected)`` of RANSAC's consensus (:func:`support`), None without one.
    search_offset : tuple
        The correlator's search offset (dx, dy, p, q) the pair was matched with.
    """

    k: int
    valid: bool
    reason: str
    similarity: Similarity | None
    features: int
    matches: int
    gates: dict
    inliers: int
    rms_px: float | None
    support: tuple | None = None
    search_offset: tuple = (0, 0, 0, 0)

    def to_dict(self, width, height):
        """JSON-ready fields (``docs/cli.md``, ``heliovision drift``)."""
        s = self.similarity
        shift = centre_shift(s, width, height) if s is not None else (None, None)
        return {
            "k": self.k, "valid": self.valid, "reason": self.reason,
            "scale": None if s is None else s.scale,
            "rotation_deg": None if s is None else s.rotation_deg,
            "tx": None if s is None else s.tx, "ty": None if s is None else s.ty,
            "dx": shift[0], "dy": shift[1],
            "features": self.features, "matches": self.matches, "used": self.gates["ok"],
            "gates": dict(self.gates), "inliers": self.inliers, "rms_px": self.rms_px,
            "support": None if self.support is None else list(self.support),
            "search_offset": [int(v) for v in self.search_offset],
        }


def centre_shift(similarity, width, height):
    """How far a similarity moves the frame's centre pixel ``((W-1)/2, (H-1)/2)``: ``(dx, dy)``.

    ``tx, ty`` are about the top-left pixel, so a pure turn has a large translation there; the centre's
    motion is what a camera translation shows as.
    """
    c = np.array([[(width - 1) / 2, (height - 1) / 2]])
    d = similarity.apply(c)[0] - c[0]
    return float(d[0]), float(d[1])


def guide_offset(similarity, width, height):
    """The search offset ``(dx, dy, p, q)`` for the next pair from this pair's similarity: each
    feature's search area centred where the similarity moves the feature (``docs/matcher.md``).

    ``(dx, dy)`` is the motion of the point the correlator turns about, ``(width // 2, height // 2)``,
    to the nearest pixel (halves up); ``p = s·cos θ − 1`` and ``q = s·sin θ`` in units of 2⁻¹⁵, to
    the nearest unit; each clamped to what the SEARCH_OFFSET and SEARCH_LINEAR registers hold. A
    feature at (u, v) from that point then moves by (dx + p·u − q·v, dy + q·u + p·v): the similarity's
    motion of it, to within a pixel.
    """
    c = np.array([width >> 1, height >> 1], float)
    dx, dy = similarity.apply(c[None])[0] - c
    a = similarity.matrix()
    p, q = (a[0, 0] - 1) * (1 << matcher.LINEAR_FRAC), a[1, 0] * (1 << matcher.LINEAR_FRAC)
    return matcher.clamp_offset(*(np.floor(v + 0.5) for v in (dx, dy, p, q)))


def estimate_pair(k, pairs, features, width, height, settings=None, offset=(0, 0)):
    """Gate the pairs of ``k-1 → k`` and estimate their similarity: a :class:`PairResult`.

    Parameters
    ----------
    pairs : numpy.ndarray
        Correlator pairs, :data:`heliovision.hdl.model.matcher.PAIR_DTYPE`.
    features : int
        Features detected in frame k-1.
    offset : tuple
        The search offset (dx, dy) or (dx, dy, p, q) the correlator matched the pair with (for the
        edge gate and the support check).
    """
    settings = settings or Settings()
    g = gate(pairs, width, height, settings.max_ratio, offset)
    counts = g.counts()
    base = dict(k=k, features=int(features), matches=len(pairs), gates=counts,
                search_offset=matcher.check_offset(offset))
    if features < settings.min_features:
        return PairResult(valid=False, reason=f"too few features: {features} in frame {k - 1}, "
                          f"{settings.min_features} needed", similarity=None, inliers=0, rms_px=None, **base)
    if counts["ok"] < settings.min_matches:
        return PairResult(valid=False, reason=f"too few matches: {counts['ok']} usable of {len(pairs)} "
                          f"(edge {counts['edge']}, ambiguous {counts['ambiguous']}, unrefinable "
                          f"{counts['unrefinable']}), {settings.min_matches} needed",
                          similarity=None, inliers=0, rms_px=None, **base)
    used = g.used
    src = np.stack([g.x[used], g.y[used]], -1)
    dst = np.stack([g.x2[used], g.y2[used]], -1)
    res = estimate_similarity(src, dst, threshold=settings.threshold, iterations=settings.iterations,
                              seed=settings.seed)
    if not res.valid:
        return PairResult(valid=False, reason=res.reason, similarity=None, inliers=res.inlier_count,
                          rms_px=None, **base)
    found, expected = support(res.similarity, pairs, width, height, offset)
    if found < settings.min_support * expected:
        return PairResult(valid=False, reason=f"unsupported: {found} of the {expected} features predicted "
                          f"inside their search area were found there, {settings.min_support:.0%} needed "
                          f"(RANSAC's consensus: {res.inlier_count} of {counts['ok']})", similarity=None,
                          inliers=res.inlier_count, rms_px=None, support=(found, expected), **base)
    return PairResult(valid=True, reason=res.reason, similarity=res.similarity, inliers=res.inlier_count,
                      rms_px=res.rms_px, support=(found, expected), **base)


class Accumulator:
    """The camera's motion since frame 0, from the per-pair estimates.

    ``pose`` is the similarity from frame 0 to the current frame, the composition of every valid pair
    (an invalid pair adds nothing: that motion is lost, and shows as error). The *path* sums are what
    Fig. 5 accumulates: rotation ``Σθ`` (signed, so turns over 360° count), scale change ``Σ|s − 1|``,
    and the centre's translation ``Σdx``, ``Σdy`` (signed) and ``Σ|d|``.

    Parameters
    ----------
    width, height : int
        Frame size (for the centre's translation).
    """

    def __init__(self, width, height):
        self.width, self.height = width, height
        self.pose = Similarity(1.0, 0.0, 0.0, 0.0)
        self.rotation_deg = 0.0
        self.scale_path = 0.0
        self.log_scale = 0.0
        self.dx = self.dy = self.distance = 0.0
        self.valid_pairs = self.invalid_pairs = 0

    def add(self, similarity):
        """Add one pair's similarity (None for an invalid pair)."""
        if similarity is None:
            self.invalid_pairs += 1
            return
        self.valid_pairs += 1
        a = similarity.scale * np.exp(1j * similarity.theta)
        pa = self.pose.scale * np.exp(1j * self.pose.theta)
        self.pose = Similarity.from_complex(a * pa, a * complex(self.pose.tx, self.pose.ty)
                                            + complex(similarity.tx, similarity.ty))
        self.rotation_deg += similarity.rotation_deg
        self.scale_path += abs(similarity.scale - 1.0)
        self.log_scale += float(np.log(similarity.scale))
        dx, dy = centre_shift(similarity, self.width, self.height)
        self.dx += dx
        self.dy += dy
        self.distance += float(np.hypot(dx, dy))

    def to_dict(self):
        """JSON-ready fields: the path sums and the composed pose."""
        return {"rotation_deg": self.rotation_deg, "scale_path": self.scale_path,
                "scale": float(np.exp(self.log_scale)), "dx": self.dx, "dy": self.dy,
                "distance": self.distance, "valid_pairs": self.valid_pairs, "invalid_pairs": self.invalid_pairs,
                "pose": {"scale": self.pose.scale, "rotation_deg": self.pose.rotation_deg,
                         "tx": self.pose.tx, "ty": self.pose.ty}}
