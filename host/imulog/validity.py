"""Validity checks of a noise recording: an Allan analysis is only valid on a static base.

Every check looks for one way a recording breaks the assumptions of the Allan analysis (a
static, temperature-stable base, data that follow the sensor, a record long enough, no lost
data) and returns a :class:`Check` per sensor/axis it finds affected, with the time span, the
statistic, the threshold it crossed and one line saying what to do. Thresholds come from the
data's own noise: each statistic is scaled by a noise level measured on the same record, and the
limit is the normal (or Student t) quantile that keeps the false-alarm probability of a check
on one sensor at :data:`ALPHA` over all the windows and axes it tests (Bonferroni).

All statistics work on block means (:data:`BLOCKS_PER_WINDOW` blocks per window of
:data:`WINDOW_S`), one strided pass over each axis; stuck and saturated samples need one
comparison pass over the samples. No Python loop runs over samples or windows.

Checks (docs/analysis.md, "Validity checks"): ``motion`` (:func:`check_motion`), ``temperature``
(:func:`check_temperature`), ``record_length`` (:func:`check_record_length`), ``saturation``
(:func:`check_saturation`), ``stuck_axis`` (:func:`check_stuck`), ``bias_step``
(:func:`check_bias_step`), ``gaps`` (:func:`check_gaps`); :func:`check_recording` runs them all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

from . import units as U
from .analysis import AxisAnalysis
from .noise import _fmt_len as _dur
from .series import Series

__all__ = [
    "ALPHA",
    "CHECKS",
    "SEVERITIES",
    "STATIC_CHECKS",
    "STRICT_EXIT",
    "BlockMeans",
    "Check",
    "TempSegments",
    "ValidityError",
    "WindowGrid",
    "WindowMeans",
    "check_bias_step",
    "check_gaps",
    "check_motion",
    "check_record_length",
    "check_recording",
    "check_saturation",
    "check_stuck",
    "check_temperature",
    "check_temperature_trend",
    "mean_steps",
    "normal_limit",
    "repeat_runs",
    "running_excursions",
    "severity",
    "smooth_temperature",
    "t_limit",
    "temp_segments",
    "temperature_slope",
    "window_grid",
]

#: The checks, in the order :func:`check_recording` runs them.
CHECKS: tuple[str, ...] = ("motion", "temperature", "temperature_trend", "record_length",
                           "saturation", "stuck_axis", "bias_step", "gaps")
#: Static-base checks: a run they flag was not a static, stable bench run.
STATIC_CHECKS: frozenset[str] = frozenset(
    {"motion", "temperature", "temperature_trend", "saturation", "stuck_axis", "bias_step"})

#: False-alarm probability of one statistical check on one sensor of a clean static record.
ALPHA = 1e-3
#: Length of the moving windows of the motion, step and temperature checks, s.
WINDOW_S = 1.0
#: Blocks per window: the white noise is measured on block means (long enough to average over
#: a digital low-pass filter's memory, short enough that slow motion does not reach them).
BLOCKS_PER_WINDOW = 32
#: Windows of the running median the motion check measures excursions from (odd).
MEDIAN_WINDOWS = 31
#: Windows averaged on either side of a candidate bias step.
STEP_WINDOWS = 15
#: Fewest windows for the motion, step and temperature checks.
MIN_WINDOWS = 8
#: Most segments of the temperature regression (at least 2 windows each).
TEMP_SEGMENTS = 32
#: Median absolute deviation → standard deviation of a normal variable.
MAD_SIGMA = 1.482602218505602
#: Exit status of ``imulog analyze --strict`` when a check warned (distinct from every other
#: status of the CLI: 1 bad input, 2 usage, 3 the `export` command refusing a term).
STRICT_EXIT = 4


class ValidityError(Exception):
    """``analyze --strict``: a validity check warned (exit :data:`STRICT_EXIT`)."""


@dataclass(frozen=True)
class Check:
    """One warning of a validity check.

    Attributes
    ----------
    check : str
        One of :data:`CHECKS`.
    sensor : str or None
        Sensor name (``gyro``, ``accel``); None for a table.
    axis : str or None
        Axis name (``x``, ``y``, ``z`` or a table column); None when the check concerns the
        whole sensor.
    t_start_s, t_end_s : float or None
        Affected span, s from the first analysed sample; None when it has no place in time.
    value : float
        The statistic, in ``unit``.
    unit : str
        Unit of ``value`` and ``threshold``.
    threshold : float
        The limit ``value`` crossed.
    message : str
        One line a user can act on.
    severity : str
        ``"warning"``: the run (or this axis) is not what the analysis assumes, its numbers are
        marked and ``analyze --strict`` fails; ``"note"``: what the record cannot answer (the
        numbers given are right; e.g. ``record_length``), shown but never failing.
    """

    check: str
    sensor: str | None
    axis: str | None
    t_start_s: float | None
    t_end_s: float | None
    value: float
    unit: str
    threshold: float
    message: str
    severity: str = "warning"

    @property
    def is_warning(self) -> bool:
        """True for a warning (not a note)."""
        return self.severity == "warning"

    def as_dict(self) -> dict[str, Any]:
        """The JSON form (docs/cli.md, ``analyze``: ``checks[]``)."""
        return asdict(self)

    def concerns(self, sensor: str | None, axis: str) -> bool:
        """Whether the warning is about this sensor's axis (or the whole sensor)."""
        return self.sensor == sensor and (self.axis is None or self.axis == axis)


# ---------------------------------------------------------------------------------------------
# Limits

#: The severities a check can have (:class:`Check`): a warning, or a note.
SEVERITIES: tuple[str, ...] = ("warning", "note")


def severity(check: dict[str, Any]) -> str:
    """The severity of a check in its JSON form (:meth:`Check.as_dict`): ``"warning"`` or
    ``"note"``; a document written before checks carried one holds only warnings."""
    return str(check.get("severity", "warning"))


