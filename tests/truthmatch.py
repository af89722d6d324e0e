"""Match a recording against the simulator's truth file (docs/simulator.md "Truth file").

``imusim --truth PATH`` writes what the simulated chips really did: per chip the true instant of
every sample produced (``PATH.<chip>.instants``, all activation runs in order) and the runs'
bounds. This module puts a recording next to it, per sensor:

- **Matching.** A SAMPLE's ``seq`` counts the samples the chip produced since acquisition start,
  so within a stretch of consecutive sequence numbers (a *segment*: no GAP inside it) the true
  sample index is ``seq + offset`` with one offset per segment. The offset is found robustly: a
  starting guess from the instant just before the segment's median timestamp, then the offset
  within ``± search`` of it that minimises the median of ``|t_mono_ns − t_true|`` over the whole
  segment. Samples are never matched one by one to the nearest instant; a sample the daemon lost
  without accounting for it shifts the rest of its segment by one period and shows up as a
  *mismatch* (an error more than ¾ of a nominal period from the segment's median error). Indices are global over the chip's runs
  (the instants file concatenates them), so a chip reset between two segments needs nothing
  special.
- **Accounting.** ``produced`` is what the chip produced during acquisition: from the daemon's
  START event (or the true instant of the first recorded sample if that is earlier: the daemon
  primes each chip just before START, and a sample produced in between is its ``seq`` 0) to the
  true instant of the last recorded sample (or the end of a GAP written after it). The identity
  ``recorded + Σ gap counts == produced`` is checked overall and per *hole* (the sequence numbers
  between two consecutive recorded samples, plus the leading and trailing ones): exactly where
  every GAP in the hole is an exact chip count, within a stated tolerance where one is an
  estimate (format 1.1 GAP flag ESTIMATED; a 1.0 file cannot say, so all its gaps count as
  estimates).
- **Timestamp error** ``t_mono_ns − t_true`` per sample, with mean, RMS, 99.9th percentile of
  ``|error|``, maximum (µs) and the fraction beyond the writer's bound (format 1.1 descriptor
  ``ts_error_bound_ns`` when the reader exposes it, else a value the caller gives).

All arrays are numpy, all times int64 ns unless a name says otherwise.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

__all__ = [
    "GAP_ESTIMATED",
    "ChipTruth",
    "ErrorStats",
    "Gaps",
    "SensorMatch",
    "estimate_tolerance",
    "load_truth",
    "match_recording",
    "match_sensor",
]

#: GAP ``flags`` bit 0 (format 1.1): the count is an estimate from elapsed time.
GAP_ESTIMATED = 0x0001
#: Relative error allowed on an estimated gap count: the chip's oscillator error against the
#: nominal ODR the daemon divides by (percent-level, docs/imulogd.md "Flags and loss").
ODR_TOLERANCE = 0.01
#: A sample whose error is this many nominal periods from its segment's median error is
#: mismatched: one lost or repeated without being accounted shifts the rest of its segment by a
#: whole period, while correct errors spread over at most about half a period (timer mode: the
#: poll period, half a sample period, plus the transfer).
MISMATCH_PERIODS = 0.75
#: Segments up to this many samples get their medians from one sort of all of them together.
_SHORT_SEGMENT = 256
#: Offsets tried on each side of a segment's starting guess.
SEARCH = 3
#: GAP reasons by code (format.md §3.2, 1.1 adds 7).
GAP_REASON_NAMES = {1: "OVERWRITE", 2: "READ_ERROR", 3: "FIFO_OVERFLOW", 4: "CHIP_RESET",
                    5: "WRITER_BACKLOG", 6: "HOST_STALL", 7: "UNPLUG"}
_EVENT_START = 1


@dataclass(frozen=True)
class ChipTruth:
    """What one simulated chip produced (from the truth file).

    Attributes
    ----------
    instants_ns : ndarray of int64, shape (n,)
        True instant of every sample produced, all runs in order, simulator clock ns.
    run_first : ndarray of int64, shape (runs,)
        Index in ``instants_ns`` of each run's first sample.
    run_t_valid_ns, run_t_end_ns : ndarray of int64, shape (runs,)
        Start of valid data and end of each run, ns.
    """

    instants_ns: np.ndarray
    run_first: np.ndarray
    run_t_valid_ns: np.ndarray
    run_t_end_ns: np.ndarray


@dataclass(frozen=True)
class Gaps:
    """One sensor's GAP records as columns.

    Attributes
    ----------
    seq_first : ndarray of int64
        First lost sequence number of each gap.
    count : ndarray of int64
        Samples lost.
    reason : ndarray of int64
        GAP reason code.
    estimated : ndarray of bool
        The count is an estimate (not an exact chip count).
    t_end_ns : ndarray of int64
        First observation after the gap, ns.
    """

    seq_first: np.ndarray
    count: np.ndarray
    reason: np.ndarray
    estimated: np.ndarray
    t_end_ns: np.ndarray

    @classmethod
    def empty(cls) -> Gaps:
        """No gaps."""
        z = np.empty(0, np.int64)
        return cls(z, z, z, np.empty(0, bool), z)

    @classmethod
    def from_records(cls, g: np.ndarray, all_estimated: bool) -> Gaps:
        """From GAP records (a structured array of the reader's GAP dtype).

        Parameters
        ----------
        g : ndarray
            GAP records; the 1.1 ``flags`` field is used if present (in 1.0 it is ``reserved``).
        all_estimated : bool
            Treat every count as an estimate (a 1.0 file, which has no ESTIMATED flag).
        """
        names = g.dtype.names or ()
        flags = g["flags"] if "flags" in names else np.zeros(len(g), np.uint16)
        est = np.ones(len(g), bool) if all_estimated else (flags & GAP_ESTIMATED) != 0
        return cls(g["seq_first"].astype(np.int64), g["count"].astype(np.int64),
                   g["reason"].astype(np.int64), est, g["t_end_ns"].astype(np.int64))


@dataclass(frozen=True)
class ErrorStats:
    """Timestamp error ``t_mono_ns − t_true`` of the matched samples.

    Attributes
    ----------
    n : int
        Samples matched.
    mean_us, rms_us : float
        Mean and root-mean-square error, µs (NaN without samples).
    p999_abs_us, max_abs_us : float
        99.9th percentile and maximum of ``|error|``, µs.
    bound_us : float
        The bound the fraction below is taken against, µs.
    frac_beyond_bound : float
        Fraction of samples with ``|error| > bound``.
    """

    n: int
    mean_us: float
    rms_us: float
    p999_abs_us: float
    max_abs_us: float
    bound_us: float
    frac_beyond_bound: float


@dataclass(frozen=True)
class SensorMatch:
    """A recorded sensor next to its chip's truth.

    Attributes
    ----------
    name : str
        ``gyro`` or ``accel``.
    odr_hz : float
        Nominal ODR of the recording, Hz.
    produced : int
        Samples the chip produced during acquisition (see the module docstring).
    recorded : int
        SAMPLE records.
    lost : int
        Σ GAP counts.
    lost_by_reason : dict of str to int
        Σ GAP counts per reason name.
    lost_estimated : int
        Σ counts of the gaps that are estimates.
    identity_diff : int
        ``recorded + lost − produced``.
    tolerance : int
        Allowed ``|identity_diff|``: the sum of the holes' tolerances (0 if all gaps are exact).
    holes_ok : bool
        Every hole's gap sum equals the truth's missing samples within its tolerance.
    seq_identity_diff : int
        ``recorded + lost − (last accounted seq + 1)``: the file's own identity (format.md §3.1).
    hole_seq_after : ndarray of int64
        Per hole, the seq of the recorded sample before it (−1: leading hole).
    hole_gap_count, hole_true_missing, hole_tolerance : ndarray of int64
        Per hole: Σ GAP counts in it, samples the chip really produced in it, tolerance.
    true_index : ndarray of int64
        Per recorded sample, its index in the chip's instants (−1: outside them).
    err_ns : ndarray of int64
        Per recorded sample, ``t_mono_ns − t_true`` (0 where ``true_index`` is −1).
    mismatched : int
        Samples whose error differs from their segment's median error by more than
        :data:`MISMATCH_PERIODS` nominal periods, or that fall outside the instants (a sample lost or repeated without
        being accounted for shifts the rest of its segment by one period).
    duplicates : int
        Recorded samples matched to a true sample already matched.
    segments : int
        Stretches of consecutive sequence numbers matched separately.
    stats : ErrorStats
        Timestamp error statistics.
    """

    name: str
    odr_hz: float
    produced: int
    recorded: int
    lost: int
    lost_by_reason: dict[str, int]
    lost_estimated: int
    identity_diff: int
    tolerance: int
    holes_ok: bool
    seq_identity_diff: int
    hole_seq_after: np.ndarray
    hole_gap_count: np.ndarray
    hole_true_missing: np.ndarray
    hole_tolerance: np.ndarray
    true_index: np.ndarray
    err_ns: np.ndarray
    mismatched: int
    duplicates: int
    segments: int
    stats: ErrorStats

    @property
    def identity_exact(self) -> bool:
        """``recorded + lost == produced`` exactly."""
        return self.identity_diff == 0

    @property
    def identity_ok(self) -> bool:
        """The identity holds within the tolerance, hole by hole and overall."""
        return self.holes_ok and abs(self.identity_diff) <= self.tolerance

    def describe(self) -> str:
        """One line for assertion messages."""
        s = self.stats
        return (f"{self.name}: produced {self.produced}, recorded {self.recorded}, lost "
                f"{self.lost} {self.lost_by_reason} (estimated {self.lost_estimated}), diff "
                f"{self.identity_diff} (tolerance {self.tolerance}, holes ok {self.holes_ok}), "
                f"seq diff {self.seq_identity_diff}, mismatched {self.mismatched}, duplicates "
                f"{self.duplicates}, segments {self.segments}; error mean {s.mean_us:.1f} µs, "
                f"rms {s.rms_us:.1f} µs, p99.9 {s.p999_abs_us:.1f} µs, max {s.max_abs_us:.1f} µs,"
                f" beyond {s.bound_us:.1f} µs: {s.frac_beyond_bound:.2%}")


def estimate_tolerance(count: np.ndarray, odr_hz: float, bound_ns: float,
                       odr_tolerance: float = ODR_TOLERANCE) -> np.ndarray:
    """Allowed error of estimated gap counts, samples.

    A count estimated as elapsed time × nominal ODR is off by the chip's oscillator error
    (``odr_tolerance`` of the count), by the timestamp error of both ends of the interval
    (``2 · bound_ns · odr_hz`` samples) and by rounding (1).

    Parameters
    ----------
    count : ndarray of int
        Estimated counts, samples.
    odr_hz : float
        Nominal ODR, Hz.
    bound_ns : float
        Timestamp error bound, ns.
    odr_tolerance : float
        Relative oscillator error allowed.

    Returns
    -------
    ndarray of int64
        Tolerance per count, samples.
    """
    c = np.asarray(count, dtype=np.float64)
    return (1 + np.ceil(c * odr_tolerance + 2.0 * bound_ns * 1e-9 * odr_hz)).astype(np.int64)


def _error_stats(err_ns: np.ndarray, bound_ns: float) -> ErrorStats:
    """Statistics of the timestamp errors (ns in, µs out)."""
    if err_ns.size == 0:
        nan = float("nan")
        return ErrorStats(0, nan, nan, nan, nan, bound_ns / 1e3, nan)
    e = err_ns.astype(np.float64)
    a = np.abs(e)
    return ErrorStats(
        n=int(e.size),
        mean_us=float(e.mean()) / 1e3,
        rms_us=float(np.sqrt(np.mean(e * e))) / 1e3,
        p999_abs_us=float(np.quantile(a, 0.999)) / 1e3,
        max_abs_us=float(a.max()) / 1e3,
        bound_us=bound_ns / 1e3,
        frac_beyond_bound=float(np.count_nonzero(a > bound_ns)) / e.size,
    )


def _segment_median(v: np.ndarray, seg_of: np.ndarray, starts: np.ndarray,
                    stops: np.ndarray) -> np.ndarray:
    """Median of ``v`` over each segment (``seg_of``: segment number per element, ascending).

    Long segments one by one (a selection, linear time); the short ones, however many, in one
    sort of their elements by (segment, value).
    """
    out = np.empty(starts.size)
    size = stops - starts
    long = np.flatnonzero(size > _SHORT_SEGMENT)
    for k in long.tolist():
        out[k] = np.median(v[starts[k]:stops[k]])
    short = np.flatnonzero(size <= _SHORT_SEGMENT)
    if short.size:
        sel = size[seg_of] <= _SHORT_SEGMENT
        sv = v[sel][np.lexsort((v[sel], seg_of[sel]))]
        first = np.concatenate(([0], np.cumsum(size[short])[:-1]))
        out[short] = 0.5 * (sv[first + (size[short] - 1) // 2] + sv[first + size[short] // 2])
    return out


def _segment_offsets(seq: np.ndarray, t_ns: np.ndarray, instants: np.ndarray, starts: np.ndarray,
                     search: int) -> np.ndarray:
    """Per segment the offset ``true index − seq`` minimising the median ``|t − t_true|``.

    The samples are in sequence order; ``starts`` are the segment starts (first is 0).
    """
    n_inst = instants.size
    stops = np.append(starts[1:], seq.size)
    mid = (starts + stops - 1) // 2
    # starting guess: the last instant at or before the segment's median sample time
    guess = np.searchsorted(instants, t_ns[mid], side="right") - 1 - seq[mid]
    cand = guess[:, None] + np.arange(-search, search + 1)[None, :]  # (segments, 2·search + 1)
    seg_of = np.repeat(np.arange(starts.size), stops - starts)
    cost = np.full((starts.size, cand.shape[1]), np.inf)
    for j in range(cand.shape[1]):
        idx = seq + cand[seg_of, j]
        ok = (idx >= 0) & (idx < n_inst)
        a = np.abs(t_ns - instants[np.clip(idx, 0, max(n_inst - 1, 0))]).astype(np.float64)
        a[~ok] = np.inf
        cost[:, j] = _segment_median(a, seg_of, starts, stops)
    return cand[np.arange(starts.size), np.argmin(cost, axis=1)]


def match_sensor(name: str, seq: np.ndarray, t_ns: np.ndarray, gaps: Gaps, truth: ChipTruth, *,
                 odr_hz: float, t_start_ns: int, bound_ns: float, search: int = SEARCH,
                 odr_tolerance: float = ODR_TOLERANCE) -> SensorMatch:
    """Match one sensor's samples and gaps to its chip's true instants.

    Parameters
    ----------
    name : str
        Sensor name, for messages.
    seq : ndarray of int
        Unwrapped sequence numbers of the SAMPLE records, file order.
    t_ns : ndarray of int
        Their ``t_mono_ns``, ns.
    gaps : Gaps
        The sensor's GAP records.
    truth : ChipTruth
        The chip's truth.
    odr_hz : float
        Nominal ODR, Hz.
    t_start_ns : int
        The daemon's START event time, ns.
    bound_ns : float
        Timestamp error bound, ns.
    search : int
        Offsets tried on each side of a segment's starting guess.
    odr_tolerance : float
        Relative oscillator error allowed in estimated gap counts.

    Returns
    -------
    SensorMatch
    """
    seq = np.asarray(seq, np.int64)
    t_ns = np.asarray(t_ns, np.int64)
    inst = np.asarray(truth.instants_ns, np.int64)
    order = np.argsort(seq, kind="stable")
    s, t = seq[order], t_ns[order]
    n = s.size
    shift_ns = MISMATCH_PERIODS * 1e9 / odr_hz
    tol_of = partial(estimate_tolerance, odr_hz=odr_hz, bound_ns=bound_ns,
                     odr_tolerance=odr_tolerance)

    g_order = np.argsort(gaps.seq_first, kind="stable")
    g_seq, g_cnt = gaps.seq_first[g_order], gaps.count[g_order]
    g_est, g_end = gaps.estimated[g_order], gaps.t_end_ns[g_order]
    lost = int(g_cnt.sum())
    by_reason: dict[str, int] = {}
    for code in np.unique(gaps.reason).tolist():
        label = GAP_REASON_NAMES.get(int(code), f"reason{int(code)}")
        by_reason[label] = int(gaps.count[gaps.reason == code].sum())
    last_seq = max(int(s[-1]) if n else -1, int((g_seq + g_cnt - 1).max()) if g_seq.size else -1)

    if n == 0:
        # nothing recorded: the chip's production from START to the last gap's end
        t_hi = int(g_end.max()) if g_end.size else t_start_ns - 1
        produced = int(np.searchsorted(inst, t_hi, "right") - np.searchsorted(inst, t_start_ns))
        produced = max(produced, 0)
        tol = int(tol_of(g_cnt[g_est]).sum())
        diff = lost - produced
        empty = np.empty(0, np.int64)
        return SensorMatch(name, odr_hz, produced, 0, lost, by_reason, int(g_cnt[g_est].sum()),
                           diff, tol, abs(diff) <= tol, lost - (last_seq + 1),
                           np.array([-1]), np.array([lost]), np.array([produced]),
                           np.array([tol]), empty, empty, 0, 0, 0, _error_stats(empty, bound_ns))

    starts = np.flatnonzero(np.diff(s, prepend=s[0] - 2) != 1)
    off = _segment_offsets(s, t, inst, starts, search)
    idx = s + np.repeat(off, np.diff(np.append(starts, n)))
    inside = (idx >= 0) & (idx < inst.size)
    err = np.where(inside, t - inst[np.clip(idx, 0, max(inst.size - 1, 0))], 0)
    # a sample lost or repeated without accounting shifts the rest of its segment by a period
    stops = np.append(starts[1:], n)
    seg_of = np.repeat(np.arange(starts.size), stops - starts)
    med = _segment_median(np.where(inside, err, 0).astype(np.float64), seg_of, starts, stops)
    mism = int(np.count_nonzero(~inside | (np.abs(err - med[seg_of]) > shift_ns)))
    si = np.sort(idx)
    dups = int(np.count_nonzero(si[1:] == si[:-1]))

    # Holes: the leading one, one per seq jump between consecutive samples, the trailing one.
    jump = np.flatnonzero(np.diff(s) > 1)
    after = np.concatenate(([-1], s[jump], [s[-1]]))          # seq before the hole
    before = np.concatenate(([s[0]], s[jump + 1], [last_seq + 1]))  # seq after the hole
    # Σ GAP counts whose first seq lies in (after, before)
    cum = np.concatenate(([0], np.cumsum(g_cnt)))
    cum_est = np.concatenate(([0], np.cumsum(np.where(g_est, tol_of(g_cnt), 0))))
    lo_g = np.searchsorted(g_seq, after, "right")
    hi_g = np.searchsorted(g_seq, before, "left")
    hole_gaps = cum[hi_g] - cum[lo_g]
    hole_tol = cum_est[hi_g] - cum_est[lo_g]
    # truth: the samples produced in each hole
    i_first, i_last = int(idx[0]), int(idx[-1])
    t_first = int(inst[i_first]) if inside[0] else int(t[0])
    t_last = int(inst[i_last]) if inside[-1] else int(t[-1])
    lead = int(max(np.searchsorted(inst, t_first, "left") - np.searchsorted(inst, t_start_ns),
                   0))
    trailing_gaps = g_seq > s[-1]
    t_tail = int(g_end[trailing_gaps].max()) if trailing_gaps.any() else t_last
    tail = int(max(np.searchsorted(inst, t_tail, "right") - np.searchsorted(inst, t_last,
                                                                            "right"), 0))
    middle = idx[jump + 1] - idx[jump] - 1
    true_missing = np.concatenate(([lead], middle, [tail])).astype(np.int64)
    holes_ok = bool(np.all(np.abs(hole_gaps - true_missing) <= hole_tol))
    produced = lead + (i_last - i_first + 1) + tail
    diff = n + lost - produced
    est_lost = int(g_cnt[g_est].sum())

    # errors back in file order
    inv = np.empty(n, np.int64)
    inv[order] = np.arange(n)
    err_file, idx_file, inside_file = err[inv], idx[inv], inside[inv]
    return SensorMatch(
        name=name, odr_hz=odr_hz, produced=produced, recorded=n, lost=lost,
        lost_by_reason=by_reason, lost_estimated=est_lost, identity_diff=diff,
        tolerance=int(hole_tol.sum()), holes_ok=holes_ok, seq_identity_diff=n + lost - (last_seq
                                                                                        + 1),
        hole_seq_after=after.astype(np.int64), hole_gap_count=hole_gaps.astype(np.int64),
        hole_true_missing=true_missing, hole_tolerance=hole_tol.astype(np.int64),
        true_index=np.where(inside_file, idx_file, -1), err_ns=err_file.astype(np.int64),
        mismatched=mism, duplicates=dups, segments=int(starts.size),
        stats=_error_stats(err[inside], bound_ns),
    )


def load_truth(path: str | os.PathLike[str]) -> dict[str, ChipTruth]:
    """The chips of a truth file (``imusim --truth PATH``) that ran, by name (gyro, accel).

    Raises
    ------
    ValueError
        Not a truth file, or an instants file that does not match its runs.
    """
    p = Path(path)
    doc = json.loads(p.read_text())
    if doc.get("format") != "imusim-truth":
        raise ValueError(f"{p}: not an imusim truth file (format {doc.get('format')!r})")
    out: dict[str, ChipTruth] = {}
    for name, chip in doc.get("chips", {}).items():
        if not chip.get("instants_file"):
            continue
        inst = np.load(p.parent / chip["instants_file"])
        runs = chip["runs"]
        if inst.shape != (int(chip["samples"]),):
            raise ValueError(f"{p}: {name}: {inst.shape[0]} instants, truth says "
                             f"{chip['samples']}")
        out[name] = ChipTruth(
            instants_ns=inst.astype(np.int64, copy=False),
            run_first=np.array([r["first_sample"] for r in runs], np.int64),
            run_t_valid_ns=np.array([r["t_valid_ns"] for r in runs], np.int64),
            run_t_end_ns=np.array([r["t_end_ns"] for r in runs], np.int64),
        )
    return out


def match_recording(recording: str | os.PathLike[str], truth: str | os.PathLike[str], *,
                    bound_ns: float | None = None, search: int = SEARCH,
                    odr_tolerance: float = ODR_TOLERANCE) -> dict[str, SensorMatch]:
    """Match every sensor of a recording against the truth file of the same run.

    Parameters
    ----------
    recording : path
        The ``.imlog`` file.
    truth : path
        Its truth JSON (``imusim --truth PATH``); the instants files beside it.
    bound_ns : float, optional
        Timestamp error bound, ns, used where the sensor descriptor states none (format 1.0, or
        a reader without ``ts_error_bound_ns``). Required then.
    search, odr_tolerance
        As for :func:`match_sensor`.

    Returns
    -------
    dict of str to SensorMatch
        By sensor name (``gyro``, ``accel``), in the recording's order.

    Raises
    ------
    ValueError
        No START event, a sensor whose chip has no truth, or no bound for a sensor.
    """
    from imulog.reader import Recording

    chips = load_truth(truth)
    with Recording(recording) as rec:
        starts = [e.t_mono_ns for e in rec.events() if e.code == _EVENT_START]
        if not starts:
            raise ValueError(f"{recording}: no START event")
        all_est = rec.header.version_minor == 0
        out: dict[str, SensorMatch] = {}
        for info in rec.sensors:
            bound = float(getattr(info, "ts_error_bound_ns", 0) or 0) or bound_ns
            if bound is None or not math.isfinite(bound) or bound <= 0:
                raise ValueError(f"{recording}: {info.name}: the descriptor states no timestamp "
                                 "error bound and none was given")
            c = rec.columns(info, ("seq", "t_ns"))
            if info.name not in chips:
                if c["seq"].size == 0:
                    continue
                raise ValueError(f"{truth}: no truth for the recorded chip {info.name}")
            out[info.name] = match_sensor(
                info.name, c["seq"], c["t_ns"], Gaps.from_records(rec.gaps(info), all_est),
                chips[info.name], odr_hz=info.odr_hz, t_start_ns=starts[0], bound_ns=bound,
                search=search, odr_tolerance=odr_tolerance)
    return out
