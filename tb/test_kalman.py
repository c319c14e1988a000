"""Per-dot Kalman filter (heliovision.sw.kalman), SORT (heliovision.sw.sort) and the two-dot tracker
(heliovision.sw.target), including the paper's Fig. 6 re-entry case and the abrupt-jump case of §VI.E."""

import numpy as np
import pytest

from heliovision.sw.kalman import DotFilter
from heliovision.sw.scenes import fig6_path
from heliovision.sw.sort import OutlierGate
from heliovision.sw.target import INLIER, MISSING, OUTLIER, TargetTracker, target_similarity
from heliovision.sw.undistort import RadialModel

OFFSET = np.array([50.0, 0.0])  # red is right of cyan


def track(tracker, red, cyan, visible_red, noise, seed):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(len(red)):
        zr = red[k] + rng.normal(0, noise, 2) if visible_red[k] else None
        out.append(tracker.step(zr, cyan[k] + rng.normal(0, noise, 2)))
    return out


def reentry_errors(borrow, seed, noise=0.7):
    centre = fig6_path()
    red, cyan = centre + OFFSET, centre - OFFSET
    visible = red[:, 0] < 640
    est = track(TargetTracker(borrow=borrow), red, cyan, visible, noise, seed)
    gone = np.nonzero(~visible)[0]
    assert 20 < len(gone) < 60 and np.all(np.diff(gone) == 1)  # one absence, C to D
    back = gone[-1] + 1
    err = [np.linalg.norm(np.subtract(e.positions["red"], r)) for e, r in zip(est, red, strict=True)]
    assert all(est[k].status["red"] == MISSING for k in gone)
    return np.array(err), back, est


@pytest.mark.parametrize("seed", range(5))
def test_fig6_reentry_within_4px(seed):
    err, back, est = reentry_errors("frame", seed)
    assert err[back] < 4.0
    assert np.max(err[back - 5 : back + 10]) < 4.0
    assert est[back].status["red"] == INLIER  # the re-entry agrees with the track: SORT accepts it
    assert np.max(err[10:]) < 4.0


def test_fig6_paper_rule_drifts_under_acceleration():
    # Eq. (16) as written borrows a velocity lagging ~2.5 frames; on the arc it drifts well past 4 px.
    err, back, _ = reentry_errors("eq16", 0)
    assert err[back - 1] > 4.0


def test_abrupt_jump_first_rejected_then_accepted():
    tr = TargetTracker()
    rng = np.random.default_rng(0)
    red, cyan = np.array([300.0, 200.0]), np.array([250.0, 200.0])
    for _ in range(30):
        tr.step(red + rng.normal(0, 0.5, 2), cyan + rng.normal(0, 0.5, 2))
    jump = np.array([60.0, 0.0])
    status, pos = [], []
    for _ in range(25):
        e = tr.step(red + jump + rng.normal(0, 0.5, 2), cyan + jump + rng.normal(0, 0.5, 2))
        status.append(e.status["red"])
        pos.append(e.positions["red"][0])
    first_ok = status.index(INLIER)
    assert first_ok == 3 and set(status[:first_ok]) == {OUTLIER}  # rejected at first
    assert all(s == INLIER for s in status[first_ok:])  # then accepted for good
    assert abs(pos[first_ok - 2] - 300) < 5  # two outliers barely moved the estimate
    assert abs(pos[first_ok - 1] - 360) < 1.5  # the third established the new place: the filter restarts there
    assert abs(pos[-1] - 360) < 1.5


def test_fast_dot_is_acquired():
    """A dot first seen moving 25 px a frame (faster than the 10 px band of a one-location window):
    three outliers on a straight path establish it, and the filter starts with their velocity."""
    tr = TargetTracker(image_size=(2000, 2000))
    status = []
    for k in range(20):
        e = tr.step((100.0 + 25 * k, 300.0), (50.0 + 25 * k, 300.0))
        status.append(e.status["red"])
    assert status[:4] == [INLIER, OUTLIER, OUTLIER, OUTLIER] and set(status[4:]) == {INLIER}
    assert e.positions["red"] == pytest.approx((100.0 + 25 * 19, 300.0), abs=0.5)


def test_three_scattered_glitches_do_not_establish_a_track():
    tr = TargetTracker()
    for _ in range(30):
        tr.step((300.0, 200.0), (250.0, 200.0))
    for z in ((500.0, 100.0), (100.0, 400.0), (550.0, 420.0)):
        e = tr.step(z, (250.0, 200.0))
        assert e.status["red"] == OUTLIER
    assert e.positions["red"] == pytest.approx((300.0, 200.0), abs=1.0)


