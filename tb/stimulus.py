"""Test stimulus shared by several benches: colour classes, their threshold word, class-mask scenes."""

import numpy as np

from heliovision.hdl.model.colour_class import FIELDS, classify, threshold_table
from heliovision.hdl.model.hsv import rgb2hsv
from tb import images

#: Eight classes active at once, overlapping on purpose: red wraps through hue 0, class 6 takes
#: every saturated colour, class 7 bright unsaturated pixels of any hue (a full-circle wrap).
TEST_CLASSES = [
    {"name": "red", "h": [240, 12], "s": [120, 255], "v": [80, 255]},
    {"name": "cyan", "h": [115, 140], "s": [120, 255], "v": [80, 255]},
    {"name": "green", "h": [70, 100], "s": [120, 255], "v": [60, 255]},
    {"name": "blue", "h": [155, 180], "s": [120, 255], "v": [60, 255]},
    {"name": "yellow", "h": [30, 50], "s": [120, 255], "v": [80, 255]},
    {"name": "magenta", "h": [200, 225], "s": [120, 255], "v": [60, 255]},
    {"name": "saturated", "h": [0, 255], "s": [150, 255], "v": [60, 255]},
    {"name": "bright", "h": [128, 127], "s": [0, 60], "v": [180, 255]},
]


def threshold_word(table):
    """The integer the ``thresholds`` port takes for an ``(8, 6)`` threshold table."""
    from heliovision.hdl.colour_class import thresholds_port
    from heliovision.hdl.sim.payload import pack

    table = np.asarray(table)
    return pack(thresholds_port(), **{f: table[None, :, j] for j, f in enumerate(FIELDS)})[0]


def mask_frame(kind, h, w, seed):
    """An 8-bit class-mask frame of the named kind."""
    rng = np.random.default_rng(seed)
    if kind == "discs":                                   # the real thing: eight classes of a scene
        return classify(rgb2hsv(images.colour_discs(h, w, seed)), *threshold_table(TEST_CLASSES))
    if kind == "full":                                    # every class over every whole row
        return np.full((h, w), 255, np.uint8)
    if kind == "edges":                                   # runs from column 0 and to column w-1
        xs = np.arange(w)
        a, b = rng.integers(0, w, (2, h, 8, 1))           # per row and class: [0, a] and [b, w-1]
        bits = (xs <= a) | (xs >= b)                      # (h, 8, w); overlapping ranges merge
        return (bits.astype(np.uint8) << np.arange(8, dtype=np.uint8)[:, None]).sum(1).astype(np.uint8)
    if kind == "stripes":                                 # random segments of random class sets
        out = np.zeros((h, w), np.uint8)
        for y in range(h):
            x = 0
            while x < w:
                n = int(rng.integers(1, 10))
                out[y, x:x + n] = rng.integers(0, 256)
                x += n
        return out
    if kind == "noise":                                   # a record storm: every bit random
        return rng.integers(0, 256, (h, w), dtype=np.uint8)
    if kind == "empty":
        return np.zeros((h, w), np.uint8)
    raise ValueError(kind)
