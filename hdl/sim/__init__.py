"""Simulation-only parts: the external SRAM's behavioural model and the harnesses that wire it up.

Nothing here is synthesised; ``ZBT_SRAM`` is the hand-written Verilog a simulation of a harness must
compile alongside the generated Verilog, ``MULT18X18D`` that of a design with ECP5 multiplier
blocks (``heliovision.hdl.ecp5_multiplier``) and ``DSP48`` that of one with Virtex-4 DSP48 slices
(``heliovision.hdl.dsp48``).
"""

import pathlib

ZBT_SRAM = pathlib.Path(__file__).parent / "zbt_sram.v"
#: The board-level part: a ZBT SRAM with one shared data bus (``heliovision.hdl.sim.board``).
ZBT_DEVICE = pathlib.Path(__file__).parent / "zbt_device.v"
#: A model of the ECP5 multiplier block, in the modes ``heliovision.hdl.ecp5_multiplier`` uses.
MULT18X18D = pathlib.Path(__file__).parent / "mult18x18d.v"
#: A model of the Virtex-4 DSP48 slice, in the mode ``heliovision.hdl.dsp48`` uses.
DSP48 = pathlib.Path(__file__).parent / "dsp48.v"
