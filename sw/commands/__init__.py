"""Subcommands of the ``heliovision`` command line, one module per command.

Each module defines ``NAME``, ``HELP``, ``add_arguments(parser)``, ``run(args) -> dict`` and
``text(result) -> str``. ``run`` returns the JSON object printed by ``--json``; ``text`` renders the
same object for people. Bad input raises :class:`heliovision.sw.cli.CommandError`.
"""

COMMANDS = [
    "verilog",
    "ise",
    "similarity",
    "calibrate",
    "features",
    "segment",
    "match",
    "regs",
    "sensor",
    "drift",
    "track",
    "demo",
]
