"""Products by constants as sums of shifted copies: logic instead of a multiplier block.

A multiplier is a fixed site on the chip; in the sensor, routing to and from one far away was the
slowest path twice (rgb2gray's weights, the correlator's row addresses, both on the ECP5).
"""

from amaranth import Value


def times(value, constant):
    """``value · constant`` for a constant ``constant ≥ 0``: a balanced sum of ``value`` shifted to
    the constant's set bits (popcount − 1 adders)."""
    terms = [Value.cast(value) << k for k in range(constant.bit_length()) if constant >> k & 1]
    if not terms:
        return Value.cast(0)
    while len(terms) > 1:
        terms = [a + b for a, b in zip(terms[0::2], terms[1::2])] + terms[len(terms) & ~1:]
    return terms[0]
