"""Template-matching correlator golden model: brute force, OpenCV, shift recovery, sub-pixel accuracy.

The RTL (dispatcher and processing elements) is checked against this model in ``tb/test_matcher_rtl.py``;
these tests cover the model and the software refinement that define it.
"""

import math
from fractions import Fraction

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from heliovision.hdl.model import harris, matcher
from heliovision.sw.subpixel import equiangular_offset, refine
from tb import images


def test_search_offset_linear_part_moves_each_feature():
    """docs/matcher.md's offset of each feature written out in exact fractions: (dx + ⌊(p·u − q·v) / 2¹⁵
    + ½⌋, dy + ⌊(q·u + p·v) / 2¹⁵ + ½⌋), (u, v) the feature's position from (width / 2, height / 2);
    the search area is centred at the feature moved by it."""
    w, h = 640, 480
    rng = np.random.default_rng(5)
    x, y = rng.integers(0, w, 300), rng.integers(0, h, 300)
    half = Fraction(1, 2)
    for offset in [(3, -2, 1711, -1310), (0, 0, -32768, 32767), (-40, 25, 32767, -32768), (0, 0, 0, 0)]:
        dx, dy, p, q = offset
        want = [(dx + math.floor(Fraction(p * (a - w // 2) - q * (b - h // 2), 1 << 15) + half),
                 dy + math.floor(Fraction(q * (a - w // 2) + p * (b - h // 2), 1 << 15) + half))
                for a, b in zip(x.tolist(), y.tolist())]
        fx, fy = matcher.feature_offset(x, y, w, h, offset)
        assert list(zip(fx.tolist(), fy.tolist())) == want, offset
        sx, sy = matcher.search_origin(x, y, w, h, offset)
        assert sx.tolist() == [min(max(a + f - 32, 0), w - 64) // 4 * 4 for a, (f, _) in zip(x.tolist(), want)]
        assert sy.tolist() == [min(max(b + g - 16, 0), h - 32) for b, (_, g) in zip(y.tolist(), want)]
    assert matcher.check_offset((1, 2)) == (1, 2, 0, 0)
    for bad in [(0, 0, 32768, 0), (0, 0, 0, -32769), (1, 2, 3)]:
        with pytest.raises(ValueError, match="search offset"):
            matcher.search_origin(x, y, w, h, bad)
    assert matcher.clamp_offset(0, 0, 1e6, -1e6) == (0, 0, 32767, -32768)


def _scene(h, w, seed, blur=0.0):
    img = images.make("texture", h, w, seed)
    return cv2.GaussianBlur(img, (0, 0), blur) if blur else img


def _shifted_pair(dx, dy, seed, h=240, w=320, blur=0.0):
    """Frame k and frame k+1 = frame k moved by (dx, dy): features move from (x, y) to (x+dx, y+dy)."""
    big = _scene(h + 80, w + 80, seed, blur)
    a = big[40:40 + h, 40:40 + w]
    if float(dx).is_integer() and float(dy).is_integer():
        b = big[40 - int(dy):40 - int(dy) + h, 40 - int(dx):40 - int(dx) + w]
    else:
        m = np.float32([[1, 0, dx], [0, 1, dy]])
        b = cv2.warpAffine(big, m, big.shape[::-1], flags=cv2.INTER_CUBIC)[40:40 + h, 40:40 + w]
    return np.ascontiguousarray(a), np.ascontiguousarray(b)


def _inside_window(pairs, dx, dy, w, h, offset=(0, 0)):
    """Features whose true match lies in their search area (others cannot be found by design)."""
    sx, sy = matcher.search_origin(pairs["x"], pairs["y"], w, h, offset)
    tx, ty = pairs["x"].astype(int) + dx, pairs["y"].astype(int) + dy
    return ((tx - matcher.T_OFF >= sx) & (tx + matcher.T - matcher.T_OFF <= sx + matcher.SW)
            & (ty - matcher.T_OFF >= sy) & (ty + matcher.T - matcher.T_OFF <= sy + matcher.SH))


def _spec_pair(a, b, x, y, offset=(0, 0)):
    """docs/matcher.md written out for one feature whose template fits: the pair record as a dict,
    from the SSD of every position summed in Python-width integers, the search area centred at
    (x + dx, y + dy) and clamped."""
    h, w = a.shape
    dx, dy = offset
    sx = max(0, min(x + dx - 32, w - 64)) // 4 * 4
    sy = max(0, min(y + dy - 16, h - 32))
    t = a[y - 4:y + 4, x - 4:x + 4].astype(int)
    s = b[sy:sy + 32, sx:sx + 64].astype(int)
    ssd = np.array([[int(((s[v:v + 8, u:u + 8] - t) ** 2).sum()) for u in range(57)] for v in range(25)])
    v, u = divmod(int(ssd.argmin()), 57)              # the first minimum in raster order
    near = (abs(np.arange(25)[:, None] - v) <= 1) & (abs(np.arange(57) - u) <= 1)
    rec = {"x": x, "y": y, "x2": sx + u + 4, "y2": sy + v + 4, "ssd": ssd[v, u],
           "second": np.where(near, matcher.SSD_NONE, ssd).min()}
    for name, (du, dv) in matcher.NEIGHBOURS.items():
        inside = 0 <= u + du < matcher.NU and 0 <= v + dv < matcher.NV
        rec[name] = ssd[v + dv, u + du] if inside else matcher.SSD_NONE
    return rec


def test_model_equals_brute_force():
    a, b = _shifted_pair(3, -2, 1, 64, 96)
    feats = harris.features(a)[:40]
    pairs, _ = matcher.match(a, b, feats)
    for p in pairs[:40]:
        exp = _spec_pair(a, b, int(p["x"]), int(p["y"]))
        assert {k: int(p[k]) for k in exp} == exp


@st.composite
def _frame_pairs(draw):
    h, w = draw(st.integers(32, 44)), draw(st.integers(64, 84))
    # Few levels make equal SSDs (the tie rule) likely; full swing reaches the 22-bit maximum.
    levels = draw(st.sampled_from([st.integers(0, 255), st.sampled_from([0, 255]), st.sampled_from([7, 8])]))
    a = draw(arrays(np.uint8, (h, w), elements=levels))
    b = np.roll(a, (draw(st.integers(-3, 3)), draw(st.integers(-3, 3))), (0, 1)) if draw(st.booleans()) \
        else draw(arrays(np.uint8, (h, w), elements=levels))
    n = draw(st.integers(0, 12))
    xs = draw(arrays(np.int64, n, elements=st.integers(0, w - 1)))
    ys = draw(arrays(np.int64, n, elements=st.integers(0, h - 1)))
    # Search offsets: none (today's search), small ones that move the area inside these small
    # frames, and the register's extremes, which clamp every area to a border.
    (x_lo, x_hi), (y_lo, y_hi) = matcher.OFFSET_X_RANGE, matcher.OFFSET_Y_RANGE
    offset = draw(st.sampled_from([(0, 0), None, (x_lo, y_hi), (x_hi, y_lo)]))
    if offset is None:
        offset = (draw(st.integers(-40, 40)), draw(st.integers(-24, 24)))
    return a, b, xs, ys, offset


@settings(max_examples=80, deadline=None)
@given(case=_frame_pairs(), chunk=st.integers(1, 8))
def test_model_equals_the_spec_on_random_frames(case, chunk):
    """The fast model (correlation by OpenCV in float32, window squares, chunks) against the spec's
    sum per position, on random frames with ties, borders, clamped search areas, skipped features
    and search offsets."""
    a, b, xs, ys, offset = case
    feats = np.zeros(len(xs), [("x", np.int64), ("y", np.int64)])
    feats["x"], feats["y"] = xs, ys
    pairs, skipped = matcher.match(a, b, feats, chunk=chunk, offset=offset)
    h, w = a.shape
    fits = [(x, y) for x, y in zip(xs.tolist(), ys.tolist()) if 4 <= x <= w - 4 and 4 <= y <= h - 4]
    assert skipped == len(xs) - len(fits) and len(pairs) == len(fits)
    for p, (x, y) in zip(pairs, fits):
        exp = _spec_pair(a, b, x, y, offset)
        assert {k: int(p[k]) for k in exp} == exp


def test_model_borders_and_skips():
    a = images.make("noise", 40, 80, 2)
    feats = np.array([(3, 20), (4, 4), (76, 36), (77, 20), (40, 3)], dtype=[("x", int), ("y", int)])
    pairs, skipped = matcher.match(a, a, feats)
    assert skipped == 3 and pairs[["x", "y"]].tolist() == [(4, 4), (76, 36)]
    assert (pairs["x2"] == pairs["x"]).all() and (pairs["ssd"] == 0).all()   # same frame: zero shift
    sx, sy = matcher.search_origin(np.array([4, 76, 33]), np.array([4, 36, 20]), 80, 40)
    assert sx.tolist() == [0, 16, 0] and sy.tolist() == [0, 8, 4]


def test_search_offset_clamps_at_the_borders():
    """The centre (x + dx, y + dy) is clamped into the frame as the unguided centre is; the column
    is rounded down to a word after the offset is added."""
    x, y = np.array([4, 40, 76, 40, 40, 33]), np.array([4, 20, 36, 20, 20, 20])
    cases = {(0, 0): ([0, 8, 16, 8, 8, 0], [0, 4, 8, 4, 4, 4]),
             (-1024, -512): ([0] * 6, [0] * 6),
             (1023, 511): ([16] * 6, [8] * 6),
             (-5, 3): ([0, 0, 16, 0, 0, 0], [0, 7, 8, 7, 7, 7]),
             (3, -7): ([0, 8, 16, 8, 8, 4], [0, 0, 8, 0, 0, 0])}
    for offset, (sx, sy) in cases.items():
        got = matcher.search_origin(x, y, 80, 40, offset)
        assert (got[0].tolist(), got[1].tolist()) == (sx, sy), offset
    for bad in [(1024, 0), (0, -513)]:
        with pytest.raises(ValueError, match="search offset"):
            matcher.search_origin(x, y, 80, 40, bad)
    assert matcher.clamp_offset(5000.0, -700) == (1023, -512, 0, 0)


def test_offset_equals_a_shifted_search():
    """Away from the borders, the offset (dx, dy) with dx a multiple of 4 (so the word rounding is
    the same) is the unguided search in the frame moved by (−dx, −dy): every SSD equal, the match
    moved by (dx, dy)."""
    h, w, dx, dy = 120, 200, -24, 17
    big = images.make("texture", h + 80, w + 80, 12)
    a = np.ascontiguousarray(big[40:40 + h, 40:40 + w])
    b = np.ascontiguousarray(big[43:43 + h, 38:38 + w])
    moved = np.ascontiguousarray(big[43 + dy:43 + dy + h, 38 + dx:38 + dx + w])
    feats = harris.features(a)
    x, y = feats["x"].astype(int), feats["y"].astype(int)
    inside = (x + min(dx, 0) >= 32) & (x + max(dx, 0) <= w - 32) & (y + min(dy, 0) >= 16) & (y + max(dy, 0) <= h - 16)
    feats = feats[inside]
    assert len(feats) > 50
    guided, _ = matcher.match(a, b, feats, offset=(dx, dy))
    plain, _ = matcher.match(a, moved, feats)
    for k in matcher.PAIR_DTYPE.names:
        want = plain[k].astype(int) + {"x2": dx, "y2": dy}.get(k, 0)
        assert np.array_equal(guided[k].astype(int), want), k


def test_guided_search_finds_a_shift_beyond_the_search_area():
    """(40, −20) is outside the ±28 × ±12 of the unguided search (only areas clamped at a border
    reach it); with the offset it is in the middle of the area and ≥ 95 % of the features whose
    match is in their area recover it."""
    dx, dy = 40, -20
    a, b = _shifted_pair(dx, dy, 4)
    feats = harris.features(a)
    plain, _ = matcher.match(a, b, feats)
    guided, _ = matcher.match(a, b, feats, offset=(dx, dy))

    def hit(p):
        return (p["x2"].astype(int) - p["x"] == dx) & (p["y2"].astype(int) - p["y"] == dy)

    ok = _inside_window(guided, dx, dy, 320, 240, (dx, dy))
    assert ok.sum() > 200 and hit(guided)[ok].mean() >= 0.95
    # Measured: 76 % of the features guided (the others' match leaves the frame), 0.2 % unguided.
    assert _inside_window(plain, dx, dy, 320, 240).mean() < 0.01 and hit(plain).mean() < 0.01


def test_model_agrees_with_opencv_matchtemplate():
    """Per feature, cv2.matchTemplate(TM_SQDIFF) over the same search area: same arg-min, or a tie."""
    a, b = _shifted_pair(-4, 3, 3)
    pairs, _ = matcher.match(a, b, harris.features(a))
    h, w = a.shape
    same = ties = 0
    for p in pairs:
        x, y = int(p["x"]), int(p["y"])
        sx, sy = (int(v) for v in matcher.search_origin(x, y, w, h))
        res = cv2.matchTemplate(b[sy:sy + 32, sx:sx + 64], a[y - 4:y + 4, x - 4:x + 4], cv2.TM_SQDIFF)
        v, u = np.unravel_index(int(res.argmin()), res.shape)
        if (sx + u + 4, sy + v + 4) == (p["x2"], p["y2"]):
            same += 1
        else:                   # a tie: our SSD at OpenCV's position equals our minimum
            t = a[y - 4:y + 4, x - 4:x + 4].astype(int)
            assert ((b[sy + v:sy + v + 8, sx + u:sx + u + 8].astype(int) - t) ** 2).sum() == p["ssd"]
            ties += 1
    assert same + ties == len(pairs) > 300 and ties <= 0.02 * len(pairs)


def test_integer_shifts_are_recovered():
    for dx, dy in [(0, 0), (7, -3), (-20, 9), (25, -11)]:
        a, b = _shifted_pair(dx, dy, 4)
        pairs, _ = matcher.match(a, b, harris.features(a))
        ok = _inside_window(pairs, dx, dy, 320, 240)
        hit = ((pairs["x2"].astype(int) - pairs["x"].astype(int) == dx)
               & (pairs["y2"].astype(int) - pairs["y"].astype(int) == dy))
        assert ok.sum() > 200 and hit[ok].mean() >= 0.95, (dx, dy, hit[ok].mean())


def _equiangular(pairs):
    """Per-axis equiangular fits: the separable baseline the refinement must beat."""
    dx = equiangular_offset(pairs["left"], pairs["ssd"], pairs["right"])
    dy = equiangular_offset(pairs["up"], pairs["ssd"], pairs["down"])
    return pairs["x2"] + np.nan_to_num(dx), pairs["y2"] + np.nan_to_num(dy)


def _with_noise(frame, sigma, rng):
    """Sensor noise: Gaussian of standard deviation sigma, rounded and clipped to 8 bits."""
    return np.clip(np.round(frame + rng.normal(0, sigma, frame.shape)), 0, 255).astype(np.uint8)


def _subpixel_errors(a, b, dx, dy):
    """Euclidean errors of the refined, whole-pixel and equiangular positions of the valid pairs."""
    pairs, _ = matcher.match(a, b, harris.features(a))
    x2, y2, valid = refine(pairs)
    x, y = pairs["x"].astype(float), pairs["y"].astype(float)
    ex2, ey2 = _equiangular(pairs)
    return [np.hypot(px - x - dx, py - y - dy)[valid] for px, py in
            [(x2, y2), (pairs["x2"], pairs["y2"]), (ex2, ey2)]]


def test_subpixel_refinement_improves_on_whole_pixels():
    """Median error below 0.1 px over two scenes and eight shifts. Shift (0.05, 0.5) is one of
    the hard ones, with one axis near a whole pixel and the other at half a pixel. Seeds 5 and 6
    are not among the development scenes of ``sw/subpixel.py`` (seeds 1000…1029). Measured:
    0.066 px, against 0.116 px for per-axis equiangular fits and 0.47 px for whole-pixel matches.
    The same shifts with noise σ = 2 in both frames, refined without being told the noise, give
    0.089 px against 0.125 px."""
    clean, noisy, worst = [], [], 0.0
    for seed, shifts in [(5, [(0.3, -0.4), (-2.25, 1.5), (5.6, 0.1), (0.5, 0.5)]),
                         (6, [(0.05, 0.5), (1.2, -3.3), (-0.45, 0.15), (-4.7, 2.2)])]:
        rng = np.random.default_rng(seed)
        for dx, dy in shifts:
            a, b = _shifted_pair(dx, dy, seed)
            clean.append(_subpixel_errors(a, b, dx, dy))
            worst = max(worst, np.median(clean[-1][0]))
            noisy.append(_subpixel_errors(_with_noise(a, 2, rng), _with_noise(b, 2, rng), dx, dy))
    err, whole, equi = (np.median(np.concatenate(e)) for e in zip(*clean))
    assert sum(len(e[0]) for e in clean) > 3000
    assert err < 0.1 and err < 0.4 * whole and err < 0.7 * equi, (err, whole, equi)
    assert worst < 0.1, worst           # no shift is left far behind the pooled figure
    err, _, equi = (np.median(np.concatenate(e)) for e in zip(*noisy))
    assert err < 0.8 * equi, (err, equi)


def test_model_matches_2000_features_of_a_vga_pair():
    """Its speed is a `make bench` figure (matcher.model_s_2000_vga), not asserted here."""
    a, b = _shifted_pair(2, 1, 6, 480, 640)
    feats = harris.features(a)
    feats = np.concatenate([feats] * (2000 // len(feats) + 1))[:2000]
    pairs, _ = matcher.match(a, b, feats)
    assert len(pairs) > 1900
