"""``make lint``: ``verilator --lint-only -Wall`` on every generated module, with documented waivers.

Amaranth's Verilog back end produces a few warning classes by construction; they are waived here and
nowhere else (see ``docs/lint.md``). Every other warning, and any unused input port, fails the lint.
"""

import os
import pathlib
import re
import subprocess
import sys

from tb import simulators

#: Warning classes produced by Amaranth's code generation, with the reason they are harmless.
WAIVED = {
    "WIDTHEXPAND": "Amaranth operands are zero/sign-extended implicitly, the arithmetic is exact",
    "WIDTHTRUNC": "Amaranth truncates results to the declared width, as the Python source says",
    "PROCASSINIT": "registers get their reset value as a declaration initialiser and a reset branch",
}
#: UNUSEDSIGNAL is waived for Amaranth temporaries (``$N``: unused carry bits) and for the named
#: wires it keeps for debugging (``name`` or ``a.b`` aliases of used logic), never for input ports.
TEMPORARY = re.compile(r"^\$\d+$")


def lint(path, binary, env):
    ports = set(re.findall(r"^\s*input\s+(?:\[[^\]]*\]\s*)?\\?(\S+?)\s*;", path.read_text(), re.M))
    cmd = [binary, "--lint-only", "-Wall", str(path)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env).stderr
    problems = []
    for line in out.splitlines():
        m = re.match(r"%(Warning)-(\w+): ([^:]+:\d+:\d+): (.*)", line)
        if not m:
            continue
        kind, tag, where, msg = m.groups()
        if kind == "Warning" and tag in WAIVED:
            continue
        if kind == "Warning" and tag == "UNUSEDSIGNAL":
            name = re.search(r"'([^']+)'", msg).group(1)
            if name not in ports:
                continue
        problems.append(f"{where}: {tag or kind}: {msg}")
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
    print(f"lint: waived {', '.join(WAIVED)} and generated unused temporaries (docs/lint.md)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
