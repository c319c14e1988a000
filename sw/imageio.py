"""One image loader for every command: header first, then one decode rule (``docs/cli.md``, "Input rules").

Every command that reads an image goes through :func:`load`, so the same file gives the same
pixels, size and orientation to ``features``, ``match``, ``segment`` and ``calibrate``:

* the size comes from the file's header, and is checked (against :data:`MAX_SIDE`,
  :data:`MAX_PIXELS` and the command's own limits) *before* anything is decoded;
* an EXIF / TIFF orientation tag is applied, always (as a photo viewer shows the image);
* samples become 8 bits by one fixed rule: 8-bit as is, 16-bit by the high byte (``v >> 8``),
  floats as ``round(255 v)`` clipped to 0..255; NaN and infinities are refused;
* what OpenCV or its codec libraries print while decoding is captured, never shown: the one
  error line of the command is the only thing on stderr.

Errors are :class:`heliovision.sw.cli.CommandError` with one line of text.
"""

import contextlib
import os
import struct
import tempfile

import numpy as np

#: Largest width or height of any image file read (the largest WebP and JPEG photos of phones fit).
MAX_SIDE = 16384
#: Largest pixel count of any image file read: 64 Mpixel, well under OpenCV's own 2^30 limit, so a
#: header claiming more is refused here with a clear line instead of a ``cv2.error``.
MAX_PIXELS = 1 << 26
#: Largest file read; bounds the read of devices and pipes too (``/dev/zero`` never ends).
MAX_FILE_BYTES = 256 << 20
#: Formats whose header this module parses, by the name used in messages.
FORMATS = ("PNG", "JPEG", "BMP", "TIFF", "PBM/PGM/PPM", "PFM", "WebP")

_ORIENT_TAG = 0x0112


def _error(message):
    from heliovision.sw.cli import CommandError

    return CommandError(message)


class _Truncated(Exception):
    """The header ends before the field being read."""


def _unpack(fmt, data, offset):
    size = struct.calcsize(fmt)
    if offset < 0 or offset + size > len(data):
        raise _Truncated
    return struct.unpack_from(fmt, data, offset)


def _tiff_orientation(data, offset=0):
    """The Orientation tag (1..8) of the first IFD of TIFF-structured ``data[offset:]``, 1 if absent."""
    order = {b"II": "<", b"MM": ">"}.get(bytes(data[offset:offset + 2]))
    if order is None:
        return 1
    try:
        ifd = offset + _unpack(order + "I", data, offset + 4)[0]
        (n,) = _unpack(order + "H", data, ifd)
        for k in range(n):
            tag, typ, _count = _unpack(order + "HHI", data, ifd + 2 + 12 * k)
            if tag == _ORIENT_TAG:
                value = _unpack(order + ("H" if typ == 3 else "I"), data, ifd + 10 + 12 * k)[0]
                # Values outside 1..8 are not defined by EXIF: the image is taken as stored.
                return value if 1 <= value <= 8 else 1
    except _Truncated:
        pass                # a damaged EXIF block says nothing about the pixels: as stored
    return 1


def _png(data):
    if data[12:16] != b"IHDR":
        raise _error_format("PNG", "its first chunk is not IHDR")
    w, h = _unpack(">II", data, 16)
    orientation, pos = 1, 8
    while pos + 8 <= len(data):             # eXIf, when present, precedes IDAT
        length, kind = _unpack(">I4s", data, pos)
        if kind == b"IDAT":
            break
        if kind == b"eXIf":
            orientation = _tiff_orientation(data[pos + 8:pos + 8 + length])
        pos += 12 + length
    return w, h, orientation


def _jpeg(data):
    pos, orientation = 2, 1
    while True:
        marker, = _unpack(">B", data, pos)
        if marker != 0xFF:
            raise _error_format("JPEG", "a segment does not start with a marker")
        kind, = _unpack(">B", data, pos + 1)
        if kind == 0xFF:                    # fill byte
            pos += 1
            continue
        if kind in (0x01, *range(0xD0, 0xD8)):   # markers without a length
            pos += 2
            continue
        length, = _unpack(">H", data, pos + 2)
        if kind == 0xE1 and data[pos + 4:pos + 10] == b"Exif\0\0":
            orientation = _tiff_orientation(data[pos + 10:pos + 2 + length])
        if 0xC0 <= kind <= 0xCF and kind not in (0xC4, 0xC8, 0xCC):     # SOFn (not DHT, JPG, DAC)
            h, w = _unpack(">HH", data, pos + 5)
            return w, h, orientation
        if kind in (0xD9, 0xDA):
            raise _error_format("JPEG", "no frame header before the image data")
        pos += 2 + length


def _bmp(data):
    (dib,) = _unpack("<I", data, 14)
    if dib == 12:
        w, h = _unpack("<hh", data, 18)
    else:
        w, h = _unpack("<ii", data, 18)
    return w, abs(h), 1                     # a negative height is a top-down bitmap


