"""Per-axis Allan analysis of a :class:`~imulog.series.Series`: ADEV with confidence intervals,
noise identification and the noise-term fit, in the series' unit U (SI unless asked otherwise).

The pipeline for one axis (one float64 phase array alive at a time):

1. θ = the phase of the axis (:func:`imulog.allan.phase`: mean removed, compensated sum, leading
   0), in counts·s for a recording (``scale`` is applied to the results, which are linear in it);
2. overlapping ADEV over every term whose window lies inside one run (gap-aware,
   :func:`imulog.allan.oadev_phase`), with the term count per τ;
3. per-τ noise type α by the lag-1 autocorrelation (:func:`imulog.ci.noise_id`; at τ too long for
   it, the nearest identified α, or in :func:`analyze` the fitted model's slope), EDF by
   Greenhall & Riley (:func:`imulog.ci.edf_greenhall`) — summed over the runs of a gapped record by
   the Satterthwaite rule — and χ² intervals at 68 % and 95 % (NIST SP1065 eq. 45);
4. the noise-term fit (:func:`imulog.noise.fit_noise`) and the classic read-offs
   (:func:`imulog.noise.readings`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import allan, ci, noise
from .series import Series

__all__ = ["AxisAdev", "AxisAnalysis", "adev_axes", "analyze", "grid", "phase_runs"]



class GridError(ValueError):
    """No usable averaging time (record too short, or a requested τ beyond the record)."""


@dataclass
class AxisAdev:
    """ADEV of one axis with its confidence intervals.

    Attributes
    ----------
    name, unit : str
        Axis name and unit U of the series.
    tau_s : ndarray (K,)
        Averaging times, s.
    m : ndarray of int64 (K,)
        Averaging factors.
    adev : ndarray (K,)
        Overlapping Allan deviation, U.
    n_terms : ndarray of int64 (K,)
        Second differences summed (gap-aware: only windows inside one run).
    alpha : ndarray of int (K,)
        Power-law noise exponent used for the EDF (2 white PM … −2 random-walk FM).
    alpha_direct : ndarray of bool (K,)
        Whether α was identified at that τ from its own data (lag-1 autocorrelation of at least
        ``MIN_ID_POINTS`` averages); else :func:`adev_axes` takes the nearest identified τ's α
        and :func:`analyze` the α of the fitted model's slope there (:func:`model_alpha`).
    edf : ndarray (K,)
        Equivalent degrees of freedom of each σ²(τ).
    ci68, ci95 : tuple of ndarray (K,)
        (lo, hi) deviation bounds, U.
    bias : float
        Mean of the axis, U.
    notes : list of str
        Per-axis remarks (e.g. a constant axis).
    """

    name: str
    unit: str
    tau_s: np.ndarray
    m: np.ndarray
    adev: np.ndarray
    n_terms: np.ndarray
    alpha: np.ndarray
    alpha_direct: np.ndarray
    edf: np.ndarray
    ci68: tuple[np.ndarray, np.ndarray]
    ci95: tuple[np.ndarray, np.ndarray]
    bias: float
    notes: list[str] = field(default_factory=list)


@dataclass
class AxisAnalysis:
    """:class:`AxisAdev` plus the noise-term fit (None, with ``no_fit`` saying why, when the
    curve cannot be fitted) and the classic readings."""

    adev: AxisAdev
    fit: Any
    readings: Any
    warnings: list[str] = field(default_factory=list)
    no_fit: str | None = None


def phase_runs(series: Series) -> np.ndarray:
    """The series' runs in phase-point indices: for rate samples a run [a, b) of L samples has the
    L + 1 phase points θ_a … θ_b (θ_k is the sum of the first k samples), so [a, b + 1); phase
    samples are their own phase points."""
    out = np.asarray(series.runs, dtype=np.int64).copy()
    if series.input_type == "rate":
        out[:, 1] += 1
    return out


def _phases(series: Series) -> Iterator[tuple[int, np.ndarray, float]]:
    """(k, θ_k, mean_k) for every axis: θ float64, mean removed, in stored units · s. Rate
    samples: :func:`imulog.allan.phases` (two axes per pass over the input, the buffers reused:
    use θ before asking for the next axis)."""
    if series.input_type == "rate":
        yield from allan.phases(series.values, series.rate_hz)
        return
    for k in range(len(series.axes)):
        theta = np.array(series.axis(k), dtype=np.float64)
        mean = float(theta.mean())
        theta -= mean
        yield k, theta, mean


def n_terms(prun: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Terms of the gap-aware overlapping estimator per m: Σ_runs max(0, P_r − 2m), P_r the phase
    points of run r (``prun`` from :func:`phase_runs`)."""
    lengths = np.sort((prun[:, 1] - prun[:, 0]).astype(np.int64))
    csum = np.concatenate(([0], np.cumsum(lengths)))
    need = 2 * np.asarray(m, dtype=np.int64)
    first = np.searchsorted(lengths, need, side="right")  # runs with P > 2m contribute
    return (csum[-1] - csum[first]) - need * (lengths.size - first)


