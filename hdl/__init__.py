"""Gateware of the heliovision sensor (Amaranth 0.5) and the golden models that define it.

RTL cores live in ``hdl/<core>.py``, their bit-exact numpy models in ``hdl/model/<core>.py``, their
specs in ``docs/<core>.md`` and their testbenches in ``tb/test_<core>.py``.
"""
