"""Fixtures for the end-to-end tests: the unmodified imulogd under imusim, then the host tool.

These tests need the firmware built (``make`` at the top level) and run the real binaries.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from simrun import FW, IMULOGD, IMUSIM, Run, run


@pytest.fixture(scope="session")
def firmware() -> Path:
    """The firmware build directory; fails clearly if it was not built."""
    for exe in (IMULOGD, IMUSIM, FW / "libimusim.so"):
        if not exe.exists():
            pytest.fail(f"{exe} is missing: run 'make' at the top level first")
    return FW


@pytest.fixture()
def record(firmware: Path, tmp_path: Path) -> Callable[..., tuple[Run, Path]]:
    """Run ``imusim [--scenario S] -- imulogd ARGS --out tmp/rec.imlog``; return (run, path)."""

    def go(*args: str, scenario: str | None = None, seed: int | None = None,
           out: Path | None = None, timeout: float = 120.0) -> tuple[Run, Path]:
        path = out if out is not None else tmp_path / "rec.imlog"
        sim: list[str] = [str(IMUSIM)]
        if scenario is not None:
            scen = tmp_path / "scenario.ini"
            scen.write_text(scenario)
            sim += ["--scenario", str(scen)]
        if seed is not None:
            sim += ["--seed", str(seed)]
        cmd = [*sim, "--", str(IMULOGD), *args, "--out", str(path)]
        return run(cmd, timeout=timeout), path

    return go