def grid(series: Series, per_decade: int = 10, taus: Sequence[float] | None = None
         ) -> tuple[np.ndarray, list[str]]:
    """Averaging factors to analyse, and notes.

    Default: the log grid (``per_decade`` points per decade) of the recorded sample count up to
    T/4, keeping the m whose gap-aware term count is at least 2m — for a gap-free record that is
    exactly m ≤ (N − 1)/4, the T/4 rule; for a gapped one, the same amount of information. Explicit
    ``taus`` are rounded to multiples of τ0 and accepted while at least one term exists; a τ with
    fewer than 2m terms gets a note (its value rests on few terms: see its interval).

    Raises
    ------
    GridError
        No m at all, or a requested τ that no window fits.
    """
    notes: list[str] = []
    n = series.n
    rate = series.rate_hz
    prun = phase_runs(series)
    if taus is not None:
        t = np.asarray(taus, dtype=np.float64)
        try:
            m = allan.taus_to_m(t, rate)
        except ValueError as e:
            raise GridError(f"{series.label}: {e}") from None
        nt = n_terms(prun, m)
        if np.any(nt < 1):
            longest = int((prun[:, 1] - prun[:, 0]).max())
            bad = float(m[nt < 1][0] / rate)
            raise GridError(
                f"{series.label}: tau {bad:g} s is beyond the record: its longest gap-free run "
                f"({longest} phase points at {rate:g} Hz) allows at most tau = "
                f"{((longest - 1) // 2) / rate:g} s")
        rounded = [float(x) for x in t
                   if abs(round(x * rate) - x * rate) > 1e-9 * max(1.0, x * rate)]
        if rounded:
            notes.append(f"tau(s) {', '.join(f'{x:g}' for x in rounded)} s rounded to the "
                         f"nearest multiple of tau0 = {1 / rate:.9g} s")
        few = m[nt < 2 * m]
        if few.size:
            notes.append(
                f"tau(s) {', '.join(f'{x / rate:g}' for x in few)} s rest on fewer terms than "
                "the T/4 rule allows (beyond a quarter of the record): few degrees of freedom, "
                "see the confidence interval")
        return m, notes
    full = allan.log_grid(n, per_decade, series.input_type)  # type: ignore[arg-type]
    m = full[n_terms(prun, full) >= 2 * full] if full.size else full
    if m.size == 0:
        raise GridError(f"{series.label}: {n} samples are too few for an Allan deviation")
    if m.size < full.size and series.samples_missing:
        frac = series.samples_missing / (series.n + series.samples_missing)
        notes.append(
            f"the gaps leave no window longer than tau = {m[-1] / rate:.4g} s inside recorded "
            f"data (a gap-free record reaches {full[-1] / rate:.4g} s); --gaps interpolate would "
            f"fill the {series.samples_missing} missing samples ({100 * frac:.2g} % of the span) "
            "and reach further, at a small low bias at short tau")
    return m, notes


