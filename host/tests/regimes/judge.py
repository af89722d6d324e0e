"""What the regime tests share: records with known truth, the ``analyze`` document of them, and
the judgement "within the stated error, or says it cannot answer; never a confident wrong number".

A *confident wrong number* is

- a value printed as a number that is 0, negative, NaN or infinite;
- an ADEV point whose 95 % interval excludes the true ADEV, more often than the interval's
  coverage allows (pooled over seeds, axes and τ: :func:`assert_adev`);
- an identified noise term whose 95 % profile interval excludes the truth (0 for a term the
  record does not contain), more often than 5 % allows, on an axis that carries no warning that
  excuses it (:data:`EXCUSES`);
- a term *not* identified whose one-sided 95 % upper limit is below the truth, likewise;
- an export that writes a number for a term the fit did not identify, or a number that is not the
  fit's, or drops the validity warnings.

Coverage tolerance: the misses of n independent trials at a nominal miss rate p are binomial;
a test fails when they exceed the binomial quantile at 1 − 1e-4 (:func:`allowed_misses`), so a
correct method fails one run in 10⁴, and intervals half as wide as they should be fail nearly
always. Seeds are fixed (the tests are deterministic).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import recwriter as W

from imulog.cmd_analyze import analyze_report
from imulog.export import TermNotIdentified, imu_model
from imulog.validity import STATIC_CHECKS

DEG = math.pi / 180.0
#: FXAS21002C-sized gyro noise, rad/s-based units (N rad/s·√s, B rad/s, K rad/s/√s).
GYRO_NOISE = {"N": 0.025 * DEG, "B": 0.006 * DEG, "K": 1e-4 * DEG}
#: The chip's count, rad/s (250 dps range), and its raw range.
LSB = W.GYRO.scale
RAW_MAX = (1 << (W.GYRO.raw_bits - 1)) - 1
TERMS = ("Q", "N", "B", "K", "R")
#: Warnings that excuse a term's miss: a static-base check on the axis (the record is not what
#: the model assumes), or a warning of the fit itself (the model does not describe the curve).
EXCUSES = frozenset(STATIC_CHECKS)


def allowed_misses(n: int, p: float = 0.05, risk: float = 1e-4) -> int:
    """Largest number of misses among ``n`` trials of miss probability ``p`` that a correct
    method exceeds with probability below ``risk`` (binomial upper quantile)."""
    cdf = 0.0
    for k in range(n + 1):
        cdf += math.comb(n, k) * p**k * (1.0 - p) ** (n - k)
        if 1.0 - cdf < risk:
            return k
    return n


def gyro_sensor(rate_hz: float) -> W.Sensor:
    """The FXAS21002C descriptor of :mod:`recwriter` at ``rate_hz``."""
    return replace(W.GYRO, odr_hz=float(rate_hz))


def to_counts(x_si: np.ndarray) -> np.ndarray:
    """rad/s → the chip's int16 counts (rounded, clipped to the raw range like the chip)."""
    return np.clip(np.rint(x_si / LSB), -RAW_MAX - 1, RAW_MAX).astype(np.int16)


def write_recording(path: Path, counts: np.ndarray, rate_hz: float,
                    seq: np.ndarray | None = None,
                    temps: Sequence[tuple[float, int]] = ()) -> Path:
    """A gyro-only recording of ``counts`` (L, 3) at ``seq`` (default 0 … L−1), with TEMP
    records ``(t_s, raw °C)``."""
    n = counts.shape[0]
    s = np.arange(n) if seq is None else np.asarray(seq)
    data = W.array_recording({0: counts}, {0: s}, rate_hz, sensors=[gyro_sensor(rate_hz)])
    if temps:
        blocks = math.ceil(n / 4096)
        t0 = 5_000_000_000  # array_recording's first stamp
        data += W.block(blocks, 3, [W.temp(0, int(c), t0 + round(t * 1e9)) for t, c in temps])
    path.write_bytes(data)
    return path


def gyro_axes(n: int, rate_hz: float, seed: int, noise: dict[str, Any] | None = None,
              bias: Sequence[float] = (0.3 * DEG, -0.2 * DEG, 0.1 * DEG),
              simulate: Callable[..., np.ndarray] | None = None) -> np.ndarray:
    """Three independent axes of :func:`imulog.simnoise.simulate` noise (rad/s), seeds
    1000·seed + axis."""
    from imulog.simnoise import simulate as sim

    f = simulate or sim
    p = GYRO_NOISE if noise is None else noise
    return np.column_stack([f(n, rate_hz, **p, bias=bias[k], seed=1000 * seed + k)
                            for k in range(3)])


