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
    # Checked before any core is elaborated: a bad --out must not cost a minute of conversion first.
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:          # under a file (ENOTDIR), no permission, read-only file system
        raise CommandError(f"cannot create --out {out}: {exc.strerror or exc}") from None
    files = {}
    for name in names:
        path = out / f"{name}.v"
        try:
            path.write_text(to_verilog(CORES[name](), name))
        except OSError as exc:
            raise CommandError(f"cannot write {path}: {exc.strerror or exc}") from None
        files[name] = str(path)
    return {"files": files}


def text(result):
    return "\n".join(f"{name:12s} {path}" for name, path in result["files"].items())
