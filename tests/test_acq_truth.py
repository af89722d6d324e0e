"""Acquisition measured against the simulator's truth: every mode, rate and fault.

Each test runs the daemon under ``imusim --virtual-time --truth`` (docs/simulator.md "Truth
file", "Virtual time", "Faults") and matches the recording to what the simulated chips really
produced with ``truthmatch`` (per sensor: the accounting identity ``recorded + Σ gaps ==
produced``, the true instant of every recorded sample, the timestamp error).

Modes: ``timer`` (polling), ``fifo`` without interrupt lines (drained on a timer), ``fifo`` with
the INT lines wired (drained on the watermark edge) and ``drdy`` (one read per data-ready edge).
The INT lines are the scenario's ``[gpio]`` wiring (docs/simulator.md "GPIO edges"): the gyro's
INT1 on line 17 and the accel's INT1 on line 22 of gpiochip0, given to the daemon as
``--gyro-int gpiochip0:17 --accel-int gpiochip0:22``. A mode this imulogd refuses as "not built
into this imulogd" makes its tests expected failures (strict: they turn into real tests, and an
unexpected pass is reported, as soon as the mode is built).
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import truthmatch as tm
from imulog.reader import Recording
from simrun import IMULOGD, IMUSIM, run_to_end

GPIO = "[gpio]\nchip_name = gpiochip0\ngyro_int1 = 17\naccel_int1 = 22\n"
INT_ARGS = ("--gyro-int", "gpiochip0:17", "--accel-int", "gpiochip0:22")
#: One 7-byte STATUS + X/Y/Z read on the simulated 400 kHz bus takes 232.5 µs (93 clocks).
FRAME_NS = 232_500
RATES = (200, 400, 800)


@dataclass(frozen=True)
class Mode:
    """An acquisition mode as the daemon is asked for it."""

    id: str
    mode: str
    args: tuple[str, ...] = ()

    def fallback_bound_ns(self, rate_hz: float) -> float:
        """Timestamp error bound (ns) where the recording states none (format 1.0): timer mode
        stamps the midpoint of the read, up to one poll period (half a sample period) plus the
        read after the sample; the event-driven and FIFO modes are held to one sample period."""
        if self.mode == "timer":
            return 0.5e9 / rate_hz + FRAME_NS
        return 1e9 / rate_hz


TIMER = Mode("timer", "timer")
FIFO = Mode("fifo", "fifo")
FIFO_INT = Mode("fifo-int", "fifo", INT_ARGS)
DRDY = Mode("drdy", "drdy", INT_ARGS)
MODES = (TIMER, FIFO, FIFO_INT, DRDY)


@functools.cache
def refused(mode: str) -> bool:
    """True if this imulogd refuses ``--mode MODE`` as not built in (exit 2 and that message)."""
    if not (IMULOGD.exists() and IMUSIM.exists()):
        return False  # the firmware fixture fails the tests with its own message
    with tempfile.TemporaryDirectory() as d:
        p = subprocess.run([str(IMUSIM), "--virtual-time", "--", str(IMULOGD), "--mode", mode,
                            "--duration", "0.01", "--quiet", "--out", d + "/"],
                           capture_output=True, text=True, timeout=60, check=False)
    return p.returncode == 2 and "not built into this imulogd" in p.stderr


# Cases the daemon does not get right yet, by key ("books-MODE-FAULT", "stalls-MODE-RATE",
# "transfer-stall-MODE"), each with the reason: strict expected failures, so a case fails the day
# the daemon gets it right and must then leave this table. Empty: every case holds.
KNOWN: dict[str, str] = {}


def mode_param(m: Mode, *rest: object, known: str | None = None) -> object:
    """A pytest parameter for mode ``m``: an expected failure while imulogd refuses the mode, or
    while the case is in KNOWN (``known`` is its key)."""
    marks = [pytest.mark.xfail(refused(m.mode), strict=True,
                               reason=f"imulogd --mode {m.mode} is not built into this imulogd yet")]
    if known in KNOWN:
        marks.append(pytest.mark.xfail(strict=True, reason=KNOWN[known]))
    return pytest.param(m, *rest, marks=marks, id="-".join([m.id, *map(str, rest)]))


@dataclass
class Acquired:
    """One run: the daemon's exit, the recording, its truth and the matches by sensor."""

    proc: subprocess.CompletedProcess
    rec: Path
    truth: dict
    match: dict[str, tm.SensorMatch]


