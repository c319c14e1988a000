"""Every core with the parameters ``make verilog`` and ``make lint`` build it with."""

from heliovision.hdl.camera import CameraIngress
from heliovision.hdl.colour_class import ColourClassifier
from heliovision.hdl.colour_pipeline import ColourPipeline
from heliovision.hdl.frame_store import FrameStore
from heliovision.hdl.harris import Harris
from heliovision.hdl.hsv import RGBToHSV
from heliovision.hdl.matcher import Matcher
from heliovision.hdl.rank import RankTransform
from heliovision.hdl.reframe import Reframer
from heliovision.hdl.rgb2gray import RGBToGray
from heliovision.hdl.sensor import VisionSensor
from heliovision.hdl.sram import SRAMController
from heliovision.hdl.ssd_group import SSDGroup
from heliovision.hdl.streak import StreakFinder
from heliovision.hdl.tap import ImageTap
from heliovision.hdl.window import WindowGenerator

#: name → factory of the component at its default (paper) parameters.
CORES = {
    "camera": lambda: CameraIngress(width=640, height=480),
    "reframe": lambda: Reframer(width=640, height=480),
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
    "tap": lambda: ImageTap(height=480),
    "sensor": lambda: VisionSensor(width=640, height=480),
}
