"""Sample timing statistics: measured rate, interval jitter, drops, duplicates, reordering.

The rate fit (:func:`fit_rate`) is described in docs/analysis.md §1: for timer-polling stamps a
lower-envelope (set-membership) fit that bridges estimated GAP counts and gives a bound, not a
standard error.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ._arrays import sorted_unique
from .format import RESTART_REASONS
from .reader import seq_first_unwrapped

__all__ = ["IntervalStats", "JitterResult", "RateFit", "fit_rate", "fit_rate_brackets", "jitter"]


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

    Three methods (``method``; ``"drain"`` and ``"edge"``: :func:`fit_rate_brackets`):

    ``"envelope"`` (timer-polling timestamps, ``timestamp_error_ns`` > 0)
        A read returns the chip's latest sample, so a stamp is the sample's true instant plus
        a delay 0 ≤ d < T (T: the period; more only if the transfer itself was preempted), and
        a read on time (polls every q = 2 · ``timestamp_error_ns``) adds d < q. Stalls only add
        delay: they are one-sided outliers, and they take part only as "the line lies at or
        below every stamp", so they never widen the bound. Two bounds; the narrower is used:

        * interval: the periods for which one line per segment lies at or below every stamp
          and within T (+ 1/32) of every stamp that does not stand out above that band — the
          set-membership form of the lower-envelope clock-skew estimate (Moon, Skelly &
          Towsley, "Estimation and removal of clock skew from network delay measurements",
          IEEE INFOCOM 1999). It is computed from pairs of block extremes, a relaxation: never
          narrower than the exact set. Rate = 1 / its midpoint, bound = its half-width. With a
          constant rate T lies in the interval of each half of the record as well; if those
          two are disjoint the rate changed (drift), and the hull of all three is used.
        * block minima (records with the polling beat): the delay is a sawtooth that grows by
          |2q − T| per sample and drops by q once every q / |2q − T| samples, so a block two
          such "wraps" long holds a stamp within one sawtooth step (plus its read latency) of
          the lowest delay. The least-squares line through the blocks' lowest stamps gives the
          period; its bound is H · Σ|x| / Σx² (x: their index about its mean) with H = twice
          the spread of their residuals plus one step (a slope error would tilt the minima
          and show in that spread). Assumes the lowest read latency does not drift over the
          record and a constant rate.

        Seq gaps (whose GAP counts are estimates) are bridged where the lowest stamps on both
        sides tell the number of missing samples to within 0.35 of a whole number with the
        current period (its bound over the gap below 0.05 periods); runs shorter than 8
        samples (between stalls) are left out. Bridged gaps join runs into segments with one
        offset each; with a better period, longer gaps are bridged, until none is left.
    ``"lsq"`` (no known timestamp structure)
        The least-squares fit t = a_j + T · seq, one offset a_j per run of consecutive seq.

    Attributes
    ----------
    rate_hz : float
        1 / T, Hz.
    stderr_ppm : float
        Standard error of T relative to T, ppm, assuming independent timestamp errors, of the
        least-squares fit (``"envelope"``: over the longest segment, stamps read on time).
    resolution_ppm : float
        ``"envelope"``: the bound on the error of T (see above) relative to T, ppm.
        ``"lsq"``: worst-case error of T relative to T, ppm, if every timestamp error were as
        large as the largest residual (or the known timestamp error, if larger):
        δ · Σ|s′| / Σ s′² / T (s′ = seq minus its run mean).
    runs : int
        Runs of consecutive seq (``"lsq"``: those with two samples or more).
    method : str
        ``"envelope"`` or ``"lsq"``.
    segments : int
        Stretches fitted with one offset each (``"envelope"``: runs joined by bridged gaps;
        ``"lsq"``: equal to ``runs``).
    bridged_gaps : int
        Seq gaps bridged (``"envelope"``; 0 for ``"lsq"``).
    recounted_samples : int
        Sum over the bridged gaps of (samples missing by the time − samples missing by seq):
        how many samples the estimated GAP counts missed (negative: counted too many) where
        the time tells (``"envelope"``; 0 for ``"lsq"``).
    late_stamps : int
        Stamps more than the late threshold above their segment's lower envelope, i.e. read
        late (``"envelope"``; 0 for ``"lsq"``): q (+ 1/32), or ``late_ns`` of :func:`fit_rate`
        when given (a daemon whose poll deadlines are dithered states a longer on-time delay).
    """

    rate_hz: float
    stderr_ppm: float
    resolution_ppm: float
    runs: int
    method: str = "lsq"
    segments: int = 0
    bridged_gaps: int = 0
    recounted_samples: int = 0
    late_stamps: int = 0

    @property
    def uncertainty_ppm(self) -> float:
        """What the rate can be trusted to, ppm.

        ``"envelope"``, ``"drain"``: the bound itself (not a statistical spread); ``"edge"``:
        max(3 standard errors, the largest residual's worst case), inside the drain bound.
        ``"lsq"``: the larger of 3 standard errors and the resolution.
        """
        if self.method in ("envelope", "drain", "edge"):
            return self.resolution_ppm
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
        1 / the fitted sample period (:func:`fit_rate`), Hz.
    rate_error_ppm : float or None
        (measured / nominal − 1) · 10⁶.
    rate_stderr_ppm, rate_resolution_ppm : float or None
        See :class:`RateFit`.
    rate_uncertainty_ppm : float or None
        :attr:`RateFit.uncertainty_ppm`: what the measured rate can be trusted to, ppm.
    rate_error_resolved : bool or None
        Whether |rate_error_ppm| exceeds ``rate_uncertainty_ppm``; False means the record cannot
        tell the clock error from zero (too short, or timestamps too coarse).
    rate_method : str or None
        :attr:`RateFit.method`: ``"envelope"``, ``"drain"``, ``"edge"`` or ``"lsq"``.
    rate_segments, rate_bridged_gaps, rate_recounted_samples : int or None
        See :class:`RateFit` (``segments``, ``bridged_gaps``, ``recounted_samples``).
    interval_s : IntervalStats
        Intervals between consecutive recorded samples whose seq differs by exactly 1, s.
    dropped : int
        Samples missing by seq: (last seq + 1 − first_seq) − distinct seqs recorded.
    dropped_by_time : int or None
        ``dropped`` with the estimated GAP counts recounted from the time:
        dropped + ``rate_recounted_samples``, when the envelope fit bridged every seq gap
        (one segment); None otherwise.
    duplicates : int
        Samples whose seq was already seen.
    out_of_order : int
        Intervals (file order) in which t decreases.
    seq_gaps : int
        Places where seq (file order) jumps forward by more than 1.
    unexplained_seq_gaps, unexplained_seq_gap_samples : int
        Seq jumps with no GAP record of the same ``seq_first`` and ``count``, and their samples.
    late_stamp_episodes : int or None
        With sequence numbers: intervals with a seq step of exactly 1 longer than 1.5 measured
        periods. The seq says no sample is missing there: a read came late (a stall), so the
        sample was stamped late. None without sequence numbers.
    late_stamps : int or None
        Stamps more than one poll period (+ margin) above the lower envelope of the
        ``"envelope"`` fit: read late, whether or not the interval before them is long. None
        for the other fits.
    time_gaps : int or None
        Without sequence numbers only (None otherwise): intervals longer than 1.5 measured
        periods, where the time is the only evidence that samples are missing.
    time_gap_samples : int or None
        Samples those intervals suggest are missing: Σ (round(Δt / period) − 1); None with
        sequence numbers.
    """

    samples: int
    rate_nominal_hz: float | None
    rate_measured_hz: float | None
    rate_error_ppm: float | None
    rate_stderr_ppm: float | None
    rate_resolution_ppm: float | None
    rate_uncertainty_ppm: float | None
    rate_error_resolved: bool | None
    rate_method: str | None
    rate_segments: int | None
    rate_bridged_gaps: int | None
    rate_recounted_samples: int | None
    interval_s: IntervalStats
    dropped: int
    dropped_by_time: int | None
    duplicates: int
    out_of_order: int
    seq_gaps: int
    unexplained_seq_gaps: int
    unexplained_seq_gap_samples: int
    late_stamp_episodes: int | None
    late_stamps: int | None
    time_gaps: int | None
    time_gap_samples: int | None

    def to_dict(self) -> dict:
        """Plain-dict form (for JSON)."""
        return asdict(self)


# Envelope fit tuning (see RateFit and docs/analysis.md §1).
_MARGIN = 1.0 / 32.0  # allowance for read-time variation: band T (1 + m), late above q (1 + m)
_BLOCKS = 32          # blocks per segment whose extreme stamps make the constraints
_SEGMENTS = 8         # longest segments whose constraints are used (the rest add little)
_MIN_RUN = 8          # runs shorter than this (stamps between stalls) are left out
_SHORT = 64           # segments shorter than this are left out once nothing more bridges
_PASSES = 16          # bridging passes at most
_FRAC_MAX = 0.35      # a recount must be within this many periods of a whole number
_EXTRAP_MAX = 0.05    # and the period's error over the gap below this many periods


def _offset_fit(x: np.ndarray, y: np.ndarray, seg: np.ndarray, nseg: int
                ) -> tuple[float, np.ndarray, np.ndarray, float, int, np.ndarray] | None:
    """Least squares y = a_j + T·x with one offset a_j per segment id ``seg`` (0 … nseg − 1).

    ``x`` and ``y`` (float64) are centred per segment in place. Returns (T, residuals, centred x,
    Σx², degrees of freedom, segment sizes), or None when Σx² is 0."""
    size = np.bincount(seg, minlength=nseg).astype(np.float64)
    x -= (np.bincount(seg, x, nseg) / size)[seg]
    y -= (np.bincount(seg, y, nseg) / size)[seg]
    sxx = float(np.dot(x, x))
    if sxx == 0.0:
        return None
    period = float(np.dot(x, y)) / sxx
    return period, y - period * x, x, sxx, int(y.size) - nseg - 1, size


def _lsq(t: np.ndarray, sq: np.ndarray, timestamp_error_ns: float) -> RateFit | None:
    """Least-squares fit with one offset per run of consecutive seq (``method="lsq"``)."""
    run = np.concatenate(([0], np.cumsum(np.diff(sq) != 1)))
    fit = _offset_fit((sq - sq[0]).astype(np.float64), (t - t[0]).astype(np.float64), run,
                      int(run[-1]) + 1)
    if fit is None:
        return None
    period, resid, x, sxx, dof, size = fit
    if period <= 0:
        return None
    if dof < 1:
        return None  # two points per run at most: a period, but nothing to judge it by
    stderr = float(np.sqrt(np.dot(resid, resid) / dof / sxx))
    delta = max(float(np.abs(resid).max()), float(timestamp_error_ns))
    bound = delta * float(np.abs(x).sum()) / sxx
    used = int((size >= 2).sum())
    return RateFit(rate_hz=1e9 / period, stderr_ppm=stderr / period * 1e6,
                   resolution_ppm=bound / period * 1e6, runs=used, method="lsq", segments=used)


def _slope_stderr(x: np.ndarray, y: np.ndarray) -> float:
    """Standard error of the least-squares slope of y against x (0 without a dof); y may have
    any line removed (the residuals of t − T·k keep float64 precise)."""
    if x.size < 3:
        return 0.0
    x = x - x.mean()  # two arrays of the input's size at most, reused in place below
    y = y - y.mean()
    sxx = float(np.dot(x, x))
    if sxx == 0.0:
        return 0.0
    x *= float(np.dot(x, y)) / sxx
    y -= x  # the residuals
    return float(np.sqrt(np.dot(y, y) / (y.size - 2) / sxx))


def _segments(cut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[start, stop) index ranges of the segments that ``cut`` (shape (N − 1,)) separates."""
    starts = np.concatenate(([0], np.flatnonzero(cut) + 1))
    return starts, np.concatenate((starts[1:], [cut.size + 1]))


