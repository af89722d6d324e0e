"""Virtual time (docs/simulator.md "Virtual time"): the unmodified imulogd under
``imusim --virtual-time``.

What is exact in virtual time is asserted exactly: the epoch is fixed, the same seed gives the same
bytes, and the measured rate error is the scenario's to a fraction of a ppm because there is no
scheduling noise. The 3 h 800 Hz run is in the acceptance suite (tests/acceptance, scenarios
``3h-*``), which accounts for every sample against the truth file.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from simrun import IMULOGD, IMUSIM, imulog_json, run_signalled


def _vrecord(out: Path, *args: str, scenario: Path | None = None, seed: int | None = None,
             timeout: float = 120.0) -> subprocess.CompletedProcess:
    cmd = [str(IMUSIM), "--virtual-time"]
    if scenario is not None:
        cmd += ["--scenario", str(scenario)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    cmd += ["--", str(IMULOGD), *args, "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    assert proc.returncode == 0, proc.stderr
    return proc


def _by_chip(doc: dict) -> dict:
    return {s["chip"]: s for s in doc["sensors"]}


@pytest.mark.usefixtures("firmware")
def test_same_seed_same_bytes_other_seed_differs(tmp_path: Path) -> None:
    a, b, c = (tmp_path / f"{n}.imlog" for n in "abc")
    for path, seed in ((a, 5), (b, 5), (c, 6)):
        _vrecord(path, "--rate", "800", "--duration", "60", seed=seed)
    assert subprocess.run(["cmp", str(a), str(b)], check=False).returncode == 0
    assert a.read_bytes() != c.read_bytes()
    assert a.stat().st_size == c.stat().st_size  # same timing, different noise


@pytest.mark.usefixtures("firmware")
def test_jitter_shows_the_scenario_ppm_exactly(tmp_path: Path) -> None:
    scen = tmp_path / "ppm.ini"
    scen.write_text("[gyro]\nodr_error_ppm = 150\n[accel]\nodr_error_ppm = -420\n")
    out = tmp_path / "ppm.imlog"
    _vrecord(out, "--rate", "800", "--duration", "60", scenario=scen)
    want = {"FXAS21002C": 150.0, "MMA8451Q": -420.0}
    for chip, s in _by_chip(imulog_json("jitter", out)).items():
        assert s["rate_error_ppm"] == pytest.approx(want[chip], abs=1.0), (chip, s)
        # The stated uncertainty covers the truth and is small enough to resolve the error.
        assert abs(s["rate_error_ppm"] - want[chip]) <= s["rate_uncertainty_ppm"] < 100.0
        assert s["rate_error_resolved"] is True
        assert s["dropped"] == 0 and s["duplicates"] == 0


@pytest.mark.usefixtures("firmware")
def test_epoch_is_fixed_and_configurable(tmp_path: Path) -> None:
    out = tmp_path / "e.imlog"
    _vrecord(out, "--rate", "100", "--duration", "1")
    doc = imulog_json("info", out)
    # the header is written after the bring-up (~90 ms of virtual sleeps and bus time)
    assert 0 < doc["t0_real_ns"] - 1767225600 * 10**9 < 10**9
    assert 0 < doc["t0_mono_ns"] - 1000 * 10**9 < 10**9
    assert doc["t0_real_ns"] - 1767225600 * 10**9 == doc["t0_mono_ns"] - 1000 * 10**9
    scen = tmp_path / "epoch.ini"
    scen.write_text("start_time = 2031-07-04T12:00:00Z\nmonotonic_start = 50\n")
    out2 = tmp_path / "e2.imlog"
    _vrecord(out2, "--rate", "100", "--duration", "1", scenario=scen)
    doc2 = imulog_json("info", out2)
    assert doc2["start_time_utc"].startswith("2031-07-04T12:00:00.")
    assert doc2["t0_mono_ns"] - 50 * 10**9 == doc["t0_mono_ns"] - 1000 * 10**9


@pytest.mark.usefixtures("firmware")
def test_sigterm_in_real_time_stops_a_virtual_run(tmp_path: Path) -> None:
    """The daemon's signalfd is a real fd: a real SIGTERM stops it, whatever virtual time says."""
    out = tmp_path / "t.imlog"
    r = run_signalled([IMUSIM, "--virtual-time", "--", IMULOGD, "--rate", "100", "--out", out],
                      [(1.0, signal.SIGTERM)])
    assert r.returncode == 0, r.stderr
    doc = imulog_json("info", out)
    assert doc["duration_s"] > 10  # a second of wall time is far more virtual time
    for s in doc["sensors"]:
        assert s["end"]["stop_reason_name"] == "SIGTERM", s


