"""The assertion groups of the acceptance suite (docs/acceptance-suite.md "What is checked").

Each ``check_*`` function takes a :class:`Run` (one scenario's daemon run, its recording and its
truth file) and returns the failures it found, one line each, empty when the group passes; the
runner collects every group's failures before it reports, so one message shows all that is wrong
with a scenario. The host side is the ``imulog`` CLI with ``--json`` (what a user runs); the truth
side is the simulator's truth file, matched to the recording by ``truthmatch`` (accounting,
true instants, timestamp errors).
"""

from __future__ import annotations

import json
import math
import subprocess
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import truthmatch as tm
from acceptance_expect import CountRange, Expect
from simrun import imulog

__all__ = ["CHECKERS", "Run", "true_rate_error_ppm"]

#: The truth file's SI unit suffix of each sensor's scenario values (docs/simulator.md "Truth file").
SI_SUFFIX = {"gyro": "rad_s", "accel": "m_s2"}
#: The SI unit ``imulog analyze`` reports each sensor in by default.
SI_UNIT = {"gyro": "rad/s", "accel": "m/s^2"}
#: Truth-file scenario key of each noise term (before the unit suffix) and its unit tail.
TERM_KEYS = {"N": ("white_noise", "_per_sqrt_hz"), "B": ("bias_instability", ""),
             "K": ("rate_random_walk", "_per_sqrt_s"), "R": ("rate_ramp", "_per_s")}


@dataclass
class Run:
    """One scenario run: the daemon's exit, the recording, the truth, and the host's reports
    (each computed once, when a check first asks)."""

    expect: Expect
    proc: subprocess.CompletedProcess
    rec: Path
    truth_path: Path

    @cached_property
    def truth(self) -> dict:
        """The truth file's JSON."""
        return json.loads(self.truth_path.read_text())

    @cached_property
    def chips(self) -> dict[str, tm.ChipTruth]:
        """Each chip's true sample instants."""
        return tm.load_truth(self.truth_path)

    @cached_property
    def match(self) -> dict[str, tm.SensorMatch]:
        """The recording matched to the truth, per sensor (bound: the recording's own)."""
        return tm.match_recording(self.rec, self.truth_path)

    def host(self, *args: str) -> dict:
        """``imulog ARGS --json``, parsed; a failure of the command is an AssertionError."""
        r = imulog(*args, "--json")
        if r.returncode != 0:
            raise AssertionError(f"imulog {' '.join(args)} --json: exit {r.returncode}: "
                                 f"{r.stderr.strip()}")
        return json.loads(r.stdout)

    @cached_property
    def info(self) -> dict:
        """``imulog info --json`` of the recording."""
        return self.host("info", str(self.rec))

    @cached_property
    def jitter(self) -> dict:
        """``imulog jitter --json`` of the recording."""
        return self.host("jitter", str(self.rec))

    def sensor_info(self) -> dict[str, dict]:
        """``info``'s sensors by name."""
        return {s["name"]: s for s in self.info["sensors"]}


def _range_fail(what: str, n: int, want: CountRange) -> list[str]:
    return [] if n in want else [f"{what}: {n}, expected {want}"]


def check_exit(run: Run) -> list[str]:
    """A run expected to fail: the exit status, and no recording left behind."""
    e, out = run.expect, []
    if run.proc.returncode != e.exit_code:
        out.append(f"exit status {run.proc.returncode}, expected {e.exit_code}")
    if run.rec.exists():
        out.append(f"a recording was written ({run.rec.stat().st_size} bytes), expected none")
    return out


def check_stderr(run: Run) -> list[str]:
    """The texts the daemon's stderr must contain."""
    return [f"stderr lacks {t!r}" for t in run.expect.stderr if t not in run.proc.stderr]


def check_faults(run: Run) -> list[str]:
    """The truth file lists the injected faults: their types and how many began."""
    e, faults = run.expect, run.truth["faults"]
    out = []
    types = sorted({f["type"] for f in faults})
    if e.fault_types and types != sorted(e.fault_types):
        out.append(f"fault types in the truth {types}, expected {sorted(e.fault_types)}")
    if e.fault_count is not None and len(faults) != e.fault_count:
        out.append(f"{len(faults)} faults in the truth, expected {e.fault_count}")
    return out


