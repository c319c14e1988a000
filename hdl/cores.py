"""Every core with the parameters ``make verilog`` and ``make lint`` build it with."""

from hdl.rgb2gray import RGBToGray
from hdl.window import WindowGenerator

#: name → factory of the component at its default (paper) parameters.
CORES = {
    "rgb2gray": RGBToGray,
    "window3": lambda: WindowGenerator(n=3, width=640, height=480),
    "window5": lambda: WindowGenerator(n=5, width=640, height=480),
}
