"""Linked-list connected components (heliovision.sw.components) against cv2.connectedComponentsWithStats."""

import cv2
import numpy as np
import pytest

from heliovision.hdl.model.streak import STREAK_DTYPE, streaks_from_mask
from heliovision.sw.components import as_streaks, connected_components


def stats_of(components):
    return sorted((c.col_min, c.row_min, c.col_max - c.col_min + 1, c.row_max - c.row_min + 1, c.mass)
                  for c in components)


def opencv_stats(mask, connectivity):
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8),
                                                              connectivity=connectivity)
    return sorted(tuple(int(v) for v in stats[i]) for i in range(1, n)), centroids[1:]


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("seed", range(20))
def test_matches_opencv_on_random_masks(connectivity, seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((40, 60)) < rng.uniform(0.2, 0.6)
    comps = connected_components(streaks_from_mask(mask), connectivity=connectivity)
    want, centroids = opencv_stats(mask, connectivity)
    assert stats_of(comps) == want
    got = np.array(sorted(c.centroid for c in comps))
    np.testing.assert_allclose(got, np.array(sorted(map(tuple, centroids))), atol=1e-9)


def test_paper_overlap_rule_is_four_connectivity():
    # Two diagonal pixels touch only at a corner: separate under 4-, joined under 8-connectivity.
    streaks = [(0, 0, 3, 3), (0, 1, 4, 4)]
    assert len(connected_components(streaks)) == 2
    assert len(connected_components(streaks, connectivity=8)) == 1


def test_bridging_streak_merges_components():
    # A "U": two arms that meet only in the bottom row.
    streaks = [(0, 0, 0, 1), (0, 0, 6, 7), (0, 1, 0, 1), (0, 1, 6, 7), (0, 2, 0, 7)]
    (comp,) = connected_components(streaks)
    assert (comp.row_min, comp.row_max, comp.col_min, comp.col_max, comp.mass) == (0, 2, 0, 7, 16)
    assert comp.streaks == (0, 1, 2, 3, 4)


def test_classes_do_not_join_and_rows_must_be_adjacent():
    streaks = [(0, 5, 10, 20), (1, 6, 10, 20), (0, 8, 10, 20)]
    comps = connected_components(streaks)
    assert [(c.cls, c.row_min) for c in comps] == [(0, 5), (0, 8), (1, 6)]


def test_disc_center_eq5_and_centroid():
    yy, xx = np.mgrid[0:480, 0:640]
    mask = (xx - 200.3) ** 2 + (yy - 150.8) ** 2 <= 15**2
    (c,) = connected_components(streaks_from_mask(mask, cls=1))
    assert c.cls == 1 and c.mass == int(mask.sum())
    assert c.center == ((c.col_min + c.col_max) / 2, (c.row_min + c.row_max) / 2)
    np.testing.assert_allclose(c.center, (200.3, 150.8), atol=1.0)
    np.testing.assert_allclose(c.centroid, (xx[mask].mean(), yy[mask].mean()))


def test_min_mass_rejects_noise():
    streaks = [(0, 0, 0, 0), (0, 10, 0, 9), (0, 11, 0, 9)]
    assert [c.mass for c in connected_components(streaks, min_mass=5)] == [20]


def test_accepts_structured_arrays_in_any_order():
    rec = np.array([(0, 2, 0, 7), (0, 0, 0, 1), (0, 1, 0, 1)], STREAK_DTYPE)
    (c,) = connected_components(rec)
    assert c.mass == 12 and c.streaks == (1, 2, 0)


def test_empty_input():
    assert connected_components([]) == []
    assert connected_components(np.zeros(0, STREAK_DTYPE)) == []


@pytest.mark.parametrize(
    "bad",
    [[(0, 1, 5, 4)], [(0, -1, 0, 0)], [(0, 1, 2)], [(0, 1.5, 2, 3)], [("a", 1, 2, 3)],
     np.zeros(2, [("row", "u2")])],
)
def test_bad_records_raise_value_error(bad):
    with pytest.raises(ValueError):
        as_streaks(bad)


def test_bad_connectivity():
    with pytest.raises(ValueError):
        connected_components([], connectivity=6)


@pytest.mark.parametrize("streaks", [[(0, 0, 0, 9), (0, 0, 0, 9)], [(0, 0, 0, 4), (0, 0, 5, 9)],
                                     [(1, 3, 2, 8), (1, 3, 6, 12)]])
def test_overlapping_or_touching_runs_are_refused(streaks):
    with pytest.raises(ValueError, match="overlap or touch"):
        as_streaks(streaks)
    as_streaks([(0, 0, 0, 4), (0, 0, 6, 9), (1, 0, 5, 5)])      # separated, or of another class