def gyro_maker(folder: Path, n: int, rate_hz: float, tag: str, *, seed0: int = 0,
               noise: dict[str, Any] | None = None,
               add: Callable[[np.ndarray, int], None] | None = None,
               **write_kw: Any) -> Callable[[int], Path]:
    """seed → the path of a recording of :func:`gyro_axes` (seed ``seed0 + seed``), with
    ``add(x, seed)`` applied to the rad/s samples in place before they become counts."""
    def make(seed: int) -> Path:
        x = gyro_axes(n, rate_hz, seed0 + seed, noise)
        if add is not None:
            add(x, seed)
        return write_recording(folder / f"{tag}{seed}.imlog", to_counts(x), rate_hz, **write_kw)
    return make


def chip_truth(rate_hz: float) -> dict[str, float]:
    """:data:`GYRO_NOISE` with N of the rounded output (:func:`n_out`)."""
    return {**GYRO_NOISE, "N": n_out(GYRO_NOISE["N"], rate_hz)}


def report(path: Path | str, **kw: Any) -> dict[str, Any]:
    """``imulog analyze --json`` of ``path`` (every method: OADEV, fit, checks)."""
    return analyze_report(str(path), **kw)


def checks_on(doc: dict[str, Any], axis: dict[str, Any]) -> list[dict[str, Any]]:
    """The document's validity warnings about ``axis``."""
    return [c for c in doc["checks"] if c["sensor"] == axis["sensor"]
            and c["axis"] in (None, axis["name"])]


def excused(doc: dict[str, Any], axis: dict[str, Any]) -> bool:
    """The axis says its numbers do not describe the sensor: a static-base check warned about
    it, or the axis itself carries a warning (the fit's model does not describe the curve, the
    noise is below a count, the axis is constant)."""
    return any(c["check"] in EXCUSES for c in checks_on(doc, axis)) or bool(axis["warnings"])


def n_out(n: float, rate_hz: float, lsb: float = LSB) -> float:
    """N of the rounded output: the sensor's N with the rounding's white noise, 1/12 count² per
    sample, added (exact within 0.3 % once the noise of one sample is 0.6 counts or more:
    :data:`imulog.analysis.MIN_NOISE_COUNTS`)."""
    return math.sqrt(n * n + lsb * lsb / (12.0 * rate_hz))


def adev_truth(rate_hz: float, lsb: float = LSB, extra: Callable[[np.ndarray], np.ndarray]
               | None = None, **terms: Any) -> Callable[[np.ndarray], np.ndarray]:
    """τ → the true ADEV of :func:`imulog.simnoise.simulate` with ``terms`` (and ``gm``), the
    rounding's white noise and ``extra`` (τ → AVAR) added."""
    from imulog.simnoise import theory_avar

    def f(tau: np.ndarray) -> np.ndarray:
        a = theory_avar(tau, **terms) + lsb * lsb / (12.0 * rate_hz) / tau
        return np.sqrt(a if extra is None else a + extra(tau))
    return f


def _number(v: Any) -> bool:
    return v is not None and isinstance(v, float | int) and math.isfinite(v) and v > 0


