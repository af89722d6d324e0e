"""Progress on a terminal for work that takes more than a moment (docs/cli.md, "Progress").

A :class:`Progress` writes one self-overwriting line to a stream — ``label  42 %  (12.3 s)`` —
only when the stream is a terminal, output is not ``--quiet``, and the work has already taken
longer than ``delay_s`` (2 s: short commands stay silent). It redraws at most ``1 / max_hz``
times a second and clears its line when done, so piped or redirected output never contains it.
The clock is injectable for tests.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

__all__ = ["Progress", "enabled"]


def enabled(stream: TextIO | None = None, quiet: bool = False) -> bool:
    """True when progress may be drawn on ``stream`` (default stderr): a terminal, not quiet,
    and ``IMULOG_PROGRESS`` is not ``0``."""
    s = sys.stderr if stream is None else stream
    if quiet or os.environ.get("IMULOG_PROGRESS", "") == "0":
        return False
    isatty = getattr(s, "isatty", None)
    return bool(isatty and isatty())


class Progress:
    """One line of progress for ``total`` units of work (0: unknown, shows elapsed time only).

    Parameters
    ----------
    label : str
        What is being done ("analysing gyro").
    total : float
        Units of work in all (any unit: samples, axes, bytes).
    stream : text stream, optional
        Where to draw (default stderr).
    quiet : bool
        Draw nothing.
    delay_s : float
        Draw nothing until the work has taken this long, s.
    max_hz : float
        Redraw at most this often, 1/s.
    clock : callable, optional
        Monotonic seconds (default :func:`time.monotonic`).
    """

    def __init__(self, label: str, total: float = 0.0, *, stream: TextIO | None = None,
                 quiet: bool = False, delay_s: float = 2.0, max_hz: float = 10.0,
                 clock: Callable[[], float] | None = None) -> None:
        self.label = label
        self.total = float(total)
        self.done = 0.0
        self._stream = sys.stderr if stream is None else stream
        self._on = enabled(self._stream, quiet)
        self._clock = clock or time.monotonic
        self._t0 = self._clock()
        self._delay = delay_s
        self._period = 1.0 / max_hz
        self._last = -float("inf")
        self._drawn = 0  # width of the line on screen, characters

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def advance(self, units: float = 1.0) -> None:
        """Count ``units`` more done; redraw if it is time."""
        self.done += units
        self._maybe_draw()

    def set(self, done: float, label: str | None = None) -> None:
        """Set the amount done (and optionally a new label); redraw if it is time."""
        self.done = float(done)
        if label is not None:
            self.label = label
        self._maybe_draw()

    def line(self) -> str:
        """The text the progress line shows now."""
        elapsed = self._clock() - self._t0
        if self.total > 0:
            pct = min(100.0, 100.0 * self.done / self.total)
            return f"{self.label}  {pct:3.0f} %  ({elapsed:.1f} s)"
        return f"{self.label}  ({elapsed:.1f} s)"

    def _maybe_draw(self) -> None:
        if not self._on:
            return
        now = self._clock()
        if now - self._t0 < self._delay or now - self._last < self._period:
            return
        self._last = now
        text = self.line()
        pad = max(0, self._drawn - len(text))
        self._stream.write("\r" + text + " " * pad)
        self._stream.flush()
        self._drawn = len(text)

    def close(self) -> None:
        """Clear the line if one was drawn (the terminal is left as it was)."""
        if self._drawn:
            self._stream.write("\r" + " " * self._drawn + "\r")
            self._stream.flush()
            self._drawn = 0
