"""``heliovision verilog``: write the Verilog of every core (or of the named ones)."""

import pathlib

NAME = "verilog"
HELP = "write build/verilog/<core>.v for every core at its default parameters"


def add_arguments(parser):
    parser.add_argument("cores", nargs="*", metavar="CORE", help="cores to write (default: all)")
    parser.add_argument("--out", default="build/verilog", help="output directory (default: %(default)s)")


def run(args):
    from heliovision.hdl.cores import CORES
    from heliovision.hdl.verilog import to_verilog
    from heliovision.sw.cli import CommandError

    names = args.cores or sorted(CORES)
    unknown = sorted(set(names) - set(CORES))
    if unknown:
        raise CommandError(f"unknown core(s) {', '.join(unknown)}; known: {', '.join(sorted(CORES))}")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name in names:
        path = out / f"{name}.v"
        path.write_text(to_verilog(CORES[name](), name))
        files[name] = str(path)
    return {"files": files}


def text(result):
    return "\n".join(f"{name:12s} {path}" for name, path in result["files"].items())