@pytest.mark.usefixtures("firmware")
def test_real_time_stays_the_default(tmp_path: Path) -> None:
    out = tmp_path / "r.imlog"
    proc = subprocess.run([str(IMUSIM), "--", str(IMULOGD), "--rate", "50", "--duration", "0.5",
                           "--out", str(out)], capture_output=True, text=True, timeout=60,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    doc = imulog_json("info", out)
    assert abs(doc["t0_real_ns"] / 1e9 - time.time()) < 120


PROBE = textwrap.dedent("""
    import ctypes, json, os, select, struct, time
    libc = ctypes.CDLL(None, use_errno=True)
    r = {}
    r["mono0"] = time.monotonic_ns()
    r["real0"] = time.time_ns()
    time.sleep(3600)                        # clock_nanosleep
    r["after_sleep"] = time.monotonic_ns()
    select.select([], [], [], 5)            # select timeout
    r["after_select"] = time.monotonic_ns()
    p = select.poll()
    rd, wr = os.pipe()
    p.register(rd, select.POLLIN)
    r["poll_empty"] = len(p.poll(250))      # poll timeout: 250 ms
    r["after_poll"] = time.monotonic_ns()
    os.write(wr, b"x")
    r["poll_ready"] = len(p.poll(10000))    # a ready real fd: no time passes
    r["after_poll_ready"] = time.monotonic_ns()
    ep = select.epoll()
    r["epoll_empty"] = len(ep.poll(2.0))
    r["after_epoll"] = time.monotonic_ns()
    # a periodic virtual timerfd (10 ms, first at 25 ms), through libc as a C program would
    class TS(ctypes.Structure):
        _fields_ = [("s", ctypes.c_long), ("ns", ctypes.c_long)]
    class ITS(ctypes.Structure):
        _fields_ = [("interval", TS), ("value", TS)]
    fd = libc.timerfd_create(1, 0)          # CLOCK_MONOTONIC
    its = ITS(TS(0, 10_000_000), TS(0, 25_000_000))
    assert libc.timerfd_settime(fd, 0, ctypes.byref(its), None) == 0
    t = time.monotonic_ns()
    p2 = select.poll()
    p2.register(fd, select.POLLIN)
    r["tfd_poll"] = len(p2.poll(-1))        # infinite timeout, virtual timer pending
    r["tfd_wait"] = time.monotonic_ns() - t
    r["tfd_read1"] = struct.unpack("Q", os.read(fd, 8))[0]
    ep.register(fd, select.EPOLLIN)
    t = time.monotonic_ns()
    r["tfd_epoll"] = len(ep.poll(1.0))
    r["tfd_epoll_wait"] = time.monotonic_ns() - t
    time.sleep(0.1)
    r["tfd_read2"] = struct.unpack("Q", os.read(fd, 8))[0]   # expirations accumulate
    print(json.dumps(r))
""")


@pytest.mark.usefixtures("firmware")
def test_interposed_clocks_sleeps_and_waits() -> None:
    """Any program sees the virtual clock: Python's time, select, poll, epoll and a timerfd."""
    t0 = time.monotonic()
    proc = subprocess.run([str(IMUSIM), "--virtual-time", "--", sys.executable, "-c", PROBE],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - t0 < 30  # an hour of sleeping took no real hour
    r = json.loads(proc.stdout)
    ms = 1_000_000
    assert 1000 * 10**9 <= r["mono0"] < 1001 * 10**9
    assert 1767225600 * 10**9 <= r["real0"] < 1767225601 * 10**9
    assert r["after_sleep"] - r["mono0"] == 3600 * 10**9
    assert r["after_select"] - r["after_sleep"] == 5 * 10**9
    assert r["poll_empty"] == 0 and r["after_poll"] - r["after_select"] == 250 * ms
    assert r["poll_ready"] == 1 and r["after_poll_ready"] == r["after_poll"]
    assert r["epoll_empty"] == 0 and r["after_epoll"] - r["after_poll_ready"] == 2000 * ms
    assert r["tfd_poll"] == 1 and r["tfd_wait"] == 25 * ms
    assert r["tfd_read1"] == 1
    assert r["tfd_epoll"] == 1 and r["tfd_epoll_wait"] == 10 * ms
    # the one the epoll reported (at 35 ms, not read) and the ten of the 100 ms sleep (45..135 ms)
    assert r["tfd_read2"] == 11
