"""Golden model of the pixel-stream framing rules (spec: ``docs/pixel_stream.md``).

Frame-aware cores split their input transfers into frames by the same rule; this module is that
rule, and turns numpy frames into transfers for testbenches and the sensor model.
"""

from dataclasses import dataclass, field

import numpy as np


def frame_to_transfers(frame):
    """Raster-order ``(data, sof, eol)`` arrays of one ``(H, W, ...)`` frame."""
    frame = np.asarray(frame)
    h, w = frame.shape[:2]
    data = frame.reshape(h * w, *frame.shape[2:])
    idx = np.arange(h * w)
    return data, idx == 0, idx % w == w - 1


@dataclass
class Framing:
    """Frames as a frame-aware core sees them after resynchronisation.

    ``frames[j]`` holds the pixels received of the j-th frame (``received[j]`` of them in raster
    order, the rest zero); ``errors`` and ``dropped`` are the counters the core reports.
    """

    frames: list = field(default_factory=list)
    received: list = field(default_factory=list)
    errors: int = 0
    dropped: int = 0


def split_frames(data, sof, eol, width, height, pixel_shape=(), dtype=np.int64):
    """Apply the resynchronisation rule of ``docs/pixel_stream.md`` to a transfer sequence.

    - At the start of a frame, transfers without ``sof`` are dropped; each run of them is one error.
    - In a frame, a transfer with ``sof`` ends the frame early (one error) and starts the next one.
    - A transfer whose ``eol`` disagrees with its column is dropped and ends the frame (one error).
    - A frame ends normally after ``width * height`` pixels.
    A frame ended early still counts: its missing pixels are simply never received. A frame still
    in progress when the transfers run out is not returned (the core is still waiting for it).
    """
    out = Framing()
    npix = width * height
    cur, n, dropping = None, 0, False

    def close():
        out.frames.append(cur.reshape(height, width, *pixel_shape))
        out.received.append(n)

    for value, s, e in zip(data, sof, eol):
        while True:
            if cur is None:
                if not s:
                    out.dropped += 1
                    out.errors += 0 if dropping else 1
                    dropping = True
                    break
                cur, n, dropping = np.zeros((npix, *pixel_shape), dtype=dtype), 0, False
            if n and s:                         # early start of frame: close, then reconsider it
                out.errors += 1
                close()
                cur = None
                continue
            if bool(e) != (n % width == width - 1):
                out.errors += 1
                out.dropped += 1
                close()
                cur = None
                break
            cur[n] = value
            n += 1
            if n == npix:
                close()
                cur = None
            break
    return out
