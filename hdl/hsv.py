"""RGB → HSV conversion, 6-stage pipeline, 1 pixel per clock. Spec: ``docs/hsv.md``."""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from heliovision.hdl.ecp5_multiplier import check_products, ecp5_product
from heliovision.hdl.model.hsv import HUE_TABLE, SAT_TABLE, SHIFT
from heliovision.hdl.pipeline import Pipeline
from heliovision.hdl.pixel import RGBLayout, pixel_stream


class HSVLayout(data.StructLayout):
    """24-bit HSV pixel: ``h`` (0..255 over the full circle) is the least significant byte."""

    def __init__(self):
        super().__init__({"h": 8, "s": 8, "v": 8})


class RGBToHSV(wiring.Component):
    """Integer HSV as OpenCV's ``COLOR_RGB2HSV_FULL``, without dividers.

    Saturation and hue are products with reciprocals read from two 256-entry ROMs
    (``lib.memory``, synchronous read). Stages: (1) max, min, which channel is the max; (2)
    difference, hue numerator, ROM reads; (3) the ROM data registered; (4) products; (5) rounding;
    (6) hue wrap and output register. The whole pipeline stalls when ``o`` is not ready
    (:class:`heliovision.hdl.pipeline.Pipeline`). Markers pass through unchanged.

    Parameters
    ----------
    products : str
        ``"fabric"``: the products as ``*`` (a DSP48 each on the Virtex-4); ``"ecp5_dsp"``: each in
        an ECP5 ``MULT18X18D`` whose input and output registers are stages 4 and 5
        (:class:`heliovision.hdl.ecp5_multiplier.ECP5Multiplier`; for the ECP5 flow). Same values
        and latency.

    Attributes
    ----------
    i : In(pixel_stream(RGBLayout()))
    o : Out(pixel_stream(HSVLayout()))
    """

    LATENCY = 6

    def __init__(self, products="fabric"):
        check_products(products)
        self.products = products
        super().__init__({"i": In(pixel_stream(RGBLayout())), "o": Out(pixel_stream(HSVLayout()))})

    def elaborate(self, platform):
        m = Module()
        rgb_to_hsv(m, self.i, self.o, self.products)
        return m


def rgb_to_hsv(m, i, o, products="fabric"):
    """Add the :class:`RGBToHSV` pipeline from stream ``i`` to stream ``o`` to module ``m``.

    A function rather than a submodule so that the colour pipeline holds its stages in one module.
    """
    m.submodules.sat_rom = sat_rom = Memory(shape=20, depth=256, init=[int(x) for x in SAT_TABLE])
    m.submodules.hue_rom = hue_rom = Memory(shape=18, depth=256, init=[int(x) for x in HUE_TABLE])
    sat_rd, hue_rd = sat_rom.read_port(), hue_rom.read_port()
    p = Pipeline(m, i, o)
    px = i.payload
    r, g, b = px.data.r, px.data.g, px.data.b

    # Stage 1: max and min; ties choose R, then G (as the model's hue_numerator).
    gb_max, gb_min = Mux(g > b, g, b), Mux(g < b, g, b)
    r_max = r >= gb_max
    v, mn = Mux(r_max, r, gb_max), Mux(r <= gb_min, r, gb_min)
    s1 = p.stage(r=r, g=g, b=b, v=v, mn=mn, sel=Mux(r_max, 0, Mux(g >= b, 1, 2)), sof=px.sof, eol=px.eol)

    # Stage 2: difference and sextant numerator (signed, -255..1275); the ROMs are addressed from the
    # registered max and difference (their address does not follow the compares of stage 1 in one
    # cycle), and their data is registered in stage 3, so that the multipliers of stage 4 start from
    # flip-flops (block-RAM output is slow).
    d = Signal(8)
    m.d.comb += d.eq(s1.v - s1.mn)
    m.d.comb += [sat_rd.addr.eq(s1.v), hue_rd.addr.eq(d), sat_rd.en.eq(p.en), hue_rd.en.eq(p.en)]
    hn = Mux(s1.sel == 0, s1.g - s1.b, Mux(s1.sel == 1, s1.b - s1.r + 2 * d, s1.r - s1.g + 4 * d))
    s2 = p.stage(d=d, hn=hn, v=s1.v, sof=s1.sof, eol=s1.eol)

    # Stage 3: the ROM data registered.
    s3 = p.stage(d=s2.d, hn=s2.hn, v=s2.v, sat=sat_rd.data, hue=hue_rd.data, sof=s2.sof, eol=s2.eol)

    if products == "ecp5_dsp":
        s, h, s5 = _products_in_ecp5_blocks(m, p, s3)
    else:
        # Stage 4: the two products (one DSP multiply each); stage 5: round to nearest, ties up (the
        # arithmetic shift floors).
        half = 1 << (SHIFT - 1)
        s4 = p.stage(sp=s3.d * s3.sat, hp=s3.hn * s3.hue, v=s3.v, sof=s3.sof, eol=s3.eol)
        s5 = p.stage(s=(s4.sp + half) >> SHIFT, h=(s4.hp + half) >> SHIFT, v=s4.v, sof=s4.sof, eol=s4.eol)
        s, h = s5.s, s5.h

    # Stage 6: hue modulo 256 (its low byte) wraps the negative hues of magenta-red through 0.
    p.output(data=Cat(h[:8], s[:8], s5.v), sof=s5.sof, eol=s5.eol)
    assert p.latency == RGBToHSV.LATENCY


def _products_in_ecp5_blocks(m, p, s3):
    """Stages 4 and 5 as the input and output registers of two ``MULT18X18D``; returns S and H
    rounded (expressions of stage 5, at most 20 bits) and stage 5.

    Only the output bytes matter, bits 12…19 of each rounded sum, so each product is needed modulo
    2²⁰: a table value t (20 or 18 bits, wider than the block's signed 18) is split at bit 17,
    ``x · t ≡ x · t[:17] + ((x mod 8) · t[17:] mod 8) · 2¹⁷``, the first term in the block and the
    3-bit second beside it in the fabric. The rounding then shares a cycle with the output register:
    the product leaves its block from a register (timing).
    """
    products, highs = [], {}
    for name, x, table in (("sat", s3.d, s3.sat), ("hue", s3.hn, s3.hue)):
        products.append(ecp5_product(m, f"{name}_product", x, table[:17], p.en, p.en))
        highs[f"{name}_high"] = (x[:3] * table[17:])[:3]
    s4 = p.stage(**highs, v=s3.v, sof=s3.sof, eol=s3.eol)
    s5 = p.stage(sat_high=s4.sat_high, hue_high=s4.hue_high, v=s4.v, sof=s4.sof, eol=s4.eol)
    half = 1 << (SHIFT - 1)
    s, h = ((product[:20] + (high << 17) + half)[:20] >> SHIFT
            for product, high in zip(products, (s5.sat_high, s5.hue_high)))
    return s, h, s5