def _interval(y: np.ndarray, k: np.ndarray, starts: np.ndarray, stops: np.ndarray,
              ref: float, d: float) -> tuple[float, float] | None:
    """Interval of periods (ns) consistent with the stamps of the longest segments.

    Every stamp must lie on or above the line; every stamp admitted (at most d above the
    segment's lower envelope of slope ``ref``) at most d above it. Constraints are
    taken between pairs of blocks (the lowest stamp of one, the highest admitted stamp of a
    later one, and the reverse) with the index distance chosen to loosen them: a relaxation, so
    the interval can only be wider than the exact one. None: no constraint on one side.
    """
    lo, hi = -np.inf, np.inf
    big = np.argsort(stops - starts, kind="stable")[::-1][:_SEGMENTS]
    for a, b in zip(starts[big], stops[big], strict=True):
        size = int(b - a)
        if size < 2:
            continue
        ks = k[a:b]
        u = ks * -ref  # u = y − ref·k, built in place (one array of the segment's size)
        u += y[a:b]
        admitted = u.copy()
        admitted[u > u.min() + d] = -np.inf
        nb = min(_BLOCKS, size)
        edges = (np.arange(nb, dtype=np.int64) * size) // nb
        ends = np.concatenate((edges[1:], [size])) - 1
        umin = np.minimum.reduceat(u, edges)
        umax = np.maximum.reduceat(admitted, edges)
        i, j = np.triu_indices(nb, 1)
        dk_min = ks[edges[j]] - ks[ends[i]]
        dk_max = ks[ends[j]] - ks[edges[i]]
        up = umin[j] - umax[i] + d  # T <= ref + up / dk  (+inf: no admitted stamp in block i)
        dn = umax[j] - d - umin[i]  # T >= ref + dn / dk  (-inf: none in block j)
        ok_up, ok_dn = np.isfinite(up), np.isfinite(dn)
        if ok_up.any():
            u1 = up[ok_up]
            hi = min(hi, ref + float(np.where(u1 >= 0, u1 / dk_min[ok_up],
                                              u1 / dk_max[ok_up]).min()))
        if ok_dn.any():
            d1 = dn[ok_dn]
            lo = max(lo, ref + float(np.where(d1 >= 0, d1 / dk_max[ok_dn],
                                              d1 / dk_min[ok_dn]).max()))
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return None
    return lo, hi


