"""Fixtures for the end-to-end tests: the unmodified imulogd under imusim, then the host tool.

These tests need the firmware built (``make`` at the top level) and run the real binaries.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FW = ROOT / "firmware" / "build"
IMULOGD = FW / "imulogd"
IMUSIM = FW / "imusim"


@dataclass(frozen=True)
class Run:
    """Result of one command: exit code and captured output."""

    returncode: int
    stdout: str
    stderr: str


def _run(cmd: Sequence[str | os.PathLike[str]], timeout: float = 120.0) -> Run:
    proc = subprocess.run(
        [str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, check=False
    )
    return Run(proc.returncode, proc.stdout, proc.stderr)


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
        return _run(cmd, timeout=timeout), path

    return go


def imulog(*args: str | os.PathLike[str]) -> Run:
    """Run the host CLI with the interpreter running the tests."""
    return _run([sys.executable, "-m", "imulog.cli", *[str(a) for a in args]])


def imulog_json(*args: str | os.PathLike[str]) -> dict:
    """Run ``imulog ARGS --json`` and parse its stdout; fail with its stderr if it failed."""
    r = imulog(*args, "--json")
    assert r.returncode == 0, f"imulog {' '.join(map(str, args))} failed: {r.stderr}"
    return json.loads(r.stdout)
