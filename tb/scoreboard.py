"""Compare DUT output with the golden model and report the first mismatch with its coordinates."""

import numpy as np


def compare_frames(what, expected, actual, mask=None):
    """Assert ``actual == expected`` for arrays shaped ``(frames, H, W, ...)``.

    Only positions where ``mask`` (``(frames, H, W)``) is true are compared. The message names the
    number of mismatching pixels and the first one in raster order: frame, x, y, both values.
    """
    expected, actual = np.asarray(expected), np.asarray(actual)
    if expected.shape != actual.shape:
        raise AssertionError(f"{what}: shape {actual.shape} from the DUT, {expected.shape} expected")
    diff = expected != actual
    if diff.ndim > 3:
        diff = diff.reshape(*diff.shape[:3], -1).any(axis=-1)
    if mask is not None:
        diff &= np.asarray(mask, dtype=bool)
    if diff.any():
        f, y, x = (int(v) for v in np.argwhere(diff)[0])
        raise AssertionError(
            f"{what}: {int(diff.sum())} mismatching pixel(s); first at frame {f} (x={x}, y={y}): "
            f"expected {expected[f, y, x].tolist()}, got {actual[f, y, x].tolist()}"
        )


def compare_values(what, expected, actual):
    """Assert equality of two scalars or sequences with a message naming both."""
    if np.any(np.asarray(expected) != np.asarray(actual)):
        raise AssertionError(f"{what}: expected {expected}, got {actual}")


def compare_records(what, expected, actual, fields):
    """Assert two record sequences (dicts or structured arrays of ``fields``) are equal, naming
    the first differing record."""
    exp = np.stack([np.asarray(expected[f], np.int64) for f in fields], -1).reshape(-1, len(fields))
    got = np.stack([np.asarray(actual[f], np.int64) for f in fields], -1).reshape(-1, len(fields))
    n = min(len(exp), len(got))
    bad = np.flatnonzero((exp[:n] != got[:n]).any(axis=-1))
    if len(bad) or len(exp) != len(got):
        at = int(bad[0]) if len(bad) else n
        raise AssertionError(
            f"{what}: {len(got)} records from the DUT, {len(exp)} expected; first difference at "
            f"record {at}: expected {exp[at].tolist() if at < len(exp) else None}, "
            f"got {got[at].tolist() if at < len(got) else None} ({', '.join(fields)})"
        )
