"""The feature budget (``sw/budget.py``): it settles on a scene's count curve, and it keeps the drift
estimate alive on soft ground where the fixed default threshold sees nothing."""

import pytest

from heliovision.hdl.model.harris import response_floor
from heliovision.sw import processor, scenes, sensor
from heliovision.sw.budget import FeatureBudget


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