def acquire(tmp: Path, m: Mode, rate: int, duration_s: float, faults: str = "",
            timeout_s: float = 30.0, globals_: str = "") -> Acquired:
    """Record ``duration_s`` virtual seconds at ``rate`` Hz in mode ``m`` with the given
    ``[fault]`` sections (and global scenario keys); match the recording to the truth."""
    scen = tmp / "scene.ini"
    scen.write_text(globals_ + GPIO + faults)
    rec, truth = tmp / "rec.imlog", tmp / "truth.json"
    cmd = [str(IMUSIM), "--virtual-time", "--scenario", str(scen), "--truth", str(truth), "--",
           str(IMULOGD), "--mode", m.mode, *m.args, "--rate", str(rate), "--duration",
           f"{duration_s:g}", "--quiet", "--out", str(rec)]
    proc = run_to_end(cmd, timeout_s, f"imulogd --mode {m.mode} {' '.join(m.args)}: "
                      f"{duration_s:g} s of virtual time")
    assert proc.returncode == 0, f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr}"
    match = tm.match_recording(rec, truth, bound_ns=m.fallback_bound_ns(rate))
    assert set(match) == {"gyro", "accel"}, match
    return Acquired(proc, rec, json.loads(truth.read_text()), match)


@pytest.mark.parametrize(("m", "rate"), [mode_param(m, r) for m in MODES for r in RATES])
def test_accounting_and_timestamps(firmware: Path, tmp_path: Path, m: Mode, rate: int) -> None:
    """No faults: every sample the chip produced is recorded once, at the right instant, within
    the stated bound (p99.9)."""
    a = acquire(tmp_path, m, rate, 30.0)
    for s in a.match.values():
        info = s.describe()
        assert s.identity_exact and s.holes_ok, info
        assert s.seq_identity_diff == 0 and s.lost == 0, info
        assert s.mismatched == 0 and s.duplicates == 0, info
        assert s.produced >= 0.99 * 30 * rate, info
        assert s.stats.p999_abs_us <= s.stats.bound_us, info


@pytest.mark.parametrize("rate", RATES)
def test_int_driven_chips_share_wake_ups_and_keep_their_edges(firmware: Path, tmp_path: Path,
                                                              rate: int) -> None:
    """fifo mode with both INT lines (docs/imulogd.md, "FIFO mode"): nearly every drain still
    has its watermark edge (the edges not waited on are read from the kernel's queue), the
    early drains that bring the chips together are at most one per chip per second, and the
    wake-ups are shared: most drains of one chip start right after a drain of the other (its
    burst's bus time plus 0.5 ms), where independent edges would rarely meet."""
    dur = 20.0
    a = acquire(tmp_path, FIFO_INT, rate, dur)
    rec = Recording(a.rec)
    wm = rec.sensor(rec.sensors[0]).fifo_watermark
    drains = [rec.drains(sid) for sid in rec.sensors]
    for sid, d in zip(rec.sensors, drains, strict=True):
        edge = (d["flags"] & 2) != 0
        early = d["fifo_count"] < wm
        assert edge.mean() >= 0.95, (sid, edge.mean())
        assert int(early.sum()) <= dur + 2, (sid, int(early.sum()))
    first, second = (d["t_read_start_ns"].astype(np.int64) for d in drains)
    dur0 = drains[0]["t_read_end_ns"].astype(np.int64) - first
    i = np.clip(np.searchsorted(second, first), 1, second.size - 1)
    near = np.minimum(np.abs(second[i] - first), np.abs(second[i - 1] - first))
    shared = float(np.mean(near <= dur0 + 500_000))
    assert shared >= 0.7, shared  # (independent edges: 0.05 at 200 Hz, 0.42 at 800 Hz)
    for s in a.match.values():
        assert s.stats.p999_abs_us <= s.stats.bound_us, s.describe()


STALLS_30MS = "".join(f"[fault]\ntype = stall\nat = {at:g}\nduration = 0.03\n"
                      for at in (2, 4.0137, 6.5, 9.001, 11.3, 13.77, 16.2, 18.5))


@pytest.mark.parametrize(("m", "rate"), [mode_param(m, r, known=f"stalls-{m.id}-{r}")
                                         for m in (FIFO, FIFO_INT) for r in RATES])
def test_fifo_loses_nothing_in_30ms_stalls(firmware: Path, tmp_path: Path, m: Mode,
                                           rate: int) -> None:
    """The default watermark leaves room for a 30 ms stall at every rate (32 − ceil(30 ms·ODR)
    − 3: 23 at 200 Hz, 17 at 400 Hz, 5 at 800 Hz, where the FIFO holds 40 ms): a 30 ms host
    stall costs no sample."""
    a = acquire(tmp_path, m, rate, 20.0, STALLS_30MS)
    assert sum(f["type"] == "stall" for f in a.truth["faults"]) == 8
    for s in a.match.values():
        info = s.describe()
        assert s.lost == 0 and s.identity_exact and s.recorded == s.produced, info
        assert s.mismatched == 0 and s.duplicates == 0, info


