"""Simulation-only parts: the external SRAM's behavioural model and the harnesses that wire it up.

Nothing here is synthesised; ``ZBT_SRAM`` is the hand-written Verilog a simulation of a harness must
compile alongside the generated Verilog.
"""

import pathlib

ZBT_SRAM = pathlib.Path(__file__).parent / "zbt_sram.v"
#: The board-level part: a ZBT SRAM with one shared data bus (``heliovision.hdl.sim.board``).
ZBT_DEVICE = pathlib.Path(__file__).parent / "zbt_device.v"
