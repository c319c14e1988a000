"""Verification and benchmarks of heliovision (pytest + cocotb)."""
