"""``heliovision ise``: write the ISE build tree of the sensor on an XC4VFX60 board (``hdl/helios.py``)."""

NAME = "ise"
HELP = "write the Xilinx ISE build tree (Verilog, project, UCF, scripts) of the sensor on a Helios-like board"


def add_arguments(parser):
    parser.add_argument("--pins", default="constraints/helios_pins.toml",
                        help="the board's pin file, which you edit (default: %(default)s)")
    parser.add_argument("--out", default="build/ise", help="output directory (default: %(default)s)")
    parser.add_argument("--groups", type=int, default=4, help="correlator groups (default: %(default)s)")
    parser.add_argument("--lanes", type=int, choices=(4, 8, 16), default=4,
                        help="lanes per correlator group (default: %(default)s)")


def run(args):
    import pathlib

    from heliovision.hdl.helios import write_ise_tree
    from heliovision.sw.cli import CommandError

    out = pathlib.Path(args.out)
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {out} exists and is not a directory")
    if args.groups < 1:
        raise CommandError("--groups must be at least 1")
    try:
        files, unplaced = write_ise_tree(args.pins, out, groups=args.groups, lanes=args.lanes)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    except OSError as exc:
        raise CommandError(f"cannot write {out}: {exc.strerror or exc}") from None
    return {"out": str(out), "files": files, "unplaced": unplaced,
            "build": f"cd {out} && sh build_heliovision.sh   (needs ISE 10.1-14.7 on the PATH)"}


def text(result):
    lines = [f"wrote {result['out']}/: {', '.join(result['files'])}"]
    if result["unplaced"]:
        lines.append(f"UNPLACED pins (no location in the pin file; commented out in the UCF): "
                     f"{', '.join(result['unplaced'])}")
    lines.append(f"build: {result['build']}")
    return "\n".join(lines)
