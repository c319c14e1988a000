"""Frame-size limits of every core, as plain constants: the command line imports them without Amaranth.

The feature word has a 10-bit x and a 9-bit y (``docs/harris.md``), so no core takes a frame wider
than 1024 or taller than 512 pixels.
"""

MAX_WIDTH = 1024
MAX_HEIGHT = 512
