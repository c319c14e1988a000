"""Bit-exact numpy golden models, one module per core, written from the specs in ``docs/``.

They import nothing from Amaranth so that software (and the fast sensor backend) can run them.
"""
