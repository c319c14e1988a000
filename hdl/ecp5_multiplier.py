"""A signed 18 × 18 product in one ECP5 sysDSP multiplier, with the block's own registers.

On the ECP5, Yosys's ``synth_ecp5`` maps a product to a ``MULT18X18D`` with its registers unused, and
nextpnr places the fabric registers on either side of it anywhere: in the whole sensor, whose
multipliers fill most of the device's DSP sites, the route from a register to a distant multiplier
and back took two thirds of a 15.5 ns path. This component instantiates the block with its input
and output registers on (and, if asked, its pipeline register), so that each route from and to the
fabric has a cycle of its own. It is for the ECP5 flow (``make pnr``); simulations compile
``MULT18X18D`` from ``heliovision.hdl.sim.MULT18X18D`` (a model of the subset used here).
"""

from amaranth import Cat, ClockSignal, Instance, Module, ResetSignal, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

#: Ways a core forms its products (``products=…`` of HSV, Harris and the dispatcher): ``*`` in the
#: fabric (a DSP48 each on the Virtex-4), or :class:`ECP5Multiplier` blocks for the ECP5 flow.
PRODUCTS = ("fabric", "ecp5_dsp")


def check_products(products):
    """Raise ``ValueError`` unless ``products`` is one of :data:`PRODUCTS`."""
    if products not in PRODUCTS:
        raise ValueError(f"products must be one of {', '.join(PRODUCTS)}, not {products!r}")


def ecp5_product(m, name, a, b, first, second):
    """``a · b`` through an :class:`ECP5Multiplier` (no pipeline register) added to ``m`` as ``name``:
    the operands load where ``first`` is high, the product where ``second`` is; returns the product."""
    m.submodules[name] = block = ECP5Multiplier(pipeline=False)
    m.d.comb += [block.a.eq(a), block.b.eq(b), block.en.eq(Cat(first, second))]
    return block.p


class ECP5Multiplier(wiring.Component):
    """``p = a · b`` (signed) through two or three registers inside a ``MULT18X18D``.

    Behaves as fabric registers in a row: ``en[0]`` loads ``a`` and ``b`` into the input registers,
    then, with ``pipeline``, ``en[1]`` the product into the pipeline register, and the last enable
    bit that (or the product) into the output register, which drives ``p``. The synchronous reset
    clears them all, as it would fabric registers.

    Parameters
    ----------
    pipeline : bool
        Use the pipeline register: three cycles from ``a``, ``b`` to ``p`` instead of two.

    Attributes
    ----------
    a, b : In(signed(18))
    en : In(3) with ``pipeline``, else In(2)
        Clock enables of the input, (pipeline,) and output registers.
    p : Out(signed(36))
        ``a · b``, from the output register.
    """

    def __init__(self, pipeline=True):
        self.pipeline = pipeline
        super().__init__({"a": In(signed(18)), "b": In(signed(18)), "en": In(3 if pipeline else 2),
                          "p": Out(signed(36))})

    def elaborate(self, platform):
        m = Module()
        p = Signal(36)
        m.d.comb += self.p.eq(p)
        ports = {f"i_{port}{k}": value[k] for port, value in (("A", self.a), ("B", self.b)) for k in range(18)}
        ports.update({f"i_C{k}": 0 for k in range(18)})
        ports.update({f"o_P{k}": p[k] for k in range(36)})
        ports.update({"i_SIGNEDA": 1, "i_SIGNEDB": 1, "i_SOURCEA": 0, "i_SOURCEB": 0,
                      "i_CLK0": ClockSignal(), "i_CLK1": 0, "i_CLK2": 0, "i_CLK3": 0,
                      "i_CE0": self.en[0], "i_CE1": self.en[1], "i_CE2": self.en[2] if self.pipeline else 0,
                      "i_CE3": 0, "i_RST0": ResetSignal(), "i_RST1": 0, "i_RST2": 0, "i_RST3": 0})
        params = {"p_REG_INPUTC_CLK": "NONE", "p_GSR": "DISABLED", "p_RESETMODE": "SYNC",
                  "p_MULT_BYPASS": "DISABLED", "p_CAS_MATCH_REG": "FALSE", "p_SOURCEB_MODE": "B_SHIFT"}
        # Each register on clock 0 with its own clock enable (en bit k is CEk).
        registers = {"REG_INPUTA": 0, "REG_INPUTB": 0}
        registers.update({"REG_PIPELINE": 1, "REG_OUTPUT": 2} if self.pipeline else {"REG_OUTPUT": 1})
        if not self.pipeline:
            params["p_REG_PIPELINE_CLK"] = "NONE"
        for reg, ce in registers.items():
            params.update({f"p_{reg}_CLK": "CLK0", f"p_{reg}_CE": f"CE{ce}", f"p_{reg}_RST": "RST0"})
        m.submodules.mult = Instance("MULT18X18D", **params, **ports)
        return m
