"""Progress of long work on stderr: a tqdm bar on a terminal, one line every ``interval`` s otherwise.

When stderr is piped or logged (CI, ``2> log``, ``| tee``) a redrawn bar is noise
and a silent tool looks hung, so :class:`Progress` prints a plain line at start,
at each ``stage`` and then at most every ``interval`` seconds of wall time; on a
terminal it drives a tqdm bar whose text is built here (no tqdm postfix, whose
", " prefix garbles a custom format). ``quiet`` prints nothing (``--json -``).
The caller gives ``done`` in its own unit and a ``describe(done)`` text.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Callable, TextIO

INTERVAL_S = 10.0


def eta_text(seconds: float | None) -> str:
    """``1 h 02 min``, ``3 min 05 s`` or ``42 s``; ``?`` when unknown."""
    if seconds is None or seconds != seconds or seconds < 0 or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60:02d} min"
    if s >= 60:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s} s"


class Progress:
    """One task's progress: ``update(done, text)`` often (cheap), ``stage(text)``, ``close()``."""

    def __init__(self, label: str, total: float | None = None, *, unit: str = "", quiet: bool = False,
                 stream: TextIO | None = None, tty: bool | None = None, interval: float = INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic):
        self.label = label
        self.total = total
        self.unit = unit
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.interval = float(interval)
        self.clock = clock
        self.t0 = clock()
        self._last_line = -float("inf")
        self._bar = None
        self._lock = threading.Lock()
        self._ticker: threading.Thread | None = None
        self._stop = threading.Event()
        self.lines = 0

    # ------------------------------------------------------------ output
    def _print(self, text: str) -> None:
        print(f"{self.label}: {text}", file=self.stream, flush=True)
        self.lines += 1

    def stage(self, text: str) -> None:
        """A step before the measurable work (loading, building, planning): one line when piped."""
        if self.quiet:
            return
        if self.tty:
            self._ensure_bar()
            self._bar.set_description_str(f"{self.label}: {text}", refresh=True)
        else:
            self._print(text)
            self._last_line = self.clock()

    def set_total(self, total: float) -> None:
        self.total = float(total)
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.refresh()

    def _ensure_bar(self) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=self.label, file=self.stream, leave=False, dynamic_ncols=True,
                             bar_format="{desc} |{bar}| {percentage:3.0f}%")

    def update(self, done: float, text: str | Callable[[], str]) -> None:
        """Record progress; ``text`` (or a function giving it, called only when shown) describes it."""
        if self.quiet:
            return
        with self._lock:
            self._update(done, text)

    def _update(self, done: float, text) -> None:
        now = self.clock()
        if self.tty:
            if now - self._last_line < 0.1:     # a terminal redraw at most 10 times a second
                return
            self._last_line = now
            self._ensure_bar()
            self._bar.n = min(float(done), self.total) if self.total else float(done)
            self._bar.set_description_str(f"{self.label}: {text() if callable(text) else text}", refresh=False)
            self._bar.refresh()
        elif now - self._last_line >= self.interval:
            self._last_line = now
            self._print(text() if callable(text) else text)

    def elapsed(self) -> float:
        return self.clock() - self.t0

    def start_ticker(self, done: Callable[[], float], text: Callable[[], str], every: float = 1.0) -> None:
        """Call ``update(done(), text)`` every ``every`` seconds from a daemon thread, for work
        (a sweep waiting on its workers) that has no natural callback between items."""
        if self.quiet or self._ticker is not None:
            return

        def loop() -> None:
            while not self._stop.wait(every):
                self.update(done(), text)

        self._ticker = threading.Thread(target=loop, name="progress-ticker", daemon=True)
        self._ticker.start()

    def close(self) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(timeout=2.0)
            self._ticker = None
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def rate_eta(done: int, total: int, elapsed: float) -> tuple[float, float | None]:
    """(items per minute, seconds left) from ``done`` of ``total`` in ``elapsed`` seconds."""
    if done <= 0 or elapsed <= 0:
        return 0.0, None
    per_s = done / elapsed
    return per_s * 60.0, (total - done) / per_s
