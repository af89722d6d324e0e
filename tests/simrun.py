"""Helpers shared by the end-to-end tests: paths of the built binaries and the host CLI runner.

Kept out of conftest.py so that test modules import it by a name no other test tree uses.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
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


def imusim(tmp: Path, scenario: str | None = None, *, seed: int | None = None,
           virtual: bool = False) -> list[str]:
    """``imusim [--virtual-time] [--scenario TMP/scenario.ini] [--seed N]``, the scenario's text
    written there first: the command before its ``--``."""
    cmd = [str(IMUSIM), *(["--virtual-time"] if virtual else [])]
    if scenario is not None:
        scen = tmp / "scenario.ini"
        scen.write_text(scenario)
        cmd += ["--scenario", str(scen)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    return cmd


def run(cmd: Sequence[str | os.PathLike[str]], timeout: float = 120.0) -> Run:
    """Run a command, capturing its output as text."""
    proc = subprocess.run(
        [str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, check=False
    )
    return Run(proc.returncode, proc.stdout, proc.stderr)


def run_signalled(cmd: Sequence[str | os.PathLike[str]], signals: Sequence[tuple[float, int]],
                  timeout: float = 30.0) -> Run:
    """Start a command, send it each (delay s, signal) in turn, wait for it to end; the
    process is killed if it outlives the timeout (or the test fails meanwhile)."""
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        for delay, sig in signals:
            time.sleep(delay)
            proc.send_signal(sig)
        out, err = proc.communicate(timeout=timeout)
    finally:
        proc.kill()
    return Run(proc.returncode, out, err)


def run_to_end(cmd: Sequence[str | os.PathLike[str]], timeout_s: float,
               what: str) -> subprocess.CompletedProcess:
    """Run ``cmd`` capturing its output; past ``timeout_s`` of wall time stop it with SIGTERM,
    which imusim forwards to the daemon (a SIGKILL of imusim would leave the daemon running),
    and fail the test naming ``what``."""
    args = [str(c) for c in cmd]
    with subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as p:
        try:
            out, err = p.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.terminate()
            try:
                out, err = p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                out, err = p.communicate()
            last = err.strip().splitlines()[-3:]
            pytest.fail(f"{what} not done after {timeout_s:g} s of wall time (blocked, or "
                        f"looping without letting virtual time pass); last messages: {last}",
                        pytrace=False)
    return subprocess.CompletedProcess(args, p.returncode, out, err)


def imulog(*args: str | os.PathLike[str]) -> Run:
    """Run the host CLI with the interpreter running the tests."""
    return run([sys.executable, "-m", "imulog.cli", *[str(a) for a in args]])


def imulog_json(*args: str | os.PathLike[str]) -> dict:
    """Run ``imulog ARGS --json`` and parse its stdout; fail with its stderr if it failed."""
    r = imulog(*args, "--json")
    assert r.returncode == 0, f"imulog {' '.join(map(str, args))} failed: {r.stderr}"
    return json.loads(r.stdout)
