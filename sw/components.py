"""Connected components from streak records (§V.A), the paper's linked-list algorithm.

A *streak* is a horizontal run of pixels of one colour class in one image row, as the colour
pipeline's streak finder emits it. Its record is :data:`STREAK_DTYPE`::

    class  uint8   colour class (0 = red, 1 = cyan, ... as the segmentation thresholds number them)
    row    uint16  image row y, 0 at the top
    first  uint16  first column x of the run, inclusive
    last   uint16  last column x of the run, inclusive (first <= last)

Functions accept a numpy structured array with these fields, an ``(N, 4)`` integer array, or any
sequence of ``(class, row, first, last)`` tuples. The spec is ``docs/components.md``.
"""

from dataclasses import dataclass

import numpy as np

from heliovision.hdl.model.streak import STREAK_DTYPE


@dataclass(frozen=True)
class Component:
    """One connected component of one colour class.

    Attributes
    ----------
    cls : int
        Colour class.
    row_min, row_max, col_min, col_max : int
        Inclusive bounding box.
    mass : int
        Pixel count (sum of the streak lengths).
    center : tuple of float
        ``(x_c, y_c)`` of Eq. (5), the middle of the bounding box.
    centroid : tuple of float
        Pixel-weighted centroid ``(x, y)``, which Eq. (5) approximates for round blobs.
    streaks : tuple of int
        Indices into the streak records given, in raster order (the component's linked list).
    """

    cls: int
    row_min: int
    row_max: int
    col_min: int
    col_max: int
    mass: int
    center: tuple
    centroid: tuple
    streaks: tuple


def as_streaks(streaks):
    """Validate streak records and return them as a :data:`STREAK_DTYPE` array.

    Raises
    ------
    ValueError
        For anything that is not streak records, negative or out-of-range values, or ``first > last``.
    """
    if isinstance(streaks, np.ndarray) and streaks.dtype.names:
        missing = {"class", "row", "first", "last"} - set(streaks.dtype.names)
        if missing:
            raise ValueError(f"streak array lacks field(s) {sorted(missing)}")
        cols = [np.asarray(streaks[f]) for f in ("class", "row", "first", "last")]
        table = np.stack(cols, axis=-1) if len(streaks) else np.zeros((0, 4))
    else:
        try:
            table = np.asarray(streaks, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"streaks must be (class, row, first, last) records: {exc}") from None
        if table.size == 0:
            table = table.reshape(0, 4)
    if table.ndim != 2 or table.shape[1] != 4:
        raise ValueError(f"streaks must be (class, row, first, last) records, got shape {table.shape}")
    if not np.all(np.isfinite(table)) or np.any(table != np.round(table)):
        raise ValueError("streak fields must be integers")
    limits = np.array([255, 65535, 65535, 65535])
    if np.any(table < 0) or np.any(table > limits):
        raise ValueError("streak fields out of range (class 0..255, row/first/last 0..65535)")
    if np.any(table[:, 2] > table[:, 3]):
        raise ValueError("a streak has first > last (columns are inclusive)")
    # Runs of one class in one row are separated by at least one other pixel (as the streak finder
    # makes them); overlapping or touching ones would be split into separate components.
    order = np.lexsort((table[:, 2], table[:, 1], table[:, 0]))
    t = table[order]
    same = (t[1:, 0] == t[:-1, 0]) & (t[1:, 1] == t[:-1, 1])
    if np.any(same & (t[1:, 2] <= t[:-1, 3] + 1)):
        raise ValueError("streaks of one class in one row overlap or touch; merge them into one run")
    out = np.zeros(len(table), STREAK_DTYPE)
    for k, name in enumerate(("class", "row", "first", "last")):
        out[name] = table[:, k]
    return out


