"""Fixtures for the end-to-end tests: the unmodified imulogd under imusim, then the host tool.

These tests need the firmware built (``make`` at the top level) and run the real binaries.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from simrun import FW, IMULOGD, IMUSIM, Run, imusim, run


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
        cmd = [*imusim(tmp_path, scenario, seed=seed), "--", str(IMULOGD), *args, "--out",
               str(path)]
        return run(cmd, timeout=timeout), path

    return go
