"""Colour-class files (format: ``docs/cli.md``): the sensor's eight HSV boxes, read strictly."""

import json
import pathlib

#: The paper's red and cyan target classes.
DEFAULT_CLASSES = pathlib.Path(__file__).resolve().parent / "data" / "classes.json"

#: Keys a classes file may hold, at the top and per class; anything else is refused (a typo such as
#: "hue" must not be silently ignored).
TOP_KEYS = {"classes"}
CLASS_KEYS = {"name", "h", "s", "v"}
#: Largest classes file read: eight classes fit in well under 1 KiB.
MAX_CLASSES_BYTES = 1 << 20


def _no_duplicates(pairs):
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate key {dup[0]!r}")
    return dict(pairs)


def read_classes(path):
    """``(names, table, enable)`` from a classes file (format in ``docs/cli.md``).

    Parameters
    ----------
    path : str
        JSON file, UTF-8 (a byte-order mark is allowed, as in the similarity CSV).

    Returns
    -------
    names : list of str
        Class names, index = class number.
    table, enable
        As :func:`heliovision.hdl.model.colour_class.threshold_table`.

    Raises
    ------
    heliovision.sw.cli.CommandError
        Unreadable, not JSON, nested too deeply, duplicate or unknown keys, no non-empty
        ``classes`` list, more than 8 classes, a class whose ``h``, ``s`` or ``v`` is not two
        integers in 0..255, a ``name`` that is not a string.
    """
    from heliovision.hdl.model.colour_class import threshold_table
    from heliovision.sw.cli import CommandError
    from heliovision.sw.files import read_bounded

    raw = read_bounded(path, MAX_CLASSES_BYTES, "classes file")
    try:
        doc = json.loads(raw.decode("utf-8-sig"), object_pairs_hook=_no_duplicates,
                         parse_constant=lambda c: c)     # NaN / Infinity stay strings: refused below
    except UnicodeDecodeError as exc:
        raise CommandError(f"classes file {path} is not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    except json.JSONDecodeError as exc:
        raise CommandError(f"classes file {path} is not JSON: {exc}") from None
    except RecursionError:
        raise CommandError(f"classes file {path} is not JSON of the expected shape: nested too deeply") from None
    except ValueError as exc:
        raise CommandError(f"classes file {path}: {exc}") from None
    classes = doc.get("classes") if isinstance(doc, dict) else None
    if not isinstance(classes, list) or not classes:
        raise CommandError(f"{path}: expected an object with a non-empty list \"classes\"")
    if set(doc) - TOP_KEYS:
        raise CommandError(f"{path}: unknown key(s) {', '.join(sorted(set(doc) - TOP_KEYS))}; only \"classes\"")
    for k, c in enumerate(classes):
        if not isinstance(c, dict) or any(ch not in c for ch in "hsv"):
            raise CommandError(f"{path}: class {k} needs \"h\", \"s\" and \"v\" ranges [lo, hi]")
        if set(c) - CLASS_KEYS:
            raise CommandError(f"{path}: class {k}: unknown key(s) {', '.join(sorted(set(c) - CLASS_KEYS))}; "
                               "a class has name, h, s, v")
        if "name" in c and not (isinstance(c["name"], str) and c["name"].strip()):
            raise CommandError(f"{path}: class {k}: name must be a non-empty string")
    try:
        table, enable = threshold_table(classes)
    except (ValueError, TypeError) as exc:
        raise CommandError(f"{path}: {exc}") from None
    return [c.get("name", f"class{k}") for k, c in enumerate(classes)], table, enable
