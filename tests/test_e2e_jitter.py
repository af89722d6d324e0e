"""End to end, in virtual time: the jitter rate fit against the simulator's truth.

The unmodified imulogd records for 60 s at 800 Hz under ``imusim --virtual-time`` while the
scenario injects host stalls (deterministic: virtual time jumps by each stall). In timer mode
(``--mode timer``: dithered polls at 2 x ODR, stamps at the read) the record has OVERWRITE GAPs
whose counts the daemon only estimates, and late stamps: the host's lower-envelope fit bridges
them.
In FIFO mode (the default; drained on a timer, or on the watermark edge with an INT line) the
stamps are reconstructed, and the host measures the rate from the DRAIN records' reads instead
(docs/analysis.md §1). The truth file gives each chip's true period and the true instant of
every sample it produced.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
from imulog.reader import Recording
from simrun import IMULOGD, IMUSIM, imulog, imulog_json, run

RATE = 800.0
# The daemon's frame read is 93 SCL clocks at the default 400 kHz: the chip latches the data at
# the start of the transfer, the stamp is its midpoint (docs/simulator.md "Bus time").
HALF_READ_NS = 116_250


def _stalls(seed: int, n: int = 30) -> str:
    """n stall faults of 2-30 ms (not whole periods), one every 0.8-1.8 s from 1 s on."""
    rnd = random.Random(seed)
    at, text = 1.0, []
    for _ in range(n):
        at += rnd.uniform(0.8, 1.8)
        text.append(f"[fault]\ntype = stall\nat = {at:.4f}\nduration = {rnd.uniform(0.002, 0.03):.5f}\n")
    return "".join(text)


GPIO = "[gpio]\nchip_name = gpiochip0\ngyro_int1 = 17\naccel_int1 = 22\n"
INT_ARGS = ["--gyro-int", "gpiochip0:17", "--accel-int", "gpiochip0:22"]


def _record(tmp_path: Path, scenario: str, seed: int,
            mode: tuple[str, ...] = ("--mode", "timer")) -> tuple[Path, dict]:
    scen, out, truth = tmp_path / "s.ini", tmp_path / "r.imlog", tmp_path / "truth.json"
    scen.write_text(scenario)
    r = run([IMUSIM, "--virtual-time", "--seed", str(seed), "--scenario", scen, "--truth", truth,
             "--", IMULOGD, "--rate", str(int(RATE)), "--duration", "60", "--quiet",
             *mode, "--out", out])
    assert r.returncode == 0, r.stderr
    return out, json.loads(truth.read_text())


def _truth_index(truth: dict, path: Path, chip: str, t_ns: np.ndarray) -> np.ndarray:
    """Index of the sample each stamp belongs to: the latest produced before its read began
    (right for stamps of undisturbed reads; a stall inside a transfer moves its midpoint)."""
    key = "gyro" if chip == "FXAS21002C" else "accel"
    instants = np.load(path.parent / truth["chips"][key]["instants_file"])
    return np.searchsorted(instants, np.asarray(t_ns) - HALF_READ_NS, side="right") - 1


def _true_ppm(truth: dict, chip: str) -> float:
    key = "gyro" if chip == "FXAS21002C" else "accel"
    (run0,) = truth["chips"][key]["runs"]
    return (1e9 / run0["period0_ns"] / RATE - 1.0) * 1e6


@pytest.mark.usefixtures("firmware")
@pytest.mark.parametrize(("seed", "ppm"), [(1, (2000, -1000)), (2, (150, -4200)), (3, (-35, 60))])
def test_the_bound_covers_the_truth_and_is_within_one_ppm_where_the_beat_allows(
        tmp_path: Path, seed: int, ppm: tuple[int, int]) -> None:
    """The bound always covers the true clock error, and every gap is bridged (one segment).
    It is <= 1 ppm when the 2 x ODR polls beat against the chip's clock at least 8 times in the
    record (|error| >~ 70 ppm in 60 s at 800 Hz); with a slower beat (-35, +60 ppm) the
    dithered polls still meet the samples at every phase, but only the envelope's band (one
    period) bounds the slope, and the bound is under 10 ppm (about 3 ppm; 8 ppm and 4 segments
    before the polls were dithered, docs/imulogd.md "Timer-polling mode")."""
    scenario = (f"[gyro]\nodr_error_ppm = {ppm[0]}\n[accel]\nodr_error_ppm = {ppm[1]}\n"
                + _stalls(seed))
    path, truth = _record(tmp_path, scenario, seed)
    assert len([f for f in truth["faults"] if f["type"] == "stall"]) == 30
    rec = Recording(str(path))
    doc = imulog_json("jitter", path)
    for s in doc["sensors"]:
        true_ppm = _true_ppm(truth, s["chip"])
        assert abs(s["rate_error_ppm"] - true_ppm) <= s["rate_uncertainty_ppm"], s
        beats = abs(true_ppm) * 1e-6 * 2 * RATE * 60.0  # times the poll phase slips by a poll
        assert s["rate_uncertainty_ppm"] <= (1.0 if beats >= 8 else 10.0), (beats, s)
        assert s["rate_method"] == "envelope" and s["rate_error_resolved"] is True
        assert s["seq_gaps"] >= 25 and s["unexplained_seq_gaps"] == 0
        # every gap bridged: the samples really missing, recounted from the time
        smp = rec.samples(s["sensor_id"])
        k = _truth_index(truth, path, s["chip"], smp.t_ns[[0, -1]])
        lost = int(k[-1] - k[0] + 1 - smp.t_ns.size) + int(smp.seq[0])  # seq 0: first produced
        assert s["dropped"] != lost  # the daemon's GAP counts are estimates...
        assert s["rate_segments"] == 1 and s["dropped_by_time"] == lost  # ...recounted exactly
        # so the long intervals with a seq step of 1 are late stamps, not losses
        assert s["time_gaps"] is None and s["late_stamp_episodes"] is not None
        # a stamp is late only beyond the stated bound (dithered polls come up to ~1.67 poll
        # periods apart on time): the 30 stalls' reads, a few stamps each, not thousands
        assert s["late_stamps"] <= 30 * 8, s["late_stamps"]


@pytest.mark.usefixtures("firmware")
def test_text_output_says_late_not_missing(tmp_path: Path) -> None:
    path, _ = _record(tmp_path, _stalls(4), 4)
    r = imulog("jitter", path)
    assert r.returncode == 0, r.stderr
    assert "time gaps" not in r.stdout
    assert "late stamps:" in r.stdout and "no sample missing" in r.stdout
    assert "rate fit: lower envelope" in r.stdout


@pytest.mark.usefixtures("firmware")
@pytest.mark.parametrize(("seed", "ppm", "wired"),
                         [(5, (2000, -1000), False), (6, (-35, 60), False),
                          (7, (150, -4200), True), (8, (-35, 60), True)])
def test_fifo_rate_comes_from_the_drain_reads_and_covers_the_truth(
        tmp_path: Path, seed: int, ppm: tuple[int, int], wired: bool) -> None:
    """FIFO mode under stalls: the rate fitted to the DRAIN reads (each a one-period bracket on
    the sample clock; with an INT line, the watermark edges inside those brackets) has a bound
    that covers the true clock error and is below 1 ppm in 60 s; every seq gap is a GAP."""
    scenario = (f"[gyro]\nodr_error_ppm = {ppm[0]}\n[accel]\nodr_error_ppm = {ppm[1]}\n"
                + (GPIO if wired else "") + _stalls(seed))
    mode = ("--mode", "fifo", *(INT_ARGS if wired else ()))
    path, truth = _record(tmp_path, scenario, seed, mode)
    doc = imulog_json("jitter", path)
    for s in doc["sensors"]:
        true_ppm = _true_ppm(truth, s["chip"])
        assert s["rate_method"] == ("edge" if wired else "drain"), s
        assert abs(s["rate_error_ppm"] - true_ppm) <= s["rate_uncertainty_ppm"], (true_ppm, s)
        assert s["rate_uncertainty_ppm"] <= 1.0, s
        assert s["unexplained_seq_gaps"] == 0
    text = imulog("jitter", path).stdout
    assert ("rate fit: FIFO watermark edges" if wired else "rate fit: FIFO drain reads") in text


def test_drain_fit_is_not_fooled_by_the_reconstructed_stamps(tmp_path: Path) -> None:
    """Synthetic drains of a chip 250 ppm fast, read on a dithered timer, with stamps that say
    0 ppm (what a daemon's early estimate could write): the fit follows the reads, and its bound
    covers 250 ppm; an ESTIMATED gap between drains splits the line, a wrong count across it
    does not bias the rate; overflowed drains are left out."""
    from imulog.jitter import fit_rate_brackets
    from imulog.series import drain_brackets

    rng = np.random.default_rng(3)
    period = 1e9 / 800.0 / (1 + 250e-6)
    reads = np.cumsum(rng.uniform(0.5, 1.5, 4000) * 5 * 1.25e6) + 1e6
    latest = np.floor(reads / period).astype(np.int64)  # newest sample produced before the read
    drains = np.zeros(reads.size, dtype=[("seq_first", "<u4"), ("n_samples", "<u2"),
                                         ("fifo_count", "u1"),
                                         ("flags", "u1"), ("t_read_start_ns", "<i8"),
                                         ("t_read_end_ns", "<i8")])
    first = np.concatenate(([0], latest[:-1] + 1))
    drains["seq_first"], drains["fifo_count"] = first, latest - first + 1
    drains["t_read_start_ns"] = reads.astype(np.int64)
    drains["n_samples"] = drains["fifo_count"]
    drains["t_read_end_ns"] = drains["t_read_start_ns"] + 600_000
    # a read preempted before its transfer by 300 us: it latched 300 us after its start stamp
    # (a sample produced in between is in its FIFO), and took 300 us longer
    late = 1234
    drains["t_read_end_ns"][late] += 300_000
    lt_late = int(np.floor((reads[late] + 300_000) / period))
    drains["fifo_count"][late] += lt_late - latest[late]
    # a chip reset at drain 2000: the daemon's count across it is 7 samples off, and flagged
    gap = np.zeros(1, dtype=[("seq_first", "<u4"), ("count", "<u4"), ("flags", "<u2")])
    gap["seq_first"], gap["flags"] = first[2000], 1
    drains["seq_first"][2000:] += 7
    drains["flags"][100] = 1  # OVERFLOW: its fifo_count says nothing of the newest sample
    drains["fifo_count"][100] = 3
    start, lt, cut, excess, _ = drain_brackets(drains, gap)
    assert start.size == reads.size - 1 and cut.sum() == 1
    assert excess.max() >= 299_000 and np.count_nonzero(excess > 1000) == 1
    fit = fit_rate_brackets(start, lt, cut, excess)
    assert fit is not None and fit.method == "drain" and fit.segments == 2
    err_ppm = (fit.rate_hz / 800.0 - 1) * 1e6
    assert abs(err_ppm - 250.0) <= fit.uncertainty_ppm <= 1.0, (err_ppm, fit)
    # the same drains without the flag: one line across a wrong count cannot fit the reads
    # within a period, so the bound grows or the fit refuses -- it never claims < 1 ppm wrongly
    bad = fit_rate_brackets(start, lt, np.zeros_like(cut), excess)
    assert bad is None or abs((bad.rate_hz / 800.0 - 1) * 1e6 - 250.0) <= bad.uncertainty_ppm


@pytest.mark.usefixtures("firmware")
@pytest.mark.parametrize("drift", [(600, -900), (30, -30)])
@pytest.mark.parametrize("mode", ["timer", "fifo"])
def test_a_drifting_rate_widens_the_bound_to_cover_the_mean_rate(tmp_path: Path, mode: str,
                                                                drift: tuple[int, int]) -> None:
    """odr_drift_ppm_per_hour: the rate is not constant; the bound covers the mean rate (the
    least-squares period of the true instants of the recorded samples)."""
    scenario = (f"[gyro]\nodr_drift_ppm_per_hour = {drift[0]}\n"
                f"[accel]\nodr_drift_ppm_per_hour = {drift[1]}\n")
    scen, path, truth_path = tmp_path / "s.ini", tmp_path / "r.imlog", tmp_path / "truth.json"
    scen.write_text(scenario)
    r = run([IMUSIM, "--virtual-time", "--scenario", scen, "--truth", truth_path, "--",
             IMULOGD, "--rate", str(int(RATE)), "--duration", "120", "--quiet", "--mode", mode,
             "--out", path])
    assert r.returncode == 0, r.stderr
    truth = json.loads(truth_path.read_text())
    rec = Recording(str(path))
    for s in imulog_json("jitter", path)["sensors"]:
        smp = rec.samples(s["sensor_id"])
        # timer stamps are read times (the sample they belong to is the latest before the
        # read); FIFO stamps are reconstructed, and with nothing lost seq is the sample's index
        k = (_truth_index(truth, path, s["chip"], smp.t_ns) if mode == "timer"
             else smp.seq.astype(np.int64))
        key = "gyro" if s["chip"] == "FXAS21002C" else "accel"
        instants = np.load(path.parent / truth["chips"][key]["instants_file"])[k].astype(float)
        x = (k - k.mean()).astype(float)
        mean_ppm = (1e9 / (np.dot(x, instants - instants.mean()) / np.dot(x, x)) / RATE - 1) * 1e6
        assert abs(s["rate_error_ppm"] - mean_ppm) <= s["rate_uncertainty_ppm"], (mean_ppm, s)
