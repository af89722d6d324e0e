"""imulog.progress: drawn only on a terminal, after the delay, rate-limited, and cleared."""

from __future__ import annotations

import io

import pytest

from imulog.progress import Progress, enabled


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_silent_when_piped_or_quiet() -> None:
    clock = Clock()
    for stream, quiet in ((io.StringIO(), False), (Tty(), True)):
        with Progress("reading", 10, stream=stream, quiet=quiet, clock=clock) as p:
            clock.t = 5.0
            p.advance(5)
        assert stream.getvalue() == ""


def test_env_turns_it_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("IMULOG_PROGRESS", "0")
    assert not enabled(Tty())
    monkeypatch.delenv("IMULOG_PROGRESS")
    assert enabled(Tty())


def test_nothing_before_the_delay_then_rate_limited_then_cleared() -> None:
    clock, tty = Clock(), Tty()
    p = Progress("analysing gyro", 200, stream=tty, clock=clock)
    clock.t = 1.9
    p.advance(50)
    assert tty.getvalue() == ""  # a short command stays silent
    clock.t = 2.5
    p.advance(50)
    first = tty.getvalue()
    assert first == "\ranalysing gyro   50 %  (2.5 s)"
    clock.t = 2.55
    p.advance(50)
    assert tty.getvalue() == first  # at most 10 redraws a second
    clock.t = 2.7
    p.set(200, label="analysing accel")
    assert tty.getvalue().endswith("\ranalysing accel  100 %  (2.7 s)")
    p.close()
    out = tty.getvalue()
    assert out.endswith("\r" + " " * len("analysing accel  100 %  (2.7 s)") + "\r")


def test_unknown_total_shows_elapsed_time() -> None:
    clock, tty = Clock(), Tty()
    p = Progress("reading", stream=tty, clock=clock)
    clock.t = 3.0
    p.advance()
    assert tty.getvalue() == "\rreading  (3.0 s)"


def test_analyze_on_a_terminal_shows_progress_and_clears_it(monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture) -> None:
    """The analyze report draws on a (fake) terminal stderr once the work is older than the
    delay, and leaves the line cleared; with progress off, nothing."""
    import itertools
    from pathlib import Path

    from imulog import progress as P
    from imulog.cmd_analyze import analyze_report

    golden = Path(__file__).resolve().parents[2] / "tests" / "data" / "golden-v1.1.imlog"
    tty = Tty()
    ticks = itertools.count(0.0, 1.0)  # every clock read is a second later
    monkeypatch.setattr(P.sys, "stderr", tty)
    monkeypatch.setattr(P.time, "monotonic", lambda: next(ticks))
    doc = analyze_report(str(golden), progress=True)
    text = tty.getvalue()
    assert "\ranalysing accel" in text and text.endswith("\r")
    assert doc["axes"]  # the report itself is unchanged by the progress line
    tty2 = Tty()
    monkeypatch.setattr(P.sys, "stderr", tty2)
    analyze_report(str(golden), progress=False)
    assert tty2.getvalue() == ""
