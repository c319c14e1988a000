"""The colour pipeline: RGB → HSV → class mask → streak records. Spec: ``docs/streak.md``."""

from amaranth import Module, Value
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.colour_class import ColourClassifier, classify, thresholds_port
from heliovision.hdl.hsv import HSVLayout, RGBToHSV, rgb_to_hsv
from heliovision.hdl.model.colour_class import MAX_CLASSES
from heliovision.hdl.pixel import RGBLayout, pixel_stream
from heliovision.hdl.streak import StreakLayout, find_streaks
from heliovision.hdl.tap import Observed

STATUS = ("frames", "frame_errors", "dropped", "error", "count", "overflow")


class ColourPipeline(wiring.Component):
    """:class:`RGBToHSV`, :class:`ColourClassifier` and :class:`~hdl.streak.StreakFinder` in a row (§V.A).

    The streak finder never stalls its input, so neither does the pipeline: ``i.ready`` is
    always high and one RGB pixel is taken per clock. Records leave on ``o``; the status outputs
    are the streak finder's.

    Parameters
    ----------
    width, height, depth : int
        As for :class:`StreakFinder`.
    products : str
        As for :class:`RGBToHSV`.

    Attributes
    ----------
    i : In(pixel_stream(RGBLayout()))
    o : Out(stream.Signature(StreakLayout))
    thresholds, enable : In
        As for :class:`ColourClassifier`.
    frames, frame_errors, dropped, error, count, overflow : Out
    clear : In(1)
        As for :class:`StreakFinder`.
    seen_hsv, seen_mask : Out(:class:`heliovision.hdl.tap.Observed`)
        The transfers of the HSV and class-mask images inside, for the sensor's image tap.
    """

    LATENCY = RGBToHSV.LATENCY + ColourClassifier.LATENCY

    def __init__(self, width=640, height=480, depth=16, products="fabric"):
        self.width, self.height, self.depth, self.products = width, height, depth, products
        super().__init__({
            "i": In(pixel_stream(RGBLayout())), "o": Out(stream.Signature(StreakLayout(width, height))),
            "thresholds": In(thresholds_port()), "enable": In(MAX_CLASSES),
            **{name: Out(1 if name == "error" else 32) for name in STATUS},
            "seen_hsv": Out(Observed()), "seen_mask": Out(Observed()), "clear": In(1),
        })

    def elaborate(self, platform):
        # The stages are added to this module (functions, not submodules): they share only streams.
        m = Module()
        hsv = pixel_stream(HSVLayout()).create()
        mask = pixel_stream(8).create()
        rgb_to_hsv(m, self.i, hsv, self.products)
        classify(m, hsv, mask, self.thresholds, self.enable)
        find_streaks(m, mask, self.o, self, self.width, self.height, self.depth)
        for seen, s in ((self.seen_hsv, hsv), (self.seen_mask, mask)):
            m.d.comb += [seen.valid.eq(s.valid & s.ready), seen.pixel.data.eq(Value.cast(s.payload.data)),
                         seen.pixel.sof.eq(s.payload.sof), seen.pixel.eol.eq(s.payload.eol)]
        return m
