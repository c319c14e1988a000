"""Golden model of ``heliovision.hdl.frame_store`` (spec: ``docs/frame_store.md``): slot layout and pair rule."""

import numpy as np


def slot_geometry(width, height, slots, addr_bits):
    """``(words_per_row, slot_shift)``: rows are word-aligned; slot s starts at ``s << slot_shift``."""
    words_per_row = (width + 3) // 4
    shift = max(0, (words_per_row * height - 1).bit_length())
    if slots << shift > 1 << addr_bits:
        raise ValueError(f"{slots} slots of {width}x{height} do not fit {1 << addr_bits} words")
    return words_per_row, shift


def pack_frame(frame):
    """The SRAM words of a slot holding ``frame``: ``(height, words_per_row)`` uint32.

    Pixel x of a row is byte ``x % 4`` of word ``x // 4``; bytes past the row's end are not written
    (their content is whatever the slot held), here zero.
    """
    frame = np.asarray(frame, dtype=np.uint8)
    h, w = frame.shape
    padded = np.zeros((h, (w + 3) // 4 * 4), dtype=np.uint8)
    padded[:, :w] = frame
    return padded.view("<u4").reshape(h, -1)


def pairs(complete):
    """Frame numbers ``(k - 1, k)`` that become pairs: both frames complete, in a row.

    ``complete[k]`` says whether frame k (numbered from 0 in order of their ``sof``) was completely
    written. Which of these the matcher takes, and which a newer pair replaces, depends on its speed.
    """
    return [(k - 1, k) for k in range(1, len(complete)) if complete[k] and complete[k - 1]]