def _solve(y: np.ndarray, k: np.ndarray, cut: np.ndarray, ref: float,
           band: float) -> tuple[float, float] | None:
    """Interval (lo, hi) of periods, ns, for stamps at most ``band`` (+ a margin) above the
    true line, the envelope's slope iterated to the interval's midpoint. The margin grows when
    the constraints leave no period (the rate is not constant); None past 2 × band."""
    starts, stops = _segments(cut)
    for grow in (_MARGIN, 0.125, 0.25, 0.5, 1.0):
        d = band * (1.0 + grow)
        r = ref
        iv = None
        for _ in range(8):
            iv = _interval(y, k, starts, stops, r, d)
            if iv is None or iv[0] > iv[1]:
                iv = None
                break
            mid = 0.5 * (iv[0] + iv[1])
            if abs(mid - r) <= 0.05 * (iv[1] - iv[0]):
                break
            r = mid
        if iv is not None:
            return iv
    return None


def _drift_hull(iv: tuple[float, float], iv1: tuple[float, float] | None,
                iv2: tuple[float, float] | None) -> tuple[float, float]:
    """A constant rate puts T in the interval of each half of the record too: if the halves'
    intervals are disjoint the rate changed (drift), and the hull of the three holds the mean
    rate; else ``iv`` itself."""
    if iv1 is not None and iv2 is not None and max(iv1[0], iv2[0]) > min(iv1[1], iv2[1]):
        return min(iv1[0], iv2[0], iv[0]), max(iv1[1], iv2[1], iv[1])
    return iv


