"""Sample timing statistics: measured rate, interval jitter, drops, duplicates, reordering."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["IntervalStats", "JitterResult", "jitter", "measured_rate"]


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


def measured_rate(t_ns: np.ndarray, seq: np.ndarray) -> float | None:
    """Sample rate from the least-squares slope of t against seq.

    Parameters
    ----------
    t_ns : ndarray of int64 or float64
        Sample times, ns.
    seq : ndarray of int
        Sequence numbers.

    Returns
    -------
    float or None
        1 / slope, Hz; None if fewer than 2 distinct seqs or a non-positive slope.
    """
    if len(t_ns) < 2:
        return None
    s = seq.astype(np.float64)
    s -= s.mean()
    t = (np.asarray(t_ns) - t_ns[0]).astype(np.float64)
    t -= t.mean()
    ss = float(np.dot(s, s))
    if ss == 0.0:
        return None
    slope_ns = float(np.dot(s, t)) / ss
    if slope_ns <= 0:
        return None
    return 1e9 / slope_ns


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
           gaps: np.ndarray | None = None, first_seq: int | None = 0) -> JitterResult:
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

    Returns
    -------
    JitterResult
    """
    t = np.asarray(t_ns)
    n = int(t.size)
    s = np.arange(n, dtype=np.int64) if seq is None else np.asarray(seq, dtype=np.int64)
    rate = measured_rate(t, s)
    ppm = None
    if rate is not None and rate_nominal_hz:
        ppm = (rate / rate_nominal_hz - 1.0) * 1e6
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
