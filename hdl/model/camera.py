"""Golden model of ``heliovision.hdl.camera`` (spec: ``docs/camera.md``): camera samples to pixels."""

import numpy as np


def ingress(frame_valid, line_valid, rgb, width, height):
    """What the ingress emits for camera samples, one per ``cam`` clock, when its FIFO never fills.

    Returns ``(data, sof, eol, counters)``: ``(N, 3)`` RGB pixels, their markers, and the counts
    ``frames``, ``bad_lines``, ``bad_frames`` (``lost`` is 0 without an overflow).
    """
    fv = np.asarray(frame_valid, bool)
    lv = np.asarray(line_valid, bool)
    pixel = fv & lv
    rgb = np.asarray(rgb).reshape(len(fv), 3)
    idx = np.flatnonzero(pixel)
    # eol: the next sample carries no pixel (a last sample is followed by none: the camera's
    # signals must fall before the end of a recording).
    nxt = np.append(pixel[1:], False)
    eol = ~nxt[idx]
    rise = fv & ~np.concatenate([[False], fv[:-1]])
    frame_of = np.cumsum(rise)                    # frame number of every sample (0: before any)
    first = np.concatenate([[True], frame_of[idx][1:] != frame_of[idx][:-1]]) if len(idx) else np.zeros(0, bool)
    sof = first & (frame_of[idx] > 0)
    counters = {"frames": int(sof.sum()), "bad_lines": 0, "bad_frames": 0}
    # Line lengths: runs of pixels ended by eol, restarted by nothing else (docs/camera.md).
    ends = np.flatnonzero(eol)
    lengths = np.diff(np.concatenate([[-1], ends]))
    counters["bad_lines"] = int(np.count_nonzero(lengths != width))
    # Frames: lines whose eol falls between a frame_valid rise and its fall, per started frame.
    line_frame = frame_of[idx][ends]
    for f in np.unique(frame_of[idx][sof]):
        ended = (~fv[1:] & fv[:-1]) & (frame_of[1:] == f)
        if ended.any() and np.count_nonzero(line_frame == f) != height:
            counters["bad_frames"] += 1
    return rgb[idx].astype(np.uint8), sof, eol, counters


def camera_signals(frames, h_blank=8, v_blank=3, seed=None):
    """Camera samples ``(frame_valid, line_valid, rgb)`` of frames with blanking.

    A frame is an ``(H, W, 3)`` array or a list of ``(W_y, 3)`` rows (lines of other lengths).

    ``h_blank`` cycles without ``line_valid`` after each line and ``v_blank`` lines of blanking
    between frames (``frame_valid`` low); with a ``seed`` the blanking varies randomly around them.
    """
    rng = np.random.default_rng(seed)
    fv, lv, px = [], [], []

    def idle(n, frame):
        fv.extend([frame] * n)
        lv.extend([False] * n)
        px.extend([(0, 0, 0)] * n)

    for frame in frames:
        w = len(frame[0])
        blank = int(rng.integers(1, 2 * v_blank + 1)) if seed is not None else v_blank
        idle(blank * (w + h_blank), False)
        idle(2, True)                             # frame_valid leads the first line
        for row in frame:
            fv.extend([True] * len(row))
            lv.extend([True] * len(row))
            px.extend(map(tuple, row))
            idle(int(rng.integers(1, 2 * h_blank + 1)) if seed is not None else h_blank, True)
    idle(3, False)
    return np.array(fv), np.array(lv), np.array(px, np.uint8)
