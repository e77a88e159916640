"""A dependency-free progress bar with rate and ETA (writes to stderr; quiet when not a TTY unless forced)."""
from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress(total, "label") as bar: bar.update(done)``."""

    def __init__(self, total: int, label: str = "", stream=None, width: int = 28, enabled: bool | None = None):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self.enabled = True if enabled is None else enabled
        self.t0 = time.time()
        self.done = 0
        self._last = 0.0
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_decile = -1

    def __enter__(self):
        self.t0 = time.time()
        self._draw(force=True)
        return self

    def __exit__(self, *exc):
        self._draw(force=True)
        if self.enabled and self._tty:
            self.stream.write("\n")
            self.stream.flush()

    def update(self, done: int, total: int | None = None) -> None:
        if total is not None:
            self.total = max(int(total), 1)
        self.done = int(done)
        self._draw()

    def __call__(self, done: int, total: int | None = None) -> None:
        self.update(done, total)

    def _draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.time()
        frac = min(self.done / self.total, 1.0)
        if not self._tty:  # logs and CI: one line per 10 %
            decile = int(frac * 10)
            if decile == self._last_decile:
                return
            self._last_decile = decile
        elif not force and now - self._last < 0.2 and self.done < self.total:
            return
        self._last = now
        fill = int(round(frac * self.width))
        el = now - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        eta_s = f"{eta:5.0f}s" if eta == eta else "    ?s"
        self.stream.write(f"{'\r' if self._tty else ''}{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} "
                          f"{el:5.0f}s elapsed, ETA {eta_s}" + ("" if self._tty else "\n"))
        self.stream.flush()