def _tiff(data):
    order = "<" if data[:2] == b"II" else ">"
    if _unpack(order + "H", data, 2)[0] != 42:
        raise _error_format("TIFF", "only classic TIFF is read, not BigTIFF")
    ifd = _unpack(order + "I", data, 4)[0]
    (n,) = _unpack(order + "H", data, ifd)
    size = {}
    for k in range(n):
        tag, typ = _unpack(order + "HH", data, ifd + 2 + 12 * k)
        if tag in (256, 257):
            size[tag] = _unpack(order + ("H" if typ == 3 else "I"), data, ifd + 10 + 12 * k)[0]
    if len(size) != 2:
        raise _error_format("TIFF", "its first directory has no ImageWidth/ImageLength")
    return size[256], size[257], _tiff_orientation(data)


def _pnm_tokens(data, count):
    """The first ``count`` whitespace-separated header fields after the magic, skipping comments."""
    tokens, pos = [], 2
    while len(tokens) < count:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if pos < len(data) and data[pos:pos + 1] == b"#":
            while pos < len(data) and data[pos:pos + 1] not in b"\r\n":
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace() and data[pos:pos + 1] != b"#":
            pos += 1
        if start == pos:
            raise _Truncated
        tokens.append(bytes(data[start:pos]))
    return tokens


def _pnm(data):
    w, h = _pnm_tokens(data, 2)
    if not (w.isdigit() and h.isdigit()):
        raise _error_format("PBM/PGM/PPM", "width and height are not numbers")
    return int(w), int(h), 1


def _pfm(data):
    w, h, _scale = _pnm_tokens(data, 3)
    if not (w.isdigit() and h.isdigit()):
        raise _error_format("PFM", "width and height are not numbers")
    return int(w), int(h), 1


