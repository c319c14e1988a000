"""Drift (heliovision.sw.drift): match gating, the per-pair similarity on rendered ground, accumulation."""

import functools

import numpy as np
import pytest

from heliovision.hdl.model import matcher
from heliovision.sw import drift, scenes, sensor
from heliovision.sw.similarity import Similarity

W, H = 320, 240


@functools.lru_cache(maxsize=None)
def _ground():
    return scenes.ground(1024, seed=5)


@functools.lru_cache(maxsize=None)
def _run(name, w=W, h=H):
    seq = scenes.drift_sequence(name, _ground(), scenes.Camera(seed=5), 1, w, h, seed=5)
    return seq, sensor.run(seq.frames).frames


def _pair(name, w=W, h=H):
    seq, frames = _run(name, w, h)
    return seq.truth[0], frames[1].matches, len(frames[0].features)


def test_gate_codes_follow_the_rules():
    # 640x480: a 3° turn moves the corners of the frame beyond the search area's ±12 rows
    truth, pairs, _ = _pair("rotation", 640, 480)
    W, H = 640, 480
    g = drift.gate(pairs, W, H)
    sx, sy = matcher.search_origin(pairs["x"], pairs["y"], W, H)
    u = pairs["x2"].astype(int) - matcher.T_OFF - sx
    v = pairs["y2"].astype(int) - matcher.T_OFF - sy
    on_edge = (u == 0) | (u == matcher.NU - 1) | (v == 0) | (v == matcher.NV - 1)
    assert on_edge.any() and np.array_equal(g.gate == drift.EDGE, on_edge)      # a 3° turn reaches the edge
    ambiguous = ~on_edge & ~(pairs["ssd"] < 0.8 * pairs["second"].astype(float))
    assert np.array_equal(g.gate == drift.AMBIGUOUS, ambiguous)
    counts = g.counts()
    assert sum(counts.values()) == len(pairs) and counts["ok"] > 50


def test_unrefinable_pair_is_gated():
    p = np.zeros(1, matcher.PAIR_DTYPE)
    p["x"], p["y"], p["x2"], p["y2"] = 100, 100, 100, 100
    p["ssd"], p["second"] = 10, 1000
    for n in matcher.NEIGHBOURS:
        p[n] = 10                               # flat: no minimum to refine to
    assert drift.gate(p, W, H).gate[0] == drift.UNREFINABLE
    for n in matcher.NEIGHBOURS:
        p[n] = 200
    assert drift.gate(p, W, H).gate[0] == drift.OK


@pytest.mark.parametrize("name", scenes.EXPERIMENTS)
def test_pair_estimate_on_rendered_ground(name):
    truth, pairs, features = _pair(name)
    res = drift.estimate_pair(1, pairs, features, W, H)
    assert res.valid and res.reason == "ok" and res.inliers > 0.8 * res.gates["ok"]
    s = res.similarity
    # ~100 to 300 features at 320x240: a few hundredths of a degree per pair
    assert abs(s.rotation_deg - truth.rotation_deg) < 0.03
    assert abs(s.scale - truth.scale) < 3e-4
    got, want = drift.centre_shift(s, W, H), drift.centre_shift(truth, W, H)
    assert np.hypot(got[0] - want[0], got[1] - want[1]) < 0.05


def test_ungated_pairs_would_bias_the_estimate():
    """What gating is for: the same 640x480 turn, every pair at whole pixels as the similarity
    command takes them, errs by ~2 % of the 3° (issue 13 saw 2.8 %); gated and sub-pixel, ~0.01 %."""
    from heliovision.sw.similarity import estimate_similarity

    truth, pairs, features = _pair("rotation", 640, 480)
    src = np.stack([pairs["x"], pairs["y"]], -1).astype(float)
    dst = np.stack([pairs["x2"], pairs["y2"]], -1).astype(float)
    raw = estimate_similarity(src, dst, threshold=3.0).similarity
    ours = drift.estimate_pair(1, pairs, features, 640, 480).similarity
    assert abs(ours.rotation_deg - 3.0) < 0.003 < 0.02 < abs(raw.rotation_deg - 3.0)


def test_too_few_features_and_matches_are_reported():
    empty = np.zeros(0, matcher.PAIR_DTYPE)
    res = drift.estimate_pair(3, empty, 2, W, H)
    assert not res.valid and res.reason.startswith("too few features: 2 in frame 2")
    _, pairs, _ = _pair("rotation", 640, 480)
    edge = pairs[drift.gate(pairs, 640, 480).gate == drift.EDGE]
    res = drift.estimate_pair(1, edge, 500, 640, 480)
    assert not res.valid and res.reason.startswith(f"too few matches: 0 usable of {len(edge)} (edge {len(edge)}")
    assert res.similarity is None and res.to_dict(W, H)["scale"] is None


def test_flat_frames_give_no_features():
    frames = [np.full((H, W, 3), 128, np.uint8)] * 2
    out = sensor.run(frames).frames
    res = drift.estimate_pair(1, out[1].matches, len(out[0].features), W, H)
    assert not res.valid and "too few features" in res.reason


def test_accumulator_composes_and_sums_paths():
    acc = drift.Accumulator(W, H)
    steps = [scenes.about_centre(1.02, 3.0, 1.0, -2.0, W, H), None, scenes.about_centre(1 / 1.02, -1.0, 0, 0, W, H)]
    pose = np.eye(3)
    for s in steps:
        acc.add(s)
        if s is not None:
            pose = np.vstack([s.matrix(), [0, 0, 1]]) @ pose
    assert (acc.valid_pairs, acc.invalid_pairs) == (2, 1)
    np.testing.assert_allclose(acc.pose.matrix(), pose[:2], atol=1e-9)
    assert acc.rotation_deg == pytest.approx(2.0)
    assert acc.scale_path == pytest.approx(0.02 + (1 - 1 / 1.02))
    d = acc.to_dict()
    assert d["scale"] == pytest.approx(1.0) and d["dx"] == pytest.approx(1.0) and d["dy"] == pytest.approx(-2.0)


def test_centre_shift_of_a_turn_is_zero():
    s = scenes.about_centre(rotation_deg=30, width=W, height=H)
    assert drift.centre_shift(s, W, H) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert drift.centre_shift(Similarity(1, 0, 2, 3), W, H) == pytest.approx((2.0, 3.0))
