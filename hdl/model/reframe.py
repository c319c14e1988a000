"""Golden model of ``heliovision.hdl.reframe.Reframer`` (rules in its docstring and ``docs/sensor.md``)."""

import numpy as np


def reframe(data, sof, eol, width, height):
    """The transfers the reframer sends for input transfers ``(data, sof, eol)``, with ``ended``
    never raised (a frame cut short is completed when the next ``sof`` arrives).

    Returns ``(data, sof, eol, padded, cut)``; padding pixels are 0. A last frame the input leaves
    incomplete is sent as far as it came.
    """
    data = np.asarray(data)
    out_d, out_s, out_e = [], [], []
    padded = cut = 0
    in_frame, skip, x, y = False, False, 0, 0
    zero = np.zeros(data.shape[1:], data.dtype)

    def send(d, s):
        nonlocal x, y, in_frame, skip
        out_d.append(d)
        out_s.append(s)
        out_e.append(x == width - 1)
        if x == width - 1:
            x, y = 0, y + 1
            if y == height:
                in_frame, skip, y = False, False, 0
        else:
            x += 1

    def pad(whole_frame):
        """Pad to the end of the line (or of the frame)."""
        nonlocal padded
        while in_frame and (whole_frame or x != 0):
            send(zero, False)
            padded += 1

    for d, s, e in zip(data, np.asarray(sof, bool), np.asarray(eol, bool)):
        if in_frame and s:                                 # cut short: complete it first
            pad(whole_frame=True)
        if not in_frame:
            if s:
                in_frame, x, y = True, 0, 0
                send(d, True)
                in_frame = in_frame and width * height > 1
            else:
                cut += 1
            continue
        if skip:
            cut += 1
            skip = not e
            continue
        col = x
        send(d, False)
        if e and col < width - 1:                          # a short line: pad it
            pad(whole_frame=False)
        elif not e and col == width - 1 and in_frame:      # a long line: cut the rest
            skip = True
    return (np.asarray(out_d, data.dtype).reshape(-1, *data.shape[1:]), np.asarray(out_s, bool),
            np.asarray(out_e, bool), padded, cut)
