"""Progress of builds and simulations on stderr, so that a run of minutes is never silent.

On a terminal one line is rewritten in place; otherwise (a log, CI) a line is printed at most every
``interval`` seconds. ``HV_QUIET=1`` silences it.
"""

import os
import sys
import time


class Progress:
    """Report the steps of one job on stderr.

    Parameters
    ----------
    job : str
        What is running, e.g. ``"harris on verilator"``; the prefix of every line.
    interval : float
        Minimum seconds between two lines when stderr is not a terminal.
    """

    def __init__(self, job, interval=5.0):
        self.job, self.interval = job, interval
        self.quiet = os.environ.get("HV_QUIET", "0") not in ("", "0")
        self.tty = sys.stderr.isatty()
        self._t0 = self._last = time.monotonic()
        self._open = False

    def _write(self, text, final):
        if self.quiet:
            return
        line = f"[heliovision] {self.job}: {text} ({time.monotonic() - self._t0:.1f} s)"
        if self.tty:
            sys.stderr.write("\r\x1b[K" + line + ("\n" if final else ""))
            self._open = not final
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def step(self, text):
        """A new step (always shown)."""
        self._last = time.monotonic()
        self._write(text, final=not self.tty)

    def update(self, text):
        """A running figure of the current step (shown at most every ``interval`` s off a terminal)."""
        now = time.monotonic()
        if self.tty or now - self._last >= self.interval:
            self._last = now
            self._write(text, final=not self.tty)

    def done(self, text):
        """The end of the job (always shown, ends the line)."""
        self._write(text, final=True)
        self._open = False
