"""Colour classifier: eight HSV threshold boxes evaluated per pixel. Spec: ``docs/colour_class.md``."""

from amaranth import Cat, Module, Mux
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from heliovision.hdl.hsv import HSVLayout
from heliovision.hdl.model.colour_class import FIELDS, MAX_CLASSES
from heliovision.hdl.pipeline import Pipeline
from heliovision.hdl.pixel import pixel_stream


class ThresholdLayout(data.StructLayout):
    """Inclusive bounds of one class: ``h_lo, h_hi, s_lo, s_hi, v_lo, v_hi``, 8 bits each.

    ``h_lo > h_hi`` selects the hue range that wraps through 0 (``h ≥ h_lo or h ≤ h_hi``).
    """

    def __init__(self):
        super().__init__({name: 8 for name in FIELDS})


def thresholds_port():
    """Shape of the run-time threshold input: one :class:`ThresholdLayout` per class."""
    return data.ArrayLayout(ThresholdLayout(), MAX_CLASSES)


def class_match(t, px):
    """Combinational: does HSV pixel ``px`` lie in the box of threshold view ``t``."""
    h, s, v = px.h, px.s, px.v
    inner = (h >= t.h_lo) & (h <= t.h_hi)
    outer = (h >= t.h_lo) | (h <= t.h_hi)
    hue = Mux(t.h_lo <= t.h_hi, inner, outer)
    return hue & (s >= t.s_lo) & (s <= t.s_hi) & (v >= t.v_lo) & (v <= t.v_hi)


class ColourClassifier(wiring.Component):
    """8-bit class mask per HSV pixel, one register stage, 1 pixel per clock.

    Bit k of the output is set when class k is enabled and the pixel lies in its box. Thresholds
    and enables are sampled on every pixel; change them between frames. The pipeline stalls as a
    whole (:class:`heliovision.hdl.pipeline.Pipeline`); markers pass through unchanged.

    Attributes
    ----------
    i : In(pixel_stream(HSVLayout()))
    o : Out(pixel_stream(8))
    thresholds : In(ArrayLayout(ThresholdLayout(), 8))
    enable : In(8)
        Class enables; a disabled class never matches.
    """

    LATENCY = 1

    def __init__(self):
        super().__init__({
            "i": In(pixel_stream(HSVLayout())), "o": Out(pixel_stream(8)),
            "thresholds": In(thresholds_port()), "enable": In(MAX_CLASSES),
        })

    def elaborate(self, platform):
        m = Module()
        classify(m, self.i, self.o, self.thresholds, self.enable)
        return m


def classify(m, i, o, thresholds, enable):
    """Add the :class:`ColourClassifier` stage from stream ``i`` to stream ``o`` to module ``m``."""
    p = Pipeline(m, i, o)
    px = i.payload
    hits = Cat(class_match(thresholds[k], px.data) for k in range(MAX_CLASSES))
    p.output(data=hits & enable, sof=px.sof, eol=px.eol)
