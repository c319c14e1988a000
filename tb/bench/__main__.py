"""Run benchmark groups: ``python -m tb.bench [GROUP ...] [--list]``."""

import argparse
import importlib
import json
import pathlib
import sys
import time

from tb.bench import GROUPS

RESULTS = pathlib.Path("build/bench/results.json")


def _fmt(value):
    if isinstance(value, float):
        if abs(value) >= 1000:
            return f"{value:,.0f}"
        return f"{value:.3f}" if abs(value) >= 1 else f"{value:.4g}"
    return f"{value:,}" if isinstance(value, int) else str(value)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="make bench", description=__doc__)
    ap.add_argument("groups", nargs="*", help=f"groups to run (default: all of {', '.join(GROUPS)})")
    ap.add_argument("--list", action="store_true", help="list the keys and their meaning")
    args = ap.parse_args(argv)
    names = args.groups or GROUPS
    unknown = [g for g in names if g not in GROUPS]
    if unknown:
        print(f"bench: unknown group(s) {', '.join(unknown)}; known: {', '.join(GROUPS)}", file=sys.stderr)
        return 2
    modules = [importlib.import_module(f"tb.bench.{g}") for g in names]
    if args.list:
        for mod in modules:
            for key, desc in mod.FIGURES.items():
                print(f"{key:45s} {desc}")
        return 0
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    for name, mod in zip(names, modules):
        t0 = time.perf_counter()
        values = mod.run()
        missing = set(mod.FIGURES) - set(values)
        if missing:
            raise RuntimeError(f"bench group {name} did not measure {sorted(missing)}")
        print(f"\n== {name} ({time.perf_counter() - t0:.1f} s)")
        for key, desc in mod.FIGURES.items():
            print(f"  {key:45s} {_fmt(values[key]):>14s}   {desc}")
        results.update(values)
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    print(f"\nwrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