def check_accounting(run: Run) -> list[str]:
    """Every sample each chip produced is recorded once or counted in a GAP, exactly where the
    GAP counts are chip counts, within the estimate where they are ESTIMATED; the file's own
    identity holds and the daemon's END totals equal the file's."""
    e, out = run.expect, []
    info = run.sensor_info()
    if set(run.match) != set(info):
        out.append(f"sensors matched {sorted(run.match)}, recorded {sorted(info)}")
    for name, m in run.match.items():
        bad = []
        if m.seq_identity_diff != 0:
            bad.append(f"recorded + lost − (last seq + 1) = {m.seq_identity_diff}")
        if not m.identity_ok:
            bad.append("recorded + lost ≠ produced beyond the estimates' tolerance")
        if e.exact and not m.identity_exact:
            bad.append("recorded + lost ≠ produced (exact asked)")
        if m.duplicates > e.max_duplicates:
            bad.append(f"{m.duplicates} recorded samples matched to a true sample already "
                       f"matched (allowed {e.max_duplicates})")
        if m.mismatched > e.max_mismatched:
            bad.append(f"{m.mismatched} samples off their true instant by a period or more "
                       f"(allowed {e.max_mismatched})")
        floor = e.min_produced_fraction * e.duration_s * e.rate_hz
        if m.produced < floor:
            bad.append(f"produced {m.produced} < {floor:.0f} (min_produced_fraction)")
        end = info.get(name, {}).get("end")
        if end is None or not end["matches_counted"]:
            bad.append(f"END record {end} does not match the file's counts")
        if bad:
            out.append(f"{name}: {'; '.join(bad)} [{m.describe()}]")
    return out


def check_timestamps(run: Run) -> list[str]:
    """Timestamps within the bound the recording states (format 1.1 ``ts_error_bound_ns``)."""
    e, out = run.expect, []
    for name, m in run.match.items():
        s = m.stats
        if e.p999_within_bound and not s.p999_abs_us <= s.bound_us:
            out.append(f"{name}: p99.9 |t − t_true| {s.p999_abs_us:.1f} µs > the stated bound "
                       f"{s.bound_us:.1f} µs")
        if e.max_beyond_bound is not None and s.frac_beyond_bound > e.max_beyond_bound:
            out.append(f"{name}: {s.frac_beyond_bound:.3%} of the stamps beyond the stated bound "
                       f"{s.bound_us:.1f} µs (allowed {e.max_beyond_bound:.3%})")
    return out


def check_gaps(run: Run) -> list[str]:
    """The GAP records by reason: only the reasons listed for each sensor, their record and
    sample counts in range (a reason listed with 0 records allowed may be absent); a sensor the
    file does not list has no GAP."""
    out = []
    for name, s in run.sensor_info().items():
        want = run.expect.gaps.get(name, {})
        got = s["gaps"]["by_reason"]
        if set(got) - set(want):
            out.append(f"{name}: GAP reasons {sorted(got)}, expected only {sorted(want)} ({got})")
        for reason, (records, samples) in want.items():
            g = got.get(reason, {"count": 0, "samples": 0})
            out += _range_fail(f"{name}: {reason} GAP records", g["count"], records)
            if samples is not None:
                out += _range_fail(f"{name}: {reason} GAP samples", g["samples"], samples)
    return out


def check_events(run: Run) -> list[str]:
    """The EVENT records each sensor must have, by name, their numbers in range."""
    ids = {s["sensor_id"]: s["name"] for s in run.info["sensors"]}
    if run.info["events_total"] > len(run.info["events"]):
        return [f"{run.info['events_total']} events, more than info lists"]
    got = Counter((ids.get(ev["sensor_id"]), ev["name"]) for ev in run.info["events"])
    out = []
    for sensor, names in run.expect.events.items():
        for name, want in names.items():
            out += _range_fail(f"{sensor}: {name} events", got[(sensor, name)], want)
    return out


