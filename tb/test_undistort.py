"""Radial correction of Eqs. (6)-(11) (heliovision.sw.undistort)."""

import json

import numpy as np
import pytest

from heliovision.sw.undistort import RadialModel


def eq_6_to_11(x, y, alpha, w, h):
    """Eqs. (6)-(11) written out for one point, as in the paper (x_d != 0)."""
    xd, yd = x - w / 2, h / 2 - y
    r = alpha[0] * (xd**2 + yd**2) + alpha[1] * np.sqrt(xd**2 + yd**2) + alpha[2]
    theta = np.arctan(yd / xd)
    xu, yu = (r * np.cos(theta), r * np.sin(theta)) if xd >= 0 else (-r * np.cos(theta), -r * np.sin(theta))
    return w / 2 + xu, h / 2 - yu


def test_identity():
    pts = np.random.default_rng(0).uniform(0, [640, 480], (100, 2))
    np.testing.assert_allclose(RadialModel().undistort(pts), pts, atol=1e-9)


@pytest.mark.parametrize("alpha", [(3e-4, 1.0, 0.0), (-2e-4, 1.1, 0.7), (1e-4, 0.95, -1.0)])
def test_matches_the_equations_in_every_quadrant(alpha):
    model = RadialModel(alpha, 640, 480)
    pts = np.random.default_rng(1).uniform(0, [640, 480], (200, 2))
    pts = pts[pts[:, 0] != 320]
    want = np.array([eq_6_to_11(x, y, alpha, 640, 480) for x, y in pts])
    np.testing.assert_allclose(model.undistort(pts), want, atol=1e-9)


def test_axes_and_centre_are_well_defined():
    model = RadialModel((2e-4, 1.0, 0.5), 640, 480)
    got = model.undistort([[320, 100], [320, 400], [100, 240], [320, 240]])
    rd = 140.0
    r = 2e-4 * rd**2 + rd + 0.5
    np.testing.assert_allclose(got[0], [320, 240 - r])  # above the centre: y_d > 0, stays on the axis
    np.testing.assert_allclose(got[1], [320, 240 + 160 + 2e-4 * 160**2 + 0.5])
    r = 2e-4 * 220**2 + 220 + 0.5
    np.testing.assert_allclose(got[2], [320 - r, 240])
    np.testing.assert_allclose(got[3], [320, 240])  # no direction at the centre
    assert np.all(np.isfinite(got))


def test_barrel_correction_pushes_points_outwards():
    model = RadialModel((3e-4, 1.0, 0.0), 640, 480)
    p = np.array([[600.0, 450.0]])
    assert np.linalg.norm(model.undistort(p) - [320, 240]) > np.linalg.norm(p - [320, 240])


@pytest.mark.parametrize("alpha", [(3e-4, 1.0, 0.0), (-2e-4, 1.0, 0.3), (0.0, 1.2, 0.0)])
def test_distort_inverts_undistort(alpha):
    model = RadialModel(alpha, 640, 480)
    pts = np.random.default_rng(2).uniform(0, [640, 480], (500, 2))
    np.testing.assert_allclose(model.undistort(model.distort(pts)), pts, atol=1e-8)


def test_json_round_trip(tmp_path):
    model = RadialModel((1e-4, 1.0, -0.2), 800, 600)
    path = tmp_path / "calib.json"
    path.write_text(json.dumps({**model.to_dict(), "residual_after_px": 0.1}))
    assert RadialModel.load(path) == model


@pytest.mark.parametrize("kwargs", [{"alpha": (1, 2)}, {"alpha": (0, np.nan, 0)}, {"width": 0}])
def test_bad_models(kwargs):
    with pytest.raises(ValueError):
        RadialModel(**kwargs)


def test_bad_points_and_dicts():
    with pytest.raises(ValueError):
        RadialModel().undistort([1, 2, 3])
    with pytest.raises(ValueError):
        RadialModel.from_dict({"alpha": [0, 1, 0]})
