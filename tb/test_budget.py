"""The feature budget (``sw/budget.py``): it settles on a scene's count curve, in one frame with the
sensor's candidate histogram, and it keeps the drift estimate alive on soft ground where the fixed
default threshold sees nothing."""

import cv2
import numpy as np
import pytest

from heliovision.hdl.model import harris
from heliovision.hdl.model.harris import response_floor
from heliovision.hdl.model.rgb2gray import rgb2gray
from heliovision.sw import processor, scenes, sensor
from heliovision.sw.budget import FeatureBudget, threshold_for
from tb import images


@pytest.mark.parametrize("exponent", [0.7, 1.0, 2.0])
def test_budget_settles_on_a_power_law_scene(exponent):
    """Counts falling as R^-exponent, from 30 to 10^5 features at the default threshold."""
    for scale in (30, 1e5):
        budget = FeatureBudget(2636)
        for _ in range(12):
            count = scale * (response_floor(budget.threshold) / 1024.0) ** -exponent
            budget.update(count)
        assert abs(count / 2636 - 1) < 0.25, (exponent, scale, count)


def test_budget_holds_inside_its_band_and_refuses_nonsense():
    budget = FeatureBudget(1000, threshold=2000)
    assert budget.update(1050) == 2000 and budget.update(960) == 2000
    assert budget.update(0) < 2000                       # nothing found: lower
    with pytest.raises(ValueError):
        FeatureBudget(0)


def test_budget_climbs_out_of_the_lowest_codes():
    """Codes below 512 are single responses: from threshold 1, too many features must still raise
    the threshold, one code at a time at least."""
    budget = FeatureBudget(2000, threshold=1)
    assert budget.update(3000) == 2 and budget.update(3000) == 3
    assert budget.update(2300) == 3                      # within √2: a code's step may be too coarse
    assert FeatureBudget(2000, threshold=1).update(0) == 1


def test_budget_keeps_drift_on_soft_ground():
    """Optical blur σ 2 px over the rendered ground: the default threshold finds no feature in any
    frame; with a budget of 600 every pair after the first is valid and right to 0.05 px."""
    seq = scenes.drift_sequence("translation", camera=scenes.Camera(blur=2.0, seed=1), count=6, width=320,
                                height=240, seed=1)
    settings = processor.Settings(target=False)
    fixed = list(processor.process(seq.frames, sensor.Config(), settings))
    assert not any(r.drift.valid for r in fixed if r.drift)
    steered = [r for r in processor.process(seq.frames, sensor.Config(), settings, budget=FeatureBudget(600))
               if r.drift]
    assert all(r.drift.valid for r in steered[1:])
    for r, truth in zip(steered[1:], seq.truth[1:]):
        assert abs(r.drift.similarity.tx - truth.tx) < 0.05 and abs(r.drift.similarity.ty - truth.ty) < 0.05


# --- with the sensor's candidate histogram ---------------------------------------------------------

def _ground(name, soft):
    """Ground from a photograph enlarged 2×: as it is (crisp), or blurred σ 3 px and at half its
    contrast, the soft ground of ``tb/test_cli_drift.py::test_drift_finds_soft_photographed_ground_by_default``."""
    g = images.photo(name, 2.0)
    if soft:
        g = cv2.GaussianBlur(g.astype(np.float32), (0, 0), 3)
        g = np.clip(128 + (g - g.mean()) * 0.5, 0, 255).astype(np.uint8)
    return np.repeat(g[..., None], 3, 2)


def _frames(name, soft, n, w=320, h=240):
    return scenes.drift_sequence("translation", _ground(name, soft), scenes.Camera(seed=2), n - 1, w, h, seed=2).frames


def _counts(frames, target, histogram):
    """Features per frame with the budget steering the threshold (the Harris model, as the sensor)."""
    budget, out = FeatureBudget(target, histogram=histogram), []
    for rgb in frames:
        feats, hist = harris.features_and_histogram(rgb2gray(rgb), budget.threshold)
        out.append(len(feats))
        budget.update(len(feats), hist if histogram else None)
    return out


def _within(count, target):
    return abs(count / target - 1) <= 0.1


@pytest.mark.parametrize("soft", [True, False], ids=["soft", "crisp"])
@pytest.mark.parametrize("name", images.PHOTOS)
def test_histogram_settles_in_one_frame(name, soft):
    """320 × 240, the paper's density (659 features): from the default threshold, the frame after the
    first is within ±10 % of the target with the histogram, and stays there; the count rule is not
    there yet (docs/processor.md has the frames it needs)."""
    frames = _frames(name, soft, 4)
    with_hist, without = _counts(frames, 659, True), _counts(frames, 659, False)
    assert not _within(with_hist[0], 659)                      # the default threshold is off
    assert all(_within(c, 659) for c in with_hist[1:]), with_hist
    assert not _within(without[1], 659), without


def test_histogram_settles_in_one_frame_after_the_ground_turns_soft():
    """Crisp ground, then soft from frame 3: the frame at the change is seen at the crisp threshold
    (no feature); the next is within ±10 % again."""
    frames = _frames("gravel", False, 3) + _frames("gravel", True, 6)[3:]
    counts = _counts(frames, 659, True)
    assert counts[3] == 0 and all(_within(c, 659) for c in counts[1:3] + counts[4:]), counts


def test_threshold_from_a_histogram():
    hist = np.zeros(harris.HIST_BINS, np.int64)
    hist[9:13] = [400, 200, 100, 50]          # 750 candidates with 2^9 <= R < 2^13
    assert threshold_for(hist, 350) == harris.hist_floor(10) == 768      # a bin floor: exact
    assert threshold_for(hist, 150) == harris.hist_floor(11) == 1024
    assert threshold_for(hist, 750) == threshold_for(hist, 2000) == 1    # not more: take them all
    t = threshold_for(hist, 500)                                         # inside bin 9, geometric
    assert harris.hist_floor(9) < t < harris.hist_floor(10)
    assert t == round(512 + np.log(750 / 500) / np.log(750 / 350) * 256)
    # The frame's own count at its threshold is one more exact point: 500 features at 600.
    assert threshold_for(hist, 500, known=(600, 500)) == 600
    assert threshold_for(hist, 500, known=(600, 900)) == t               # inconsistent: ignored
    assert threshold_for(hist, 20) > harris.hist_floor(12)               # the last bin, towards 0
    with pytest.raises(ValueError):
        threshold_for(hist[:24], 100)


def test_processor_steers_by_the_histogram_of_each_frame():
    """``processor.process`` hands the budget each frame's histogram (the model's here; from an RTL
    backend, HARRIS_HIST_k as read) and the drift stays valid after the first pair."""
    seen = []

    class Recording(FeatureBudget):
        def update(self, count, histogram=None):
            seen.append((self.threshold, count, histogram is not None))
            return super().update(count, histogram)

    frames = _frames("grass", True, 4)
    out = list(processor.process(frames, sensor.Config(), processor.Settings(target=False), budget=Recording(659)))
    assert [s[2] for s in seen] == [True] * 4 and seen[0][:2] == (768, 0)
    assert all(_within(count, 659) for _, count, _ in seen[1:]), seen
    assert all(r.drift.valid for r in out[2:])
