"""A progress line on stderr for long runs: shown once a run has taken more than a second."""

import sys
import time


class Progress:
    """``label: done/total frames, rate`` rewritten in place on stderr.

    Nothing is written before ``delay`` seconds have passed, so short runs stay silent, nor ever
    with ``quiet``; the line is finished with a newline by :meth:`close`.

    Parameters
    ----------
    label : str
        What is running (e.g. the command name).
    total : int or None
        Frames expected, if known.
    quiet : bool
        Never write.
    """

    def __init__(self, label, total=None, quiet=False, delay=1.0, stream=None):
        self.label, self.total, self.quiet, self.delay = label, total, quiet, delay
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()
        self.done, self._shown, self._last = 0, False, 0.0

    def update(self, done=None, what=""):
        """Count one more frame (or set ``done``); redraw at most ten times a second."""
        self.done = self.done + 1 if done is None else done
        now = time.perf_counter()
        if self.quiet or now - self.start < self.delay or now - self._last < 0.1:
            return
        self._last, self._shown = now, True
        rate = self.done / (now - self.start)
        of = f"/{self.total}" if self.total else ""
        self.stream.write(f"\r{self.label}: {self.done}{of} frames, {rate:.1f} frames/s {what}\033[K")
        self.stream.flush()

    def close(self):
        """Finish the line (if one was shown)."""
        if self._shown:
            elapsed = time.perf_counter() - self.start
            self.stream.write(f"\r{self.label}: {self.done} frames in {elapsed:.1f} s\033[K\n")
            self.stream.flush()
            self._shown = False
