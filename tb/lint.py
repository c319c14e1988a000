"""``make lint``: ``verilator --lint-only -Wall`` on every generated module, with documented waivers.

Amaranth's Verilog back end produces a few warning classes by construction; they are waived here and
nowhere else (see ``docs/lint.md``). Every other warning, and any unused input port, fails the lint.
"""

import os
import pathlib
import re
import subprocess
import sys

from heliovision.hdl.sim import DSP48, MULT18X18D, simulators

#: Warning classes produced by Amaranth's code generation, with the reason they are harmless.
WAIVED = {
    "WIDTHEXPAND": "Amaranth operands are zero/sign-extended implicitly, the arithmetic is exact",
    "WIDTHTRUNC": "Amaranth truncates results to the declared width, as the Python source says",
    "PROCASSINIT": "registers get their reset value as a declaration initialiser and a reset branch",
}
#: UNUSEDSIGNAL is waived for Amaranth temporaries (``$N``: unused carry bits) and for the named
#: wires it keeps for debugging (aliases of used logic), never for an input port of its module.
#: DECLFILENAME is waived for submodules, which Amaranth writes into their top's file as ``<top>.<sub>``.
#: UNUSEDSIGNAL is also waived for the reset input of lib.cdc synchronisers (modules with ``stage1``):
#: Amaranth passes the domain's reset to them although their flops are reset-less on purpose.
#: CASEINCOMPLETE is waived for the case statements of Amaranth FSMs (``casez (fsm_state)``, or
#: ``fsm_<name>_state`` for FSMs named ``fsm_<name>``, as the group's two): the state
#: register only ever holds the encodings of declared states, and the others keep every value.

def _inputs(text):
    """Input port names of every module in a Verilog file: ``{module: {port, ...}}``."""
    ports = {}
    for module, body in re.findall(r"^module\s+\\?(\S+)\s*\(.*?\);(.*?)^endmodule", text, re.M | re.S):
        ports[module] = set(re.findall(r"^\s*input\s+(?:\[[^\]]*\]\s*)?\\?(\S+?)\s*;", body, re.M))
    return ports


def lint(path, binary, env):
    text = path.read_text()
    inputs = _inputs(text)
    bodies = dict(re.findall(r"^module\s+\\?(\S+)\s*\(.*?\);(.*?)^endmodule", text, re.M | re.S))
    source = text.splitlines()
    cmd = [binary, "--lint-only", "-Wall", str(path)]
    if re.search(r"^\s*MULT18X18D\b", text, re.M):     # an ECP5 multiplier block: its model, as a library
        cmd += ["-v", str(MULT18X18D)]
    if re.search(r"^\s*DSP48\b", text, re.M):          # a Virtex-4 DSP48 slice: its model, as a library
        cmd += ["-v", str(DSP48)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env).stderr
    problems = []
    lines = out.splitlines()
    for n, line in enumerate(lines):
        m = re.match(r"%Warning-(\w+): ([^:]+:\d+:\d+): (.*)", line)
        if not m:
            continue
        tag, where, msg = m.groups()
        if tag in WAIVED:
            continue
        if tag == "CASEINCOMPLETE" and re.search(r"casez \(fsm\w*_state\)", source[int(where.split(":")[1]) - 1]):
            continue                                      # an Amaranth FSM: other encodings never occur
        if tag == "DECLFILENAME" and re.search(rf"MODULE name: '{re.escape(path.stem)}\.", msg):
            continue                                      # Amaranth names submodules <top>.<sub>
        if tag == "UNUSEDSIGNAL":
            name = re.search(r"'([^']+)'", msg).group(1)
            instance = re.search(r"In instance '([^']+)'", "\n".join(lines[n + 1:n + 3]))
            module = instance.group(1) if instance else path.stem
            if name not in inputs.get(module, ()):
                continue
            if re.fullmatch(r"(\w+_)?rst", name) and "stage1" in bodies.get(module, ""):
                continue                                  # a reset-less lib.cdc synchroniser
        problems.append(f"{where}: {tag}: {msg}")
    fatal = [ln for ln in out.splitlines() if ln.startswith("%Error") and "Exiting due to" not in ln]
    problems += fatal
    return problems


def main(argv):
    sim = simulators.verilator()
    env = {**os.environ, **sim.env}
    files = sorted(pathlib.Path(argv[0] if argv else "build/verilog").glob("*.v"))
    if not files:
        print("lint: no Verilog found; run `make verilog` first", file=sys.stderr)
        return 2
    failed = 0
    for path in files:
        problems = lint(path, sim.binary, env)
        status = "clean" if not problems else f"{len(problems)} problem(s)"
        print(f"lint {sim}: {path.name:24s} {status}")
        for p in problems:
            print(f"  {p}")
        failed += bool(problems)
    print(f"lint: waived {', '.join(WAIVED)}, generated unused wires, submodule file names and FSM case "
          "statements (docs/lint.md)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
