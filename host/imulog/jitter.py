"""Sample timing statistics: measured rate, interval jitter, drops, duplicates, reordering."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["IntervalStats", "JitterResult", "RateFit", "fit_rate", "jitter"]


@dataclass(frozen=True)
class IntervalStats:
    """Statistics of sample intervals, s (``n`` intervals; the others are None when n = 0).

    Percentiles use linear interpolation between order statistics (``numpy.percentile``).
    """

    n: int
    mean: float | None
    std: float | None
    min: float | None
    max: float | None
    p99: float | None
    p999: float | None


@dataclass(frozen=True)
class RateFit:
    """Sample period fitted to the timestamps, with how far it can be trusted.

    The fit is t = a_j + T · seq, one common period T and one offset a_j per run of consecutive
    seq (a run ends wherever seq does not step by exactly 1). Offsets per run keep an estimated
    GAP count (format.md §3.2: the OVERWRITE and READ_ERROR counts are estimates) from biasing T.

    Attributes
    ----------
    rate_hz : float
        1 / T, Hz.
    stderr_ppm : float
        Standard error of T relative to T, ppm, assuming independent timestamp errors.
    resolution_ppm : float
        Worst-case error of T relative to T, ppm, if every timestamp error were as large as the
        largest residual (or the known timestamp error, if larger): δ · Σ|s′| / Σ s′² / T
        (s′ = seq minus its run mean). Timestamps taken at
        host-timer ticks (timer-polling mode) carry a deterministic beat, not independent noise,
        so this bound, not ``stderr_ppm``, is what a short record can resolve.
    runs : int
        Runs of consecutive seq used.
    """

    rate_hz: float
    stderr_ppm: float
    resolution_ppm: float
    runs: int

    @property
    def uncertainty_ppm(self) -> float:
        """The larger of 3 standard errors and the resolution, ppm."""
        return max(3.0 * self.stderr_ppm, self.resolution_ppm)


@dataclass(frozen=True)
class JitterResult:
    """Timing statistics of one sample stream.

    Attributes
    ----------
    samples : int
        Samples recorded.
    rate_nominal_hz : float or None
        Configured rate, Hz.
    rate_measured_hz : float or None
        1 / (least-squares slope of t against seq), Hz.
    rate_error_ppm : float or None
        (measured / nominal − 1) · 10⁶.
    rate_stderr_ppm, rate_resolution_ppm : float or None
        See :class:`RateFit`.
    rate_uncertainty_ppm : float or None
        max(3 · stderr, resolution), ppm: what the measured rate can be trusted to.
    rate_error_resolved : bool or None
        Whether |rate_error_ppm| exceeds ``rate_uncertainty_ppm``; False means the record cannot
        tell the clock error from zero (too short, or timestamps too coarse).
    interval_s : IntervalStats
        Intervals between consecutive recorded samples whose seq differs by exactly 1, s.
    dropped : int
        Samples missing by seq: (last seq + 1 − first_seq) − distinct seqs recorded.
    duplicates : int
        Samples whose seq was already seen.
    out_of_order : int
        Intervals (file order) in which t decreases.
    seq_gaps : int
        Places where seq (file order) jumps forward by more than 1.
    unexplained_seq_gaps, unexplained_seq_gap_samples : int
        Seq jumps with no GAP record of the same ``seq_first`` and ``count``, and their samples.
    time_gaps : int
        Intervals with a seq step of exactly 1 longer than 1.5 measured periods (a gap the time
        shows but the seq does not).
    time_gap_samples : int
        Samples those intervals suggest are missing: Σ (round(Δt / period) − 1).
    """

    samples: int
    rate_nominal_hz: float | None
    rate_measured_hz: float | None
    rate_error_ppm: float | None
    rate_stderr_ppm: float | None
    rate_resolution_ppm: float | None
    rate_uncertainty_ppm: float | None
    rate_error_resolved: bool | None
    interval_s: IntervalStats
    dropped: int
    duplicates: int
    out_of_order: int
    seq_gaps: int
    unexplained_seq_gaps: int
    unexplained_seq_gap_samples: int
    time_gaps: int
    time_gap_samples: int

    def to_dict(self) -> dict:
        """Plain-dict form (for JSON)."""
        return asdict(self)


def fit_rate(t_ns: np.ndarray, seq: np.ndarray, timestamp_error_ns: float = 0.0) -> RateFit | None:
    """Fit the sample period to timestamps against sequence numbers (see :class:`RateFit`).

    Parameters
    ----------
    t_ns : ndarray of int64 or float64, shape (N,)
        Sample times in file order, ns.
    seq : ndarray of int, shape (N,)
        Sequence numbers.
    timestamp_error_ns : float
        Known bound of a timestamp's error about its mean offset, ns, used as the floor of δ in
        the resolution. Timestamps that stay on a host-timer grid leave no residual at all until
        the beat slips, so without this floor a short record would claim an exact rate. For
        timer-polling recordings it is a quarter of the sample period (half the poll period).

    Returns
    -------
    RateFit or None
        None when the runs leave no degree of freedom to judge the fit by (fewer than three
        samples in every run), or the fitted period is not positive.
    """
    t = np.asarray(t_ns)
    n = int(t.size)
    if n < 2:
        return None
    sq = np.asarray(seq, dtype=np.int64)
    run = np.concatenate(([0], np.cumsum(np.diff(sq) != 1)))
    nruns = int(run[-1]) + 1
    size = np.bincount(run, minlength=nruns).astype(np.float64)
    x = (sq - sq[0]).astype(np.float64)
    y = (t - t[0]).astype(np.float64)
    x -= (np.bincount(run, x, nruns) / size)[run]
    y -= (np.bincount(run, y, nruns) / size)[run]
    sxx = float(np.dot(x, x))
    if sxx == 0.0:
        return None
    period = float(np.dot(x, y)) / sxx
    if period <= 0:
        return None
    dof = n - nruns - 1  # n points, one offset per run, one period
    if dof < 1:
        return None  # two points per run at most: a period, but nothing to judge it by
    resid = y - period * x
    stderr = float(np.sqrt(np.dot(resid, resid) / dof / sxx))
    delta = max(float(np.abs(resid).max()), float(timestamp_error_ns))
    bound = delta * float(np.abs(x).sum()) / sxx
    used = int((size >= 2).sum())
    return RateFit(rate_hz=1e9 / period, stderr_ppm=stderr / period * 1e6,
                   resolution_ppm=bound / period * 1e6, runs=used)


def _interval_stats(dt_ns: np.ndarray) -> IntervalStats:
    if dt_ns.size == 0:
        return IntervalStats(0, None, None, None, None, None, None)
    dt_s = dt_ns.astype(np.float64) * 1e-9
    p99, p999 = np.percentile(dt_s, [99.0, 99.9])
    # The mean from the exact (integer ns) sum: no accumulated rounding.
    mean = float(dt_ns.sum()) / dt_ns.size * 1e-9
    return IntervalStats(
        n=int(dt_s.size), mean=mean, std=float(dt_s.std()),
        min=float(dt_s.min()), max=float(dt_s.max()), p99=float(p99), p999=float(p999),
    )


def jitter(t_ns: np.ndarray, seq: np.ndarray | None = None, rate_nominal_hz: float | None = None,
           gaps: np.ndarray | None = None, first_seq: int | None = 0,
           timestamp_error_ns: float = 0.0) -> JitterResult:
    """Timing statistics of a sample stream.

    Parameters
    ----------
    t_ns : ndarray of int64 (or float64), shape (N,)
        Sample times in file order, ns.
    seq : ndarray of int, shape (N,), optional
        Sequence numbers (unwrapped). Default: 0 … N − 1 (data from other loggers; then drops
        can only be seen in the time, as ``time_gaps``).
    rate_nominal_hz : float, optional
        Configured rate, Hz.
    gaps : structured ndarray, optional
        GAP records (fields ``seq_first``, ``count``) used to explain seq jumps.
    first_seq : int or None
        Seq of the first produced sample (0 for imulog recordings, format.md §3.1); samples lost
        before the first recorded one count as dropped. None: start from the first recorded seq.
    timestamp_error_ns : float
        Known timestamp error bound, ns (see :func:`fit_rate`).

    Returns
    -------
    JitterResult
    """
    t = np.asarray(t_ns)
    n = int(t.size)
    s = np.arange(n, dtype=np.int64) if seq is None else np.asarray(seq, dtype=np.int64)
    fit = fit_rate(t, s, timestamp_error_ns)
    rate = None if fit is None else fit.rate_hz
    ppm = resolved = None
    if fit is not None and rate_nominal_hz:
        ppm = (fit.rate_hz / rate_nominal_hz - 1.0) * 1e6
        resolved = bool(abs(ppm) > fit.uncertainty_ppm)
    dseq = np.diff(s)
    dt_ns = np.diff(t)
    step1 = dseq == 1
    dt_s = dt_ns[step1].astype(np.float64) * 1e-9
    distinct = int(np.unique(s).size)
    dropped = 0
    if n:
        start = int(s.min()) if first_seq is None else min(int(first_seq), int(s.min()))
        dropped = int(s.max()) + 1 - start - distinct
    jump = dseq > 1
    starts = s[:-1][jump] + 1
    counts = dseq[jump] - 1
    explained = np.zeros(starts.size, dtype=bool)
    if gaps is not None and len(gaps) and starts.size:
        g_first = np.asarray(gaps["seq_first"], dtype=np.int64)
        g_count = np.asarray(gaps["count"], dtype=np.int64)
        order = np.argsort(g_first)
        g_first, g_count = g_first[order], g_count[order]
        # GAP seq_first is u32: compare modulo 2**32 (seq is unwrapped, GAP fields are not).
        key = starts & 0xFFFFFFFF
        idx = np.clip(np.searchsorted(g_first, key), 0, g_first.size - 1)
        explained = (g_first[idx] == key) & (g_count[idx] == counts)
    time_gaps, time_gap_samples = 0, 0
    if rate is not None and dt_s.size:
        period = 1.0 / rate
        long = dt_s > 1.5 * period
        time_gaps = int(long.sum())
        time_gap_samples = int((np.rint(dt_s[long] / period) - 1).sum())
    return JitterResult(
        samples=n,
        rate_nominal_hz=rate_nominal_hz,
        rate_measured_hz=rate,
        rate_error_ppm=ppm,
        rate_stderr_ppm=None if fit is None else fit.stderr_ppm,
        rate_resolution_ppm=None if fit is None else fit.resolution_ppm,
        rate_uncertainty_ppm=None if fit is None else fit.uncertainty_ppm,
        rate_error_resolved=resolved,
        interval_s=_interval_stats(dt_ns[step1]),
        dropped=dropped,
        duplicates=n - distinct,
        out_of_order=int((dt_ns < 0).sum()),
        seq_gaps=int(jump.sum()),
        unexplained_seq_gaps=int((~explained).sum()),
        unexplained_seq_gap_samples=int(counts[~explained].sum()),
        time_gaps=time_gaps,
        time_gap_samples=time_gap_samples,
    )
