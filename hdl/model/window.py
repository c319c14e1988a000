"""Golden model of ``heliovision.hdl.window`` (spec: ``docs/window.md``)."""

import numpy as np


def window_latency(n, width):
    """Steps from a pixel entering to the window centred ``n//2`` rows and columns earlier leaving."""
    h = n // 2
    return h * width + h + 1


def inside_mask(height, width, n, received=None):
    """``inside[y, x]``: the N×N window centred on ``(x, y)`` lies in the image and every one of its
    pixels is among the first ``received`` pixels of the frame (default: all)."""
    h = n // 2
    inside = np.zeros((height, width), bool)
    inside[h:height - h, h:width - h] = True
    if received is not None:
        ys, xs = np.mgrid[0:height, 0:width]
        inside &= (ys + h) * width + xs + h < received
    return inside


def windows(frame, n, received=None):
    """All N×N windows of an ``(H, W, ...)`` frame.

    Returns ``(taps, inside)``: ``taps[y, x, r, c] = frame[y - n//2 + r, x - n//2 + c]`` where that
    lies in the image (zero elsewhere), and ``inside[y, x]``, true when the window lies in the image
    and every one of its pixels is among the first ``received`` pixels of the frame (default: all).
    """
    frame = np.asarray(frame)
    H, W = frame.shape[:2]
    h = n // 2
    padded = np.zeros((H + 2 * h, W + 2 * h, *frame.shape[2:]), dtype=frame.dtype)
    padded[h:h + H, h:h + W] = frame
    view = np.lib.stride_tricks.sliding_window_view(padded, (n, n), axis=(0, 1))
    taps = np.moveaxis(view, (-2, -1), (2, 3))   # (H, W, n, n, ...)
    return taps, inside_mask(H, W, n, received)
