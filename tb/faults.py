"""Framing faults for the testbenches of frame-aware cores (rules: ``docs/pixel_stream.md``)."""

import numpy as np

from heliovision.hdl.model.pixel import frame_to_transfers
from tb import images

#: Faults :func:`transfers` can inject into a frame.
FAULTS = ("short", "bad_eol", "junk", "long", "bad_start", "long_line")


def transfers(cfg, frames=None):
    """``(data, sof, eol)`` arrays of a test's frames with its framing faults injected.

    ``cfg`` has ``size`` ([width, height]), ``kinds`` (image kinds, :mod:`tb.images`), ``seed`` and
    optionally ``faults`` (one of :data:`FAULTS` or None per frame). ``frames`` replaces the
    generated images (e.g. colour frames); pixel data may have trailing axes.
    """
    h, w = cfg["size"][1], cfg["size"][0]
    rng = np.random.default_rng(cfg["seed"])
    if frames is None:
        frames = [images.make(kind, h, w, cfg["seed"] + j) for j, kind in enumerate(cfg["kinds"])]
    parts = []
    for j, frame in enumerate(frames):
        d, s, e = frame_to_transfers(frame)
        fault = cfg.get("faults", [None] * len(frames))[j]
        if fault == "short":                      # the next frame's sof arrives early
            cut = int(rng.integers(1, h * w))
            d, s, e = d[:cut], s[:cut], e[:cut]
        elif fault == "bad_eol":                  # a line that is one pixel short
            pos = int(rng.integers(0, h)) * w + w - 2
            e = e.copy()
            e[pos] = True
        elif fault == "junk":                     # pixels before the frame, without sof
            junk = int(rng.integers(1, 3 * w))
            d = np.concatenate([rng.integers(0, 256, (junk, *d.shape[1:])), d])
            s = np.concatenate([np.zeros(junk, bool), s])
            e = np.concatenate([np.zeros(junk, bool), e])
        elif fault == "bad_start":                # junk, then a sof pixel with eol set: the rest is junk too
            junk = int(rng.integers(1, w + 1))
            d = np.concatenate([rng.integers(0, 256, (junk, *d.shape[1:])), d])
            s = np.concatenate([np.zeros(junk, bool), s])
            e = np.concatenate([np.zeros(junk, bool), e])
            e[junk] = w > 1
        elif fault == "long_line":                # eol missing at the last column: the line runs on
            pos = int(rng.integers(0, h)) * w + w - 1
            e = e.copy()
            e[pos] = False
        elif fault == "long":                     # an extra line after the frame
            d = np.concatenate([d, d[:w]])
            s, e = np.concatenate([s, np.zeros(w, bool)]), np.concatenate([e, e[:w]])
        parts.append((d, s, e))
    return [np.concatenate(p) for p in zip(*parts)]
