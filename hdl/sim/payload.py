"""Vectorised packing of Amaranth ``lib.data`` layouts to and from the integers a simulator sees.

Fields are addressed by dotted paths (``"data"``, ``"taps"``); an :class:`ArrayLayout` field maps to
trailing numpy axes, so ``taps`` of a 3×3 window is an ``(N, 3, 3)`` array.
"""

import numpy as np
from amaranth.hdl import Shape
from amaranth.lib import data

CHUNK = 32


def leaves(layout, offset=0):
    """``{path: [(offset, width, signed, index), ...]}`` of every scalar in ``layout``.

    ``index`` is the tuple of array indices below the top-level field named by ``path``; a plain
    shape (not a layout) is the single field ``"value"``.
    """
    out = {}

    def walk(shape, off, path, index):
        if isinstance(shape, data.StructLayout):
            for name, f in shape:
                walk(f.shape, off + f.offset, f"{path}.{name}" if path else name, index)
        elif isinstance(shape, data.ArrayLayout):
            elem = Shape.cast(shape.elem_shape).width
            for j in range(shape.length):
                walk(shape.elem_shape, off + j * elem, path, index + (j,))
        else:
            s = Shape.cast(shape)
            if s.width > CHUNK:
                raise ValueError(f"field {path!r} is {s.width} bits; split it into fields of <= {CHUNK}")
            out.setdefault(path or "value", []).append((off, s.width, s.signed, index))

    walk(layout, offset, "", ())
    return out


def _chunks(words, width):
    n = (width + CHUNK - 1) // CHUNK
    mask = (1 << CHUNK) - 1
    arr = np.empty((len(words), n), dtype=np.uint64)
    for j in range(n):
        arr[:, j] = [(w >> (CHUNK * j)) & mask for w in words]
    return arr


def _extract(chunks, off, width):
    j, s = divmod(off, CHUNK)
    val = chunks[:, j] >> np.uint64(s)
    if s + width > CHUNK and j + 1 < chunks.shape[1]:
        val |= chunks[:, j + 1] << np.uint64(CHUNK - s)
    return val & np.uint64((1 << width) - 1)


def unpack(layout, words):
    """Dict of numpy int64 arrays, one per field path, from a sequence of packed integers."""
    width = Shape.cast(layout).width
    chunks = _chunks(list(words), width)
    result = {}
    for path, items in leaves(layout).items():
        dims = tuple(max(ix[k] for *_, ix in items) + 1 for k in range(len(items[0][3])))
        arr = np.zeros((len(chunks), *dims), dtype=np.int64)
        for off, w, signed, index in items:
            v = _extract(chunks, off, w).astype(np.int64)
            if signed:
                v = np.where(v >= 1 << (w - 1), v - (1 << w), v)
            arr[(slice(None), *index)] = v
        result[path] = arr
    return result


def pack(layout, **fields):
    """List of Python ints from per-field arrays (missing fields are zero); paths use ``__`` for ``.``."""
    width = Shape.cast(layout).width
    lv = leaves(layout)
    fields = {k.replace("__", "."): np.asarray(v) for k, v in fields.items()}
    unknown = set(fields) - set(lv)
    if unknown:
        raise KeyError(f"fields {sorted(unknown)} not in layout {layout!r}")
    count = len(next(iter(fields.values())))
    n = (width + CHUNK - 1) // CHUNK
    chunks = np.zeros((count, n + 1), dtype=np.uint64)
    for path, arr in fields.items():
        for off, w, _signed, index in lv[path]:
            v = arr[(slice(None), *index)].astype(np.int64).astype(np.uint64) & np.uint64((1 << w) - 1)
            j, s = divmod(off, CHUNK)
            chunks[:, j] |= (v << np.uint64(s)) & np.uint64((1 << CHUNK) - 1)
            if s + w > CHUNK:
                chunks[:, j + 1] |= v >> np.uint64(CHUNK - s)
    cols = [chunks[:, j].tolist() for j in range(n)]
    return [sum(c[i] << (CHUNK * j) for j, c in enumerate(cols)) for i in range(count)]


def pack_rgb_pixels(rgb, sof, eol):
    """Words of an RGB pixel stream (``PixelLayout(RGBLayout())``) from ``(N, 3)`` pixels and markers."""
    from heliovision.hdl.pixel import PixelLayout, RGBLayout

    return pack(PixelLayout(RGBLayout()), data__r=rgb[:, 0], data__g=rgb[:, 1], data__b=rgb[:, 2],
                sof=sof, eol=eol)
