"""``make bench``: measured figures, one module per group.

A group module ``tb/bench/<group>.py`` defines ``FIGURES``, a dict from key (``<group>.<figure>``) to a
one-line description with its unit, and ``run() -> dict`` returning a value for every key. The runner
prints a table and merges the values into ``build/bench/results.json`` so that ``BENCH=<group>``
updates one group and runs stay comparable.
"""

GROUPS = [
    "rgb2gray",
    "window",
    "colour",
    "harris",
    "matcher",
    "sensor",
    "sram",
    "sim",
    "ransac",
    "components",
    "kalman",
    "pipeline",
    "footage",
    "pnr",
]