def true_rate_error_ppm(true_index: np.ndarray, odr_hz: float, chip: tm.ChipTruth) -> float:
    """The chip's mean clock error over the recorded samples, ppm against the nominal ODR.

    The least-squares period of the true instants of the recorded samples against their true
    index, one offset per activation run (a reset or power cycle restarts the clock's phase):
    the rate a drifting clock had on average, the rate of a constant one exactly.

    Parameters
    ----------
    true_index : ndarray of int64
        Per recorded sample its index in the chip's instants (−1: unmatched, left out).
    odr_hz : float
        Nominal ODR, Hz.
    chip : ChipTruth
        The chip's true instants and runs.

    Returns
    -------
    float
        ppm; NaN with fewer than 3 matched samples.
    """
    idx = true_index[true_index >= 0]
    if idx.size < 3:
        return math.nan
    y = chip.instants_ns[idx].astype(np.float64)
    run = np.searchsorted(chip.run_first, idx, side="right") - 1
    x = (idx - chip.run_first[run]).astype(np.float64)
    n = np.bincount(run).astype(np.float64)
    keep = n[run] > 0
    x = x - (np.bincount(run, x) / np.maximum(n, 1))[run]
    y = y - (np.bincount(run, y) / np.maximum(n, 1))[run]
    period_ns = float(np.dot(x[keep], y[keep]) / np.dot(x[keep], x[keep]))
    return (1e9 / period_ns / odr_hz - 1.0) * 1e6


def check_jitter(run: Run) -> list[str]:
    """``imulog jitter`` against the injected timing: the rate error's bound covers the clock
    error the truth shows, every seq gap is a GAP, the losses equal the GAP totals, and (for
    ``recount``) the losses recounted from the time equal the samples really missing."""
    j, out = run.expect.jitter, []
    assert j is not None
    info = run.sensor_info()
    for s in run.jitter["sensors"]:
        name = s["name"]
        m = run.match.get(name)
        if m is None:
            out.append(f"{name}: in the jitter report but not matched to the truth")
            continue
        true_ppm = true_rate_error_ppm(m.true_index, m.odr_hz, run.chips[name])
        if s["rate_error_ppm"] is None:
            out.append(f"{name}: no rate measured ({s['rate_method']}), truth {true_ppm:.3f} ppm")
            continue
        where = (f"{name}: rate error {s['rate_error_ppm']:.3f} ± "
                 f"{s['rate_uncertainty_ppm']:.3g} ppm ({s['rate_method']}), truth "
                 f"{true_ppm:.3f} ppm")
        if j.covers_truth and not abs(s["rate_error_ppm"] - true_ppm) <= s["rate_uncertainty_ppm"]:
            out.append(f"{where}: the bound does not cover the truth")
        if j.max_uncertainty_ppm is not None and s["rate_uncertainty_ppm"] > j.max_uncertainty_ppm:
            out.append(f"{where}: bound above {j.max_uncertainty_ppm:g} ppm")
        if j.resolved is not None and s["rate_error_resolved"] is not j.resolved:
            out.append(f"{where}: rate_error_resolved {s['rate_error_resolved']}, expected "
                       f"{j.resolved}")
        if name in j.method and s["rate_method"] != j.method[name]:
            out.append(f"{where}: method {s['rate_method']}, expected {j.method[name]}")
        if s["unexplained_seq_gaps"]:
            out.append(f"{name}: {s['unexplained_seq_gaps']} seq gaps without a GAP record")
        if s["dropped"] != info[name]["lost"]:
            out.append(f"{name}: jitter dropped {s['dropped']}, GAP total {info[name]['lost']}")
        missing = m.produced - m.recorded
        if j.recount and s["dropped_by_time"] != missing:
            out.append(f"{name}: dropped_by_time {s['dropped_by_time']}, the truth misses "
                       f"{missing} (GAP estimates {s['dropped']})")
    return out


