"""Simulation-only parts: the external SRAM's behavioural model and the harnesses that wire it up.

Nothing here is synthesised; ``ZBT_SRAM`` is the hand-written Verilog a simulation of a harness must
compile alongside the generated Verilog, and ``MULT18X18D`` that of a design with ECP5 multiplier
blocks (``heliovision.hdl.ecp5_multiplier``).
"""

import pathlib

ZBT_SRAM = pathlib.Path(__file__).parent / "zbt_sram.v"
#: The board-level part: a ZBT SRAM with one shared data bus (``heliovision.hdl.sim.board``).
ZBT_DEVICE = pathlib.Path(__file__).parent / "zbt_device.v"
#: A model of the ECP5 multiplier block, in the modes ``heliovision.hdl.ecp5_multiplier`` uses.
MULT18X18D = pathlib.Path(__file__).parent / "mult18x18d.v"
