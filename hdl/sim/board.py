"""A core's SRAM pins on a simulated board: the generated Verilog wrapped with the ZBT part's model.

Amaranth lets an I/O port be used once, so the shared data bus between the core's I/O buffers
(``hdl/zbt.py``) and the part (``hdl/sim/zbt_device.v``) is made one level up, in a Verilog module
written from the core's own port list: every port of the core passes through, except the ``sram_*``
pins, which meet the part's; its ``faults`` count is the output ``sram_faults``.
"""

import re

from heliovision.hdl.zbt import PINS

#: The part's pins; the core's port for pin ``p`` is ``sram_<p>``: :data:`heliovision.hdl.zbt.PINS`,
#: the active-low controls (all but address and data) with ``_n``.
DEVICE_PINS = tuple(p if p in ("a", "dq") else f"{p}_n" for p in PINS)

_PORT = re.compile(r"^\s*(input|output|inout)\s+(\[[^\]]+\]\s*)?\\?([\w$.]+)\s*;", re.M)


def ports(verilog, module):
    """``[(direction, range, name)]`` of ``module``'s ports in a Verilog text written by Amaranth."""
    start = re.search(rf"^module\s+\\?{re.escape(module)}\s*\(", verilog, re.M)
    if not start:
        raise ValueError(f"no module {module} in the Verilog")
    end = verilog.index("endmodule", start.end())
    header = verilog[start.end():verilog.index(");", start.end())]
    names = [n.strip().lstrip("\\") for n in header.replace("\n", " ").split(",")]
    decls = {m.group(3): (m.group(1), (m.group(2) or "").strip()) for m in _PORT.finditer(verilog, start.end(), end)}
    return [(decls[n][0], decls[n][1], n) for n in names]


def with_zbt_device(verilog, core, addr_bits):
    """``(top, text)``: the Verilog of module ``top = <core>_board``, ``core`` (in ``verilog``) with its
    SRAM pins on a ``zbt_device`` of ``addr_bits`` address bits."""
    found = ports(verilog, core)
    wanted = {f"sram_{p}" for p in DEVICE_PINS}
    missing = wanted - {name for _, _, name in found}
    if missing:
        raise ValueError(f"{core} lacks the SRAM pins {sorted(missing)}")
    outer = [(d, r, n) for d, r, n in found if n not in wanted]
    lines = [f"// {core} with its SRAM pins on the ZBT part's model (written by heliovision.hdl.sim.board).",
             f"module {core}_board({', '.join(n for _, _, n in outer)}, sram_faults);"]
    lines += [f"  {d} {r + ' ' if r else ''}{n};" for d, r, n in outer]
    lines.append("  output [31:0] sram_faults;")
    widths = {n: r for _, r, n in found}
    lines += [f"  wire {widths[n] + ' ' if widths[n] else ''}{n};" for n in sorted(wanted)]
    lines.append(f"  {core} core ({', '.join(f'.{n}({n})' for _, _, n in found)});")
    device = ", ".join([".clk(clk)", *(f".{p}(sram_{p})" for p in DEVICE_PINS), ".faults(sram_faults)"])
    lines.append(f"  zbt_device #(.ADDR_BITS({addr_bits})) part ({device});")
    lines.append("endmodule")
    return f"{core}_board", "\n".join(lines) + "\n"
