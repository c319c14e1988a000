"""Every core with the parameters ``make verilog`` and ``make lint`` build it with."""

from hdl.colour_class import ColourClassifier
from hdl.colour_pipeline import ColourPipeline
from hdl.frame_store import FrameStore
from hdl.harris import Harris
from hdl.hsv import RGBToHSV
from hdl.matcher import Matcher
from hdl.rank import RankTransform
from hdl.rgb2gray import RGBToGray
from hdl.sram import SRAMController
from hdl.ssd_group import SSDGroup
from hdl.streak import StreakFinder
from hdl.window import WindowGenerator

#: name → factory of the component at its default (paper) parameters.
CORES = {
    "rgb2gray": RGBToGray,
    "hsv": RGBToHSV,
    "colour_class": ColourClassifier,
    "streak": lambda: StreakFinder(width=640, height=480),
    "colour_pipeline": lambda: ColourPipeline(width=640, height=480),
    "window3": lambda: WindowGenerator(n=3, width=640, height=480),
    "window5": lambda: WindowGenerator(n=5, width=640, height=480),
    "harris": lambda: Harris(width=640, height=480),
    "rank": lambda: RankTransform(width=640, height=480),
    "sram_controller": SRAMController,
    "frame_store": lambda: FrameStore(width=640, height=480),
    "ssd_group": SSDGroup,
    "matcher": lambda: Matcher(width=640, height=480),
}
