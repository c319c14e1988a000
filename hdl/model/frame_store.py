"""Golden model of ``heliovision.hdl.frame_store`` (``docs/frame_store.md``): slot layout and pair rule."""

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
    written. Which of these the matcher takes, and which a newer pair replaces, depends on its speed
    (:class:`PairStream`).
    """
    return [(k - 1, k) for k in range(1, len(complete)) if complete[k] and complete[k - 1]]


class PairStream:
    """Cycle model of the ``pair`` stream: the pair offered or taken, and the pair pending behind it.

    A pair ``(k - 1, k)`` becomes pending when frame k completes; it is put on the stream at the next
    edge where no pair is on offer and none is taken, so an offer is never withdrawn or changed (the
    stream rule) and the matcher takes the newest pair there is when it is free. A newer pair replaces
    a pending one, which counts in ``skipped``.

    Attributes
    ----------
    valid : bool
        A pair is on offer (``pair.valid`` after the last edge).
    offer : tuple of int or None
        ``(template_frame, search_frame)`` on offer, or taken last.
    taken : bool
        The matcher holds ``offer`` (from the transfer until ``pair_done``).
    pending : tuple of int or None
    skipped : int
    """

    def __init__(self):
        self.valid, self.offer, self.taken, self.pending, self.skipped = False, None, False, None, 0

    def step(self, new_pair=None, ready=False, done=False):
        """One clock edge.

        Parameters
        ----------
        new_pair : tuple of int or None
            The pair whose search frame completes at this edge.
        ready, done : bool
            ``pair.ready`` and ``pair_done`` before the edge; ``done`` while no pair is taken, or at
            the edge of a transfer, is ignored.
        """
        free = not self.valid and not self.taken           # before the edge, as the registers
        if self.valid and ready:
            self.valid, self.taken = False, True
        elif done:
            self.taken = False
        if free and self.pending is not None:
            self.valid, self.offer, self.pending = True, self.pending, None
        if new_pair is not None:
            self.skipped += self.pending is not None
            self.pending = new_pair
