"""Golden model of an SRAM controller port (spec: ``docs/sram.md``): a memory, in request order."""

import numpy as np


def port_reads(requests, memory):
    """Read data a port must return for ``requests``, applying its writes to ``memory`` in order.

    ``requests`` has fields ``addr``, ``data``, ``be`` (4-bit byte enables) and ``we``; ``memory`` is a
    dict from word address to value (missing words read as 0) and is updated in place.
    """
    out = []
    for addr, value, be, we in zip(requests["addr"], requests["data"], requests["be"], requests["we"]):
        addr = int(addr)
        if we:
            mask = sum(0xFF << (8 * k) for k in range(4) if (int(be) >> k) & 1)
            memory[addr] = (memory.get(addr, 0) & ~mask) | (int(value) & mask)
        else:
            out.append(memory.get(addr, 0))
    return np.array(out, dtype=np.int64)
