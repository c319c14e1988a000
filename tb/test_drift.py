"""Drift (heliovision.sw.drift): match gating, the per-pair similarity on rendered ground, accumulation."""

import functools

import numpy as np
import pytest

from heliovision.hdl.model import harris, matcher
from heliovision.hdl.model.rgb2gray import rgb2gray
from heliovision.sw import drift, processor, scenes, sensor
from heliovision.sw.budget import PAPER_FEATURES, FeatureBudget
from heliovision.sw.similarity import Similarity
from tb import footage, images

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


def test_edge_gate_uses_the_offset_centre():
    """A match 20 rows below its feature is beyond the unguided area's last row, but in the middle of
    the area of a pair searched with the offset (0, 20)."""
    p = np.zeros(1, matcher.PAIR_DTYPE)
    p["x"], p["y"], p["x2"], p["y2"] = 100, 100, 100, 120
    p["ssd"], p["second"] = 10, 1000
    for n in matcher.NEIGHBOURS:
        p[n] = 200
    assert drift.gate(p, W, H).gate[0] == drift.EDGE
    assert drift.gate(p, W, H, offset=(0, 20)).gate[0] == drift.OK


def test_support_counts_the_features_predicted_inside_their_areas():
    """A feature at (100, 100) of a 320 × 240 frame is template position (28, 12) of its area's
    57 × 25: a motion of 11 rows keeps it inside, 12 puts it on the edge (not expected: the
    correlator's minimum there may lie beyond). Found: within one pixel in x and y of the prediction,
    rounded halves up."""
    p = np.zeros(3, matcher.PAIR_DTYPE)
    p["x"], p["y"] = [100, 160, 100], [100, 100, 150]
    p["x2"], p["y2"] = [100, 161, 102], [100, 101, 150]
    assert drift.support(Similarity(1, 0, 0, 0), p, W, H) == (2, 3)         # 0 and (1, 1) off: found
    assert drift.support(Similarity(1, 0, 1.5, 0), p, W, H) == (2, 3)       # 101.5 → 102
    assert drift.support(Similarity(1, 0, 0, 11), p, W, H) == (0, 3)
    assert drift.support(Similarity(1, 0, 0, 12), p, W, H) == (0, 0)
    assert drift.support(Similarity(1, 0, 0, 12), p, W, H, offset=(0, 12)) == (0, 3)


def test_guide_offset_rounds_and_clamps():
    assert drift.guide_offset(Similarity(1, 0, 2.5, -3.5), W, H) == (3, -3, 0, 0)        # halves up
    assert drift.guide_offset(Similarity(1, 0, -0.4, 19.6), W, H) == (0, 20, 0, 0)
    assert drift.guide_offset(Similarity(1, 0, 5000, -5000), W, H) == (1023, -512, 0, 0)   # the registers' range
    assert drift.guide_offset(Similarity(3, np.pi / 2, 0, 0), W, H)[2:] == (-32768, 32767)
    assert drift.guide_offset(Similarity(1.001, 0, 0, 0), W, H)[2:] == (33, 0)             # 32.77 units
    turn = scenes.about_centre(rotation_deg=5, tx=-7, width=W, height=H)
    offset = drift.guide_offset(turn, W, H)
    assert offset[:2] == (-7, 0)                                                           # the centre's motion
    # Every feature's offset is the turn's motion of it, to the pixel.
    y, x = np.mgrid[0:H, 0:W].reshape(2, -1)
    got = np.stack(matcher.feature_offset(x, y, W, H, offset), -1)
    assert np.abs(got - (turn.apply(np.stack([x, y], -1)) - np.stack([x, y], -1))).max() < 1.0


#: Issue 13 item 3's target: 20 px down per frame, beyond the unguided search's ±12 rows.
VERTICAL_PAIRS, VERTICAL_PX = 8, 20.0


@functools.lru_cache(maxsize=None)
def _vertical(guided):
    truth = [scenes.about_centre(ty=VERTICAL_PX, width=W, height=H)] * VERTICAL_PAIRS
    seq = scenes.motion_sequence(truth, _ground(), scenes.Camera(seed=5), W, H, seed=5)
    settings = processor.Settings(target=False, guided=guided)
    return [r.drift for r in processor.process(seq.frames, settings=settings)][1:]


def test_guided_search_tracks_20_px_per_frame():
    """With guided search every pair of 20 px per frame is valid; each pair after the first is
    searched 20 rows down and good to hundredths of a pixel (measured: at most 0.021 px, 89 to 102
    RANSAC inliers). The first pair is unguided: it is found by the features of the top rows, whose
    search areas are clamped to the frame's first 32 rows and so reach 20 rows down (5 inliers;
    0.075 px).

    Without guidance, the interior features' true matches lie outside their areas: of the 8 pairs
    only the first is right. RANSAC finds a consensus of 4 or 5 among the others' wrong matches, 24
    to 38 px from the truth, which the support check rejects (measured: 7 to 17 % of the features
    predicted inside their areas found there): invalid, "unsupported", never a wrong estimate."""
    want = (0.0, VERTICAL_PX)
    guided, plain = _vertical(True), _vertical(False)
    assert [p.search_offset[:2] for p in guided] == [(0, 0)] + [(0, 20)] * (VERTICAL_PAIRS - 1)
    for p in guided:
        assert p.valid and p.gates["ok"] > (80 if p.k > 1 else 20)
        got = drift.centre_shift(p.similarity, W, H)
        assert np.hypot(got[0] - want[0], got[1] - want[1]) < (0.05 if p.k > 1 else 0.1), (p.k, got)
    assert plain[0].valid and plain[0].support[0] == plain[0].support[1]
    assert np.hypot(*np.subtract(drift.centre_shift(plain[0].similarity, W, H), want)) < 0.1
    for p in plain[1:]:
        assert not p.valid and p.reason.startswith("unsupported") and p.inliers >= 4, (p.k, p.reason)
        assert p.support[0] < 0.25 * p.support[1], (p.k, p.support)