def test_one_wild_glitch_does_not_open_the_gate():
    """A 1000 px glitch must not widen the band so far that a 300 px glitch four frames later
    passes as an inlier (found in review: the estimate jumped by 185 px)."""
    tr = TargetTracker()
    rng = np.random.default_rng(1)
    red, cyan = np.array([300.0, 200.0]), np.array([250.0, 200.0])
    for _ in range(30):
        tr.step(red + rng.normal(0, 0.5, 2), cyan + rng.normal(0, 0.5, 2))
    # 1000 px is beyond the 640 px image: refused as a detection (missing); 300 px lies inside.
    glitches = {0: 1000.0, 4: 300.0}
    for k in range(10):
        z = red + rng.normal(0, 0.5, 2) + [glitches.get(k, 0.0), 0.0]
        e = tr.step(z, cyan + rng.normal(0, 0.5, 2))
        assert e.status["red"] == {0: MISSING, 4: OUTLIER}.get(k, INLIER), k
        assert e.rejected["red"] == (k == 0)
        assert abs(e.positions["red"][0] - 300) < 5, k
    # Without image bounds the 1000 px glitch is an outlier, and still does not open the gate.
    tr = TargetTracker(image_size=None)
    for _ in range(30):
        tr.step(red + rng.normal(0, 0.5, 2), cyan + rng.normal(0, 0.5, 2))
    for k in range(10):
        e = tr.step(red + rng.normal(0, 0.5, 2) + [glitches.get(k, 0.0), 0.0], cyan + rng.normal(0, 0.5, 2))
        assert e.status["red"] == (OUTLIER if k in glitches else INLIER), k


@pytest.mark.parametrize("period", [2, 3, 4, 5])
def test_recurring_far_glitch_never_accepted(period):
    """A glitch every 2nd..5th frame, far away but inside the image: it used to widen the band until
    accepted (after 56-165 frames), dragging the estimate 600-900 px off."""
    tr = TargetTracker(image_size=(2000, 2000))
    rng = np.random.default_rng(period)
    red, cyan = np.array([300.0, 200.0]), np.array([250.0, 200.0])
    for _ in range(30):
        tr.step(red + rng.normal(0, 0.5, 2), cyan + rng.normal(0, 0.5, 2))
    for k in range(400):
        glitch = k % period == 0
        z = red + rng.normal(0, 0.5, 2) + ([1000.0, 0.0] if glitch else 0.0)
        e = tr.step(z, cyan + rng.normal(0, 0.5, 2))
        assert e.status["red"] == (OUTLIER if glitch else INLIER), k
        assert np.linalg.norm(np.subtract(e.positions["red"], red)) < 3.0, k
    assert tr.gates["red"].band()[1][0] < 11.0          # the band never widened


@pytest.mark.parametrize("value", [1e308, 1e6, -1e6, 641.0 + 2.5])
def test_absurd_finite_measurement_is_refused(value):
    tr = TargetTracker()
    red, cyan = np.array([300.0, 200.0]), np.array([250.0, 200.0])
    for _ in range(30):
        tr.step(red, cyan)
    e = tr.step((value, 200.0), cyan)
    assert e.valid is False or e.status["red"] == MISSING
    assert e.rejected["red"] and e.status["red"] == MISSING
    for _ in range(5):
        e = tr.step(red, cyan)
    assert e.positions["red"] == pytest.approx(tuple(red), abs=0.5)


def test_coasting_limit_loses_the_target():
    from heliovision.sw.target import COAST_FRAMES

    tr = TargetTracker(reference=[[300.0, 200.0], [250.0, 200.0]])
    for k in range(30):
        tr.step((300.0 + 5 * k, 200.0), (250.0 + 5 * k, 200.0))
    for j in range(100):
        e = tr.step(None, None)
        if j < COAST_FRAMES:
            assert e.valid and not any(e.lost.values()), j     # coasting on the last velocity
        else:
            assert not e.valid and all(e.lost.values()) and "coasting limit" in e.reason, j
    e = tr.step((100.0, 100.0), (50.0, 100.0))                 # anywhere: the gate starts open
    assert e.status == {"red": INLIER, "cyan": INLIER} and e.valid


def test_one_dot_coasting_limit():
    tr = TargetTracker(dot_coast_frames=40)
    for _ in range(30):
        tr.step((300.0, 200.0), (250.0, 200.0))
    for j in range(60):
        e = tr.step(None, (250.0, 200.0))
        assert e.lost["red"] == (j >= 40), j
    assert e.positions["cyan"] == pytest.approx((250.0, 200.0))


