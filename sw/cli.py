"""``heliovision COMMAND ... [--json]``: the command line.

Every command prints a human-readable report by default, or exactly one JSON object on stdout with
``--json`` (its keys are documented in ``docs/cli.md``). Errors go to stderr with exit status 2.
"""

import argparse
import importlib
import json
import sys

from heliovision.sw.commands import COMMANDS


class CommandError(Exception):
    """Bad input or a failed run, reported as one line on stderr."""


def read_image(path, flags):
    """Decode an image file with ``cv2.imdecode`` flags; :class:`CommandError` if that fails."""
    import cv2
    import numpy as np

    # Decoding from bytes keeps OpenCV from printing its own warning for a missing file.
    try:
        with open(path, "rb") as f:
            data = np.frombuffer(f.read(), np.uint8)
    except OSError as exc:
        raise CommandError(f"cannot read image {path}: {exc.strerror}") from None
    image = cv2.imdecode(data, flags) if data.size else None
    if image is None:
        raise CommandError(f"cannot read image {path}: not an image format OpenCV decodes")
    return image


def _parser():
    parser = argparse.ArgumentParser(prog="heliovision", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"heliovision.sw.commands.{name}")
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        p.set_defaults(module=module)
    return parser


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        result = args.module.run(args)
    except CommandError as exc:
        print(f"heliovision {args.command}: error: {exc}", file=sys.stderr)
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