#: A turn that moves the features at the frame's sides by up to 42 px per frame, beyond the search area.
TURN_PAIRS, TURN_DEG = 6, 15.0


def _turning(centre_only, monkeypatch):
    if centre_only:                   # one offset for every feature: the linear part dropped
        whole = drift.guide_offset
        monkeypatch.setattr(drift, "guide_offset", lambda s, w, h: whole(s, w, h)[:2] + (0, 0))
    truth = [scenes.about_centre(rotation_deg=TURN_DEG, width=W, height=H)] * TURN_PAIRS
    seq = scenes.motion_sequence(truth, _ground(), scenes.Camera(seed=5), W, H, seed=5)
    settings = processor.Settings(target=False, guided=True)
    pairs = [r.drift for r in processor.process(seq.frames, settings=settings)][1:]
    monkeypatch.undo()
    return pairs


def test_guided_search_centres_each_feature_where_the_turn_moves_it(monkeypatch):
    """15° per frame: with the linear part of the offset, each feature's area is centred where the
    last pair's turn moves it, and the features at the sides are found (measured: 76 to 94 features
    predicted inside their areas, 74 to 101 pairs pass the gates). With the centre's motion alone
    (the offset without its linear part) only those near the centre are (15 to 29; 30 to 54 pass);
    the estimates of both are good, from fewer pairs without it."""
    linear, centre = _turning(False, monkeypatch), _turning(True, monkeypatch)
    assert [p.search_offset[2:] == (0, 0) for p in centre] == [True] * TURN_PAIRS
    for p, q in zip(linear[1:], centre[1:]):
        assert p.valid and q.valid, (p.k, p.reason, q.reason)
        assert p.search_offset[3] > 4000 and p.support[1] > 2 * q.support[1] and q.support[1] < 35, p.k
        assert p.support[0] >= 0.95 * p.support[1] and p.gates["ok"] > 1.5 * q.gates["ok"], p.k
        assert abs(p.similarity.rotation_deg - TURN_DEG) < 0.1, p.k


@pytest.mark.parametrize("photo", images.PHOTOS)
def test_hover_footage_over_photographed_ground_as_opencv(photo):
    """Issue 13's footage target on hovering footage over a real photograph, soft (blur σ 2 px) and
    at 0.3 of its contrast, 320×240, 30 pairs: valid on ≥ 95 % of the pairs OpenCV's LK pipeline has
    valid, the frame centre's motion within 0.25 px of OpenCV's (median). The first pair may be
    lost: its threshold is the default, before the budget has seen a frame."""
    seq = footage.hover_sequence(photo, 30, seed=1, blur=2.0, contrast=0.3)
    res = footage.compare(seq.frames, seq.truth)
    assert res["lk_valid"] == 30 and res["valid_share"] >= 0.95, res
    assert res["median_diff_px"] <= 0.25 and res["ours_err_px"] <= 0.1, res


def test_drift_holds_when_features_cluster_on_one_patch():
    """Issue 13's clustering check. Ground textured in one patch only (the frame's top-left quarter;
    elsewhere blurred and at 0.3 of its contrast) puts ≥ 90 % of a budget's features on the patch, at
    the paper's density (2,636 per 640×480): the threshold is global, there is no per-tile budget. The
    similarity still holds as OpenCV's does (20 pairs, 320×240): valid on ≥ 95 % of its valid pairs,
    the centre's motion within 0.25 px of it, rotation within 0.05° of the truth (medians)."""
    seq = footage.hover_sequence("gravel", 20, seed=1, blur=1.0, contrast=0.3, patch=True)
    target = PAPER_FEATURES * W * H // (640 * 480)
    gray, budget = rgb2gray(seq.frames[0]), FeatureBudget(target)
    for _ in range(6):                                  # the threshold the budget settles at
        feats = harris.features(gray, budget.threshold)
        budget.update(len(feats))
    on_patch = np.mean((feats["x"] < W // 2) & (feats["y"] < H // 2))
    assert len(feats) >= target // 2 and on_patch >= 0.9, (len(feats), on_patch)
    res = footage.compare(seq.frames, seq.truth, target)
    assert res["lk_valid"] == 20 and res["valid_share"] >= 0.95, res
    assert res["median_diff_px"] <= 0.25 and res["ours_rot_err_deg"] <= 0.05, res