@dataclass
class Tally:
    """Judgements pooled over records: trials and misses of each statement."""

    adev_trials: int = 0
    adev_misses: int = 0
    term_trials: int = 0
    term_misses: list[str] = field(default_factory=list)
    bound_trials: int = 0
    bound_misses: list[str] = field(default_factory=list)
    excused: int = 0
    identified: dict[str, int] = field(default_factory=dict)
    not_identified: dict[str, int] = field(default_factory=dict)
    bad_numbers: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)

    def add(self, doc: dict[str, Any], truth: dict[str, float],
            adev_truth: Callable[[np.ndarray], np.ndarray] | None = None,
            adev_from: float = 0.0, label: str = "") -> None:
        """Judge every axis of one ``analyze`` document against ``truth`` (term → value in SI
        units; missing terms are 0; 'GM' and 'Tc' judge the Gauss–Markov σ and T_c) and, with
        ``adev_truth`` (τ → true ADEV), its ADEV points at τ ≥ ``adev_from`` s."""
        for a in doc["axes"]:
            who = f"{label} axis {a['name']}"
            ad = a["adev"]
            for k, v in enumerate(ad["adev"]):
                if not _number(v) or not (ad["ci95"]["lo"][k] <= v <= ad["ci95"]["hi"][k]):
                    self.bad_numbers.append(f"{who}: ADEV[{k}] = {v!r} with its interval")
            if adev_truth is not None:
                tau = np.asarray(ad["tau_s"])
                sel = tau >= adev_from
                true = adev_truth(tau[sel])
                lo = np.asarray(ad["ci95"]["lo"])[sel]
                hi = np.asarray(ad["ci95"]["hi"])[sel]
                self.adev_trials += int(sel.sum())
                self.adev_misses += int(np.count_nonzero((true < lo) | (true > hi)))
            ex = excused(doc, a)
            gm = a.get("gauss_markov")
            if gm is not None and "GM" in truth:
                for key, true in (("sigma", truth["GM"]), ("tau_c", truth["Tc"])):
                    t = gm[key]
                    if not t["identified"]:
                        self.not_identified[key] = self.not_identified.get(key, 0) + 1
                        continue
                    self.identified[key] = self.identified.get(key, 0) + 1
                    lo, hi = t["ci95"]
                    hi = math.inf if hi is None else hi
                    if not ex:
                        self.term_trials += 1
                        if not (lo <= true <= hi):
                            self.term_misses.append(f"{who}: GM {key} = {t['value']:.4g}, 95 % "
                                                    f"[{lo:.4g}, {hi:.4g}], truth {true:.4g}")
            for name in TERMS:
                t = a["terms"][name]
                true = truth.get(name, 0.0)
                if t["identified"]:
                    self.identified[name] = self.identified.get(name, 0) + 1
                    if not (_number(t["value"]) and all(_number(x) or x is None
                                                        for x in t["ci95"][1:])):
                        self.bad_numbers.append(f"{who}: {name} = {t['value']!r} {t['ci95']!r}")
                        continue
                    lo, hi = t["ci95"]
                    hi = math.inf if hi is None else hi
                    if ex:
                        self.excused += 1
                        continue
                    self.term_trials += 1
                    if not (lo <= true <= hi):
                        self.term_misses.append(
                            f"{who}: {name} = {t['value']:.4g}, 95 % [{lo:.4g}, {hi:.4g}], "
                            f"truth {true:.4g}")
                else:
                    self.not_identified[name] = self.not_identified.get(name, 0) + 1
                    if t["value"] is not None or not t["reason"]:
                        self.bad_numbers.append(f"{who}: {name} not identified but value "
                                                f"{t['value']!r}, reason {t['reason']!r}")
                    up = t.get("upper95")
                    self.reasons.append(t["reason"])
                    if up is not None and not ex and true > 0:
                        self.bound_trials += 1
                        if up < true:
                            self.bound_misses.append(f"{who}: {name} upper95 {up:.4g} < truth "
                                                     f"{true:.4g}")

    def check(self, adev_tolerance: float = 0.05) -> None:
        """Assert: no bad number, term and bound misses within the binomial allowance, ADEV
        95 % misses at most ``adev_tolerance`` + the allowance of a binomial share (the points
        of one curve are correlated, so the share is the statement, not the count)."""
        assert not self.bad_numbers, self.bad_numbers
        assert len(self.term_misses) <= allowed_misses(self.term_trials), (
            f"{len(self.term_misses)} of {self.term_trials} identified terms miss the truth "
            f"with no warning: {self.term_misses}")
        assert len(self.bound_misses) <= allowed_misses(self.bound_trials), (
            f"{len(self.bound_misses)} of {self.bound_trials} upper limits below the truth: "
            f"{self.bound_misses}")
        if self.adev_trials:
            share = self.adev_misses / self.adev_trials
            assert share <= adev_tolerance + 0.05, (
                f"{self.adev_misses} of {self.adev_trials} ADEV 95 % intervals exclude the "
                f"truth ({100 * share:.3g} %)")


def export_judgement(doc: dict[str, Any], **kw: Any) -> str:
    """The export of one document: 'refused' (naming the term) or 'written'. Asserts that a
    written export holds only identified values, equal to the fit's, and carries every
    validity warning of the document."""
    try:
        m = imu_model(doc, require=("gyroscope",), **kw)
    except TermNotIdentified as e:
        msg = str(e)
        assert "not identified" in msg and "\n" not in msg
        return "refused"
    s = m.gyroscope
    assert s is not None
    axes = {a["name"]: a for a in doc["axes"]}
    for p in (s.N, s.K):
        for v in p.axes:
            t = axes[v.axis]["terms"][p.term]
            assert _number(v.value), v
            if v.source == "identified":
                assert t["identified"] and v.value == t["value"]
            else:
                assert v.source == "upper95" and kw.get("fallback_k") == "bound"
                assert v.value == t["upper95"]
    for c in doc["checks"]:
        # a note is carried as "note: ..." (docs/cli.md, checks[].severity)
        note = c.get("severity") == "note"
        assert (f"note: {c['message']}" if note else c["message"]) in m.warnings
    return "written"


def judge_seeds(make: Callable[[int], Path], seeds: Iterable[int], truth: dict[str, float],
                adev: Callable[[np.ndarray], np.ndarray] | None = None, adev_from: float = 0.0,
                **kw: Any) -> tuple[Tally, list[dict[str, Any]]]:
    """``analyze`` every record ``make(seed)`` (a path), judged into one :class:`Tally`; the
    documents too. ``kw`` goes to :func:`report`."""
    tally, docs = Tally(), []
    for s in seeds:
        d = report(make(s), **kw)
        tally.add(d, truth, adev, adev_from, label=f"seed {s}")
        docs.append(d)
    return tally, docs
