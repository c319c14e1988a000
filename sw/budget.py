"""The feature budget: the Harris threshold of the next frame, chosen from the last frame's feature count.

Spec: ``docs/processor.md`` (feature budget). The number of corners above a response falls roughly as a
power of it, so the threshold's response is scaled by a power of the count's ratio to the target,
then coded (``docs/harris.md``).
"""

import dataclasses
import math

from heliovision.hdl.model.harris import DEFAULT_THRESHOLD, response_floor, strength_code

#: Correlator capacity of the paper's sensor: features matched in a frame time at 30 fps, 640×480.
PAPER_FEATURES = 2636
#: Largest code the datapath produces (a threshold above it admits nothing).
MAX_CODE = 6143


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
        Octaves of response per octave of count error: below 1 damps the step, so that a scene
        whose count falls steeply with the response does not make it overshoot.
    """

    target: int = PAPER_FEATURES
    threshold: int = DEFAULT_THRESHOLD
    gain: float = 0.8

    def __post_init__(self):
        if self.target < 1:
            raise ValueError("the feature budget must be at least 1")

    def update(self, count):
        """The threshold for the next frame, after a frame with ``count`` features at :attr:`threshold`."""
        ratio = math.log2(max(count, 0.5) / self.target)
        if abs(ratio) > 0.1:                    # within 7 %: stay, so the threshold does not dither
            # In responses, not codes: the code is linear below 512 and logarithmic above.
            response = float(response_floor(max(self.threshold, 1))) * 2.0 ** (self.gain * ratio)
            code = int(min(MAX_CODE, max(1, strength_code(min(round(response), 1 << 31)))))
            # Low codes are single responses: a small step rounds back to the same code, and the
            # threshold would stay too low (or too high) for good. Far off the target (more than
            # √2 ×), move one code at least; nearer, a code's step may be too coarse: stay.
            if code == self.threshold and abs(ratio) > 0.5:
                code = min(MAX_CODE, code + 1) if ratio > 0 else max(1, code - 1)
            self.threshold = code
        return self.threshold
