"""cocotb drivers for valid/ready streams: a source, a sink, seeded pause patterns and one run loop.

All streams of a testbench are serviced by one coroutine, once per clock edge: it first samples the
handshake of the edge (at ``RisingEdge`` both simulators show the values the DUT sampled, before the
edge's register updates) and then drives the values for the next edge.
Per-cycle work is a few attribute reads; payloads are packed before and unpacked after the run
(:mod:`heliovision.hdl.sim.payload`).
"""

import numpy as np
from cocotb.triggers import RisingEdge

#: Named pause patterns: fraction of idle cycles on a source / not-ready cycles on a sink, and burst
#: length (idle cycles come in runs of 1..burst).
PATTERNS = {
    "none": (0.0, 1),
    "light": (0.1, 1),
    "random": (0.3, 1),
    "bursty": (0.3, 40),
    "heavy": (0.7, 4),
    "starved": (0.95, 400),        # a consumer that hardly reads: for overflow tests
    "stalled": (0.99, 3000),       # one that stops for thousands of cycles: across frame ends
    "closed": (1.0, 3000),         # closed for the first 3,000 cycles of each period, then always open
}


def pauses(pattern, cycles, seed):
    """Boolean array, True where the stream pauses in that cycle, from a named pattern and a seed."""
    prob, burst = PATTERNS[pattern]
    rng = np.random.default_rng(seed)
    if prob == 0.0:
        return np.zeros(cycles, dtype=bool)
    if prob == 1.0:
        return np.arange(cycles) < burst
    if burst == 1:
        return rng.random(cycles) < prob
    # Alternating runs: active runs with mean burst*(1-p)/p, pause runs of 1..burst.
    out = np.zeros(cycles, dtype=bool)
    pos = 0
    while pos < cycles:
        pos += int(rng.geometric(prob / (burst * (1 - prob) / 2 + prob)))
        run = int(rng.integers(1, burst + 1))
        out[pos:pos + run] = True
        pos += run
    return out


class Source:
    """Drives ``<name>__valid``/``__payload`` from a list of packed words, honouring ``__ready``.

    Pauses start only between words: an offered word stays on the bus until it is taken. ``gate``,
    if given, is called with the index of the next word and holds it back while it returns false
    (e.g. a frame's feature records until that frame's pixels have been sent).
    """

    def __init__(self, dut, name, words, pause, gate=None):
        self.valid = getattr(dut, f"{name}__valid")
        self.ready = getattr(dut, f"{name}__ready")
        self.payload = getattr(dut, f"{name}__payload")
        self.words, self.pause, self.gate = list(words), pause, gate
        self.sent, self._driving, self._taken = 0, False, False
        self.first = None                   # cycle of the first transfer
        self.cycles = []                    # cycle of every transfer
        self.valid.value = 0

    @property
    def done(self):
        return self.sent == len(self.words)

    def sample(self, cycle):
        self._taken = self._driving and bool(self.ready.value)
        if self._taken:
            self.sent += 1
            self.first = cycle if self.first is None else self.first
            self.cycles.append(cycle)

    def drive(self, cycle):
        if self._driving and not self._taken:
            return                      # a stream may not withdraw or change an offered word
        drive = (self.sent < len(self.words) and not self.pause[cycle % len(self.pause)]
                 and (self.gate is None or self.gate(self.sent)))
        if drive:
            self.payload.value = self.words[self.sent]
        if drive != self._driving:
            self.valid.value = int(drive)
            self._driving = drive


class ProtocolError(AssertionError):
    """A stream broke the valid/ready rule: the message names the stream and the cycle."""


class Sink:
    """Collects ``<name>__payload`` words on handshakes, driving ``__ready`` from a pause pattern.

    ``expect`` is the number of words to wait for, or ``(predicate, n)``: wait until ``n`` words
    satisfy ``predicate(word)`` (e.g. end-of-frame records when the word count is not known).

    It is also the protocol monitor of the producer: once ``valid`` is up it must stay up, with the
    same ``payload``, until the transfer, and ``valid`` is never X or Z after reset; a violation
    raises :class:`ProtocolError` with the cycle.
    """

    def __init__(self, dut, name, pause, expect):
        self.name = name
        self.valid = getattr(dut, f"{name}__valid")
        self.ready = getattr(dut, f"{name}__ready")
        self.payload = getattr(dut, f"{name}__payload")
        self.pause = pause
        self.until, self.expect = expect if isinstance(expect, tuple) else (None, expect)
        self.matched = 0
        self.words, self._ready = [], False
        self._held = None                   # payload offered but not taken at the last edge
        self.first = None                   # cycle of the first transfer
        self.cycles = []                    # cycle of every transfer
        self.ready.value = 0

    @property
    def done(self):
        return (self.matched if self.until else len(self.words)) >= self.expect

    def sample(self, cycle):
        try:
            valid = bool(self.valid.value)
        except ValueError:
            raise ProtocolError(f"{self.name}: valid is {self.valid.value} at cycle {cycle}") from None
        if self._held is not None:
            if not valid:
                raise ProtocolError(f"{self.name}: valid withdrawn before the transfer at cycle {cycle}")
            if int(self.payload.value) != self._held:
                raise ProtocolError(f"{self.name}: payload changed before the transfer at cycle {cycle}")
        if self._ready and valid:
            word = int(self.payload.value)
            self.words.append(word)
            if self.until:
                self.matched += bool(self.until(word))
            self.first = cycle if self.first is None else self.first
            self.last = cycle
            self.cycles.append(cycle)
        self._held = int(self.payload.value) if valid and not self._ready else None

    def drive(self, cycle):
        ready = not self.pause[cycle % len(self.pause)]
        if ready != self._ready:
            self.ready.value = int(ready)
            self._ready = ready


async def run(clk, sources, sinks, timeout, settle=0, limit=None, until=None):
    """Service the streams until every source is drained, every sink has its words and ``until()``
    (if given: e.g. a count of done pulses) is true.

    Returns the number of cycles taken. Raises ``TimeoutError`` after ``timeout`` cycles, naming the
    progress of every stream, so that a hang is a clear failure, not a stuck simulation.
    Runs ``settle`` further cycles at the end so that sinks can show extra, unexpected words.
    With ``limit``, returns after that many cycles whatever the progress (e.g. to reset mid-traffic).
    """
    edge = RisingEdge(clk)
    streams = [*sources, *sinks]
    cycle, tail = 0, None
    while True:
        await edge
        for s in streams:
            s.sample(cycle)
        if tail is None and all(s.done for s in streams) and (until is None or until()):
            tail = cycle + settle
        if (tail is not None and cycle >= tail) or cycle == limit:
            break
        if cycle >= timeout:
            progress = [f"source sent {s.sent}/{len(s.words)}" for s in sources]
            progress += [f"sink got {len(s.words)}/{s.expect}" for s in sinks]
            progress += [] if until is None or until() else [f"{until.__doc__ or 'until()'} not reached"]
            raise TimeoutError(f"streams stalled after {cycle} cycles: {'; '.join(progress)}")
        cycle += 1
        for s in streams:
            s.drive(cycle)
    return cycle