def _edf_runs(alpha: np.ndarray, m: np.ndarray, prun: np.ndarray) -> np.ndarray:
    """EDF of the gap-aware estimate: each run's Greenhall EDF, combined by Satterthwaite's rule
    ν = (Σ n_r)² / Σ (n_r² / ν_r) for the term-weighted mean of the runs' variances (n_r = P_r − 2m
    terms of a run of P_r phase points). Runs of equal length are evaluated once."""
    lengths, counts = np.unique(prun[:, 1] - prun[:, 0], return_counts=True)
    out = np.empty(m.size, dtype=np.float64)
    for i, (a, mi) in enumerate(zip(alpha.tolist(), m.tolist(), strict=True)):
        ok = lengths > 2 * mi
        P, c = lengths[ok], counts[ok].astype(np.float64)
        nr = (P - 2 * mi).astype(np.float64)
        nu = ci.edf_greenhall(a, mi, P)
        out[i] = np.einsum("i,i->", c, nr) ** 2 / np.einsum("i,i->", c, nr * nr / nu)
    return out


#: Fewest m-averaged rate points for a direct lag-1 identification of α. At 30 (the minimum of
#: Riley & Greenhall) the estimate's standard error, ≈ 1/√30 = 0.18, lets white FM read as
#: flicker PM at the longest identified τ in about a quarter of white records; at 100 it is ≈ 0.1.
MIN_ID_POINTS = 100
#: Most averages the lag-1 estimate uses per τ (in evenly spaced blocks beyond): 2^14 leaves its
#: standard error at ≈ 1/√(2^14) ≈ 0.008, thirty times below the 0.25-wide decision bins, at a
#: sixteenth of the cost of 2^18.
MAX_ID_POINTS = 1 << 14


#: Smallest white noise of one sample, in counts, at which integer samples are treated as the
#: sensor's noise plus rounding. Rounding x + u (x normal of σ counts, u the bias' place between
#: two counts) adds a variance of 1/12 count² within 0.3 % for every u once σ ≥ 0.6 (the
#: rounded output's σ ≥ 0.66; Sheppard's correction, the error's dependence on u falls as
#: exp(−2π²σ²)); below about 0.5 counts the output's variance depends on u by up to a factor 2
#: (σ = 0.3: from 0.31 to 0.50 counts), so a white level read from it is the quantiser's, not
#: the sensor's.
MIN_NOISE_COUNTS = 0.6
#: Values of an axis whose GCD is taken first when looking for a quantum coarser than one count
#: (:func:`output_quantum`): raw chip counts almost always show a step of one count among them,
#: so the whole column is only read for data that really are coarser.
QUANTUM_PROBE = 4096


def output_quantum(column: np.ndarray) -> int:
    """The output's effective quantum, counts: the GCD of every sample's difference from the first
    (1 for a chip's raw counts; k when the values only move in steps of k counts, e.g. an angle
    output rounded to a coarser step and differenced, or a left-justified register stored
    unshifted). 0 for a constant column.

    Parameters
    ----------
    column : ndarray of integer (L,)
        One axis' stored samples, counts.
    """
    if column.size == 0:
        return 0
    first = np.int64(column[0])
    q = int(np.gcd.reduce(column[:QUANTUM_PROBE].astype(np.int64) - first))
    if q == 1 or column.size <= QUANTUM_PROBE:
        return q
    return int(np.gcd.reduce(column.astype(np.int64) - first))


def _edf(alpha: np.ndarray, m: np.ndarray, prun: np.ndarray) -> np.ndarray:
    if prun.shape[0] == 1:
        return np.asarray(ci.edf_greenhall(alpha, m, int(prun[0, 1] - prun[0, 0])),
                          dtype=np.float64)
    return _edf_runs(alpha, m, prun)


