"""A status line with elapsed time while something silent runs (XLA compiles take tens of seconds).

    with progress.Status("compiling the policy step"):
        step(...)                     # prints "compiling the policy step ... 12 s", then "... done in 21.3 s"

On a terminal the line is redrawn every second; otherwise (logs, CI) one line is printed every
``every_s`` seconds. ``status.update("new text")`` changes what is shown; ``status.stop()`` ends it early.
"""

from __future__ import annotations

import sys
import threading
import time


class Status:
    """Context manager printing ``what ... <elapsed> s`` to ``stream`` (stderr) until it exits."""

    def __init__(self, what: str, stream=None, every_s: float = 15.0, enabled: bool = True):
        self.what, self.stream, self.enabled = what, stream or sys.stderr, enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = 1.0 if self.tty else every_s
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = None
        self.t0 = time.time()

    def _line(self, end: str = "") -> None:
        msg = f"{self.what} ... {time.time() - self.t0:.0f} s"
        self.stream.write(("\r\x1b[2K" + msg + end) if self.tty else (msg + "\n"))
        self.stream.flush()

    def _run(self) -> None:
        while not self._stop.wait(self.every_s):
            with self._lock:
                self._line()

    def __enter__(self) -> "Status":
        if self.enabled:
            self.t0 = time.time()
            with self._lock:
                self._line()
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()
        return self

    def update(self, what: str) -> None:
        """Shows ``what`` from now on (the clock keeps running)."""
        with self._lock:
            self.what = what
            if self.enabled and self._thread is not None:
                self._line()

    def stop(self, done: str = "done") -> None:
        """Ends the line: ``what ... done in <elapsed> s``. Idempotent."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join()
        self._thread = None
        with self._lock:
            msg = f"{self.what} ... {done} in {time.time() - self.t0:.1f} s"
            self.stream.write(("\r\x1b[2K" + msg + "\n") if self.tty else (msg + "\n"))
            self.stream.flush()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.stop("done" if exc_type is None else "stopped")
