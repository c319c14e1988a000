"""The square of a byte difference in one ECP5 sysDSP multiplier, with the block's own registers.

On the ECP5, Yosys's ``synth_ecp5`` maps a product to a ``MULT18X18D`` with its registers unused, and
nextpnr places the fabric registers on either side of it anywhere: in the whole sensor, whose 142
multipliers fill most of the device's DSP sites, the route from a register to a distant multiplier
and back took two thirds of a 15.5 ns path. This component instantiates the block with its input,
pipeline and output registers on, so that each route from and to the fabric has a cycle of its own.
It is for the ECP5 flow (``make pnr``); simulations compile ``MULT18X18D`` from
``heliovision.hdl.sim.MULT18X18D`` (a model of the subset used here).
"""

from amaranth import ClockSignal, Instance, Module, ResetSignal, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

#: The block's registers this uses, each on clock 0 with its own clock enable (``en`` bit k is CEk).
_REGISTERS = {"REG_INPUTA": 0, "REG_INPUTB": 0, "REG_PIPELINE": 1, "REG_OUTPUT": 2}


class ECP5Square(wiring.Component):
    """``square = d · d`` three cycles after ``d``, through three registers inside a ``MULT18X18D``.

    Behaves as three fabric registers in a row: ``en[0]`` loads ``d`` into the input registers,
    ``en[1]`` the product into the pipeline register, ``en[2]`` that into the output register, which
    drives ``square``. The synchronous reset clears all three, as it would fabric registers.

    Attributes
    ----------
    d : In(signed(9))
        A difference of two bytes, −255…255.
    en : In(3)
        Clock enables of the input, pipeline and output registers.
    square : Out(16)
        ``d²`` (at most 65,025), from the output register.
    """

    d: In(signed(9))
    en: In(3)
    square: Out(16)

    def elaborate(self, platform):
        m = Module()
        a = Signal(signed(18))
        p = Signal(36)
        m.d.comb += [a.eq(self.d), self.square.eq(p[:16])]
        ports = {f"i_{port}{k}": a[k] for port in "AB" for k in range(18)}
        ports.update({f"i_C{k}": 0 for k in range(18)})
        ports.update({f"o_P{k}": p[k] for k in range(36)})
        ports.update({"i_SIGNEDA": 1, "i_SIGNEDB": 1, "i_SOURCEA": 0, "i_SOURCEB": 0,
                      "i_CLK0": ClockSignal(), "i_CLK1": 0, "i_CLK2": 0, "i_CLK3": 0,
                      "i_CE0": self.en[0], "i_CE1": self.en[1], "i_CE2": self.en[2], "i_CE3": 0,
                      "i_RST0": ResetSignal(), "i_RST1": 0, "i_RST2": 0, "i_RST3": 0})
        params = {"p_REG_INPUTC_CLK": "NONE", "p_GSR": "DISABLED", "p_RESETMODE": "SYNC",
                  "p_MULT_BYPASS": "DISABLED", "p_CAS_MATCH_REG": "FALSE", "p_SOURCEB_MODE": "B_SHIFT"}
        for reg, ce in _REGISTERS.items():
            params.update({f"p_{reg}_CLK": "CLK0", f"p_{reg}_CE": f"CE{ce}", f"p_{reg}_RST": "RST0"})
        m.submodules.mult = Instance("MULT18X18D", **params, **ports)
        return m
