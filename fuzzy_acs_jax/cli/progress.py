"""The command line's progress line."""
from __future__ import annotations

import sys
import threading
import time


# ----------------------------------------------------------------------------------------------
# Progress on stderr
# ----------------------------------------------------------------------------------------------
class _Progress:
    """What the command is doing, on stderr, once a run has taken ``after`` s (nothing for quick runs).

    On a terminal one status line is rewritten every second and erased when done; otherwise (a
    log) a line is printed every ``every`` s.

    ``stage(text)`` names what is being done; ``pipeline.plan`` calls it (its ``progress``
    callback), and a long colony run reports its iterations through it.
    """

    def __init__(self, command: str, enabled: bool, after: float = 3.0, every: float = 10.0):
        self.command, self.enabled, self.after, self.every = command, enabled, after, every
        self.text = "working"
        self._stop = threading.Event()
        self._t0 = time.perf_counter()
        self._thread = None
        self._drawn = False

    def stage(self, text: str) -> None:
        self.text = str(text)

    def _run(self):
        wait, tty = self.after, sys.stderr.isatty()
        while not self._stop.wait(wait):
            line = f"fuzzy-acs {self.command}: {self.text} ({time.perf_counter() - self._t0:.0f} s)"
            if tty:  # one status line, rewritten in place and erased at the end
                sys.stderr.write("\r\033[K" + line)
                sys.stderr.flush()
                self._drawn = True
            else:  # logs: a line every ``every`` s
                print(line, file=sys.stderr, flush=True)
            wait = 1.0 if tty else self.every

    def __enter__(self):
        if self.enabled:
            self._thread = threading.Thread(target=self._run, name="fuzzy-acs-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._drawn:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
        return False