FAULTS = {
    "nack-burst": "[fault]\ntype = nack\nchip = gyro\nat = 3\nduration = 0.1\n",
    "nack-random": "[fault]\ntype = nack\nchip = gyro\nat = 2\nduration = 4\nrate = 0.05\n",
    "timeout": "[fault]\ntype = timeout\nchip = accel\nat = 3\nduration = 0.1\ntimeout_ms = 20\n",
    "lockup": "[fault]\ntype = lockup\nat = 3\nduration = 0.5\ntimeout_ms = 100\n",
    "slow": "[fault]\ntype = slow\nchip = gyro\nat = 3\nduration = 1\ndelay_ms = 1\n",
    "reset": "[fault]\ntype = reset\nchip = gyro\nat = 3\n",
    "unplug": "[fault]\ntype = unplug\nchip = accel\nat = 3\nduration = 1\n",
    "stall": "[fault]\ntype = stall\nat = 3\nduration = 0.2\n",
}


@pytest.mark.parametrize(("m", "fault"), [mode_param(m, f, known=f"books-{m.id}-{f}")
                                          for m in MODES for f in FAULTS])
def test_faults_keep_the_books(firmware: Path, tmp_path: Path, m: Mode, fault: str) -> None:
    """Under each fault the identity holds: exactly where the loss is a chip count, within the
    gap's estimate where the GAP says ESTIMATED (every gap of a format 1.0 file)."""
    a = acquire(tmp_path, m, 800, 8.0, FAULTS[fault])
    typ = FAULTS[fault].split("type = ")[1].split()[0]
    assert [f["type"] for f in a.truth["faults"]] == [typ], a.truth["faults"]
    for s in a.match.values():
        info = s.describe()
        assert s.seq_identity_diff == 0, info
        assert s.holes_ok and s.identity_ok, info
        if typ != "slow":  # slow transfers move timestamps by design; elsewhere a shift is a loss
            assert s.mismatched == 0 and s.duplicates == 0, info


def _reads_after(trace: Path, addr: int, t_s: float) -> tuple[float, float]:
    """Start times (s, simulator clock) of the first successful read transfer to ``addr`` at
    or after ``t_s`` in an ``IMUSIM_TRACE`` file, and of the next transfer on the bus after it.
    """
    t_read = None
    with trace.open() as f:
        for line in f:
            w = line.split()
            t = float(w[0])
            if t_read is None:
                if t >= t_s and int(w[1], 16) == addr and w[2] == "R" and "rc=ok" in w:
                    t_read = t
            elif t > t_read:
                return t_read, t
    raise AssertionError(f"{trace}: no read of 0x{addr:02X} after {t_s} s, or none after it")


EPOCH = "monotonic_start = 1000\n"


@pytest.mark.parametrize("m", [mode_param(m, known=f"transfer-stall-{m.id}") for m in MODES])
def test_stall_inside_a_transfer(firmware: Path, tmp_path: Path, m: Mode) -> None:
    """A 200 ms host stall that begins while a gyro read is on the wire (where a real-time
    stall always sits, docs/simulator.md "Faults"): the books still balance. The transfer is
    found in the trace of the same run without the stall (virtual time is deterministic up to
    the fault); the fault clock's origin is the daemon's first open of the bus, which happens
    at ``monotonic_start`` before anything sleeps."""
    clean = tmp_path / "clean"
    clean.mkdir()
    scen = clean / "scene.ini"
    scen.write_text(EPOCH + GPIO)
    trace = clean / "trace.txt"
    subprocess.run([str(IMUSIM), "--virtual-time", "--scenario", str(scen), "--",
                    str(IMULOGD), "--mode", m.mode, *m.args, "--rate", "800", "--duration", "4",
                    "--quiet", "--out", str(clean / "rec.imlog")],
                   env={**os.environ, "IMUSIM_TRACE": str(trace)}, capture_output=True, timeout=120,
                   check=True)
    t_read, t_next = _reads_after(trace, 0x21, 1003.0)
    at = t_read - 1000.0 + 20e-6  # 20 µs into the transfer
    a = acquire(tmp_path, m, 800, 8.0, f"[fault]\ntype = stall\nat = {at:.6f}\nduration = 0.2\n",
                globals_=EPOCH)
    (stall,) = a.truth["faults"]
    # taken at the first call after `at`: at the end of that transfer, before the next one
    assert round(t_read * 1e9) < stall["t_start_ns"] <= round(t_next * 1e9), (stall, t_read)
    for s in a.match.values():
        assert s.seq_identity_diff == 0 and s.holes_ok and s.identity_ok, s.describe()
