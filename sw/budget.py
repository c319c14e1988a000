"""The feature budget: the Harris threshold of the next frame, chosen from what the sensor reported
about the last frame: its candidate histogram (``docs/harris.md``, "Strength histogram") when there is
one, else its feature count.

Spec: ``docs/processor.md`` (feature budget). With the histogram, the count at every bin floor is
known exactly, so the threshold that gives the target is interpolated between two known points.
Without it, the number of corners above a response falls roughly as a power of it, so the
threshold's response is scaled by a power of the count's ratio to the target, then coded.
"""

import dataclasses
import math

import numpy as np

from heliovision.hdl.model.harris import (
    CODE_MAX,
    DEFAULT_THRESHOLD,
    HIST_BINS,
    hist_floor,
    response_floor,
    strength_code,
)

#: Correlator capacity of the paper's sensor: features matched in a frame time at 30 fps, 640×480.
PAPER_FEATURES = 2636
#: Largest code the datapath produces (a threshold above it admits nothing).
MAX_CODE = CODE_MAX
#: The smallest code of each histogram bin, and one past the largest code: the thresholds whose
#: counts a histogram gives exactly.
FLOORS = [hist_floor(b) for b in range(HIST_BINS)] + [CODE_MAX + 1]


@dataclasses.dataclass
class FeatureBudget:
    """Steer the threshold so that each frame yields about ``target`` features.

    Parameters
    ----------
    target : int
        Features wanted per frame (default: the paper's correlator capacity).
    threshold : int
        The threshold of the first frame.
    gain : float
        Octaves of response per octave of count error (the count rule): below 1 damps the step, so
        that a scene whose count falls steeply with the response does not make it overshoot.
    histogram : bool
        Use the sensor's candidate histogram when a frame has one (``processor.process``); False:
        the count rule always (for comparison).
    """

    target: int = PAPER_FEATURES
    threshold: int = DEFAULT_THRESHOLD
    gain: float = 0.8
    histogram: bool = True

    def __post_init__(self):
        if self.target < 1:
            raise ValueError("the feature budget must be at least 1")

    def update(self, count, histogram=None):
        """The threshold for the next frame, after a frame with ``count`` features at :attr:`threshold`
        and, when the sensor reports it, the frame's candidate ``histogram`` (``HIST_BINS`` counts:
        :func:`threshold_for`); without it, the count rule."""
        ratio = math.log2(max(count, 0.5) / self.target)
        if abs(ratio) <= 0.1:                   # within 7 %: stay, so the threshold does not dither
            return self.threshold
        if histogram is not None:
            self.threshold = threshold_for(histogram, self.target, (self.threshold, count))
        else:
            self.threshold = self._scaled(ratio)
        return self.threshold

    def _scaled(self, ratio):
        """The count rule: the threshold's response scaled by ``2^(gain · ratio)``, coded."""
        # In responses, not codes: the code is linear below 512 and logarithmic above.
        response = float(response_floor(max(self.threshold, 1))) * 2.0 ** (self.gain * ratio)
        code = int(min(MAX_CODE, max(1, strength_code(min(round(response), 1 << 31)))))
        # Low codes are single responses: a small step rounds back to the same code, and the
        # threshold would stay too low (or too high) for good. Far off the target (more than
        # √2 ×), move one code at least; nearer, a code's step may be too coarse: stay.
        if code == self.threshold and abs(ratio) > 0.5:
            code = min(MAX_CODE, code + 1) if ratio > 0 else max(1, code - 1)
        return code


def threshold_for(histogram, target, known=None):
    """The threshold code at which a frame with candidate ``histogram`` has about ``target``
    features (``docs/processor.md``, feature budget).

    The features at threshold ``FLOORS[b]`` are the candidates of bins ``b`` up, exactly; ``known``
    ``(threshold, count)``, the frame's own threshold and feature count, is one more exact point
    where it is consistent with them. Between the two points whose counts bracket the target the
    count is taken to fall geometrically with the code (log count linear in the code: a power law
    of R inside an octave bin; linearly to 0 in the last segment), and the code rounded to the
    nearest. Fewer candidates than the target in all: threshold 1, which admits every one.
    """
    hist = np.asarray(histogram, np.int64)
    if hist.shape != (HIST_BINS,):
        raise ValueError(f"a histogram has {HIST_BINS} bins, not {hist.shape}")
    above = np.concatenate([np.cumsum(hist[::-1])[::-1], [0]]).tolist()
    points = list(zip(FLOORS, above))
    if known is not None:
        t, n = int(known[0]), int(known[1])
        j = next(b for b in range(HIST_BINS) if FLOORS[b + 1] > max(t, 1))
        if FLOORS[j] < t and above[j + 1] <= n <= above[j]:
            points.insert(j + 1, (t, n))
    if points[0][1] <= target:
        return 1
    j = max(k for k, (_, n) in enumerate(points) if n >= target)
    (lo, n_lo), (hi, n_hi) = points[j], points[j + 1]
    f = math.log(n_lo / target) / math.log(n_lo / n_hi) if n_hi > 0 else (n_lo - target) / n_lo
    return int(min(MAX_CODE, max(1, round(lo + f * (hi - lo)))))