def test_paper_eq16_borrows_the_other_dots_velocity():
    """Eq. (16) as written: a missing red dot moves by cyan's Eq. (15) velocity."""
    tr = TargetTracker(borrow="eq16")
    for k in range(30):
        tr.step((300.0 + 3 * k, 200.0 - k), (250.0 + 3 * k, 200.0 - k))
    before = np.array(tr.step(None, (250.0 + 90, 200.0 - 30)).positions["red"])
    after = np.array(tr.step(None, (250.0 + 93, 200.0 - 31)).positions["red"])
    assert after - before == pytest.approx((3.0, -1.0), abs=1e-3)   # cyan's estimates, not its input


def test_missing_dot_follows_other_dot():
    tr = TargetTracker()
    for k in range(30):
        tr.step((300.0 + 2 * k, 200.0), (250.0 + 2 * k, 200.0))
    for k in range(30, 50):
        e = tr.step(None, (250.0 + 2 * k, 200.0))
    assert e.status == {"red": MISSING, "cyan": INLIER}
    assert e.positions["red"] == pytest.approx((398.0, 200.0), abs=0.5)


def test_target_similarity_against_reference():
    ref = [[350.0, 240.0], [290.0, 240.0]]
    tr = TargetTracker(reference=ref)
    for _ in range(10):
        e = tr.step((330.0, 260.0 - 30.0), (330.0, 260.0 + 30.0))  # same distance, turned 90°
    assert e.valid and e.reason == "ok"
    assert e.similarity.scale == pytest.approx(1.0, abs=1e-6)
    assert e.similarity.rotation_deg == pytest.approx(-90.0, abs=1e-6)
    assert e.center == pytest.approx((330.0, 260.0))


def test_target_not_acquired_and_no_reference():
    tr = TargetTracker()
    e = tr.step((1.0, 2.0), None)
    assert not e.valid and e.reason == "dot not yet acquired" and e.positions["cyan"] is None
    e = tr.step((1.0, 2.0), (5.0, 2.0))
    assert not e.valid and e.reason == "no reference pair" and e.center == pytest.approx((3.0, 2.0))
    assert target_similarity([[0, 0], [0, 0]], [[1, 1], [2, 2]]) is None


def test_measurements_are_undistorted_first():
    model = RadialModel((3e-4, 1.0, 0.0))
    e = TargetTracker(undistort=model).step((600.0, 400.0), (100.0, 100.0))
    np.testing.assert_allclose(e.positions["red"], model.undistort([[600.0, 400.0]])[0])


def test_bad_measurements():
    with pytest.raises(ValueError):
        TargetTracker().step((1.0, 2.0, 3.0), None)
    with pytest.raises(ValueError):
        TargetTracker().step((np.nan, 2.0), None)
    with pytest.raises(ValueError):
        TargetTracker(borrow="other")


def test_scalar_update_eq14():
    f = DotFilter(q=1.0, p0=9.0)
    f.update((10.0, 20.0), 1.0)  # initialises
    f.predict((0.0, 0.0))
    f.update((14.0, 16.0), 10.0)
    k = 10.0 / 20.0
    np.testing.assert_allclose(f.t, [10 + k * 4, 20 - k * 4])
    np.testing.assert_allclose(f.p, [10.0 - k * 10.0] * 2)


def test_velocity_eq15():
    f = DotFilter()
    for k in range(8):
        f.predict((0.0, 0.0))
        f.update((3.0 * k, -1.0 * k), 1e-9)
        f.commit()
    np.testing.assert_allclose(f.velocity(), [3.0, -1.0], atol=1e-6)
    assert np.all(DotFilter().velocity() == 0)


def test_sort_band_and_lower_limit():
    g = OutlierGate(window=20, n_sigma=3.0, min_band=10.0)
    assert not g.is_outlier((1e6, 1e6))  # nothing known yet
    for k in range(30):
        g.push((100.0 + (k % 2), 50.0))
    mean, half = g.band()
    np.testing.assert_allclose(mean, [100.5, 50.0])
    np.testing.assert_allclose(half, [10.0, 10.0])  # 3·std = 1.5 is below the lower limit
    assert not g.is_outlier((109.0, 55.0)) and g.is_outlier((111.0, 50.0)) and g.is_outlier((100.0, 61.0))
    assert len(g) == 20
    for k in range(20):
        g.push((100.0 + 10 * (k % 2), 50.0))
    assert g.band()[1][0] == pytest.approx(15.0)  # 3·std = 3·5


def test_sort_parameters():
    with pytest.raises(ValueError):
        OutlierGate(window=1)
