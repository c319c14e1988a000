"""Free-running simulation: a generated Verilog harness streams files through a core at full speed.

Python writes each input stream to a file, starts one simulator process and reads back what the
core produced; no Python runs per clock edge. The harness (:func:`harness_verilog`) is derived from
the core's signature:

* every stream the core consumes gets a **source** that reads binary big-endian records, the word
  in whole bytes preceded, for every source but the first, by a 64-bit gate, and offers them by the
  stream rule (``valid`` stays up, ``payload`` stays put until the transfer); a word
  is held back until the first source has sent ``gate`` words (e.g. a frame's features after its
  pixels);
* every stream it produces gets a **sink** that writes binary ``(word, cycle)`` records (``%u``:
  little-endian 32-bit words, least significant first) and checks the
  producer's side of the rule (a withdrawn ``valid`` or a changed ``payload`` is counted and logged
  with its cycle), and ``X`` on a handshake after reset;
* other inputs are constant for the run (``inputs``); other outputs are written at the end
  (``counters``), and one-bit outputs named in ``events`` are logged, with chosen companions, on
  every cycle they are high;
* seeded idle cycles on every source and back-pressure on every sink come from per-stream
  xorshift generators inside the harness (``pause``: out of 256).

The run ends when every source is drained and ``until`` (a Verilog expression over the harness's
counters: ``<sink>_marked``, ``<sink>_count``, ``<event>_count`` and the core's outputs) reaches
``target`` (each expression its own), ``settle`` cycles later; or at ``max_cycles``, reported as a
timeout. The same harness
runs under Icarus (its own clock) and Verilator (a small C++ main that toggles the clock).
"""

import dataclasses
import hashlib
import os
import pathlib
import subprocess
import tempfile
import time

from amaranth.hdl import Shape
from amaranth.lib import stream, wiring

from heliovision.hdl.sim import cache, simulators
from heliovision.hdl.sim.progress import Progress

TOP = "hv_harness"
RESET_CYCLES = 4
PROGRESS_EVERY = 1 << 17

_MAIN_CPP = """\
#include <memory>
#include "verilated.h"
#include "Vhv_harness.h"

// The clock is the only thing C++ drives; everything else happens in the Verilog harness.
int main(int argc, char** argv) {
    const std::unique_ptr<VerilatedContext> ctx{new VerilatedContext};
    ctx->commandArgs(argc, argv);
#if VM_TRACE
    ctx->traceEverOn(true);
#endif
    const std::unique_ptr<Vhv_harness> top{new Vhv_harness{ctx.get()}};
    top->clk = 0;
    top->eval();
    while (!ctx->gotFinish()) {
        ctx->timeInc(5);
        top->clk = 1;
        top->eval();
        ctx->timeInc(5);
        top->clk = 0;
        top->eval();
    }
    top->final();
    return 0;
}
"""


class SimulationError(RuntimeError):
    """A build or a run failed; the message ends with the last lines of the tool's log."""


@dataclasses.dataclass(frozen=True)
class Ports:
    """The core's ports as the harness sees them: name → width, by kind."""

    sources: dict
    sinks: dict
    inputs: dict
    outputs: dict


def ports(component):
    """:class:`Ports` of a ``wiring.Component``: streams by direction, other ports by flow."""
    sources, sinks, inputs, outputs = {}, {}, {}, {}
    for name, member in component.signature.members.items():
        if member.is_port:
            (inputs if member.flow == wiring.In else outputs)[name] = Shape.cast(member.shape).width
        elif isinstance(member.signature, stream.Signature):
            width = Shape.cast(member.signature.members["payload"].shape).width
            (sources if member.flow == wiring.In else sinks)[name] = width
        else:
            raise TypeError(f"port {name!r}: only streams and plain ports can be free-run; wrap the core "
                            "in a harness component (heliovision.hdl.sim.harness)")
    return Ports(sources, sinks, inputs, outputs)


def _vec(width):
    return f"[{width - 1}:0] " if width > 1 else ""


def _pad(width):
    """Zero bits that fill a payload of ``width`` bits to whole 32-bit words, as Verilog concatenation."""
    pad = -width % 32
    return f"{pad}'d0, " if pad else ""