def _with_alpha(ad: AxisAdev, alpha: np.ndarray, prun: np.ndarray) -> None:
    """Set α and the EDF that follows (the intervals come last: :func:`_intervals`)."""
    ad.alpha = alpha
    ad.edf = _edf(alpha, ad.m, prun)


def _intervals(axes: Sequence[AxisAdev]) -> None:
    """The 68 % and 95 % intervals of every axis, in one χ² quantile call (its cost is in the
    iterations, not in the number of points)."""
    if not axes:
        return
    iv = ci.confidence_intervals(np.concatenate([a.adev for a in axes]),
                                 np.concatenate([a.edf for a in axes]))
    at = 0
    for a in axes:
        sl = slice(at, at + a.adev.size)
        a.ci68, a.ci95 = (iv.lo68[sl], iv.hi68[sl]), (iv.lo95[sl], iv.hi95[sl])
        at += a.adev.size


def _quantiser_notes(name: str, column: np.ndarray, adev0_counts: float) -> list[str]:
    """Why the short-τ ADEV of an integer rate axis describes its quantiser rather than the
    sensor, if it does (``adev0_counts``: the ADEV at τ0 in counts, the white noise of one
    sample).

    With a quantum of one count (the chip's own rounding), the rule is
    :data:`MIN_NOISE_COUNTS`. With a coarser quantum q (:func:`output_quantum`) the output is
    re-quantised after the chip: a rounding of the angle to q·τ0 alone, differenced, gives an
    ADEV at τ0 of q·√(3/12) = 0.5 q when dithered, and without dither its error follows the
    signal and is not white at all; the noise of one sample must then reach one quantum before
    N and Q read from the output say anything of the sensor.
    """
    q = output_quantum(column)
    if q <= 1:
        if adev0_counts >= MIN_NOISE_COUNTS:
            return []
        return [f"axis {name}: the noise of one sample is {adev0_counts:.2g} counts, below "
                f"{MIN_NOISE_COUNTS:g}: the output is rounded noise whose level depends on where "
                "the bias falls between two counts; N (and the short-τ ADEV) describe the "
                "rounded output, not the sensor: use a finer range or a faster rate"]
    if adev0_counts >= q:
        return []
    return [f"axis {name}: the values move in steps of {q} counts (a quantiser coarser than the "
            f"chip's) and the noise of one sample is {adev0_counts / q:.2g} of a step, below one: "
            "the short-τ ADEV, N and Q describe that quantiser (not white when undithered), not "
            "the sensor"]


def _axis(series: Series, k: int, theta: np.ndarray, mean: float, m: np.ndarray,
          prun: np.ndarray) -> AxisAdev:
    """ADEV, α and EDF of axis k from its phase θ and mean (stored units); the intervals are
    left to :func:`_intervals`."""
    runs = None if prun.shape[0] == 1 else prun
    name = series.axes[k]
    res = allan.oadev_phase(theta, series.rate_hz, m, runs=runs)
    ident = ci.noise_id(theta, res.m, runs=runs, min_points=MIN_ID_POINTS,
                        max_points=MAX_ID_POINTS)
    notes = []
    if np.all(res.adev == 0):
        notes.append(f"axis {name} is constant (below one count): its ADEV is exactly 0")
    elif (np.issubdtype(series.values.dtype, np.integer) and series.input_type == "rate"
          and res.m.size and res.m[0] == 1):
        notes += _quantiser_notes(name, series.values[:, k], float(res.adev[0]))
    ad = AxisAdev(name=name, unit=series.unit, tau_s=res.tau_s, m=res.m,
                  adev=res.adev * abs(float(series.scale[k])), n_terms=res.n_terms,
                  alpha=np.asarray(ident.alpha), alpha_direct=np.asarray(ident.direct),
                  edf=np.empty(0), ci68=(np.empty(0), np.empty(0)),
                  ci95=(np.empty(0), np.empty(0)), bias=mean * float(series.scale[k]),
                  notes=notes)
    _with_alpha(ad, ad.alpha, prun)
    return ad


