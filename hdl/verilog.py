"""Reproducible Verilog from Amaranth components (no source locations, fixed module names)."""

from amaranth.back import verilog


def to_verilog(component, name):
    """Verilog text of ``component`` with top module ``name``; same input → same bytes."""
    return verilog.convert(component, name=name, emit_src=False, strip_internal_attrs=True)