def connected_components(streaks, min_mass=1, connectivity=4):
    """Group streaks into connected components with the paper's linked-list algorithm.

    Streaks are visited in raster order. A streak joins the component of every streak of the same
    class in the previous row that overlaps it; if it overlaps streaks of two components it
    bridges them and their lists are merged; with no overlap it starts a new list.

    Parameters
    ----------
    streaks : streak records
        See the module docstring; any order (they are sorted into raster order).
    min_mass : int
        Components with fewer pixels are dropped as noise.
    connectivity : {4, 8}
        4: overlap means sharing a column (``first <= other.last and other.first <= last``), the
        paper's rule, equal to 4-connectivity of the pixels. 8: also diagonal neighbours (columns
        within one of each other), equal to 8-connectivity.

    Returns
    -------
    list of Component
        Ordered by class, then top row, then left column.
    """
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity}")
    recs = as_streaks(streaks)
    reach = 0 if connectivity == 4 else 1
    order = np.lexsort((recs["first"], recs["row"], recs["class"]))
    cls_, row_ = recs["class"].astype(int), recs["row"].astype(int)
    first_, last_ = recs["first"].astype(int), recs["last"].astype(int)

    lists = {}  # head streak index -> list of member streak indices (the linked list)
    head = {}  # streak index -> head of its list
    prev, prev_key, cur, cur_key = [], None, [], None
    for s in order:
        key = (cls_[s], row_[s])
        if key != cur_key:
            adjacent = cur_key is not None and cur_key[0] == key[0] and cur_key[1] == key[1] - 1
            prev, prev_key = (cur, cur_key) if adjacent else ([], None)
            cur, cur_key = [], key
        own = None
        for p in prev:
            if first_[p] > last_[s] + reach:
                break  # prev is sorted by first column: nothing further overlaps
            if last_[p] + reach < first_[s]:
                continue
            other = _find(head, p)
            if own is None:
                own = other
            elif other != own:
                # The streak bridges two lists: append the shorter one to the longer one.
                if len(lists[own]) < len(lists[other]):
                    own, other = other, own
                lists[own].extend(lists.pop(other))
                head[other] = own
        if own is None:
            own = s
            lists[s] = []
        head[s] = own
        lists[own].append(s)
        cur.append(s)

    return _summarise(list(lists.values()), cls_, row_, first_, last_, min_mass)


def _find(head, s):
    root = s
    while head[root] != root:
        root = head[root]
    while head[s] != root:  # path compression keeps later look-ups short
        head[s], s = root, head[s]
    return root


def _summarise(lists, cls_, row_, first_, last_, min_mass):
    """Component records of all lists at once (per-component numpy calls would dominate)."""
    if not lists:
        return []
    members = np.concatenate([np.asarray(m) for m in lists])
    label = np.repeat(np.arange(len(lists)), [len(m) for m in lists])
    # Members of each component in raster order, components in turn.
    order = np.lexsort((first_[members], row_[members], label))
    members, label = members[order], label[order]
    f, l, r = first_[members], last_[members], row_[members]
    n = l - f + 1
    k = len(lists)
    mass = np.bincount(label, n, k)
    # The columns of a run sum to n·(f + l)/2.
    sum_x = np.bincount(label, n * (f + l), k) / 2
    sum_y = np.bincount(label, n * r, k)
    bounds = []
    big = 1 << 30
    for v, fn, init in ((r, np.minimum, big), (r, np.maximum, -1), (f, np.minimum, big), (l, np.maximum, -1)):
        b = np.full(k, init)
        fn.at(b, label, v)
        bounds.append(b)
    splits = np.split(members, np.cumsum(np.bincount(label, minlength=k))[:-1])
    comps = []
    for i in np.nonzero(mass >= min_mass)[0]:
        y0, y1, x0, x1 = (int(b[i]) for b in bounds)
        comps.append(Component(
            int(cls_[splits[i][0]]), y0, y1, x0, x1, int(mass[i]),
            ((x0 + x1) / 2, (y0 + y1) / 2), (float(sum_x[i] / mass[i]), float(sum_y[i] / mass[i])),
            tuple(splits[i].tolist()),
        ))
    comps.sort(key=lambda c: (c.cls, c.row_min, c.col_min))
    return comps