def _record_bits(width, gated):
    """Bits of one source record: the word in whole bytes (the first source reads only these, so
    that a pixel costs the simulator two or four bytes), after a 64-bit gate for the others."""
    return 8 * ((width + 7) // 8) + (64 if gated else 0)


def _write_records(path, words, width, gated):
    """A source file from ``(word, gate)`` pairs or plain words (gate 0)."""
    import numpy as np

    values = np.asarray([w[0] if isinstance(w, tuple) else w for w in words], np.uint64)
    nbytes = (width + 7) // 8
    body = values.astype(">u8").view(np.uint8).reshape(-1, 8)[:, 8 - nbytes:]
    if gated:
        gates = np.asarray([w[1] if isinstance(w, tuple) else 0 for w in words], np.uint64)
        body = np.concatenate([gates.astype(">u8").view(np.uint8).reshape(-1, 8), body], axis=1)
    elif any(isinstance(w, tuple) and w[1] for w in words):
        raise ValueError("the first source cannot be gated: the gates count its transfers")
    np.ascontiguousarray(body).tofile(path)


def _read_records(path, width):
    """A sink file as ``(cycles, words)``: records of ``width`` bits plus a 64-bit cycle."""
    import numpy as np

    n = (width + 31) // 32
    raw = np.fromfile(path, "<u4").reshape(-1, n + 2).astype(np.uint64)
    cycles = (raw[:, n] | (raw[:, n + 1] << np.uint64(32))).astype(np.int64).tolist()
    if n <= 2:
        lo = raw[:, 0] | (raw[:, 1] << np.uint64(32)) if n == 2 else raw[:, 0]
        return cycles, lo.tolist()
    cols = [raw[:, k].tolist() for k in range(n)]
    return cycles, [sum(c[i] << (32 * k) for k, c in enumerate(cols)) for i in range(len(raw))]


def harness_verilog(core, p, events=None, until=()):
    """Verilog text of the harness around top module ``core`` with :class:`Ports` ``p``."""
    events = events or {}
    first = next(iter(p.sources), None)
    v = [f"// Free-running harness of {core}, generated by heliovision.hdl.sim.freerun.",
         "`timescale 1ns/1ps", f"module {TOP}(", "`ifdef VERILATOR", "    input wire clk", "`endif", ");",
         "`ifndef VERILATOR", "    reg clk = 1'b0;", "    always #5 clk = ~clk;", "`endif",
         # Reset rises after time 0 so that Icarus wakes every combinational block that reads it
         # (an initialised reg makes no event; the core would start with X in its registers).
         "`ifdef VERILATOR", "    reg rst = 1'b1;", "`else", "    reg rst = 1'b0;", "    initial #1 rst = 1'b1;",
         "`endif", "    reg finished = 1'b0, settling = 1'b0;",
         # Registers the initial block sets from plusargs have no declaration initialiser: Icarus
         # may run those after the initial block and undo the setting.
         "    reg [63:0] cycle = 0, resets = 0, settle_left = 0, settle, max_cycles;",
         "    reg [63:0] violations = 0;",
         "    integer rc, fd_counters, fd_protocol, fd_events;", "    reg [8*1024-1:0] path;"]
    conn = [".clk(clk)", ".rst(rst)"]
    for name, w in p.inputs.items():
        v.append(f"    reg {_vec(w)}in_{name};")
        conn.append(f".{name}(in_{name})")
    for name, w in p.outputs.items():
        v.append(f"    wire {_vec(w)}out_{name};")
        conn.append(f".{name}(out_{name})")
    for name, w in p.sources.items():
        if w > 64:
            raise TypeError(f"stream {name!r}: source payloads of more than 64 bits are not supported")
        v += [f"    reg {name}_valid = 1'b0;", f"    reg {_vec(w)}{name}_payload = 0, {name}_word = 0;",
              f"    wire {name}_ready;", f"    reg [63:0] {name}_sent = 0, {name}_gate = 0;",
              f"    reg [{_record_bits(w, name != first) - 1}:0] {name}_record = 0;",
              f"    reg [31:0] {name}_rng, {name}_pause;",
              f"    reg {name}_have = 1'b0, {name}_eof;", f"    integer {name}_fd;"]
        conn += [f".{name}__valid({name}_valid)", f".{name}__payload({name}_payload)",
                 f".{name}__ready({name}_ready)"]
    for name, w in p.sinks.items():
        v += [f"    wire {name}_valid;", f"    wire {_vec(w)}{name}_payload;", f"    reg {name}_ready = 1'b0;",
              f"    reg [63:0] {name}_count = 0, {name}_marked = 0, {name}_mark;",
              f"    reg [31:0] {name}_rng, {name}_pause;",
              f"    reg {name}_hold = 1'b0;", f"    reg {_vec(w)}{name}_last = 0;", f"    integer {name}_fd;"]
        conn += [f".{name}__valid({name}_valid)", f".{name}__payload({name}_payload)",
                 f".{name}__ready({name}_ready)"]
    for name in events:
        v.append(f"    reg [63:0] {name}_count = 0;")
    v.append(f"    {core} dut(" + ", ".join(conn) + ");")
    for j, expr in enumerate(until):
        v += [f"    reg [63:0] target{j};", f"    wire [63:0] progress{j} = {expr};"]
    reached = " && ".join([f"progress{j} >= target{j}" for j in range(len(until))] or ["1'b1"])

    # Configuration from plusargs, files opened once.
    v += ["    initial begin", "        fd_counters = 0;", "        fd_protocol = 0;", "        fd_events = 0;",
          "        if (!$value$plusargs(\"settle=%d\", settle)) settle = 0;",
          "        if (!$value$plusargs(\"max_cycles=%d\", max_cycles)) max_cycles = 64'd1 << 40;",
          "        if ($value$plusargs(\"counters=%s\", path)) fd_counters = $fopen(path, \"w\");",
          "        if ($value$plusargs(\"protocol=%s\", path)) fd_protocol = $fopen(path, \"w\");",
          "        if ($value$plusargs(\"events=%s\", path)) fd_events = $fopen(path, \"w\");",
          "        if ($value$plusargs(\"waves=%s\", path)) begin", "            $dumpfile(path);",
          f"            $dumpvars(0, {TOP});", "        end"]
    for j in range(len(until)):
        v.append(f"        if (!$value$plusargs(\"target{j}=%d\", target{j})) target{j} = 0;")
    for name in p.inputs:
        v.append(f"        if (!$value$plusargs(\"in_{name}=%h\", in_{name})) in_{name} = 0;")
    for j, name in enumerate([*p.sources, *p.sinks]):
        v += [f"        if (!$value$plusargs(\"pause_{name}=%d\", {name}_pause)) {name}_pause = 0;",
              f"        if (!$value$plusargs(\"seed_{name}=%d\", {name}_rng)) {name}_rng = {j + 1};",
              f"        if ({name}_rng == 0) {name}_rng = {j + 1};"]
    for name in p.sources:
        v += [f"        {name}_fd = 0;",
              f"        if ($value$plusargs(\"file_{name}=%s\", path)) {name}_fd = $fopen(path, \"r\");",
              f"        {name}_eof = {name}_fd == 0;"]
    for name in p.sinks:
        v += [f"        {name}_fd = 0;",
              f"        if ($value$plusargs(\"file_{name}=%s\", path)) {name}_fd = $fopen(path, \"w\");",
              f"        if (!$value$plusargs(\"mark_{name}=%d\", {name}_mark)) {name}_mark = 64'hffffffffffffffff;"]
    v.append("    end")

    # One process per clock edge: sample the handshakes of the edge, then drive the next values.
    v += ["    always @(posedge clk) if (!finished) begin", f"        if (resets < {RESET_CYCLES}) begin",
          "            resets = resets + 1;", f"            if (resets == {RESET_CYCLES}) rst <= 1'b0;",
          "        end else begin", "            cycle = cycle + 1;"]
    for name in [*p.sources, *p.sinks]:
        v += [f"            {name}_rng = {name}_rng ^ ({name}_rng << 13);",
              f"            {name}_rng = {name}_rng ^ ({name}_rng >> 17);",
              f"            {name}_rng = {name}_rng ^ ({name}_rng << 5);"]
    for name in p.sinks:
        v += [f"            if ({name}_hold && (!{name}_valid || {name}_payload != {name}_last)) begin",
              "                violations = violations + 1;",
              f"                if (fd_protocol) $fwrite(fd_protocol, \"%0d {name} %s\\n\", cycle,",
              f"                    {name}_valid ? \"payload changed before the transfer\" : \"valid withdrawn\");",
              "            end",
              f"            if ((^{{{name}_valid, {name}_ready}}) === 1'bx) begin",
              "                violations = violations + 1;",
              f"                if (fd_protocol) $fwrite(fd_protocol, \"%0d {name} X on valid\\n\", cycle);",
              "            end",
              f"            if ({name}_valid && {name}_ready) begin",
              f"                {name}_count = {name}_count + 1;",
              f"                if ({name}_mark >= {p.sinks[name]} || {name}_payload[{name}_mark])",
              f"                    {name}_marked = {name}_marked + 1;",
              f"                if ({name}_fd)",
              f"                    $fwrite({name}_fd, \"%u\", {{cycle, {_pad(p.sinks[name])}{name}_payload}});",
              "            end",
              f"            {name}_hold = {name}_valid && !{name}_ready;",
              f"            {name}_last = {name}_payload;",
              f"            {name}_ready <= ({name}_rng[7:0] >= {name}_pause[7:0]) || {name}_pause == 0;"]
    for name, companions in events.items():
        fmt = " ".join(["%h"] * len(companions))
        args = "".join(f", out_{c}" for c in companions)
        v += [f"            if (out_{name}) begin", f"                {name}_count = {name}_count + 1;",
              f"                if (fd_events) $fwrite(fd_events, \"%0d {name} {fmt}\\n\", cycle{args});",
              "            end"]
    for name in p.sources:
        v += [f"            if ({name}_valid && {name}_ready) begin",
              f"                {name}_sent = {name}_sent + 1;", f"                {name}_have = 1'b0;",
              "            end"]
    for name in p.sources:
        gate = f"{name}_gate <= {first}_sent" if name != first else "1'b1"
        v += [f"            if (!({name}_valid && !{name}_ready)) begin",
              f"                if (!{name}_have && !{name}_eof) begin",
              f"                    rc = $fread({name}_record, {name}_fd);",
              *([f"                    {name}_gate = {name}_record[{_record_bits(p.sources[name], True) - 1}:"
                   f"{_record_bits(p.sources[name], False)}];"] if name != first else []),
              f"                    {name}_word = {name}_record[{p.sources[name] - 1}:0];",
              f"                    if (rc == {_record_bits(p.sources[name], name != first) // 8}) {name}_have = 1'b1;",
              f"                    else {name}_eof = 1'b1;",
              "                end",
              f"                if ({name}_have && {gate} && ({name}_pause == 0 || "
              f"{name}_rng[15:8] >= {name}_pause[7:0])) begin",
              f"                    {name}_valid <= 1'b1;", f"                    {name}_payload <= {name}_word;",
              f"                end else {name}_valid <= 1'b0;",
              "            end"]
    drained = " && ".join([f"{n}_eof && !{n}_have && !{n}_valid" for n in p.sources] or ["1'b1"])
    v += [f"            if (!settling && {drained} && {reached}) begin",
          "                settling = 1'b1;", "                settle_left = settle;", "            end",
          "            if (settling) begin",
          "                if (settle_left == 0) finished = 1'b1; else settle_left = settle_left - 1;",
          "            end",
          "            if (cycle >= max_cycles) finished = 1'b1;",
          f"            if (cycle % {PROGRESS_EVERY} == 0) begin",
          "                $display(\"hv-progress %0d\", cycle);", "                $fflush();",
          "            end",
          "            if (finished) begin"]
    stats = [("cycles", "cycle"), ("violations", "violations"), ("timeout", "!settling")]
    stats += [(f"{n}_sent", f"{n}_sent") for n in p.sources]
    stats += [(f"{n}_count", f"{n}_count") for n in p.sinks] + [(f"{n}_count", f"{n}_count") for n in events]
    stats += [(n, f"out_{n}") for n, w in p.outputs.items() if w <= 64]
    v.append("                if (fd_counters) begin")
    v += [f"                    $fwrite(fd_counters, \"{k} %0d\\n\", {e});" for k, e in stats]
    v += ["                    $fclose(fd_counters);", "                end"]
    v += [f"                if ({n}_fd) $fclose({n}_fd);" for n in p.sinks]
    v += ["                if (fd_events) $fclose(fd_events);",
          "                if (fd_protocol) $fclose(fd_protocol);", "                $finish;",
          "            end", "        end", "    end", "endmodule", ""]
    return "\n".join(v)


@dataclasses.dataclass
class Result:
    """What one free run produced, raw: nothing is compared.

    Attributes
    ----------
    outputs : dict
        Sink name → ``(cycles, words)``: the cycle (after reset) and the integer of every transfer.
    counters : dict
        Every output port of up to 64 bits at the end, and the harness's own figures: ``cycles``,
        ``violations`` (stream-rule violations seen by the sinks), ``timeout`` (1 if ``until`` was
        not reached), ``<source>_sent``, ``<sink>_count``, ``<event>_count``.
    events : list
        ``(cycle, name, companion values...)`` of every cycle an event output was high.
    protocol : list of str
        One line per stream-rule violation: cycle, stream, what happened.
    seconds : float
        Wall time of the simulation alone.
    wave : pathlib.Path or None
        The waveform file, when one was asked for.
    """

    outputs: dict
    counters: dict
    events: list
    protocol: list
    seconds: float
    wave: pathlib.Path = None


class FreeRun:
    """A core built once into a free-running harness, ready to run on any input files.

    Parameters
    ----------
    sim : str
        ``"icarus"`` or ``"verilator"``.
    core : str
        Top module name of the core's Verilog.
    spec : str
        ``"package.module:attr"`` of the component factory.
    params : dict
        Keyword arguments of the factory.
    events : dict
        One-bit output → list of outputs logged with it whenever it is high.
    until : sequence of str
        Verilog expressions that must each reach the run's ``target`` (see the module docstring).
    extra_sources : sequence of path
        Hand-written Verilog the core instantiates (``heliovision.hdl.sim.ZBT_SRAM``).
    waves : bool
        Build with waveform support (VCD).
    """

    def __init__(self, sim, core, spec, params, events=None, until=(), extra_sources=(), waves=False):
        self.sim = simulators.get(sim)
        self.core = core
        self.events, self.until, self.waves = dict(events or {}), tuple(until), waves
        self.extra_sources = [pathlib.Path(p) for p in extra_sources]
        self.progress = Progress(f"{core} on {self.sim.name}")
        self.progress.step("converting to Verilog")
        self.source, described = cache.verilog(core, spec, params,
                                               describe=lambda c: dataclasses.asdict(ports(c)))
        self.ports = Ports(**described)
        self._binary = None

    def build(self):
        """Convert and compile (once per configuration; later calls and processes reuse it)."""
        if self._binary:
            return self._binary
        src = self.source
        text = harness_verilog(self.core, self.ports, self.events, self.until)
        sources = [src, *self.extra_sources]
        key = hashlib.sha1(text.encode() + b"".join(p.read_bytes() for p in sources)
                           + str(self.sim).encode() + _MAIN_CPP.encode()).hexdigest()[:10]
        build = cache.root() / "sim" / self.sim.name / f"{src.stem}-free-{key}{'-waves' if self.waves else ''}"
        binary = build / ("sim.vvp" if self.sim.name == "icarus" else "obj" / pathlib.Path("sim"))
        with cache.locked(build / "build"):
            if not binary.exists():
                build.mkdir(parents=True, exist_ok=True)
                (build / "harness.v").write_text(text)
                self.progress.step(f"building with {self.sim} (once per configuration; cache {build})")
                self._compile(build, [build / "harness.v", *sources])
        self._binary = binary
        return binary

    def _compile(self, build, sources):
        log = build / "build.log"
        if self.sim.name == "icarus":
            cmd = [self.sim.binary, "-g2012", "-o", str(build / "sim.vvp.tmp"), "-s", TOP, *map(str, sources)]
        else:
            (build / "main.cpp").write_text(_MAIN_CPP)
            cmd = [self.sim.binary, "--cc", "--exe", "--build", "-j", str(os.cpu_count() or 2),
                   "--top-module", TOP, "-Wno-fatal", "-Wno-lint", "-Wno-style", "--x-assign", "fast",
                   "--x-initial", "fast", "-Mdir", str(build / "obj"), "-o", "sim",
                   *(["--trace"] if self.waves else []), *map(str, sources), str(build / "main.cpp")]
        env = {**os.environ, **self.sim.env}
        with open(log, "w") as fh:
            rc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=build).returncode
        if rc != 0:
            raise SimulationError(f"building {self.core} with {self.sim} failed; {log}:\n{_tail(log)}")
        if self.sim.name == "icarus":
            (build / "sim.vvp.tmp").replace(build / "sim.vvp")

    def run(self, inputs, inputs_const=None, capture=None, pause=None, seed=1, target=(), marks=None,
            settle=64, max_cycles=None, wave=None):
        """Run once; returns a :class:`Result`.

        ``inputs``: source name → list of ``(word, gate)`` pairs or of words (gate 0);
        ``inputs_const``: plain input name → value for the whole run; ``capture``: the sinks whose
        words are written (default all; the others are still drained and counted); ``pause``:
        stream name → idle / not-ready cycles out of 256; ``target``: one value per ``until``
        expression; ``marks``: sink name → payload bit whose transfers ``<sink>_marked`` counts (by
        default it counts every transfer); ``wave``: path of a VCD to write (needs ``waves=True``).
        """
        binary = self.build()
        unknown = (set(inputs) - set(self.ports.sources)) | (set(inputs_const or {}) - set(self.ports.inputs))
        unknown |= set(pause or {}) - set(self.ports.sources) - set(self.ports.sinks)
        if unknown:
            raise ValueError(f"{self.core} has no port(s) {sorted(unknown)}")
        capture = self.ports.sinks if capture is None else capture
        total = sum(len(w) for w in inputs.values())
        with tempfile.TemporaryDirectory(prefix="hv-run-") as tmp:
            tmp = pathlib.Path(tmp)
            if len(target) != len(self.until):
                raise ValueError(f"{len(self.until)} target(s) expected, one per `until` expression")
            args = [f"+settle={settle}", *(f"+target{j}={int(t)}" for j, t in enumerate(target)),
                    f"+counters={tmp / 'counters.txt'}",
                    f"+protocol={tmp / 'protocol.txt'}", f"+events={tmp / 'events.txt'}"]
            if max_cycles:
                args.append(f"+max_cycles={max_cycles}")
            if wave:
                if not self.waves:
                    raise ValueError("a waveform needs a harness built with waves=True")
                args.append(f"+waves={wave}")
            for name, words in inputs.items():
                path = tmp / f"in_{name}.bin"
                _write_records(path, words, self.ports.sources[name], name != next(iter(self.ports.sources)))
                args.append(f"+file_{name}={path}")
            for name in capture:
                args.append(f"+file_{name}={tmp / f'out_{name}.bin'}")
            for name, bit in (marks or {}).items():
                args.append(f"+mark_{name}={int(bit)}")
            for name, value in (inputs_const or {}).items():
                args.append(f"+in_{name}={int(value):x}")
            for j, (name, p) in enumerate((pause or {}).items()):
                args += [f"+pause_{name}={int(p)}", f"+seed_{name}={(seed * 7919 + j * 104729) % (1 << 31) + 1}"]
            result = self._execute(binary, args, tmp, total, capture)
        result.wave = pathlib.Path(wave) if wave else None
        return result

    def _execute(self, binary, args, tmp, total, capture):
        if self.sim.name == "icarus":
            cmd = [str(pathlib.Path(self.sim.binary).with_name("vvp")), "-n", str(binary), *args]
        else:
            cmd = [str(binary), *args]
        log = tmp / "sim.log"
        self.progress.step(f"simulating {total:,} input words")
        t0 = time.perf_counter()
        with open(log, "w") as fh, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=fh, text=True,
                                                    env={**os.environ, **self.sim.env}) as proc:
            for line in proc.stdout:
                if line.startswith("hv-progress"):
                    cyc = int(line.split()[1])
                    rate = cyc / max(1e-9, time.perf_counter() - t0)
                    self.progress.update(f"{cyc:,} cycles, {rate / 1e3:,.0f}k cycles/s")
                else:
                    fh.write(line)
            rc = proc.wait()
        seconds = time.perf_counter() - t0
        counters_file = tmp / "counters.txt"
        if rc != 0 or not counters_file.exists():
            raise SimulationError(f"{self.core} on {self.sim} exited with {rc} before the end of the run:\n"
                                  + _tail(log))
        counters = read_counters(counters_file, f"{self.core} on {self.sim}")
        outputs = {}
        for name in capture:
            outputs[name] = _read_records(tmp / f"out_{name}.bin", self.ports.sinks[name])
        events = []
        for ln in (tmp / "events.txt").read_text().splitlines():
            cyc, name, *vals = ln.split()
            events.append((int(cyc), name, *(int(x, 16) for x in vals)))
        protocol = (tmp / "protocol.txt").read_text().splitlines()
        rate = counters["cycles"] / max(seconds, 1e-9)
        self.progress.done(f"{counters['cycles']:,} cycles in {seconds:.1f} s ({rate / 1e3:,.0f}k cycles/s)")
        return Result(outputs, counters, events, protocol, seconds)


def read_counters(path, what):
    """The harness's end-of-run counters file as name → int; a value with unknown (X or Z) bits, which
    only a four-state simulator shows, is a :class:`SimulationError` naming the outputs."""
    values = dict(ln.split() for ln in pathlib.Path(path).read_text().splitlines())
    unknown = sorted(k for k, v in values.items() if not v.isdigit())
    if unknown:
        raise SimulationError(f"{what}: output(s) {', '.join(unknown)} hold unknown (X/Z) bits at the end of the run")
    return {k: int(v) for k, v in values.items()}


def _tail(path, lines=30):
    path = pathlib.Path(path)
    return "\n".join(path.read_text(errors="replace").splitlines()[-lines:]) if path.exists() else ""
