"""The pixel stream: the one valid/ready frame stream every heliovision core consumes and produces.

See ``docs/pixel_stream.md``. A frame is ``width * height`` transfers in raster order. Each payload
carries the pixel and two markers: ``sof`` on the first pixel of a frame and ``eol`` on the last
pixel of every line. The end of a frame is the ``eol`` of its last line, known from the configured
geometry; cores check the markers against their ``width``/``height`` parameters.
"""

from amaranth.lib import data, stream
from amaranth.utils import ceil_log2

from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH


class PixelLayout(data.StructLayout):
    """Payload of a pixel stream: ``data`` (any shape), ``sof`` and ``eol`` markers.

    Parameters
    ----------
    shape : shape-castable
        Shape of one pixel, e.g. ``8`` for grayscale or :class:`RGBLayout` for colour.
    """

    def __init__(self, shape):
        super().__init__({"data": shape, "sof": 1, "eol": 1})


class RGBLayout(data.StructLayout):
    """24-bit colour pixel; ``r`` is the least significant byte of the flattened payload."""

    def __init__(self):
        super().__init__({"r": 8, "g": 8, "b": 8})


def pixel_stream(shape):
    """Stream signature of a pixel stream of the given pixel shape."""
    return stream.Signature(PixelLayout(shape))


def check_geometry(width, height, min_size=1):
    """Validate a frame geometry parameter and return the coordinate widths ``(xw, yw)``."""
    if not (min_size <= width <= MAX_WIDTH and min_size <= height <= MAX_HEIGHT):
        raise ValueError(
            f"frame {width}x{height} outside the supported {min_size}..{MAX_WIDTH} x "
            f"{min_size}..{MAX_HEIGHT}"
        )
    return max(1, ceil_log2(width)), max(1, ceil_log2(height))