def adev_axes(series: Series, m: np.ndarray) -> list[AxisAdev]:
    """ADEV, α, EDF and 68 %/95 % intervals for every axis of ``series`` at the factors ``m``
    (at most two axes' phase in memory at a time)."""
    prun = phase_runs(series)
    out = [_axis(series, k, theta, mean, m, prun) for k, theta, mean in _phases(series)]
    _intervals(out)
    return out


def model_alpha(fit: Any, tau_s: np.ndarray) -> np.ndarray:
    """The power-law α the fitted model implies at each τ: from its local AVAR slope
    μ = d ln σ²/d ln τ, α = −μ − 1 rounded to {0, −1, −2} for μ ≥ −1.5, and α = 2 (white PM,
    the quantisation term's type) below."""
    t = np.asarray(tau_s, dtype=np.float64)
    h = 1e-3
    mu = (np.log(fit.model_avar(t * (1 + h))) - np.log(fit.model_avar(t / (1 + h)))) / (
        2 * np.log1p(h))
    return np.where(mu < -1.5, 2, np.clip(np.rint(-mu - 1), -2, 0)).astype(np.int64)


def analyze(series: Series, per_decade: int = 10, taus: Sequence[float] | None = None,
            psd: bool = False, gauss_markov: bool = False,
            phase_hook: Callable[[int, np.ndarray, float], None] | None = None
            ) -> tuple[list[AxisAnalysis], list[str]]:
    """ADEV with intervals, the noise-term fit and the readings for every axis of ``series``.

    ``phase_hook(k, theta, mean)``, if given, sees each axis' phase θ (stored units · s, mean
    removed) and mean while it exists (e.g. :class:`imulog.validity.BlockMeans`, which takes
    block sums from it instead of another pass over the samples).

    Returns
    -------
    (axes, notes)
        One :class:`AxisAnalysis` per axis, and the grid notes.
    """
    m, notes = grid(series, per_decade, taus)
    prun = phase_runs(series)
    axes = []
    for k, theta, mean in _phases(series):
        if phase_hook is not None:
            phase_hook(k, theta, mean)
        ad = _axis(series, k, theta, mean, m, prun)
        warnings = list(ad.notes)
        fit = no_fit = None
        if ad.adev.size < 2 or not np.all(ad.adev > 0):
            no_fit = (f"no noise term can be identified from an ADEV that is 0 at some τ (axis "
                      f"{ad.name} does not change by one count)")
            warnings.append(no_fit)
        else:
            fit = noise.fit_noise(ad.tau_s, ad.adev**2, ad.edf, n_samples=series.n,
                                  rate_hz=series.rate_hz, gauss_markov=gauss_markov)
            if not np.all(ad.alpha_direct):
                # τ too long for a direct identification: α from the fitted model's slope there
                # (not a copy of the last identified α), then the EDF and the fit once more.
                alpha = np.where(ad.alpha_direct, ad.alpha, model_alpha(fit, ad.tau_s))
                if np.any(alpha != ad.alpha):
                    _with_alpha(ad, alpha, prun)
                    fit = noise.fit_noise(ad.tau_s, ad.adev**2, ad.edf, n_samples=series.n,
                                          rate_hz=series.rate_hz, gauss_markov=gauss_markov)
            warnings.extend(fit.warnings)
        rate_input = series.input_type == "rate"
        rd = noise.readings(ad.tau_s, ad.adev, series.axis(k) if rate_input else None,
                            series.rate_hz, scale=float(series.scale[k]), runs=series.runs,
                            psd=psd, theta=theta if rate_input else None, mean=mean)
        axes.append(AxisAnalysis(adev=ad, fit=fit, readings=rd, warnings=warnings,
                                 no_fit=no_fit))
    _intervals([a.adev for a in axes])
    return axes, notes