def normal_limit(alpha: float, n_tests: int) -> float:
    """Two-sided normal limit k for ``n_tests`` tests at a family-wise false-alarm probability
    ``alpha`` (Bonferroni): P(|Z| > k) = alpha / n_tests."""
    return -NormalDist().inv_cdf(alpha / (2.0 * max(int(n_tests), 1)))


def t_limit(alpha: float, n_tests: int, dof: int) -> float:
    """Two-sided Student t limit with ``dof`` degrees of freedom, Bonferroni over ``n_tests``:
    the Cornish–Fisher expansion of the t quantile in the normal one (Abramowitz & Stegun
    26.7.5; better than 1 % for dof ≥ 5 at these levels)."""
    z = normal_limit(alpha, n_tests)
    v = float(dof)
    z2 = z * z
    return z * (1.0 + (z2 + 1.0) / (4.0 * v) + (5.0 * z2 * z2 + 16.0 * z2 + 3.0) / (96.0 * v * v)
                + (3.0 * z2**3 + 19.0 * z2 * z2 + 17.0 * z2 - 15.0) / (384.0 * v**3))


# ---------------------------------------------------------------------------------------------
# Statistics on arrays

def running_excursions(means: np.ndarray, sigma: np.ndarray | float, span: int = MEDIAN_WINDOWS
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Departures of window means from their running median, and their noise scale.

    Parameters
    ----------
    means : ndarray (M,)
        Consecutive window means.
    sigma : float or ndarray (M,)
        White-noise standard deviation of one window mean.
    span : int
        Windows of the running median (made odd and at most M).

    Returns
    -------
    (excursion, scale)
        ``means − running median`` and its standard deviation under white noise,
        ``sigma·√(1 + π/(2·span))`` (the median of ``span`` values has variance ≈ π σ²/(2 span)).
        A running median follows slow drifts and keeps a step a step, so what stands out is a
        transient: motion, a bump, a vibration slower than the window.
    """
    x = np.asarray(means, dtype=np.float64)
    w = min(int(span), x.size)
    w -= 1 - w % 2
    h = w // 2
    padded = np.pad(x, h, mode="reflect") if h else x
    med = np.partition(np.lib.stride_tricks.sliding_window_view(padded, w), h, axis=1)[:, h]
    return x - med, np.asarray(sigma, dtype=np.float64) * math.sqrt(1.0 + math.pi / (2.0 * w))


def mean_steps(means: np.ndarray, floor_sigma: float, h: int, limit: float
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """Bias steps in a sequence of window means: the mean of the ``h`` windows after each
    boundary minus the mean of the ``h`` before.

    The noise scale of that difference is its own robust spread (1.4826 × the median absolute
    deviation from its median: every noise type at that scale, and not inflated by a few
    steps), but at least the white-noise value ``floor_sigma``·√(2/h) (``floor_sigma``: one
    window mean). Returns the boundaries (index of the first window after the step) where
    ``|d − median(d)|`` is largest within each run of boundaries over ``limit``·scale, the
    step sizes there, and the scale.
    """
    x = np.asarray(means, dtype=np.float64)
    c = np.concatenate(([0.0], np.cumsum(x)))
    n = x.size
    left = (c[h:n - h + 1] - c[: n - 2 * h + 1]) / h
    right = (c[2 * h:] - c[h:n - h + 1]) / h
    d = right - left
    dev = d - np.median(d)
    scale = max(MAD_SIGMA * float(np.median(np.abs(dev))), floor_sigma * math.sqrt(2.0 / h))
    over = np.flatnonzero(np.abs(dev) > limit * scale)
    if over.size == 0 or scale <= 0:
        return np.empty(0, np.int64), np.empty(0), scale
    cluster = np.concatenate(([0], np.cumsum(np.diff(over) > h)))
    order = np.lexsort((-np.abs(dev[over]), cluster))
    first = np.concatenate(([True], cluster[order][1:] != cluster[order][:-1]))
    at = over[order][first]
    return at + h, d[at], scale


def repeat_runs(x: np.ndarray, breaks: np.ndarray | None = None, alpha: float = ALPHA
                ) -> tuple[np.ndarray, np.ndarray, int]:
    """Runs of identical consecutive samples longer than the noise explains.

    A sample equals its predecessor with probability p = Σ_v P(v)² (estimated: the share of zero
    first differences). r + 1 equal samples in a row have probability Σ_v P(v)^(r+1) ≤
    p·q^(r−1) with q the largest P(v): max P(v) ≤ √p always, and ≈ √2·p for a rounded normal
    variable of σ ≳ 1 count. q is min(√p, √2·p), or the measured share of zero differences
    followed by another (add-one smoothed) when that is larger, as it is when successive samples
    are correlated (e.g. behind a digital low-pass filter). The limit is the shortest run whose
    expected number in the record is below ``alpha``. The runs are tested longest first, each
    against p and q of the shorter ones, so that a stuck stretch does not raise its own limit
    (:func:`_long_runs`).

    Parameters
    ----------
    x : ndarray (n,)
        One axis' samples (any dtype; a stuck chip repeats its value exactly).
    breaks : ndarray of int, optional
        Indices i where x[i] does not follow x[i − 1] in time (gaps): no run crosses them.

    Returns
    -------
    (starts, lengths, limit)
        First index and length (identical samples) of each run of at least ``limit`` samples;
        ``limit`` is 0 when the axis repeats too often to tell (a quantised, nearly constant
        axis).
    """
    x = np.asarray(x)
    b = np.empty(0, np.int64) if breaks is None else np.asarray(breaks, dtype=np.int64)
    (idx,) = zero_differences(x[:, None], b)
    return _long_runs(idx, x.size - 1 - int(np.count_nonzero((b >= 1) & (b < x.size))), alpha)


def zero_differences(values: np.ndarray, breaks: np.ndarray) -> list[np.ndarray]:
    """Per column of ``values`` (n, k): the sorted indices i with x[i + 1] == x[i], leaving out
    i + 1 in ``breaks``. One comparison pass over a C-contiguous table (each sample against the
    one k elements before it), else one per column."""
    v = np.asarray(values)
    k = v.shape[1]
    if v.flags.c_contiguous and k > 1:
        flat = v.reshape(-1)
        hit = np.flatnonzero(flat[k:] == flat[:-k])
        col, row = hit % k, hit // k
        out = [row[col == a] for a in range(k)]
    else:
        out = [np.flatnonzero(v[1:, a] == v[:-1, a]) for a in range(k)]
    if breaks.size:
        out = [i[~np.isin(i, breaks - 1)] for i in out]
    return out


#: Most runs :func:`_long_runs` tests one by one, longest first, against the others.
MAX_RUN_TESTS = 256


def _run_limit(nz: np.ndarray, n: np.ndarray, runs: np.ndarray, alpha: float) -> np.ndarray:
    """The shortest run (identical samples) that the noise does not explain, for records with
    ``nz`` zero differences in ``runs`` runs among ``n`` differences (arrays, add-one smoothed:
    a record with no repeat at all still has a finite limit); 0 where the axis repeats too
    often to tell."""
    p = (nz + 1.0) / (n + 1.0)
    q = np.maximum((nz - runs + 1.0) / (nz + 1.0), np.minimum(math.sqrt(2.0) * p, np.sqrt(p)))
    ok = (q < 1.0) & (p < 1.0) & (q > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = 1.0 + np.ceil(np.log(alpha / (n * p)) / np.log(np.where(ok, q, 0.5)))
    return np.where(ok, np.maximum(need, 1.0) + 1.0, 0.0).astype(np.int64)


def _long_runs(idx: np.ndarray, n_diff: int, alpha: float) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`repeat_runs` from the zero-difference indices ``idx`` of ``n_diff`` differences.

    The runs are tested longest first, each against p and q of the runs shorter than it (a
    stuck stretch must not set its own limit: 391 repeats in 1600 samples of a 45-count noise
    would otherwise raise p to 0.25 and the limit above 400); the longest runs the rest does not
    explain are flagged, then the limit from the unflagged runs flags any other run reaching it.
    """
    none = (np.empty(0, np.int64), np.empty(0, np.int64), 0)
    if idx.size == 0:
        return none
    cut = np.flatnonzero(np.diff(idx) != 1) + 1
    starts = idx[np.concatenate(([0], cut))]
    zeros = np.diff(np.concatenate(([0], cut, [idx.size])))  # zero differences per run
    order = np.argsort(-zeros, kind="stable")[:MAX_RUN_TESTS]
    gone = np.cumsum(zeros[order])  # zeros of the runs tested so far, this one included
    rest = np.arange(1, order.size + 1)
    limit = _run_limit(idx.size - gone, n_diff - gone, zeros.size - rest, alpha)
    beyond = (limit > 0) & (zeros[order] + 1 >= limit)
    top = int(np.argmin(beyond)) if not beyond.all() else int(beyond.size)
    flagged = np.zeros(zeros.size, dtype=bool)
    flagged[order[:top]] = True
    nz = int(zeros[~flagged].sum())
    final = int(_run_limit(np.array([nz]), np.array([n_diff - int(zeros[flagged].sum())]),
                           np.array([int((~flagged).sum())]), alpha)[0])
    if final == 0 and not flagged.any():
        return none
    if final:
        flagged |= zeros + 1 >= final
    return starts[flagged].astype(np.int64), (zeros[flagged] + 1).astype(np.int64), final


def temperature_slope(y: np.ndarray, temp_c: np.ndarray) -> tuple[float, float, int]:
    """Bias change per °C from segment means, by regressing their first differences on those of
    the temperature (through the origin).

    Differencing makes a random-walk wander white, so it is not taken for a temperature effect
    (a regression of the levels on a temperature ramp finds a "significant" slope in most
    random-walk records: a spurious regression). The price is power on white segment noise
    (for a linear ramp the slope's standard error is about √n times that of the levels
    regression), so the check is conservative.

    Returns
    -------
    (slope, standard_error, dof)
        U/°C; NaN when the temperature does not change between segments.
    """
    dy, dt = np.diff(np.asarray(y, np.float64)), np.diff(np.asarray(temp_c, np.float64))
    sxx = float(dt @ dt)
    dof = dy.size - 1
    if sxx <= 0 or dof < 2:
        return math.nan, math.nan, dof
    slope = float(dt @ dy) / sxx
    res = dy - slope * dt
    return slope, math.sqrt(float(res @ res) / dof / sxx), dof


def smooth_temperature(t_s: np.ndarray, temp_c: np.ndarray, at_s: np.ndarray) -> np.ndarray:
    """The temperature at ``at_s`` from a record of rounded readings (the FXAS21002C TEMP
    register counts whole °C).

    A reading changes where the true temperature crosses the half-way value, so with two or
    more changes the curve is interpolated linearly between those crossings (the midpoint in
    time of the two readings, the midpoint of their values; constant beyond the first and last).
    The staircase of the raw readings would put each change at one instant: regressed
    differences of the bias against it come out about half the true slope. With fewer
    changes, the readings themselves are interpolated.
    """
    t, v = np.asarray(t_s, np.float64), np.asarray(temp_c, np.float64)
    ch = np.flatnonzero(np.diff(v) != 0)
    if ch.size < 2:
        return np.interp(at_s, t, v)
    return np.interp(at_s, 0.5 * (t[ch] + t[ch + 1]), 0.5 * (v[ch] + v[ch + 1]))


# ---------------------------------------------------------------------------------------------
# The window grid of a series

@dataclass(frozen=True)
class WindowGrid:
    """Blocks and windows of a series on its index grid.

    Attributes
    ----------
    block : int
        Samples per block.
    per_window : int
        Blocks per window.
    n_blocks : int
        Whole blocks in the series.
    block_ok : ndarray of bool (n_blocks,)
        Block lies inside one run (no gap in it).
    pair_ok : ndarray of bool (n_blocks − 1,)
        Blocks j and j + 1 are both whole and in the same run (adjacent in time).
    window_ok : ndarray of bool (n_windows,)
        Every block of the window is whole.
    """

    block: int
    per_window: int
    n_blocks: int
    block_ok: np.ndarray
    pair_ok: np.ndarray
    window_ok: np.ndarray

    @property
    def window(self) -> int:
        """Samples per window."""
        return self.block * self.per_window


def window_grid(series: Series) -> WindowGrid:
    """Windows of :data:`WINDOW_S` (at least 4 samples) on the series' index grid, cut into at
    least :data:`BLOCKS_PER_WINDOW` equal blocks where the window length allows (the window is
    a whole number of blocks, so up to a block shorter); a block holding a run boundary is not
    used."""
    length = max(4, round(series.rate_hz * WINDOW_S))
    block = max(1, length // BLOCKS_PER_WINDOW)
    per = length // block
    nb = series.n // block
    runs_end = np.asarray(series.runs, dtype=np.int64)[:, 1]
    starts = np.arange(nb, dtype=np.int64) * block
    rs = np.searchsorted(runs_end, starts, side="right")
    re = np.searchsorted(runs_end, starts + block - 1, side="right")
    ok = rs == re
    pair = ok[:-1] & ok[1:] & (rs[:-1] == rs[1:])
    nw = nb // per
    return WindowGrid(block, per, nb, ok, pair, ok[: nw * per].reshape(nw, per).all(axis=1))


def _block_means(series: Series, k: int, g: WindowGrid) -> np.ndarray:
    """Block means of axis k in the series' unit U (one strided pass)."""
    x = series.axis(k)[: g.n_blocks * g.block].reshape(g.n_blocks, g.block)
    acc = np.int64 if np.issubdtype(x.dtype, np.integer) else np.float64
    return x.sum(axis=1, dtype=acc).astype(np.float64) * (float(series.scale[k]) / g.block)


class BlockMeans:
    """Block means of every axis taken from the phase the analysis makes anyway: pass an
    instance as ``phase_hook`` to :func:`imulog.analysis.analyze`, then to
    :func:`check_recording`. A block sum is (θ_{(j+1)b} − θ_{jb})/τ0 + b·mean, θ_k = τ0·Σ_{i<k}
    (x_i − mean): no pass over the samples of its own."""

    def __init__(self, series: Series):
        self.series = series
        self.grid = window_grid(series)
        self.means: list[np.ndarray | None] = [None] * len(series.axes)

    def __call__(self, k: int, theta: np.ndarray, mean: float) -> None:
        g, s = self.grid, self.series
        edges = theta[: g.n_blocks * g.block + 1: g.block]
        sums = np.diff(edges) * s.rate_hz + g.block * mean
        self.means[k] = sums * (float(s.scale[k]) / g.block)

    @property
    def complete(self) -> bool:
        """Every axis was seen."""
        return all(m is not None for m in self.means)


#: Most block differences the white-noise σ is measured on (evenly spread over the record;
#: the robust estimate's relative standard error is then ≈ 1.17/√2^16 ≈ 0.5 %).
MAX_SIGMA_PAIRS = 1 << 16


def _white_sigma(bm: np.ndarray, g: WindowGrid, quantum: float = 0.0) -> float:
    """White-noise σ of one block mean: robust spread of differences of adjacent blocks / √2.

    ``quantum`` (U): the step of the block means when the samples are integer counts (one
    count · |scale| / block). Their differences are then multiples of it and, with a noise of a
    few counts, the plain median of |d| lands on one of a few values: it was off by −29 % at
    0.8 counts of noise per sample, −10 % at 2 and +6 % at 4 (100 Hz, 3-sample blocks), and the
    motion check raised false alarms on 2 of 6 such clean records (3 of 18 axes). The median is
    then read as that of grouped data (each multiple k·q standing for [(k − ½)q, (k + ½)q),
    interpolated linearly inside the group that holds it): within 3 % from 0.8 counts up, 7 %
    at 0.5 and 10 % at 0.3 (6 seeds × 3 axes; host/tests/regimes/test_quantisation.py,
    docs/methods.md)."""
    d = np.abs(np.diff(bm)[g.pair_ok])
    if d.size == 0:
        return 0.0
    d = d[:: max(1, d.size // MAX_SIGMA_PAIRS)]
    h = d.size // 2
    med = float(np.partition(d, h)[h])
    if quantum > 0 and med < GROUPED_MEDIAN_STEPS * quantum:
        med = _grouped_median(d, quantum)
    return MAD_SIGMA * med / math.sqrt(2.0)


#: Below this many quanta the median of |d| is read as that of grouped data (_white_sigma).
GROUPED_MEDIAN_STEPS = 32


def _grouped_median(d: np.ndarray, q: float) -> float:
    """Median of values ``d`` ≥ 0 that are multiples of ``q``, as grouped data: group k covers
    [(k − ½)q, (k + ½)q) (group 0: [0, ½q)) and the median is interpolated linearly inside
    its group."""
    k = np.minimum(np.rint(d / q).astype(np.int64), 4 * GROUPED_MEDIAN_STEPS)
    counts = np.bincount(k)
    cum = np.cumsum(counts)
    half = 0.5 * d.size
    j = int(np.searchsorted(cum, half))
    below = float(cum[j] - counts[j])
    lo, width = (0.0, 0.5 * q) if j == 0 else ((j - 0.5) * q, q)
    return lo + (half - below) / float(counts[j]) * width


def _times(series: Series, idx: np.ndarray) -> np.ndarray:
    """Time of sample index ``idx`` (s from the first analysed sample), gaps counted."""
    i = np.asarray(idx, dtype=np.int64)
    if series.policy != "aware" or series.seq_runs is None or series.seq_first is None:
        return i / series.rate_hz
    runs = np.asarray(series.runs, dtype=np.int64)
    r = np.clip(np.searchsorted(runs[:, 1], i, side="right"), 0, runs.shape[0] - 1)
    return (series.seq_runs[r, 0] - series.seq_first + (i - runs[r, 0])) / series.rate_hz


def _span(series: Series, first: int, last: int) -> tuple[float, float]:
    """(start of sample ``first``, end of sample ``last``), s."""
    t = _times(series, np.array([first, last]))
    return float(t[0]), float(t[1]) + series.tau0_s


def _who(series: Series, axis: str | None = None) -> str:
    base = series.sensor.name if series.sensor is not None else series.label
    return base if axis is None else f"{base} {axis}"


def _rate(value: float, unit: str) -> str:
    v, u = U.display_rate(value, unit)
    return f"{v:.3g} {u}"


def _sensor_name(series: Series) -> str | None:
    return None if series.sensor is None else series.sensor.name


def _fmt_s(t: float) -> str:
    return f"{t:.6g} s"


# ---------------------------------------------------------------------------------------------
# The checks

class WindowMeans:
    """What the motion, step and temperature checks share: the means of every axis over the
    windows without a gap (``means[k]``, U), the white-noise σ of one window mean per axis
    (``sigma``, U), and each window's start and end (``t0``, ``t1``, s from the first analysed
    sample). Block means come from ``blocks`` when it saw every axis, else from the samples."""

    def __init__(self, series: Series, blocks: BlockMeans | None = None):
        self.series = series
        have = blocks is not None and blocks.complete
        self.grid = g = blocks.grid if have else window_grid(series)
        nw = g.window_ok.size
        self.index = np.flatnonzero(g.window_ok)
        self.means: list[np.ndarray] = []
        self.sigma = np.zeros(len(series.axes))
        for k in range(len(series.axes)):
            if have:
                bm = blocks.means[k]
            else:
                bm = _block_means(series, k, g) if g.n_blocks else np.empty(0)
            quantum = (abs(float(series.scale[k])) / g.block
                       if np.issubdtype(series.values.dtype, np.integer) else 0.0)
            self.sigma[k] = _white_sigma(bm, g, quantum) / math.sqrt(g.per_window)
            self.means.append(bm[: nw * g.per_window].reshape(nw, g.per_window)
                              .mean(axis=1)[self.index])
        self.t0 = _times(series, self.index * g.window)
        self.t1 = _times(series, self.index * g.window + g.window - 1) + series.tau0_s

    @property
    def usable(self) -> bool:
        """At least :data:`MIN_WINDOWS` windows."""
        return self.index.size >= MIN_WINDOWS


def _excursion_check(w: WindowMeans, axis: str | None, means: np.ndarray, sigma: np.ndarray | float,
                     n_tests: int, what: str, unit: str, alpha: float) -> Check | None:
    exc, scale = running_excursions(means, sigma)
    if not np.all(scale > 0):
        return None
    limit = normal_limit(alpha, n_tests * means.size)
    z = np.abs(exc) / scale
    over = np.flatnonzero(z > limit)
    if over.size == 0:
        return None
    worst = int(np.argmax(z))
    sc = float(np.median(np.broadcast_to(scale, z.shape)))
    s = w.series
    return Check(
        "motion", _sensor_name(s), axis, float(w.t0[over[0]]), float(w.t1[over[-1]]),
        float(abs(exc[worst])), unit, limit * sc,
        f"{_who(s, axis)}: {what} depart from their running median by up to "
        f"{_rate(abs(exc[worst]), unit)} ({z[worst]:.3g}σ of the white noise; limit "
        f"{limit:.3g}σ) in {over.size} of {means.size} windows of {w.grid.window / s.rate_hz:.3g}"
        f" s, {_fmt_s(w.t0[over[0]])}..{_fmt_s(w.t1[over[-1]])}: the base was not static; "
        "record on a still, damped surface or analyse a still stretch")


def check_motion(series: Series, alpha: float = ALPHA, windows: WindowMeans | None = None
                 ) -> list[Check]:
    """Motion: moving-window means that depart from their running median by more than k σ of
    their white noise (per axis), and for a 3-axis accelerometer the magnitude of the window-mean
    vector likewise (σ: the axes' white noise projected on the gravity direction); k keeps the
    false-alarm probability at ``alpha`` over all windows and statistics."""
    w = windows or WindowMeans(series)
    if not w.usable:
        return []
    magnitude = series.sensor is not None and series.sensor.kind == 2 and len(series.axes) == 3
    n_tests = len(series.axes) + int(magnitude)
    out = []
    for k, name in enumerate(series.axes):
        if w.sigma[k] > 0:
            c = _excursion_check(w, name, w.means[k], w.sigma[k], n_tests,
                                 f"moving {w.grid.window / series.rate_hz:.3g}-s means",
                                 series.unit, alpha)
            out += [c] if c else []
    if magnitude and np.all(w.sigma > 0):
        v = np.column_stack(w.means)
        mag = np.sqrt(np.einsum("ij,ij->i", v, v))
        u = np.median(v, axis=0) / max(float(np.median(mag)), 1e-300)
        sig = math.sqrt(float(np.sum((u * w.sigma) ** 2)))
        c = _excursion_check(w, None, mag, sig, n_tests, "moving means of the accelerometer's "
                             "magnitude |a|", series.unit, alpha)
        out += [c] if c else []
    return out


def check_bias_step(series: Series, alpha: float = ALPHA, windows: WindowMeans | None = None
                    ) -> list[Check]:
    """Bias steps: the difference of the means of :data:`STEP_WINDOWS` windows after and before
    each window boundary, beyond k times its own robust spread (:func:`mean_steps`)."""
    w = windows or WindowMeans(series)
    h = min(STEP_WINDOWS, w.index.size // 8)
    if not w.usable or h < 2:
        return []
    n_d = w.index.size - 2 * h + 1
    limit = normal_limit(alpha, n_d * len(series.axes))
    out = []
    for k, name in enumerate(series.axes):
        at, size, scale = mean_steps(w.means[k], float(w.sigma[k]), h, limit)
        if at.size == 0:
            continue
        j = int(np.argmax(np.abs(size)))
        span = w.grid.window * h / series.rate_hz
        out.append(Check(
            "bias_step", _sensor_name(series), name, float(w.t0[at[0] - 1]),
            float(w.t1[at[-1]]), float(abs(size[j])), series.unit, limit * scale,
            f"{_who(series, name)}: {at.size} bias step(s), the largest "
            f"{_rate(float(size[j]), series.unit)} at {_fmt_s(w.t0[at[j]])} "
            f"({abs(size[j]) / scale:.3g}σ of the noise of {span:.3g}-s means; limit "
            f"{limit:.3g}σ): the bias jumped (a knock, a reset, a stuck stretch, a mode change); "
            "analyse the stretches either side separately"))
    return out


@dataclass(frozen=True)
class TempSegments:
    """The recorded temperature on the segments the temperature checks regress over: up to
    :data:`TEMP_SEGMENTS` equal spans of the record, each the mean of the gap-free windows in it
    (:class:`WindowMeans`).

    Attributes
    ----------
    seg : ndarray of int64 (n_windows,)
        Segment of each window.
    temp_c : ndarray of float64 (n,)
        Mean temperature of each segment that holds a window, °C (readings interpolated between
        their crossings: :func:`smooth_temperature`).
    t_s : ndarray of float64 (n,)
        Mean time of those segments, s from the first analysed sample.
    t_a, t_b : float
        First and last change of the readings, s (the span the checks name).
    lo_c, hi_c : float
        Lowest and highest reading, °C.
    source : str
        The temperature's register (:class:`imulog.series.Temperature`).
    resolution_c : float
        One count of it, °C.
    """

    seg: np.ndarray
    temp_c: np.ndarray
    t_s: np.ndarray
    t_a: float
    t_b: float
    lo_c: float
    hi_c: float
    source: str
    resolution_c: float

    @property
    def delta_c(self) -> float:
        """Range of the readings, °C."""
        return self.hi_c - self.lo_c

    def means(self, window_means: np.ndarray) -> np.ndarray:
        """Mean of ``window_means`` over each segment that holds a window."""
        n = int(self.seg.max()) + 1
        cnt = np.bincount(self.seg, minlength=n)
        return np.bincount(self.seg, window_means, n)[cnt > 0] / cnt[cnt > 0]


def temp_segments(series: Series, w: WindowMeans) -> TempSegments | None:
    """The series' temperature on its segments, or None when the series has none, too few
    windows, or readings that never change by a count inside the record."""
    temp = series.temperature
    if temp is None or not w.usable:
        return None
    inside = (temp.t_s >= -1.0) & (temp.t_s <= series.record_s + 1.0)
    tc, ts = temp.temp_c[inside], temp.t_s[inside]
    if tc.size < 2 or float(tc.max() - tc.min()) < temp.resolution_c:
        return None
    n_seg = min(TEMP_SEGMENTS, w.index.size // 2)
    mid = 0.5 * (w.t0 + w.t1)
    seg = np.minimum((mid / series.record_s * n_seg).astype(np.int64), n_seg - 1)
    cnt = np.bincount(seg, minlength=n_seg)
    have = cnt > 0
    changed = np.flatnonzero(tc != tc[0])
    return TempSegments(
        seg=seg,
        temp_c=np.bincount(seg, smooth_temperature(ts, tc, mid), n_seg)[have] / cnt[have],
        t_s=np.bincount(seg, mid, n_seg)[have] / cnt[have],
        t_a=float(ts[max(int(changed[0]) - 1, 0)]),
        t_b=float(ts[min(int(np.flatnonzero(tc != tc[-1])[-1]) + 1, tc.size - 1)]),
        lo_c=float(tc.min()), hi_c=float(tc.max()), source=temp.source,
        resolution_c=temp.resolution_c)


def check_temperature(series: Series, alpha: float = ALPHA, windows: WindowMeans | None = None,
                      segments: TempSegments | None = None) -> list[Check]:
    """Temperature drift: the bias change the recorded temperature explains (per axis,
    :func:`temperature_slope` over up to :data:`TEMP_SEGMENTS` segments), when its slope is
    beyond the Student t limit at ``alpha`` over the axes. ``segments``: the series'
    :func:`temp_segments` when already made."""
    w = windows or WindowMeans(series)
    ts = segments or temp_segments(series, w)
    if ts is None:
        return []
    d_temp = ts.delta_c
    out = []
    for k, name in enumerate(series.axes):
        slope, se, dof = temperature_slope(ts.means(w.means[k]), ts.temp_c)
        if not (math.isfinite(se) and se > 0):
            continue
        limit = t_limit(alpha, len(series.axes), dof)
        if abs(slope) <= limit * se:
            continue
        out.append(Check(
            "temperature", _sensor_name(series), name, ts.t_a, ts.t_b, abs(slope) * d_temp,
            series.unit, limit * se * d_temp,
            f"{_who(series, name)}: the temperature ({ts.source}) changed by {d_temp:.3g} °C "
            f"over the run ({ts.lo_c:.3g}..{ts.hi_c:.3g} °C, {_fmt_s(ts.t_a)}..{_fmt_s(ts.t_b)});"
            f" it explains a bias change of {_rate(abs(slope) * d_temp, series.unit)} "
            f"({_rate(slope, series.unit)}/°C, t = {abs(slope) / se:.3g}, limit {limit:.3g}): "
            "the long-τ end shows the temperature, not the sensor; record at a stable "
            "temperature (after warm-up)"))
    return out


#: Smallest change of the recorded temperature, in its counts, that :func:`check_temperature_trend`
#: treats as a drift (one count can be a single crossing of a reading's half-way value).
TREND_MIN_COUNTS = 2
#: Smallest |correlation| of the segments' temperature with time for a steady (one-way) drift.
TREND_MIN_CORR = 0.9
#: The terms a steady temperature drift can pass for: a bias that follows it is a rate ramp.
RISING_TERMS = ("K", "R")


def check_temperature_trend(series: Series, analyses: Sequence[AxisAnalysis],
                            windows: WindowMeans | None = None,
                            named: Sequence[Check] = (),
                            segments: TempSegments | None = None) -> list[Check]:
    """A rising term next to a steady temperature drift: K or R identified on an axis while the
    temperature changed one way through the record (by :data:`TREND_MIN_COUNTS` counts or more,
    |corr(T, t)| ≥ :data:`TREND_MIN_CORR`), on axes :func:`check_temperature` did not already
    name (``named``).

    A bias that follows the temperature is a rate ramp tempco·dT/dt. Over one steady ramp its
    rise at long τ is fitted about as well by N + K as by N + R (docs/methods.md, "Where each
    method breaks"), and no regression on the temperature can say which: the levels of a random
    walk regressed on a monotonic temperature give a "significant" slope (a spurious
    regression), and the first differences :func:`check_temperature` uses have too little power
    for a small tempco. So the term is named as possibly thermal, with the tempco that a
    regression of the segment means on the temperature would give it. ``segments`` as for
    :func:`check_temperature`.
    """
    w = windows or WindowMeans(series)
    ts = segments or temp_segments(series, w)
    if ts is None or ts.delta_c < TREND_MIN_COUNTS * ts.resolution_c or ts.temp_c.size < 3:
        return []
    corr = float(np.corrcoef(ts.t_s, ts.temp_c)[0, 1])
    if not abs(corr) >= TREND_MIN_CORR:
        return []
    done = {(c.sensor, c.axis) for c in named if c.check == "temperature"}
    sensor = _sensor_name(series)
    rate_c_per_s = float(np.polyfit(ts.t_s, ts.temp_c, 1)[0])
    out = []
    for k, a in enumerate(analyses):
        name = a.adev.name
        if a.fit is None or (sensor, name) in done:
            continue
        rising = [t for t in RISING_TERMS if t in a.fit.terms and a.fit.terms[t].identified]
        if not rising:
            continue
        tempco = float(np.polyfit(ts.temp_c, ts.means(w.means[k]), 1)[0])
        terms = " and ".join(rising)
        out.append(Check(
            "temperature_trend", sensor, name, ts.t_a, ts.t_b, ts.delta_c, "°C",
            TREND_MIN_COUNTS * ts.resolution_c,
            f"{_who(series, name)}: {terms} identified while the temperature ({ts.source}) "
            f"{'rose' if corr > 0 else 'fell'} steadily by {ts.delta_c:.3g} °C "
            f"({ts.lo_c:.3g}..{ts.hi_c:.3g} °C, r = {corr:.2f} with time): a bias following "
            f"the temperature ({_rate(tempco, series.unit)}/°C would do) is a rate ramp of "
            f"{_rate(abs(tempco * rate_c_per_s), series.unit)}/s, which one steady drift cannot "
            f"tell from a rate random walk; {terms} may be thermal: record at a stable "
            "temperature (after warm-up)"))
    return out


def check_saturation(series: Series) -> list[Check]:
    """Saturation: raw counts at either end of the chip's ``raw_bits`` range (recordings)."""
    s = series.sensor
    if s is None or not np.issubdtype(series.values.dtype, np.integer):
        return []
    lo, hi = -(1 << (s.raw_bits - 1)), (1 << (s.raw_bits - 1)) - 1
    v = series.values
    if v.size == 0:
        return []
    if v.flags.c_contiguous and int(v.min()) > lo and int(v.max()) < hi:
        return []  # (one pass over the whole table: the common case)
    out = []
    for k, name in enumerate(series.axes):
        x = series.axis(k)
        if int(x.min()) > lo and int(x.max()) < hi:
            continue
        at = np.flatnonzero((x <= lo) | (x >= hi))
        t0, t1 = _span(series, int(at[0]), int(at[-1]))
        full = _rate(hi * abs(float(series.scale[k])), series.unit)
        out.append(Check(
            "saturation", s.name, name, t0, t1, float(at.size), "samples", 0.0,
            f"{s.name} {name}: {at.size} samples at the end of the range (±{full}, raw "
            f"{lo}/{hi}) between {_fmt_s(t0)} and {_fmt_s(t1)}: the input exceeded the "
            "range; use a wider range or remove the motion"))
    return out


def check_stuck(series: Series, alpha: float = ALPHA) -> list[Check]:
    """Stuck axis: runs of identical samples longer than the axis' own repeat statistics
    explain (:func:`repeat_runs`)."""
    breaks = np.asarray(series.runs, dtype=np.int64)[1:, 0]
    zeros = zero_differences(series.values, breaks)
    out = []
    for k, name in enumerate(series.axes):
        starts, lengths, limit = _long_runs(zeros[k], series.n - 1 - breaks.size,
                                            alpha / len(series.axes))
        if starts.size == 0:
            continue
        j = int(np.argmax(lengths))
        t0, _ = _span(series, int(starts[0]), int(starts[0]))
        _, t1 = _span(series, int(starts[-1] + lengths[-1] - 1), int(starts[-1] + lengths[-1] - 1))
        tj = float(_times(series, starts[j:j + 1])[0])
        out.append(Check(
            "stuck_axis", _sensor_name(series), name, t0, t1, float(lengths[j]), "samples",
            float(limit),
            f"{_who(series, name)}: {starts.size} run(s) of identical samples, the longest "
            f"{lengths[j]} ({lengths[j] / series.rate_hz:.3g} s from {_fmt_s(tj)}; the noise "
            f"explains at most {limit - 1}): the output was stuck; check the chip and its "
            "wiring, and analyse without that stretch"))
    return out


def check_record_length(series: Series, analyses: Sequence[AxisAnalysis]) -> list[Check]:
    """Record too short for a term: the noise-term fit found a rising term (K, R) more than
    1σ from 0 but short of selection, and the record length at which a term of its best-fit
    size would be selected (:func:`imulog.noise.fit_noise`, ``Term.needed_s``).

    A *note* (``severity="note"``), not a warning: it says what the record cannot answer, the
    term is already "not identified" with its reason, and the numbers given are right. A 1σ
    hint fires on many clean short records, so as a warning it would fail ``--strict`` at
    random on runs that are as good as any other."""
    out = []
    for a in analyses:
        if a.fit is None:
            continue
        for name, term in a.fit.terms.items():
            need = term.needed_s
            if need is None:
                continue
            out.append(Check(
                "record_length", _sensor_name(series), a.adev.name, 0.0, series.record_s,
                series.record_s, "s", float(need),
                f"{_who(series, a.adev.name)}: the {_dur(series.record_s)} record is too short "
                f"to identify {name}: about {_dur(need)} would be needed (a term of its "
                "best-fit size would then pass the selection; from the EDF of a longer record); "
                f"record longer, or treat {name} as unknown", severity="note"))
    return out


def check_gaps(series: Series, analyses: Sequence[AxisAnalysis] = ()) -> list[Check]:
    """Gaps: samples missing from the record and what the gap policy did about them (for the
    gap-aware estimator, the share of ADEV terms it left out, from its term counts)."""
    if series.gaps == 0:
        return []
    name = _sensor_name(series)
    span = series.record_s
    t0 = t1 = None
    if series.policy != "longest" and series.seq_runs is not None and series.seq_first is not None:
        sr = series.seq_runs
        t0 = float(sr[0, 1] - series.seq_first) / series.rate_hz
        t1 = float(sr[-1, 0] - series.seq_first) / series.rate_hz
    where = "" if t0 is None else f", {_fmt_s(t0)}..{_fmt_s(t1)}"
    head = f"{_who(series)}: {series.gaps} gap(s)"
    if series.policy == "longest":
        excl = series.samples_recorded - series.n
        return [Check("gaps", name, None, None, None, float(excl), "samples", 0.0,
                      f"{head}: analysed the longest gap-free stretch only, {excl} of "
                      f"{series.samples_recorded} recorded samples left out; the gap-aware "
                      "default (--gaps aware) uses them all")]
    if series.policy == "interpolate":
        return [Check("gaps", name, None, t0, t1, float(series.filled), "samples", 0.0,
                      f"{head}{where}: {series.filled} samples made up by linear interpolation "
                      f"({100.0 * series.filled / max(series.n, 1):.2g} %), which biases short-τ"
                      " ADEV low by about that share; the gap-aware default does not")]
    miss = series.samples_missing
    lost = ""
    if analyses:
        ad = analyses[0].adev
        full = (series.n + miss + (1 if series.input_type == "rate" else 0)) - 2 * ad.m
        share = 1.0 - ad.n_terms / np.maximum(full, 1)
        lost = (f"; the gap-aware estimator left out the windows across a gap: "
                f"{100 * share[0]:.2g} % of the ADEV terms at τ = {ad.tau_s[0]:.3g} s, "
                f"{100 * share[-1]:.2g} % at τ = {ad.tau_s[-1]:.3g} s (their intervals are "
                "wider for it)")
    share = 100.0 * miss / max(span * series.rate_hz, 1.0)
    return [Check("gaps", name, None, t0, t1, float(miss), "samples", 0.0,
                  f"{head}{where}: {miss} samples missing ({share:.2g} % of the {_dur(span)} "
                  f"span){lost}; find what stalled the reader (imulog info lists the gaps)")]


def check_recording(series: Sequence[Series], analyses: Sequence[Sequence[AxisAnalysis]],
                    alpha: float = ALPHA, blocks: Sequence[BlockMeans | None] | None = None
                    ) -> list[Check]:
    """Every validity check on every analysed series, in the order of :data:`CHECKS` per
    series.

    Parameters
    ----------
    series : sequence of Series
        The analysed series (one per sensor, or one table).
    analyses : sequence of sequence of AxisAnalysis
        :func:`imulog.analysis.analyze`'s axes of each series, in the same order.
    alpha : float
        False-alarm probability of each statistical check per sensor.
    blocks : sequence of BlockMeans or None, optional
        The block means each series' analysis collected (``phase_hook``); made from the
        samples where missing.

    Returns
    -------
    list of Check
        The warnings; empty for a clean static record.
    """
    out: list[Check] = []
    given = list(blocks) if blocks is not None else [None] * len(series)
    for s, axes, bm in zip(series, analyses, given, strict=True):
        if s.input_type != "rate":
            out += check_record_length(s, axes)
            continue
        w = WindowMeans(s, bm)
        out += check_motion(s, alpha, w)
        ts = temp_segments(s, w)  # (None without a usable temperature: both checks skip)
        temp = check_temperature(s, alpha, w, ts) if ts is not None else []
        out += temp
        out += check_temperature_trend(s, axes, w, temp, ts) if ts is not None else []
        out += check_record_length(s, axes)
        out += check_saturation(s)
        out += check_stuck(s, alpha)
        out += check_bias_step(s, alpha, w)
        out += check_gaps(s, axes)
    return out