def _block_minima(y: np.ndarray, k: np.ndarray, a: int, b: int, ref: float,
                  q: float) -> tuple[float, float] | None:
    """Period and bound (ns) from the lowest stamp of each block of one segment.

    The delay of a polled stamp is a sawtooth: it grows by |2q − T| per sample and drops by q
    once every q / |2q − T| samples (a "wrap"), where the sample came just before a poll. A
    block two wraps long or longer therefore holds a stamp within one sawtooth step (plus that
    read's latency) of the lowest delay of the record. The least-squares line through the
    blocks' lowest stamps gives the period; if their heights above the true line spread by H,
    its slope is off by at most H · Σ|x| / Σx² (x: the stamps' index about their mean). H is
    taken as twice the spread of the residuals plus one step: a slope error would tilt the
    minima and show in that spread. None when the segment is shorter than 8 wraps.
    """
    step = abs(2.0 * q - ref)
    size = b - a
    wrap = q / step if step > 0 else np.inf
    nb = int(min(_BLOCKS, size // (2.0 * wrap))) if np.isfinite(wrap) else 0
    if nb < 4:
        return None
    lb = size // nb
    u = k[a:a + nb * lb] * -ref
    u += y[a:a + nb * lb]
    u = u.reshape(nb, lb)
    pick = a + np.arange(nb) * lb + np.argmin(u, axis=1)
    kb, yb = k[pick], y[pick]
    x = kb - kb.mean()
    sxx = float(np.dot(x, x))
    period = float(np.dot(x, yb - yb.mean())) / sxx
    resid = yb - yb.mean() - period * x
    h = 2.0 * float(np.ptp(resid)) + step
    return period, h * float(np.abs(x).sum()) / sxx


def _window_min(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """min(u[lo[i]:hi[i]]) for non-empty, non-overlapping, increasing windows."""
    idx = np.empty(2 * lo.size, dtype=np.int64)
    idx[0::2], idx[1::2] = lo, hi
    if idx[-1] == u.size:  # reduceat takes the last window to the end by itself
        idx = idx[:-1]
    return np.minimum.reduceat(u, idx)[0::2]


def _bridge(y: np.ndarray, k: np.ndarray, cut: np.ndarray, bridgeable: np.ndarray,
            shift: np.ndarray, ref: float, err: float, window: int) -> tuple[int, int]:
    """Bridge the gaps (in place: ``cut``, ``shift``) where the time tells unambiguously how
    many samples are missing; return how many were bridged and Σ (recount − seq count)."""
    starts, stops = _segments(cut)
    if starts.size < 2:
        return 0, 0
    u = y - ref * k
    head_hi = np.minimum(starts + window, stops)
    tail_lo = np.maximum(stops - window, starts)
    head = _window_min(u, starts, head_hi)
    tail = _window_min(u, tail_lo, stops)
    gap = starts[1:] - 1  # index of the boundary before each later segment
    level = (head[1:] - tail[:-1]) / ref  # the recount, periods
    c = np.rint(level)
    reach = k[head_hi[1:] - 1] - k[tail_lo[:-1]]
    ok = (bridgeable[gap] & (np.abs(level - c) <= _FRAC_MAX) & (reach * err <= _EXTRAP_MAX * ref)
          & (head_hi[1:] - starts[1:] >= _MIN_RUN) & (stops[:-1] - tail_lo[:-1] >= _MIN_RUN)
          & (k[gap + 1] - k[gap] + c >= 1))
    shift[gap[ok]] += c[ok].astype(np.int64)
    cut[gap[ok]] = False
    return int(ok.sum()), int(c[ok].sum())


def _best_fit(y: np.ndarray, k: np.ndarray, cut: np.ndarray, ref: float, q: float,
              interval: bool = True) -> tuple[float, float]:
    """The narrowest of the block-minimum fits and the interval fit: (period, bound), ns;
    bound inf when there is no fit. ``interval=False``: the interval only if no block-minimum
    fit exists (while bridging, to save time)."""
    period, bound = ref, np.inf
    starts, stops = _segments(cut)
    for a in np.argsort(stops - starts, kind="stable")[::-1][:_SEGMENTS]:
        bm = _block_minima(y, k, int(starts[a]), int(stops[a]), ref, q)
        if bm is not None and bm[1] < bound:
            period, bound = bm
    if interval or not np.isfinite(bound):
        # a read returns the latest sample, so a stamp is less than one period after it
        # (unless the transfer itself was preempted: those stand out above the band)
        iv = _solve(y, k, cut, ref, ref)
        if iv is not None:
            h = y.size // 2
            iv = _drift_hull(iv, _solve(y[:h], k[:h], cut[:h - 1], ref, ref) if h >= 2 else None,
                             _solve(y[h:], k[h:], cut[h:], ref, ref) if y.size - h >= 2 else None)
        if iv is not None and 0.5 * (iv[1] - iv[0]) < bound:
            period, bound = 0.5 * (iv[0] + iv[1]), 0.5 * (iv[1] - iv[0])
    return period, bound


def _envelope(t: np.ndarray, sq: np.ndarray, q: float, late_ns: float | None = None,
              restarts: np.ndarray | None = None) -> RateFit | None:
    """The ``"envelope"`` fit (see :class:`RateFit`); None when it finds no finite interval.
    A seq jump onto one of ``restarts`` is never bridged (:func:`fit_rate`)."""
    step = np.diff(sq)
    nruns = int(np.count_nonzero(step != 1)) + 1
    # duplicates and samples out of order: keep those whose seq is new (file order)
    if not np.all(step > 0):
        fresh = np.concatenate(([True], sq[1:] > np.maximum.accumulate(sq)[:-1]))
        t, sq = t[fresh], sq[fresh]
        del fresh
        step = np.diff(sq)
    starts, stops = _segments(step != 1)
    if np.any(stops - starts < _MIN_RUN):  # (copies only when there is a short run to drop)
        long_run = np.repeat(stops - starts >= _MIN_RUN, stops - starts)
        t, sq = t[long_run], sq[long_run]
        del long_run
        step = np.diff(sq)
    n = int(t.size)
    if n < 2:
        return None
    y = (t - t[0]).astype(np.float64)
    base = (sq - sq[0]).astype(np.float64)
    restart = _restarted(sq, restarts)  # base index -> the jump onto it is a new chip run
    bridgeable = (step > 1) & ~restart
    cut = step != 1
    del step
    shift = np.zeros(n - 1, dtype=np.int64)
    starts, stops = _segments(cut)
    a = int(np.argmax(stops - starts))
    ref = 2.0 * q  # nominal period to start with; the longest run's slope if it has one
    if stops[a] - starts[a] >= 3:
        x, yy = base[starts[a]:stops[a]], y[starts[a]:stops[a]]
        x = x - x.mean()
        slope = float(np.dot(x, yy - yy.mean())) / float(np.dot(x, x))
        ref = slope if slope > 0 else ref
    bridged = recount = 0
    best = np.inf
    k = base
    for _ in range(_PASSES):
        period, bound = _best_fit(y, k, cut, ref, q, interval=False)
        if not np.isfinite(bound):
            return None
        ref = period
        # bridge with the window that the period's bound allows (short gaps first)
        window = int(np.clip(_EXTRAP_MAX * ref / (8.0 * max(bound, 1e-9 * ref)), _MIN_RUN, n))
        nb, nc = _bridge(y, k, cut, bridgeable, shift, ref, 2.0 * bound, window)
        if nb == 0 and bound >= 0.5 * best:
            starts, stops = _segments(cut)
            short = stops - starts < _SHORT
            if starts.size < 2 or not short.any() or short.all():
                break
            # short segments between long ones have no reliable level: leave them out, so
            # that their neighbours can be bridged to each other
            keep = np.repeat(~short, stops - starts)
            seg = np.repeat(np.arange(starts.size), stops - starts)[keep]
            y, base, k = y[keep], base[keep], k[keep]
            cut = np.diff(seg) != 0
            restart = _restarted(base + sq[0], restarts)
            bridgeable = cut & (np.diff(base) > 1) & (np.diff(k) > 0) & ~restart
            shift = np.rint(np.diff(k) - np.diff(base)).astype(np.int64)
            n = int(y.size)
            best = np.inf
            continue
        best = min(best, bound)
        if nb:
            bridged += nb
            recount += nc
            k = base + np.concatenate(([0.0], np.cumsum(shift)))
    del shift, bridgeable, base, restart  # (k keeps what it needs of them)
    period, bound = _best_fit(y, k, cut, ref, q)
    if not np.isfinite(bound):
        return None
    starts, stops = _segments(cut)
    u = k * -period  # u = y − period·k, in place
    u += y
    del y
    if starts.size == 1:
        u -= u.min()
    else:
        u -= np.repeat(np.minimum.reduceat(u, starts), stops - starts)
    # u: the stamps' height above their segment's envelope
    keep = u <= (q * (1.0 + _MARGIN) if late_ns is None else max(late_ns, q * (1.0 + _MARGIN)))
    late = int(keep.size - keep.sum())
    # least-squares standard error over the longest segment, stamps read on time only
    a = int(np.argmax(stops - starts))
    on = keep[starts[a]:stops[a]]
    ka, ua = k[starts[a]:stops[a]], u[starts[a]:stops[a]]
    stderr = _slope_stderr(ka, ua) if on.all() else _slope_stderr(ka[on], ua[on])
    return RateFit(rate_hz=1e9 / period, stderr_ppm=stderr / period * 1e6,
                   resolution_ppm=bound / period * 1e6, runs=nruns, method="envelope",
                   segments=int(starts.size), bridged_gaps=bridged,
                   recounted_samples=recount, late_stamps=late)


_PRUNE_BLOCK = 64   # drains per block when keeping only the reads that can bound the line


def _bracket_gap(ys: np.ndarray, ye: np.ndarray, k: np.ndarray, starts: np.ndarray,
                 period: float, grow: float) -> float:
    """max over segments of max(ys − T·k) − min(ye − T·k) − T·(1 + grow), ns: < 0 iff a line
    of slope T (one offset per segment) has every drain's newest sample at or before its late
    edge ye and the next sample after its early edge ys (the bracket widened by T · grow)."""
    hi = np.maximum.reduceat(ys - period * k, starts)
    lo = np.minimum.reduceat(ye - period * k, starts)
    return float((hi - lo).max()) - period * (1.0 + grow)


def _prune(ys: np.ndarray, ye: np.ndarray, k: np.ndarray, seg: np.ndarray,
           periods: tuple[float, float]) -> np.ndarray:
    """Mask of the reads that hold a block's extreme at either end of the period range: the
    constraints of the others are implied up to (range width) x (block's index span), and
    dropping constraints only widens the feasible set (a relaxation, never a narrower bound)."""
    n = int(ys.size)
    edges = np.union1d(np.arange(0, n, _PRUNE_BLOCK),
                       np.flatnonzero(np.diff(seg) != 0) + 1).astype(np.int64)
    block = np.repeat(np.arange(edges.size), np.diff(np.concatenate((edges, [n]))))
    keep = np.zeros(n, dtype=bool)
    for period in periods:
        u = ys - period * k
        keep |= u == np.maximum.reduceat(u, edges)[block]
        u = ye - period * k
        keep |= u == np.minimum.reduceat(u, edges)[block]
    return keep


def _bracket_interval(ys: np.ndarray, ye: np.ndarray, k: np.ndarray, starts: np.ndarray,
                      ref: float, width: float, grow: float) -> tuple[float, float] | None:
    """The periods T in [ref − width, ref + width] that :func:`_bracket_gap` admits (a convex
    function of T, so an interval): its minimum by golden section, then each end by bisection.
    None when no period is admitted."""
    def g(period: float) -> float:
        return _bracket_gap(ys, ye, k, starts, period, grow)

    a, b = ref - width, ref + width
    r = 0.5 * (np.sqrt(5.0) - 1.0)
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = g(c), g(d)
    while b - a > 1e-7 * width:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = g(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = g(d)
        if min(fc, fd) < 0:
            break
    best = c if fc < fd else d
    if g(best) >= 0:
        return None
    ends = []
    for out in (ref - width, ref + width):
        inside = best
        if g(out) < 0:
            ends.append(out)  # (the range was too narrow: the caller widens it)
            continue
        for _ in range(60):
            mid = 0.5 * (inside + out)
            if g(mid) < 0:
                inside = mid
            else:
                out = mid
            if abs(out - inside) <= 1e-12 * ref:
                break
        ends.append(out)  # the first period outside, so the interval holds the exact set
    return ends[0], ends[1]


def _bracket_solve(ys: np.ndarray, ye: np.ndarray, k: np.ndarray, cut: np.ndarray,
                   ref: float) -> tuple[float, float] | None:
    """Feasible periods (lo, hi), ns, for the drains of ``cut``-separated segments; the band
    grows past one period (by 1/32 … 1) only when no period is feasible (a drifting rate)."""
    seg = np.concatenate(([0], np.cumsum(cut)))
    for grow in (0.0, _MARGIN, 0.125, 0.25, 0.5, 1.0):
        width = 2e-3 * ref
        keep = _prune(ys, ye, k, seg, (ref - width, ref + width))
        iv = None
        for _ in range(4):
            sk = seg[keep]
            st = np.concatenate(([0], np.flatnonzero(np.diff(sk) != 0) + 1))
            iv = _bracket_interval(ys[keep], ye[keep], k[keep], st, ref, width, grow)
            if iv is None:
                break
            if iv[0] <= ref - width or iv[1] >= ref + width:
                width *= 4.0  # the range clipped the interval: widen it
                if width > 0.05 * ref:
                    iv = None
                    break
            else:
                ref, width = 0.5 * (iv[0] + iv[1]), max(iv[1] - iv[0], 1e-9 * ref)
                width *= 2.0
            keep = _prune(ys, ye, k, seg, (ref - width, ref + width))
        if iv is not None:
            return iv
    return None


def _lsq_segments(y: np.ndarray, k: np.ndarray,
                  seg: np.ndarray) -> tuple[float, float, float] | None:
    """Least-squares period (ns) through (k, y) with one offset per segment id ``seg``, what it
    can be trusted to, max(3 standard errors, δ·Σ|x|/Σx²) with δ the largest residual (the
    worst case if every point were off by δ), and its standard error (ns). None without two
    degrees of freedom."""
    fit = _offset_fit(k.astype(np.float64), y.astype(np.float64), seg, int(seg.max()) + 1)
    if fit is None or fit[4] < 2:
        return None
    period, resid, x, sxx, dof, _ = fit
    stderr = float(np.sqrt(np.dot(resid, resid) / dof / sxx))
    bound = float(np.abs(resid).max()) * float(np.abs(x).sum()) / sxx
    return period, max(3.0 * stderr, bound), stderr


def fit_rate_brackets(read_ns: np.ndarray, latest: np.ndarray, cut: np.ndarray | None = None,
                      excess_ns: np.ndarray | None = None,
                      edges: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                      ) -> RateFit | None:
    """Fit the sample period to FIFO drain reads (``method="drain"``, or ``"edge"`` when the
    watermark edges give the narrower bound; docs/analysis.md §1).

    A FIFO burst read that starts at ``read_ns`` finds the chip's samples up to ``latest``
    (the seq of the newest sample in the FIFO: ``seq_first + fifo_count − 1`` of a DRAIN record
    that did not overflow). The chip latches the FIFO's state at the start of the bus transfer,
    a constant time c after a typical read's start, so the newest sample was produced before
    read + c and the next one after it: one bracket of one period per drain, on the read's
    clock. The reconstructed sample stamps are the daemon's estimate from the same reads;
    fitting them would restate the daemon's fit, not measure the clock. A read delayed between
    its start stamp and the transfer (preempted) latches later than read + c by at most how
    much longer it took than a typical read of as many bytes (``excess_ns``): its bracket's
    early edge is moved by that much, so the true line passes through every bracket whatever
    delayed a read. The feasible set — the periods for which one line per segment passes
    through every bracket — is an interval, computed exactly (reads that cannot bind are
    left out first, a relaxation: never narrower); rate = 1 / its midpoint, bound = its
    half-width. A drifting rate can leave no line through every bracket: then the brackets are
    widened (by 1/32 of a period up to a period) until one passes, and if the halves of the
    record give disjoint intervals, the hull of the three holds the mean rate.

    Parameters
    ----------
    read_ns : ndarray of int64, shape (D,)
        Start of each drain's burst read, CLOCK_MONOTONIC ns, in time order.
    latest : ndarray of int64, shape (D,)
        Unwrapped seq of the newest sample in the FIFO at that read.
    cut : ndarray of bool, shape (D − 1,), optional
        True where the sample count between two drains is not known exactly (an ``ESTIMATED``
        GAP, a re-initialised chip): the segments on either side get their own offset.
    excess_ns : ndarray, shape (D,), optional
        How much longer than a typical read of its length each read took, ns (≥ 0; default 0).
    edges : (t_ns, seq, segment) arrays, optional
        Watermark edges (kernel timestamps, ns) and the seq of the sample whose arrival raised
        each (``seq_first + watermark − 1``), with their segment numbers (0, 1, … as ``cut``
        makes them). Edge-driven reads come at one phase after each sample, so the brackets
        alone leave a wide interval; the edges time the samples themselves (plus the interrupt
        latency). Their least-squares period (one offset per segment; trusted to
        max(3 standard errors, the largest residual spread over the fit)) is used when it is
        narrower and lies inside the brackets' interval (the brackets are hard limits: an edge
        fit outside them is not believed).

    Returns
    -------
    RateFit or None
        None with fewer than three drains in the longest segment or no feasible period.
    """
    t0 = np.asarray(read_ns)
    k0 = np.asarray(latest, dtype=np.int64)
    if t0.size < 3:
        return None
    c = np.zeros(t0.size - 1, dtype=bool) if cut is None else np.asarray(cut, dtype=bool).copy()
    c |= np.diff(k0) < 0  # (a seq that goes back cannot share a line)
    ys = (t0 - t0[0]).astype(np.float64)
    ye = ys if excess_ns is None else ys + np.maximum(np.asarray(excess_ns, np.float64), 0.0)
    k = (k0 - k0[0]).astype(np.float64)
    starts, stops = _segments(c)
    a = int(np.argmax(stops - starts))
    x, yy = k[starts[a]:stops[a]], ys[starts[a]:stops[a]]
    if x.size < 3 or float(np.ptp(x)) <= 0:
        return None
    x = x - x.mean()
    ref = float(np.dot(x, yy - yy.mean())) / float(np.dot(x, x))
    if not ref > 0:
        return None
    iv = _bracket_solve(ys, ye, k, c, ref)
    if iv is None:
        return None
    h = ys.size // 2
    if min(h, ys.size - h) >= 3:
        iv = _drift_hull(iv, _bracket_solve(ys[:h], ye[:h], k[:h], c[:h - 1], ref),
                         _bracket_solve(ys[h:], ye[h:], k[h:], c[h:], ref))
    period, bound = 0.5 * (iv[0] + iv[1]), 0.5 * (iv[1] - iv[0])
    method, edge_stderr = "drain", 0.0
    if edges is not None and np.asarray(edges[0]).size >= 4:
        te, ke, se = (np.asarray(e) for e in edges)
        ty, tk = (te - te[0]).astype(np.float64), (ke - ke[0]).astype(np.float64)
        ts = np.unique(se, return_inverse=True)[1].astype(np.int64)
        ef = _lsq_segments(ty, tk, ts)
        if ef is not None:
            # an edge given the wrong sample (a FIFO that held more than the watermark when
            # the line rose) is off by whole periods: left out by a quarter-period gate
            r = ty - ef[0] * tk
            r -= (np.bincount(ts, r) / np.bincount(ts))[ts]
            ok = np.abs(r - np.median(r)) < 0.25 * period
            ef = _lsq_segments(ty[ok], tk[ok], np.unique(ts[ok], return_inverse=True)[1]
                               .astype(np.int64)) if ok.sum() >= 4 else None
        if ef is not None and ef[1] < bound and iv[0] <= ef[0] - ef[1] and ef[0] + ef[1] <= iv[1]:
            period, bound, edge_stderr = ef
            method = "edge"
    u = ys - period * k
    u -= np.repeat(np.minimum.reduceat(u, starts), stops - starts)
    a0, a1 = int(starts[a]), int(stops[a])
    stderr = _slope_stderr(k[a0:a1], u[a0:a1]) if method == "drain" else edge_stderr
    return RateFit(rate_hz=1e9 / period, stderr_ppm=stderr / period * 1e6,
                   resolution_ppm=bound / period * 1e6, runs=int(starts.size), method=method,
                   segments=int(starts.size))


def _restarted(sq: np.ndarray, restarts: np.ndarray | None) -> np.ndarray:
    """For each step of ``sq`` (n − 1): True where it lands on a seq of ``restarts``."""
    if restarts is None or not len(restarts) or sq.size < 2:
        return np.zeros(max(int(sq.size) - 1, 0), dtype=bool)
    return np.isin(sq[1:], np.asarray(restarts, dtype=sq.dtype))


def restart_seqs(gaps: np.ndarray | None) -> np.ndarray:
    """The seqs at which a chip's clock restarted: the first sample after each CHIP_RESET or
    UNPLUG gap (format.md §3.2), int64, unwrapped. The chip was re-initialised there: its new
    samples have a new phase, so no count of missing samples can be read from the time across
    such a gap (what the chip did not produce while down is not "missing")."""
    if gaps is None or not len(gaps):
        return np.empty(0, dtype=np.int64)
    first = seq_first_unwrapped(gaps)
    new_run = np.isin(gaps["reason"], RESTART_REASONS)
    return first[new_run] + gaps["count"].astype(np.int64)[new_run]


def fit_rate(t_ns: np.ndarray, seq: np.ndarray, timestamp_error_ns: float = 0.0,
             late_ns: float | None = None, restarts: np.ndarray | None = None
             ) -> RateFit | None:
    """Fit the sample period to timestamps against sequence numbers (see :class:`RateFit`).

    Parameters
    ----------
    t_ns : ndarray of int64 or float64, shape (N,)
        Sample times in file order, ns.
    seq : ndarray of int, shape (N,)
        Sequence numbers.
    timestamp_error_ns : float
        Half the poll period of timer-polling timestamps, ns (a quarter of the sample period
        when polling at 2 × ODR): a stamp taken on time is at most 2 · timestamp_error_ns after
        the sample's true instant (plus a constant read time). > 0 selects the ``"envelope"``
        fit; 0 (timestamps of unknown structure) the ``"lsq"`` fit, for which it is also the
        floor of δ in the resolution.
    late_ns : float, optional
        Height above the lower envelope beyond which a stamp counts as read late
        (``late_stamps``), ns; default (and floor) 2 · timestamp_error_ns · (1 + 1/32). A
        recording states its timestamp bound (format.md §1.1, ``ts_error_bound_ns``): with
        dithered poll deadlines a read on time can come up to that long after its sample.
    restarts : ndarray of int, optional
        Seqs where the chip's clock restarted (:func:`restart_seqs`): the seq jump onto one
        is a segment boundary that is never bridged.

    Returns
    -------
    RateFit or None
        None when no fit is possible: fewer than three samples in every run, a non-positive
        period, or no interval and no least-squares degree of freedom.
    """
    t = np.asarray(t_ns)
    if int(t.size) < 2:
        return None
    sq = np.asarray(seq, dtype=np.int64)
    if timestamp_error_ns > 0:
        env = _envelope(t, sq, 2.0 * float(timestamp_error_ns), late_ns, restarts)
        if env is not None:
            return env
    return _lsq(t, sq, timestamp_error_ns)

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
           timestamp_error_ns: float = 0.0, rate_fit: RateFit | None = None) -> JitterResult:
    """Timing statistics of a sample stream.

    Parameters
    ----------
    t_ns : ndarray of int64 (or float64), shape (N,)
        Sample times in file order, ns.
    seq : ndarray of int, shape (N,), optional
        Sequence numbers (unwrapped). Default: none (data from other loggers): the samples are
        taken as consecutive, and drops can only be seen in the time, as ``time_gaps``.
    rate_nominal_hz : float, optional
        Configured rate, Hz.
    gaps : structured ndarray, optional
        GAP records (fields ``seq_first``, ``count``) used to explain seq jumps.
    first_seq : int or None
        Seq of the first produced sample (0 for imulog recordings, format.md §3.1); samples lost
        before the first recorded one count as dropped. None: start from the first recorded seq.
    timestamp_error_ns : float
        Half the poll period of timer-polling timestamps, ns (see :func:`fit_rate`); 0 when
        the timestamps have no known structure.
    rate_fit : RateFit, optional
        The rate measured another way (:func:`fit_rate_brackets` from a FIFO recording's
        drains); default :func:`fit_rate` of ``t_ns`` and ``seq``.

    Returns
    -------
    JitterResult
    """
    t = np.asarray(t_ns)
    n = int(t.size)
    s = np.arange(n, dtype=np.int64) if seq is None else np.asarray(seq, dtype=np.int64)
    fit = (fit_rate(t, s, timestamp_error_ns, restarts=restart_seqs(gaps)) if rate_fit is None
           else rate_fit)
    rate = None if fit is None else fit.rate_hz
    ppm = resolved = None
    if fit is not None and rate_nominal_hz:
        ppm = (fit.rate_hz / rate_nominal_hz - 1.0) * 1e6
        resolved = bool(abs(ppm) > fit.uncertainty_ppm)
    dseq = np.diff(s)
    dt_ns = np.diff(t)
    step1 = dseq == 1
    dt_s = dt_ns[step1].astype(np.float64) * 1e-9
    # distinct seqs: all of them when seq only increases (the usual file), else by sort
    distinct = n if bool(np.all(dseq > 0)) else int(sorted_unique(s).size)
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
    # Without seq the time is the only evidence of missing samples; with seq, every sample is
    # accounted for, so a long step-1 interval is a late read, not a loss.
    late_episodes, time_gaps, time_gap_samples = (None, 0, 0) if seq is None else (0, None, None)
    if rate is not None and dt_s.size:
        long = dt_s > 1.5 / rate
        if seq is None:
            time_gaps = int(long.sum())
            time_gap_samples = int((np.rint(dt_s[long] * rate) - 1).sum())
        else:
            late_episodes = int(long.sum())
    return JitterResult(
        samples=n,
        rate_nominal_hz=rate_nominal_hz,
        rate_measured_hz=rate,
        rate_error_ppm=ppm,
        rate_stderr_ppm=None if fit is None else fit.stderr_ppm,
        rate_resolution_ppm=None if fit is None else fit.resolution_ppm,
        rate_uncertainty_ppm=None if fit is None else fit.uncertainty_ppm,
        rate_error_resolved=resolved,
        rate_method=None if fit is None else fit.method,
        rate_segments=None if fit is None else fit.segments,
        rate_bridged_gaps=None if fit is None else fit.bridged_gaps,
        rate_recounted_samples=None if fit is None else fit.recounted_samples,
        interval_s=_interval_stats(dt_ns[step1]),
        dropped=dropped,
        dropped_by_time=(dropped + fit.recounted_samples if fit is not None
                         and fit.method == "envelope" and fit.segments == 1 else None),
        duplicates=n - distinct,
        out_of_order=int((dt_ns < 0).sum()),
        seq_gaps=int(jump.sum()),
        unexplained_seq_gaps=int((~explained).sum()),
        unexplained_seq_gap_samples=int(counts[~explained].sum()),
        late_stamp_episodes=late_episodes,
        late_stamps=None if fit is None or fit.method != "envelope" else fit.late_stamps,
        time_gaps=time_gaps,
        time_gap_samples=time_gap_samples,
    )
