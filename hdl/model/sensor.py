"""Golden model of ``heliovision.hdl.sensor`` (spec: ``docs/sensor.md``): what the processor reads.

The cores' models composed as the sensor joins them: RGB → gray → Harris and the frame store, the
correlator on each pair, RGB → HSV → classes → streaks. It holds while the sensor loses nothing:
the correlator finishes each pair before the next frame is stored (no pair skipped, no stale
features), and no FIFO overflows; the counters say when that was not so.
"""

import dataclasses

import numpy as np

from heliovision.hdl.model import harris, matcher, rank
from heliovision.hdl.model.colour_class import classify
from heliovision.hdl.model.hsv import rgb2hsv
from heliovision.hdl.model.rgb2gray import rgb2gray
from heliovision.hdl.model.streak import streaks


@dataclasses.dataclass
class Config:
    """The sensor's configuration registers: Harris threshold, ``(8, 6)`` colour table and enables,
    and the correlator's search offset ``(dx, dy)`` or ``(dx, dy, p, q)`` (``SEARCH_OFFSET``,
    ``SEARCH_LINEAR``).

    In a list of one per frame, entry k is what frame k was admitted with, except ``search_offset``:
    entry k's is the offset of pair (k−1, k), the register's value when the correlator takes that
    pair, which is once frame k is stored (``docs/sensor.md``).
    """

    threshold: int
    table: np.ndarray
    enable: int
    search_offset: tuple = (0, 0)


@dataclasses.dataclass
class Frame:
    """What the processor reads about frame ``k``: the matches of pair (k−1, k) (none for the first
    frame), the features of frame k−1 ``skipped`` by the correlator (template outside the frame),
    the streak records of frame k, the features detected in it (the model's; the processor does not
    read them), ``counters`` (status registers as read; empty from the model), the
    ``search_offset`` (dx, dy, p, q) pair (k−1, k) was matched with, and the Harris candidate
    ``histogram`` of frame k (registers ``HARRIS_HIST_0..30``, ``docs/harris.md``; None when not
    read)."""

    k: int
    matches: np.ndarray
    skipped: int
    streaks: np.ndarray
    features: np.ndarray
    counters: dict = dataclasses.field(default_factory=dict)
    search_offset: tuple = (0, 0)
    histogram: np.ndarray = None


class Stream:
    """The sensor fed one RGB frame at a time: :meth:`step` gives the frame's :class:`Frame`. It
    keeps what the next pair needs, the frame's gray image and features (the frame store's and the
    feature buffer's contents), so that no frame goes through the models twice."""

    def __init__(self):
        self.k = 0
        self._previous = None           # (gray, features) of the frame before

    def step(self, rgb, config):
        """The :class:`Frame` of the next frame ``rgb``, admitted with the :class:`Config` ``config``
        (whose ``search_offset`` is that of the pair it closes)."""
        rgb = np.asarray(rgb, np.uint8)
        gray = rgb2gray(rgb)
        feats, hist = harris.features_and_histogram(gray, config.threshold)
        if self._previous is None:
            pairs, skipped = np.zeros(0, matcher.PAIR_DTYPE), 0
        else:
            previous_gray, previous_feats = self._previous
            pairs, skipped = matcher.match(previous_gray, gray, previous_feats, offset=config.search_offset)
        recs = streaks(classify(rgb2hsv(rgb), config.table, config.enable))
        frame = Frame(self.k, pairs, skipped, recs, feats, search_offset=matcher.check_offset(config.search_offset),
                      histogram=hist)
        self.k, self._previous = self.k + 1, (gray, feats)
        return frame


def run(frames, config):
    """Per RGB frame, the :class:`Frame` the sensor reports; ``config`` is one :class:`Config` or one
    per frame (the configuration a frame was admitted with, ``docs/sensor.md``)."""
    configs = config if isinstance(config, (list, tuple)) else [config] * len(frames)
    stream = Stream()
    return [stream.step(rgb, c) for rgb, c in zip(frames, configs)]


def tap_image(rgb, config, tap):
    """The image the tap port carries for ``rgb`` with TAP set to ``tap`` (``hdl/regs.py`` TAP_SOURCES)."""
    rgb = np.asarray(rgb, np.uint8)
    if tap in ("hsv", "mask"):
        hsv = rgb2hsv(rgb)
        return hsv if tap == "hsv" else classify(hsv, config.table, config.enable)
    gray = rgb2gray(rgb)
    images = {"gray": lambda: gray, "rank": lambda: rank.rank(gray), "harris": lambda: harris.response(gray)[0]}
    if tap not in images:
        raise ValueError(f"unknown tap image {tap!r}")
    return images[tap]()
