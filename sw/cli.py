"""``heliovision COMMAND ... [--json]``: the command line.

Every command prints a human-readable report by default, or exactly one JSON object on stdout with
``--json`` (its keys are documented in ``docs/cli.md``). Errors go to stderr with exit status 2.
Images are read by :mod:`heliovision.sw.imageio`, by the input rules of ``docs/cli.md``.
"""

import argparse
import importlib
import json
import sys

from heliovision.sw.commands import COMMANDS

# --help is plain text: the module docstring's reStructuredText markup would show as it is.
DESCRIPTION = ("heliovision COMMAND ... [--json]: the vision sensor's command line. Every command prints a "
               "report, or with --json one JSON object on stdout; errors are one line on stderr (status 2).")
EPILOG = "Start with 'heliovision demo'. 'heliovision COMMAND --help' describes a command; docs/cli.md all."


class CommandError(Exception):
    """Bad input or a failed run, reported as one line on stderr."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors follow the one-line rule: ``heliovision COMMAND: error: ...``.

    argparse's own ``error`` prints the usage first, a second line on stderr; ``--help`` still shows it.
    """

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser():
    parser = _Parser(prog="heliovision", description=DESCRIPTION, epilog=EPILOG)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        module = importlib.import_module(f"heliovision.sw.commands.{name}")
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        p.set_defaults(module=module)
    return parser


def main(argv=None):
    """Run one command; returns the exit status (0, or 2 for bad input, one line on stderr).

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).
    """
    args = _parser().parse_args(argv)
    try:
        result = args.module.run(args)
    except CommandError as exc:
        # One line, whatever the message quotes (a path or a library message may hold a newline).
        message = " ".join(str(exc).split())
        print(f"heliovision {args.command}: error: {message}", file=sys.stderr)
        return 2
    try:
        if args.json:
            json.dump(result, sys.stdout, sort_keys=True)
            sys.stdout.write("\n")
        else:
            print(args.module.text(result))
        sys.stdout.flush()
    except BrokenPipeError:             # e.g. `| head`: the reader has all it wanted
        sys.stdout = None
    return 0


if __name__ == "__main__":
    sys.exit(main())
