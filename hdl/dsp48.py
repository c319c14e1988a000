"""Four byte differences in one Virtex-4 DSP48: its 48-bit adder split into 9-bit fields.

A difference of two bytes costs 9 LUTs of carry chain in the fabric, and the correlator forms
``8 · lanes`` of them per cycle in each group: 288 LUTs per 4-lane group, a fifth of the group. The
DSP48's adder computes ``P = C − A:B``; with ``a + 256`` in the 9-bit fields of ``C`` and ``b`` in those
of ``A:B``, each field's result ``a − b + 256`` lies in 1 … 511, so no borrow leaves a field and one
block forms four differences. It is for the Virtex-4 flow (``make synth``, ``make ise``); simulations
compile ``DSP48`` from ``heliovision.hdl.sim.DSP48`` (a model of the mode used here).
"""

from amaranth import Cat, ClockSignal, Const, Instance, Module, ResetSignal, Signal
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

#: Differences one block forms: four 9-bit fields fill the 36 bits of its ``A:B`` operand.
LANES = 4
#: OPMODE: X = A:B, Y = 0, Z = C (with SUBTRACT, P = C − A:B).
OPMODE_C_MINUS_AB = 0b011_00_11


class DSP48Differences(wiring.Component):
    """``d[k] = a[k] − b[k] + 256`` for four pairs of bytes, registered in one DSP48's output register.

    The operands enter the block unregistered (they come from registers); ``en`` is the output
    register's clock enable and the domain's reset (if it has one) its synchronous reset, as for a
    fabric register.
    The result is the 9-bit two's-complement difference with its top bit inverted: the biased value
    ``a − b + 256`` in 1 … 511, which can address a table directly.

    Attributes
    ----------
    a, b : In(data.ArrayLayout(8, 4))
    en : In(1)
    d : Out(data.ArrayLayout(9, 4))
        ``a[k] − b[k] + 256``, a cycle after ``en``.
    """

    def __init__(self):
        super().__init__({"a": In(data.ArrayLayout(8, LANES)), "b": In(data.ArrayLayout(8, LANES)),
                          "en": In(1), "d": Out(data.ArrayLayout(9, LANES))})

    def elaborate(self, platform):
        m = Module()
        c = Cat(*(Cat(self.a[k], Const(1, 1)) for k in range(LANES)))          # a + 256 per field
        ab = Cat(*(Cat(self.b[k], Const(0, 1)) for k in range(LANES)))         # b per field
        p = Signal(48)
        m.d.comb += self.d.eq(p[:9 * LANES])
        m.submodules.dsp = Instance(
            "DSP48",
            p_AREG=0, p_BREG=0, p_CREG=0, p_MREG=0, p_PREG=1, p_CARRYINREG=0, p_CARRYINSELREG=0,
            p_OPMODEREG=0, p_SUBTRACTREG=0, p_B_INPUT="DIRECT", p_LEGACY_MODE="NONE",
            i_A=ab[18:36], i_B=ab[:18], i_C=c, i_BCIN=0, i_PCIN=0, i_CARRYIN=0, i_CARRYINSEL=0,
            i_OPMODE=OPMODE_C_MINUS_AB, i_SUBTRACT=1, o_P=p,
            i_CLK=ClockSignal(), i_CEP=self.en, i_RSTP=ResetSignal(allow_reset_less=True),
            **{f"i_{port}": 0 for port in ("CEA", "CEB", "CEC", "CEM", "CECARRYIN", "CECINSUB", "CECTRL",
                                          "RSTA", "RSTB", "RSTC", "RSTM", "RSTCARRYIN", "RSTCTRL")})
        return m
