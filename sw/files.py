"""Input files read whole, but never more than a limit: a mistaken path cannot fill the memory."""


def read_bounded(path, limit, what):
    """The bytes of ``path``; raises :class:`heliovision.sw.cli.CommandError` (naming the file as
    ``what``, e.g. ``"image"``) when it cannot be read or is larger than ``limit`` bytes."""
    from heliovision.sw.cli import CommandError

    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise CommandError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise CommandError(f"{what} {path} is larger than {limit >> 20} MiB")
    return data