def _webp(data):
    pos, size, orientation = 12, None, 1
    while pos + 8 <= len(data):
        kind, length = _unpack("<4sI", data, pos)
        body = pos + 8
        if kind == b"VP8X":
            w, h = (int.from_bytes(data[body + k:body + k + 3], "little") + 1 for k in (4, 7))
            size = size or (w, h)
        elif kind == b"VP8 " and size is None:
            if data[body + 3:body + 6] != b"\x9d\x01\x2a":
                raise _error_format("WebP", "bad VP8 start code")
            w, h = _unpack("<HH", data, body + 6)
            size = (w & 0x3FFF, h & 0x3FFF)
        elif kind == b"VP8L" and size is None:
            bits = _unpack("<I", data, body + 1)[0]
            size = ((bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1)
        elif kind == b"EXIF":
            exif = data[body:body + length]
            orientation = _tiff_orientation(exif[6:] if exif[:6] == b"Exif\0\0" else exif)
        pos = body + length + (length & 1)
    if size is None:
        raise _Truncated
    return (*size, orientation)


def _sniff(data):
    """``(format name, header parser)`` from the file's first bytes, or None."""
    head = bytes(data[:16])
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        return "PNG", _png
    if head.startswith(b"\xff\xd8\xff"):
        return "JPEG", _jpeg
    if head.startswith(b"BM"):
        return "BMP", _bmp
    if head[:4] in (b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"):
        return "TIFF", _tiff
    if head[:1] == b"P" and head[1:2] in b"123456" and len(head) > 2 and head[2:3].isspace():
        return "PBM/PGM/PPM", _pnm
    if head[:2] in (b"PF", b"Pf") and len(head) > 2 and head[2:3].isspace():
        return "PFM", _pfm
    if head[:4] == b"RIFF" and head[8:12] == b"WEBP":
        return "WebP", _webp
    return None


class _FormatError(Exception):
    def __init__(self, fmt, why):
        super().__init__(f"not a valid {fmt} file: {why}")


def _error_format(fmt, why):
    return _FormatError(fmt, why)


def read_header(data):
    """Format, size and orientation of an image file's bytes, from its header alone.

    Parameters
    ----------
    data : bytes-like
        The whole file (only the header is looked at).

    Returns
    -------
    fmt : str
        One of :data:`FORMATS`.
    width, height : int
        The size as displayed, i.e. after the orientation (5..8 swap width and height).
    orientation : int
        EXIF orientation 1..8 (1: as stored).

    Raises
    ------
    ValueError
        Not one of :data:`FORMATS`, or a header that is truncated or inconsistent; the message
        is one line.
    """
    sniffed = _sniff(data)
    if sniffed is None:
        raise ValueError(f"not an image file of a supported format ({', '.join(FORMATS)})")
    fmt, parse = sniffed
    try:
        w, h, orientation = parse(data)
    except _Truncated:
        raise ValueError(f"{fmt} file truncated within its header") from None
    except _FormatError as exc:
        raise ValueError(str(exc)) from None
    if orientation >= 5:
        w, h = h, w
    return fmt, int(w), int(h), orientation


@contextlib.contextmanager
def _captured_stderr():
    """Collect what native code writes to file descriptor 2 (libpng, libjpeg, libtiff, OpenCV's log).

    Yields a list that holds the captured text (one string) after the block.
    """
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    box = []
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield box
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            box.append(tmp.read().decode("utf-8", "replace"))


def _orient(image, orientation):
    """Apply an EXIF orientation, in the same steps as OpenCV's own ``ExifTransform``."""
    if orientation >= 5:
        image = np.swapaxes(image, 0, 1)
    flip = {2: (1,), 3: (0, 1), 4: (0,), 6: (1,), 7: (0, 1), 8: (0,)}.get(orientation, ())
    if flip:
        image = np.flip(image, flip)
    return np.ascontiguousarray(image)


def _to_8bit(image, path):
    """Samples as uint8 by the fixed rule of the module docstring."""
    if image.dtype == np.uint8:
        return image
    if image.dtype == np.uint16:
        # The high byte: a fixed rule, so the result never depends on the image's content.
        return (image >> 8).astype(np.uint8)
    if image.dtype in (np.float32, np.float64):
        if not np.isfinite(image).all():
            bad = int(np.count_nonzero(~np.isfinite(image)))
            raise _error(f"image {path} holds {bad} NaN or infinite sample(s); samples must be finite")
        return np.clip(np.rint(image * 255.0), 0, 255).astype(np.uint8)
    raise _error(f"image {path} has {image.dtype} samples; 8- or 16-bit unsigned or float samples are read")


def load(path, check_size=None):
    """An image file as 8-bit RGB ``(H, W, 3)`` or gray ``(H, W)``, by the rules of ``docs/cli.md``.

    Parameters
    ----------
    path : str
        Image file.
    check_size : callable, optional
        ``check_size(width, height)``, called with the header's (oriented) size before decoding;
        raises :class:`~heliovision.sw.cli.CommandError` when the command cannot take that size.

    Returns
    -------
    numpy.ndarray
        uint8, ``(H, W)`` for gray files, ``(H, W, 3)`` in RGB order for colour files (alpha is
        dropped), oriented as displayed.

    Raises
    ------
    heliovision.sw.cli.CommandError
        Unreadable file, unsupported format, a size outside the limits, undecodable data,
        non-finite samples or an unsupported sample type; one line of text.
    """
    import cv2

    from heliovision.sw.files import read_bounded

    data = read_bounded(path, MAX_FILE_BYTES, "image")
    try:
        fmt, w, h, orientation = read_header(data)
    except ValueError as exc:
        raise _error(f"cannot read image {path}: {exc}") from None
    if check_size is not None:          # the command's own limit first: its message is the more useful
        check_size(w, h)
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE and w * h <= MAX_PIXELS):
        raise _error(f"image {path} is {w}x{h}; images of 1..{MAX_SIDE} x 1..{MAX_SIDE} and at most "
                     f"{MAX_PIXELS:,} pixels are read")
    with _captured_stderr() as messages:
        try:
            # UNCHANGED: OpenCV neither converts colour nor depth nor orientation; this module does,
            # by one rule for every command.
            image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        except cv2.error:
            image = None
    if image is None:
        raise _error(f"cannot decode image {path}: {fmt} data truncated or corrupt")
    noise = messages[0] if messages else ""
    if fmt == "JPEG" and ("Premature end" in noise or "Corrupt JPEG data" in noise):
        # libjpeg fills what is missing with gray and only warns: refuse rather than guess pixels.
        raise _error(f"cannot decode image {path}: JPEG data truncated or corrupt")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if image.ndim == 3 and image.shape[2] == 2:         # gray + alpha
        image = image[..., 0]
    if image.ndim == 3 and image.shape[2] not in (3, 4):
        raise _error(f"image {path} has {image.shape[2]} channels; 1 (gray), 3 (colour) or 4 (with alpha) "
                     "are read")
    image = _to_8bit(image, path)
    if image.ndim == 3:
        image = np.ascontiguousarray(image[..., 2::-1])  # BGR(A) → RGB
    image = _orient(image, orientation)
    if (image.shape[1], image.shape[0]) != (w, h):
        raise _error(f"image {path}: the header says {w}x{h}, the data decode to "
                     f"{image.shape[1]}x{image.shape[0]}")
    return image


def load_gray(path, check_size=None):
    """An image file as 8-bit gray; colour through the sensor's RGB → gray (``docs/rgb2gray.md``).

    Parameters and errors as :func:`load`. Returns a uint8 ``(H, W)`` array.
    """
    from heliovision.hdl.model.rgb2gray import rgb2gray

    image = load(path, check_size)
    return rgb2gray(image) if image.ndim == 3 else image


def load_rgb(path, check_size=None):
    """An image file as 8-bit RGB; a gray file gives R = G = B.

    Parameters and errors as :func:`load`. Returns a uint8 ``(H, W, 3)`` array.
    """
    image = load(path, check_size)
    return np.ascontiguousarray(np.repeat(image[..., None], 3, -1)) if image.ndim == 2 else image
