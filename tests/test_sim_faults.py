"""Scripted faults (docs/simulator.md "Faults"), observed from outside the fixture.

Each test runs the unmodified imulogd under ``imusim --virtual-time`` with a scenario naming one
fault and checks what the recording shows and what the truth file lists.  The expected
observations follow from the documented behaviour of the fixture (docs/simulator.md) and of the
daemon (docs/imulogd.md: one retry per failed read, READ_ERROR events limited to 10 per 10 s per
sensor, a READ_ERROR GAP when data returns after failed reads, an OVERWRITE GAP when the chip
overwrote unread samples, no re-initialisation of a chip during a run).
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from simrun import IMULOGD, IMUSIM

RATE = 200.0
DURATION = 6.0
PPM = {0: 2000.0, 1: -1000.0}  # default scenario: gyro (sensor 0), accel (sensor 1)
GAP_OVERWRITE, GAP_READ_ERROR, GAP_CHIP_RESET, GAP_UNPLUG = 1, 2, 4, 7
GAP_ESTIMATED = 0x0001


@dataclass
class Faulty:
    proc: subprocess.CompletedProcess
    path: Path
    faults: list[dict]

    def rec(self):
        from imulog.reader import Recording

        return Recording(self.path)


def _odr(sensor: int) -> float:
    return RATE * (1 + PPM[sensor] * 1e-6)


@pytest.fixture()
def faulty(firmware: Path, tmp_path: Path):
    """Run the daemon under virtual time with `scenario`; return the run, file and fault list."""

    def go(scenario: str, expect_rc: int = 0, virtual: bool = True) -> Faulty:
        scen = tmp_path / "fault.ini"
        scen.write_text(scenario)
        out = tmp_path / "rec.imlog"
        truth = tmp_path / "truth.json"
        cmd = [str(IMUSIM), *(["--virtual-time"] if virtual else []), "--scenario", str(scen),
               "--truth", str(truth), "--", str(IMULOGD), "--mode", "timer", "--rate", str(RATE),
               "--duration", str(DURATION), "--out", str(out)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        assert proc.returncode == expect_rc, proc.stderr
        faults = json.loads(truth.read_text())["faults"] if truth.exists() else []
        return Faulty(proc, out, faults)

    return go


def _one_fault(f: Faulty, chip: str, typ: str) -> dict:
    assert [(x["chip"], x["type"]) for x in f.faults] == [(chip, typ)], f.faults
    return f.faults[0]


def _events(rec, sensor: int, name: str) -> list:
    return [e for e in rec.events() if e.sensor_id == sensor and e.name == name]


def _summary(stderr: str, chip: str) -> dict[str, int]:
    """The final summary line of one chip, as numbers: recorded, lost, transfer errors, ..."""
    line = next(x for x in stderr.splitlines() if f"{chip}: recorded" in x)
    out = {}
    for key in ("recorded", "lost", "transfer errors", "retries", "re-initialisations",
                "reset", "unplug", "estimated"):
        tail = line.split(f"{key} " if key != "estimated" else "; ")[1]
        out[key] = int(tail.split()[0].rstrip(",;)"))
    return out


def test_nack_burst(faulty) -> None:
    """A 90 ms NACK burst: shorter than the 100 ms of failures after which the daemon takes a
    chip as lost and only re-probes it (docs/imulogd.md "Loss accounting and recovery"; with
    dithered polls a 100 ms burst can span that long between two good reads)."""
    f = faulty("[fault]\ntype = nack\nchip = gyro\nat = 2\nduration = 0.09\n")
    truth = _one_fault(f, "gyro", "nack")
    assert truth["t_end_ns"] - truth["t_start_ns"] == 90_000_000
    rec = f.rec()
    ev = _events(rec, 0, "READ_ERROR")
    assert 1 <= len(ev) <= 10 and all("EREMOTEIO" in e.text for e in ev)
    assert all(truth["t_start_ns"] <= e.t_mono_ns <= truth["t_end_ns"] for e in ev)
    gaps = rec.gaps(0)
    assert len(gaps) == 1 and gaps["reason"][0] == GAP_READ_ERROR
    assert abs(int(gaps["count"][0]) - 0.09 * _odr(0)) <= 1
    assert gaps["t_start_ns"][0] <= truth["t_start_ns"] and gaps["t_end_ns"][0] >= truth["t_end_ns"]
    assert len(rec.gaps(1)) == 0 and not _events(rec, 1, "READ_ERROR")  # the accel is fine
    # every NACKed transfer is one failed read the daemon counted
    nacked = int(truth["detail"].split("nacked=")[1])
    summary = _summary(f.proc.stderr, "FXAS21002C")
    assert summary["recorded"] == len(rec.samples(0))
    assert summary["lost"] == int(gaps["count"][0])
    assert summary["transfer errors"] == nacked and summary["retries"] == 0
    # one failure episode: logged when it starts and, with its counts, when it ends
    assert f.proc.stderr.count("transfer failed: Remote I/O error; retrying") == 1
    assert f"transfers work again: {nacked} failed (EREMOTEIO)" in f.proc.stderr


def test_random_nacks_are_retried(faulty) -> None:
    f = faulty("[fault]\ntype = nack\nchip = gyro\nat = 1\nduration = 4\nrate = 0.05\n")
    truth = _one_fault(f, "gyro", "nack")
    kv = dict(x.split("=") for x in truth["detail"].split())
    transfers, nacked = int(kv["transfers"]), int(kv["nacked"])
    assert 0.02 < nacked / transfers < 0.09
    summary = _summary(f.proc.stderr, "FXAS21002C")
    read_errors, retries = summary["transfer errors"], summary["retries"]
    assert read_errors == nacked
    assert retries > 0.8 * nacked  # a lone NACK is retried at once, and the retry works


def test_bus_timeout(faulty) -> None:
    f = faulty("[fault]\ntype = timeout\nchip = accel\nat = 2\nduration = 0.1\ntimeout_ms = 20\n")
    truth = _one_fault(f, "accel", "timeout")
    rec = f.rec()
    ev = _events(rec, 1, "READ_ERROR")
    assert ev and all("ETIMEDOUT" in e.text for e in ev)
    # each failing transfer takes 20 ms of bus time: the gyro's reads are delayed too
    assert len(rec.gaps(1)) == 1 and rec.gaps(1)["reason"][0] == GAP_READ_ERROR
    g = rec.gaps(0)
    assert len(g) >= 1 and set(g["reason"]) == {GAP_OVERWRITE}
    assert not _events(rec, 0, "READ_ERROR")
    assert "transfers=" in truth["detail"]


def test_bus_lockup(faulty) -> None:
    f = faulty("[fault]\ntype = lockup\nat = 2\nduration = 0.5\ntimeout_ms = 100\n")
    truth = _one_fault(f, "bus", "lockup")
    assert truth["t_end_ns"] - truth["t_start_ns"] == 500_000_000
    rec = f.rec()
    for sensor in (0, 1):
        gaps = rec.gaps(sensor)
        assert len(gaps) == 1 and gaps["reason"][0] == GAP_READ_ERROR, gaps
        assert abs(int(gaps["count"][0]) - 0.5 * _odr(sensor)) <= 2
    assert any("ETIMEDOUT" in e.text for e in rec.events() if e.name == "READ_ERROR")
    # after the release the bus works: data to the end
    for sensor in (0, 1):
        assert rec.samples(sensor).t_ns[-1] > truth["t_end_ns"] + 3 * 10**9


def test_chip_reset_mid_run(faulty) -> None:
    """Registers back to defaults = standby: the daemon notices that no data comes, reads
    CTRL_REG1 back, re-initialises the chip (one CHIP_REINIT event) and records on; the samples
    the chip produced before the reset and never delivered are one estimated CHIP_RESET gap."""
    f = faulty("[fault]\ntype = reset\nchip = gyro\nat = 2\n")
    truth = _one_fault(f, "gyro", "reset")
    rec = f.rec()
    t_g = rec.samples(0).t_ns
    assert t_g[-1] > truth["t_start_ns"] + 3e9  # the gyro records again after the reset
    reinit = _events(rec, 0, "CHIP_REINIT")
    assert len(reinit) == 1 and "reset" in reinit[0].text
    assert truth["t_start_ns"] < reinit[0].t_mono_ns < truth["t_start_ns"] + 0.2e9
    gaps = rec.gaps(0)
    assert len(gaps) <= 1 and all(gaps["reason"] == GAP_CHIP_RESET)
    assert all(gaps["flags"] & GAP_ESTIMATED)
    assert rec.samples(1).t_ns[-1] > truth["t_start_ns"] + 3.5e9  # the accel goes on
    summary = _summary(f.proc.stderr, "FXAS21002C")
    assert summary["re-initialisations"] == 1 and summary["transfer errors"] == 0


def test_unplug_then_back(faulty) -> None:
    """ENXIO while unplugged: the chip is declared lost, probed every 0.2 s, and when it answers
    in its power-on state it is re-initialised; one CHIP_REINIT event and one UNPLUG gap."""
    f = faulty("[fault]\ntype = unplug\nchip = gyro\nat = 2\nduration = 1\n")
    truth = _one_fault(f, "gyro", "unplug")
    rec = f.rec()
    ev = _events(rec, 0, "READ_ERROR")
    assert ev and all("ENXIO" in e.text for e in ev)
    assert all(truth["t_start_ns"] <= e.t_mono_ns < truth["t_end_ns"] for e in ev)
    reinit = _events(rec, 0, "CHIP_REINIT")
    assert len(reinit) == 1 and "unplugged" in reinit[0].text
    assert truth["t_end_ns"] <= reinit[0].t_mono_ns < truth["t_end_ns"] + 0.3e9
    gaps = rec.gaps(0)
    assert len(gaps) == 1 and gaps["reason"][0] == GAP_UNPLUG and gaps["flags"][0] & GAP_ESTIMATED
    t = rec.samples(0).t_ns
    assert not np.any((t > truth["t_start_ns"]) & (t < truth["t_end_ns"]))  # no power, no data
    assert t[-1] > truth["t_end_ns"] + 2e9  # recording again after the replug
    summary = _summary(f.proc.stderr, "FXAS21002C")
    assert summary["re-initialisations"] == 1 and summary["unplug"] == int(gaps["count"][0])
    assert "not answering since" in f.proc.stderr


def test_wrong_who_am_i_at_start(faulty) -> None:
    f = faulty("[fault]\ntype = who_am_i\nchip = accel\nvalue = 0x2A\n", expect_rc=3)
    assert ("MMA8451Q at 0x1D on /dev/i2c-1: WHO_AM_I (reg 0x0D) reads 0x2A, expected 0x1A"
            in f.proc.stderr)
    assert not f.path.exists()
    truth = _one_fault(f, "accel", "who_am_i")
    assert truth["detail"] == "value=0x2A"


def test_stuck_data(faulty) -> None:
    f = faulty("[fault]\ntype = stuck\nchip = gyro\nat = 2\nduration = 1\n")
    truth = _one_fault(f, "gyro", "stuck")
    s = f.rec().samples(0)
    inside = (s.t_ns > truth["t_start_ns"] + 10**7) & (s.t_ns < truth["t_end_ns"])
    assert inside.sum() >= 0.98 * 0.99 * _odr(0)  # samples keep coming at the full rate
    assert len(np.unique(s.raw[inside], axis=0)) == 1
    assert len(np.unique(s.raw[~inside], axis=0)) > 500  # noise everywhere else
    assert len(f.rec().gaps(0)) == 0


def test_slow_transfers_shift_timestamps(faulty, tmp_path: Path) -> None:
    """Each gyro transfer takes 1 ms more: the gyro's midpoint timestamp moves by 0.5 ms, the
    accel (read after it in the same tick) by 1 ms; nothing is lost at 200 Hz. Measured against
    the same run without the fault: in virtual time, with the poll deadlines' fixed dither
    seed, its polls are at the same instants (docs/imulogd.md "Timer-polling mode")."""
    ref = faulty("")
    (tmp_path / "rec.imlog").rename(tmp_path / "ref.imlog")
    ref = Faulty(ref.proc, tmp_path / "ref.imlog", ref.faults).rec()
    f = faulty("[fault]\ntype = slow\nchip = gyro\nat = 2\nduration = 1\ndelay_ms = 1\n")
    truth = _one_fault(f, "gyro", "slow")
    rec = f.rec()
    for sensor, shift in ((0, 500_000), (1, 1_000_000)):
        s, r = rec.samples(sensor), ref.samples(sensor)
        assert len(rec.gaps(sensor)) == 0 and np.array_equal(s.seq, r.seq)
        moved = s.t_ns.astype(np.int64) - r.t_ns.astype(np.int64)
        before = s.t_ns < truth["t_start_ns"]
        inside = (s.t_ns > truth["t_start_ns"] + 10**7) & (s.t_ns < truth["t_end_ns"] - 10**7)
        assert np.all(moved[before] == 0)
        # most samples are read at the same poll as without the fault; the rest come from a
        # tick made late by the slow one, or (accel) were produced during the added 1 ms and
        # read a poll earlier
        values, counts = np.unique(moved[inside], return_counts=True)
        assert values[np.argmax(counts)] == shift and counts.max() > 0.5 * inside.sum()


def test_host_stall(faulty) -> None:
    f = faulty("[fault]\ntype = stall\nat = 2\nduration = 0.2\n")
    truth = _one_fault(f, "host", "stall")
    assert truth["t_end_ns"] - truth["t_start_ns"] == 200_000_000
    rec = f.rec()
    for sensor in (0, 1):
        gaps = rec.gaps(sensor)
        assert len(gaps) == 1 and gaps["reason"][0] == GAP_OVERWRITE, gaps
        assert abs(int(gaps["count"][0]) - 0.2 * _odr(sensor)) <= 1


def test_host_stall_in_real_time(faulty) -> None:
    """Real time: the stall is a real sleep inside the next bus transfer.  The daemon stamps a
    read at the midpoint of its transfer, so the chip whose transfer held the stall shows about
    half of it; the other one (or the same one at its next read) shows all of it."""
    f = faulty("[fault]\ntype = stall\nat = 2\nduration = 0.3\n", virtual=False)
    _one_fault(f, "host", "stall")
    rec = f.rec()
    counts = [int(c) for sensor in (0, 1) for c in rec.gaps(sensor)["count"]]
    assert counts and max(counts) >= 0.3 * RATE * 0.8, counts


def test_int_line_held_by_another_program(firmware: Path, tmp_path: Path) -> None:
    """A data-ready/FIFO line another program holds (EBUSY): one line naming the chip, the line
    and the reason, exit 3, and no recording is started."""
    scen, out = tmp_path / "held.ini", tmp_path / "rec.imlog"
    scen.write_text("[gpio]\nheld_line = 22\n")
    proc = subprocess.run([str(IMUSIM), "--virtual-time", "--scenario", str(scen), "--",
                           str(IMULOGD), "--mode", "fifo", "--accel-int", "gpiochip0:22",
                           "--duration", "1", "--out", str(out)],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 3, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if "INT line" in x]
    assert len(lines) == 1, proc.stderr
    assert "MMA8451Q INT line" in lines[0] and "gpiochip0" in lines[0] and "22" in lines[0]
    assert 'another program holds it: consumer "other"' in lines[0], lines[0]
    assert not out.exists()