def _term_truth(run: Run, sensor: str, term: str, axis: int, scale: float) -> float:
    """The injected value of a noise term on one axis, SI units.

    N is what the output's ADEV shows at 1 s: the simulator draws white noise of σ = N·√ODR per
    sample with the nominal ODR, the chip's clock delivers the samples at its true rate f, and the
    rounding to the LSB Δ adds Δ²/12 per sample (docs/simulator.md "Noise model",
    "Quantisation"), so N_out² = (N²·ODR + Δ²/12) / f.
    """
    if term == "Q":
        return 0.0
    key, tail = TERM_KEYS[term]
    v = float(run.truth["scenario"][sensor][f"{key}_{SI_SUFFIX[sensor]}{tail}"][axis])
    if term == "N":
        run0 = run.truth["chips"][sensor]["runs"][0]
        f_true = 1e9 / run0["period0_ns"]
        v = math.sqrt((v * v * run0["odr_nominal_hz"] + scale * scale / 12.0) / f_true)
    return v


def check_analyze(run: Run) -> list[str]:
    """``imulog analyze`` recovers each injected term within its 95 % interval (on at least
    ``min_axes`` axes; identified on all), a term the scene does not inject is not identified
    or has a 95 % interval reaching 0, and the validity warnings are exactly those expected."""
    a, out = run.expect.analyze, []
    assert a is not None
    d = run.host("analyze", str(run.rec), "--sensor", a.sensor, *a.args)
    desc = run.sensor_info()[a.sensor]
    if a.sensor == "accel" and desc["oversampling"] != "high-res+lnoise":
        return [(f"accel oversampling {desc['oversampling']}: the truth's white noise is the "
                 "high-res + LNOISE figure (docs/simulator.md \"Noise model\")")]
    covered: Counter[str] = Counter()
    missed: dict[str, list[str]] = {t: [] for t in a.injected}
    for k, ax in enumerate(d["axes"]):
        if ax["unit"] != SI_UNIT[a.sensor]:
            return [f"analyze ran in {ax['unit']}; the suite compares in {SI_UNIT[a.sensor]}"]
        for term in a.injected:
            t = ax["terms"][term]
            truth = _term_truth(run, a.sensor, term, k, desc["scale"])
            where = f"{a.sensor} {ax['name']} {term}: truth {truth:.4g} {t['unit']}"
            if not t["identified"]:
                out.append(f"{where}: not identified ({t['reason']})")
                continue
            lo, hi = t["ci95"]
            if lo <= truth and (hi is None or truth <= hi):
                covered[term] += 1
            else:
                missed[term].append(f"{where}: outside the 95 % interval [{lo:.4g}, {hi}] "
                                    f"(value {t['value']:.4g})")
        for term in a.absent:
            t = ax["terms"][term]
            if t["identified"] and t["ci95"][0] > 0:
                out.append(f"{a.sensor} {ax['name']} {term}: not in the scene, identified as "
                           f"{t['value']:.4g} {t['unit']}, 95 % interval {t['ci95']}")
    for term, lines in missed.items():  # an axis may miss its 95 % interval down to min_axes
        if covered[term] < a.min_axes:
            out += [*lines, (f"{a.sensor} {term}: truth inside the 95 % interval on "
                             f"{covered[term]} axes, expected at least {a.min_axes}")]
    warned = sorted({c["check"] for c in d["checks"] if c["severity"] == "warning"})
    if warned != sorted(a.warnings):
        msgs = [c["message"] for c in d["checks"] if c["severity"] == "warning"]
        out.append(f"validity warnings {warned}, expected {sorted(a.warnings)}: {msgs}")
    return out


#: The assertion groups by name (acceptance_expect.CHECKS), in the order they run.
CHECKERS: dict[str, Callable[[Run], list[str]]] = {
    "exit": check_exit,
    "faults": check_faults,
    "accounting": check_accounting,
    "timestamps": check_timestamps,
    "gaps": check_gaps,
    "events": check_events,
    "jitter": check_jitter,
    "analyze": check_analyze,
}
