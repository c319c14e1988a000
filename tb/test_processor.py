"""The processor loop (heliovision.sw.processor): dots from streaks, chunked sensor runs, packets,
and the Fig. 6 run rendered and tracked through the sensor model."""

import functools

import numpy as np
import pytest

from heliovision.sw import autopilot_link, processor, scenes, sensor
from heliovision.sw.target import INLIER, MISSING

W, H = 160, 120


@functools.lru_cache(maxsize=None)
def _ground():
    return scenes.ground(512, seed=7)


@functools.lru_cache(maxsize=None)
def _target_run(frames=100):
    path = scenes.fig6_path() * [W / scenes.WIDTH, H / scenes.HEIGHT]
    path = path[np.round(np.linspace(0, len(path) - 1, frames)).astype(int)]
    seq = scenes.target_sequence(_ground(), scenes.Camera(seed=7), path, W, H, seed=7, radius=4)
    return seq, list(processor.process(seq.frames, chunk=7))


def test_find_dots_takes_the_largest_whole_component():
    seq, _ = _target_run()
    recs = sensor.run(seq.frames[:1]).frames[0].streaks
    dots = processor.find_dots(recs, W, H)
    for name, true in (("red", seq.red[0]), ("cyan", seq.cyan[0])):
        assert dots[name] is not None and np.hypot(dots[name].x - true[0], dots[name].y - true[1]) < 0.25
    # A blob cut by the border has no true centre: it is not a dot.
    img = seq.frames[0].copy()
    img[:, :] = 90
    img[50:60, 0:6] = (220, 40, 40)
    img[50:60, 80:90] = (220, 40, 40)
    img[10:13, 20:23] = (220, 40, 40)              # bigger than min_mass? 9 px: no
    dots = processor.find_dots(sensor.run([img]).frames[0].streaks, W, H)
    assert dots["cyan"] is None and dots["red"].mass == 100 and dots["red"].x == pytest.approx(84.5)


def test_chunked_runs_equal_one_run():
    seq = scenes.drift_sequence("rotation", _ground(), scenes.Camera(seed=1), 5, W, H, seed=1)
    a = [r.drift for r in processor.process(seq.frames, chunk=2)]
    b = [r.drift for r in processor.process(iter(seq.frames), chunk=100)]
    assert [r is None for r in a] == [True] + [False] * 5
    assert [(r.k, r.similarity, r.gates) for r in a[1:]] == [(r.k, r.similarity, r.gates) for r in b[1:]]
    assert a[3].k == 3 and a[3].valid


def test_packets_decode_in_order():
    seq, results = _target_run()
    dec = autopilot_link.Decoder()
    packets = dec.feed(b"".join(r.packets for r in results))
    assert dec.crc_errors == dec.lost == 0
    kinds = [p.type for p in packets]
    assert kinds == [autopilot_link.TYPE_TARGET] + [autopilot_link.TYPE_DRIFT, autopilot_link.TYPE_TARGET] * (
        len(results) - 1)
    assert [p.sequence for p in packets] == [k % 256 for k in range(len(packets))]
    last = packets[-1].report
    est = results[-1].target
    assert last.valid == est.valid and last.cyan_x == pytest.approx(est.positions["cyan"][0], abs=1e-3)
    drift = packets[-2].report
    assert drift.valid == results[-1].drift.valid and drift.matches == results[-1].drift.gates["ok"]


def test_fig6_run_through_the_sensor():
    """The target's dots rendered over the ground, through the sensor model's colour pipeline: the red
    dot leaves the frame and comes back; the estimate is close to the truth at re-entry."""
    seq, results = _target_run()
    status = [r.target.status["red"] for r in results]
    seen = np.array([r.dots["red"] is not None for r in results])
    gone = np.nonzero(~seen)[0]
    assert len(gone) >= 10 and np.all(np.diff(gone) == 1)       # one absence
    back = gone[-1] + 1
    assert all(status[k] == MISSING for k in gone) and status[back] == INLIER
    err = [np.hypot(*(np.subtract(r.target.positions["red"], t))) for r, t in zip(results, seq.red, strict=True)]
    f = W / scenes.WIDTH                # a quarter of the paper's frame: errors scale with it
    assert err[back] < 4 * f + 0.5 and err[back - 1] < 12 * f
    assert max(err[back:]) < 4 * f + 0.5
    # the cyan dot is seen throughout and the target similarity is valid once both dots were seen
    assert all(r.target.status["cyan"] == INLIER for r in results)
    assert all(r.target.valid for r in results[1:])
    ref = results[0].target
    assert not ref.valid or ref.similarity.scale == pytest.approx(1.0)


def test_calibration_is_applied():
    from heliovision.sw.undistort import RadialModel

    seq, _ = _target_run()
    model = RadialModel((2e-3, 1.0, 0.0), W, H)
    out = list(processor.process(seq.frames[:3], settings=processor.Settings(undistort=model)))
    raw = out[0].dots["red"]
    np.testing.assert_allclose(out[0].target.positions["red"], model.undistort([[raw.x, raw.y]])[0])
