"""One sensor's samples as an evenly spaced series: values, rate, gaps and what was done to them.

This is the analysis layer's input. A :class:`Series` holds the samples of one sensor (or of
the columns of a table) **without converting them**: a recording's raw int16 counts stay int16
and a memory-mapped ``.npy`` stays memory-mapped; ``scale`` turns them into the series' unit
(``values · scale``, per axis). Estimators that are linear in the data (ADEV, means) run on the
stored values and multiply by ``|scale|``, so no float64 copy of a whole sensor is ever made.

Gap policies (a recording whose ``seq`` is not contiguous):

``"aware"`` (default)
    Every recorded sample, in seq order; ``runs`` lists the stretches of consecutive seq. The
    gap-aware estimators use every term whose window lies wholly inside one run: no
    interpolation, no bias.
``"longest"``
    Only the longest run of consecutive seq (the first on a tie).
``"interpolate"``
    Missing seqs filled by linear interpolation per axis (biases short-τ ADEV low by about the
    filled fraction); refused when more samples would be made up than were recorded.

τ0 of a recording is 1 / the measured rate when the timestamps resolve the chip's clock error
(:func:`imulog.jitter.fit_rate` over the first ``RATE_FIT_SAMPLES``), else 1 / the nominal ODR,
and ``rate_source`` says which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from . import format as F
from ._arrays import sorted_unique
from .jitter import RateFit, fit_rate, fit_rate_brackets, restart_seqs
from .reader import Recording, SensorInfo, seq_first_unwrapped

__all__ = [
    "SERIES_COLUMNS",
    "GapPolicy",
    "Series",
    "SeriesError",
    "Temperature",
    "from_array",
    "from_recording",
    "runs_from_seq",
    "timestamp_error_ns",
    "unit_factor",
]

GapPolicy = Literal["aware", "longest", "interpolate"]

#: The rate that sets τ0 is fitted to at most this many samples from the start (≈ 22 min at
#: 800 Hz). Its bound there is about 1 ppm or better, and a τ0 off by 1 ppm moves every τ by 1e-6
#: relative — far below any ADEV interval — while the fit over a 3 h record would cost seconds and
#: hundreds of MB. ``imulog jitter`` fits the whole record.
RATE_FIT_SAMPLES = 1 << 20
GAP_POLICIES: tuple[str, ...] = ("aware", "longest", "interpolate")
#: The sample columns :func:`from_recording` reads (its ``columns`` argument), as fields of
#: :meth:`imulog.reader.Recording.sensor_columns`: seq and raw whole, the stamps and flags only
#: as far as the rate fit reads them.
SERIES_COLUMNS: dict[str, int | None] = {"seq": None, "raw": None, "t_ns": RATE_FIT_SAMPLES,
                                         "flags": RATE_FIT_SAMPLES}

#: Units a sensor's series can be given in, per descriptor SI unit: name → factor from SI.
UNITS: dict[str, dict[str, float]] = {
    "rad/s": {"rad/s": 1.0, "deg/s": 180.0 / math.pi},
    "m/s^2": {"m/s^2": 1.0, "g": 1.0 / 9.80665},
}


class SeriesError(ValueError):
    """The samples cannot make the requested series; the message is one line."""


@dataclass(frozen=True)
class Temperature:
    """The board temperature a recording carries (TEMP records of a sensor with ``has_temp``).

    Attributes
    ----------
    t_s : ndarray of float64 (n,)
        Record times, s from the series' first analysed sample (the same CLOCK_MONOTONIC as the
        samples' stamps).
    temp_c : ndarray of float64 (n,)
        Temperature, °C (``raw · temp_scale``).
    source : str
        Which register: ``"FXAS21002C (gyro) TEMP"``.
    resolution_c : float
        One count, °C.
    """

    t_s: np.ndarray
    temp_c: np.ndarray
    source: str
    resolution_c: float


@dataclass(frozen=True)
class Series:
    """Samples of one sensor (or table) as an evenly spaced series.

    Attributes
    ----------
    label : str
        What the series is, for messages: ``"FILE: sensor 0 (FXAS21002C)"`` or the file name.
    values : ndarray, shape (L, k)
        Samples in time order (seq order for recordings), any real dtype, possibly a strided or
        memory-mapped view. Missing samples are absent (policy ``"aware"``): see ``runs``.
    scale : ndarray of float64, shape (k,)
        Multiplier from ``values`` to ``unit`` per axis (count → unit for recordings, with the
        axis sign and the unit conversion folded in).
    unit : str
        Unit U of ``values · scale`` (e.g. ``rad/s``, ``deg/s``, ``m/s^2``, ``g``, or a label).
    axes : tuple of str
        Axis names (``x``, ``y``, ``z`` or table column names).
    rate_hz : float
        Sample rate 1/τ0 used, Hz.
    rate_source : str
        ``"measured"``, ``"nominal"`` or ``"option"``.
    runs : ndarray of int64, shape (R, 2)
        [start, stop) index ranges of ``values`` with no missing sample inside, in order.
    policy : str
        ``"whole"`` (no gaps), ``"aware"``, ``"longest"`` or ``"interpolate"``.
    samples_recorded : int
        Distinct samples the sensor recorded (before a ``"longest"`` selection).
    samples_missing : int
        Samples missing inside the analysed seq span (0 without gaps).
    gaps : int
        Gaps (places where seq jumps) inside the recorded span.
    filled : int
        Samples made up by interpolation (``"interpolate"`` only).
    seq_first, seq_last : int or None
        Analysed seq range (recordings).
    sensor : SensorInfo or None
        The descriptor (recordings).
    notes : list of str
        What was done to the data, one sentence each.
    input_type : str
        ``"rate"`` (samples of a rate, the default) or ``"phase"`` (integrated samples, e.g. angle
        in U·s; tables only).
    seq_runs : ndarray of int64, shape (G, 2), or None
        Recordings: [first, last + 1) seq of every run of consecutive seq recorded (before a
        ``"longest"`` selection or an interpolation); with policy ``"aware"`` row r is ``runs[r]``.
    temperature : Temperature or None
        Recordings with TEMP records: the board temperature over the record.
    """

    label: str
    values: np.ndarray
    scale: np.ndarray
    unit: str
    axes: tuple[str, ...]
    rate_hz: float
    rate_source: str
    runs: np.ndarray
    policy: str
    samples_recorded: int
    samples_missing: int = 0
    gaps: int = 0
    filled: int = 0
    seq_first: int | None = None
    seq_last: int | None = None
    sensor: SensorInfo | None = None
    notes: list[str] = field(default_factory=list)
    input_type: str = "rate"
    seq_runs: np.ndarray | None = None
    temperature: Temperature | None = None

    @property
    def n(self) -> int:
        """Samples in ``values``."""
        return int(self.values.shape[0])

    @property
    def tau0_s(self) -> float:
        """Sample period, s."""
        return 1.0 / self.rate_hz

    @property
    def record_s(self) -> float:
        """Analysed span, s: (last − first analysed seq + 1) · τ0, gaps included."""
        span = self.n + self.samples_missing
        return span / self.rate_hz

    def axis(self, k: int) -> np.ndarray:
        """Column ``k`` of ``values`` (a view, not scaled)."""
        return self.values[:, k]


def unit_factor(si_unit: str, unit: str | None) -> tuple[str, float]:
    """The unit to use for a sensor whose SI unit is ``si_unit``, and the factor from SI.

    ``unit`` None keeps the SI unit. Raises SeriesError for a unit that does not fit the sensor.
    """
    table = UNITS.get(si_unit)
    if unit is None or unit == si_unit:
        return si_unit, 1.0
    if table is None or unit not in table:
        allowed = ", ".join(table) if table else si_unit
        raise SeriesError(f"unit {unit!r} does not fit a sensor in {si_unit} (use {allowed})")
    return unit, table[unit]


def timestamp_error_ns(sensor: SensorInfo, flags: np.ndarray) -> float:
    """Half the poll period of a recording's timer-polling timestamps, ns (0: reconstructed).

    A 1.1 descriptor states the acquisition mode and the poll period (format.md §1.1): in timer
    mode the value is half the stated ``poll_period_ns``; in an event-driven mode (drdy, fifo)
    it is 0. A 1.0 file states neither: timestamps measured at the read (no sample has
    TS_RECONSTRUCTED) are taken as timer polls at 2 × ODR, so half a poll period is a quarter of
    the sample period. :func:`imulog.jitter.fit_rate` uses the structure this implies (a stamp
    is at most a poll period after its sample when read on time); reconstructed timestamps
    have no such structure.
    """
    if sensor.acq_mode == F.ACQ_TIMER and sensor.poll_period_ns > 0:
        return 0.5 * float(sensor.poll_period_ns)
    if sensor.acq_mode in (F.ACQ_DRDY, F.ACQ_FIFO):
        return 0.0
    measured = not np.any(flags & F.FLAG_TS_RECONSTRUCTED)
    return 1e9 / (4.0 * sensor.odr_hz) if measured and sensor.odr_hz > 0 else 0.0


#: Depth of both chips' FIFOs, samples: a drain that found it full (stop mode) does not show the
#: newest sample produced.
FIFO_DEPTH = 32


def drain_brackets(drains: np.ndarray, gaps: np.ndarray | None = None,
                   max_seq: int | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The one-period brackets that a FIFO recording's DRAIN records measure (format.md §3.6).

    Returns ``(read_ns, latest, cut, excess_ns, kept)`` for :func:`imulog.jitter.fit_rate_brackets`:
    each kept drain's ``t_read_start_ns`` (int64, ns); the unwrapped seq of the newest sample
    then in the FIFO (``seq_first + fifo_count − 1``, plus the counts of GAPs inside that span:
    samples lost while the FIFO was full are numbered after the ones it held); True between two
    drains whose sample count apart is an estimate (an ``ESTIMATED`` GAP between them); how
    much longer than the median read of as many samples each read took (float64, ns, ≥ 0); the
    kept drains' indices in ``drains``.
    Left out: drains that overflowed or found the FIFO full (the newest sample produced was not
    in it), empty ones, and with ``max_seq`` those whose newest sample lies past it.
    """
    seq_first = seq_first_unwrapped(drains)
    count = drains["fifo_count"].astype(np.int64)
    latest = _with_gaps(seq_first + count - 1, seq_first, gaps)
    keep = ((drains["flags"] & 1) == 0) & (count >= 1) & (count < FIFO_DEPTH)
    if max_seq is not None:
        keep &= latest <= max_seq
    read_ns = drains["t_read_start_ns"].astype(np.int64)[keep]
    dur = (drains["t_read_end_ns"].astype(np.int64)[keep] - read_ns).astype(np.float64)
    n = drains["n_samples"].astype(np.int64)[keep]
    typical = np.zeros(int(n.max()) + 1 if n.size else 1)
    for m in sorted_unique(n):  # (one median per read length: at most the FIFO depth)
        typical[m] = np.median(dur[n == m])
    excess = np.maximum(dur - typical[n], 0.0)
    latest = latest[keep]
    cut = np.zeros(max(int(latest.size) - 1, 0), dtype=bool)
    if gaps is not None and len(gaps) and latest.size >= 2:
        est = seq_first_unwrapped(gaps)[(gaps["flags"] & F.GAP_FLAG_ESTIMATED) != 0]
        i = np.searchsorted(latest, est, side="left") - 1  # latest[i] < gap <= latest[i + 1]
        i = i[(i >= 0) & (i < cut.size)]
        cut[i] = True
    return read_ns, latest, cut, excess, np.flatnonzero(keep)


def drain_edges(drains: np.ndarray, watermark: int, gaps: np.ndarray | None,
                cut: np.ndarray, kept: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The watermark edges of a FIFO recording (for :func:`imulog.jitter.fit_rate_brackets`):
    ``(t_edge_ns, seq, segment)`` of each kept drain with the ``EDGE`` flag whose FIFO held at
    least the watermark and whose edge came after the previous drain's read ended (so the edge
    was raised by sample ``seq_first + watermark − 1``, counting GAPs inside that span);
    segments as ``cut`` separates the kept drains (``kept``: their indices in ``drains``).
    None when there are fewer than four."""
    if watermark < 1 or kept.size < 2:
        return None
    def at(name: str, idx: np.ndarray) -> np.ndarray:  # one field of some drains, int64
        return drains[name][idx].astype(np.int64)

    t_edge = at("t_edge_ns", kept)
    prev_end = np.concatenate(([np.iinfo(np.int64).min], at("t_read_end_ns", kept[1:] - 1)))
    ok = (((at("flags", kept) & 2) != 0) & (at("fifo_count", kept) >= watermark)
          & (t_edge > prev_end) & (t_edge <= at("t_read_start_ns", kept)))
    if int(ok.sum()) < 4:
        return None
    seq_first = seq_first_unwrapped(drains)[kept]
    seq = _with_gaps(seq_first + watermark - 1, seq_first, gaps)
    seg = np.concatenate(([0], np.cumsum(cut)))
    return t_edge[ok], seq[ok], seg[ok]


def _with_gaps(pos: np.ndarray, seq_first: np.ndarray, gaps: np.ndarray | None) -> np.ndarray:
    """pos (``seq_first + i``) moved on by the counts of GAPs between seq_first and it: samples
    lost while a FIFO was full are numbered after the ones it held."""
    if gaps is None or not len(gaps):
        return pos
    g_seq = seq_first_unwrapped(gaps)
    order = np.argsort(g_seq, kind="stable")
    g_seq = g_seq[order]
    g_cnt = np.concatenate(([0], np.cumsum(gaps["count"].astype(np.int64)[order])))
    before = g_cnt[np.searchsorted(g_seq, seq_first, side="right")]
    x = pos
    for _ in range(3):
        x = pos + g_cnt[np.searchsorted(g_seq, x, side="right")] - before
    return x


def measure_rate(rec: Recording, sensor: SensorInfo, t_ns: np.ndarray, seq: np.ndarray,
                 flags: np.ndarray, gaps: np.ndarray | None = None) -> RateFit | None:
    """The sample rate as the record measures it (docs/analysis.md §1).

    A FIFO recording with DRAIN records: :func:`imulog.jitter.fit_rate_brackets` of its drain
    reads (and watermark edges, :func:`drain_edges`) up to the last of these samples (the
    samples' stamps are reconstructed from the same reads). Otherwise
    :func:`imulog.jitter.fit_rate` of the stamps, with the structure
    :func:`timestamp_error_ns` tells. None when neither fits.
    """
    g = gaps if gaps is not None else rec.gaps(sensor)
    if sensor.acq_mode == F.ACQ_FIFO and seq.size:
        # a drain takes about a watermark of samples: twice as many drains as that would need
        # cover these samples (reading further would only be cut off by max_seq below)
        wm = max(1, int(sensor.fifo_watermark))
        drains = rec.drains(sensor, limit=2 * int(seq.size) // wm + 64)
        if len(drains) >= 3:
            read_ns, latest, cut, excess, kept = drain_brackets(drains, g, int(seq.max()))
            edges = drain_edges(drains, sensor.fifo_watermark, g, cut, kept)
            fit = fit_rate_brackets(read_ns, latest, cut, excess, edges)
            if fit is not None:
                return fit
    late = (float(sensor.ts_error_bound_ns)
            if sensor.acq_mode == F.ACQ_TIMER and sensor.ts_error_bound_ns > 0 else None)
    return fit_rate(t_ns, seq, timestamp_error_ns(sensor, flags), late, restart_seqs(g))


def runs_from_seq(seq: np.ndarray) -> np.ndarray:
    """[start, stop) index ranges of consecutive seq (step exactly 1), int64 (R, 2)."""
    n = int(seq.size)
    if n == 0:
        return np.empty((0, 2), dtype=np.int64)
    breaks = np.flatnonzero(np.diff(seq) != 1) + 1
    starts = np.concatenate(([0], breaks))
    stops = np.concatenate((breaks, [n]))
    return np.column_stack((starts, stops)).astype(np.int64)


def _choose_rate(rec: Recording, sensor: SensorInfo, t_ns: np.ndarray, seq: np.ndarray,
                 flags: np.ndarray, rate_hz: float | None, notes: list[str]) -> tuple[float, str]:
    if rate_hz is not None:
        return float(rate_hz), "option"
    # τ0 from the measured rate only where the record resolves the chip's clock error; an
    # unresolved measurement would be a confident wrong τ0.
    n = min(int(t_ns.size), RATE_FIT_SAMPLES)
    fit = measure_rate(rec, sensor, t_ns[:n], seq[:n], flags[:n])
    if fit is None:
        notes.append("rate could not be measured from the timestamps; using the nominal ODR")
        return sensor.odr_hz, "nominal"
    if abs(fit.rate_hz / sensor.odr_hz - 1.0) * 1e6 > fit.uncertainty_ppm:
        return fit.rate_hz, "measured"
    notes.append(f"the record does not resolve the chip's clock error "
                 f"(±{fit.uncertainty_ppm:.3g} ppm); using the nominal ODR")
    return sensor.odr_hz, "nominal"


def from_recording(rec: Recording, sensor: int | str | SensorInfo, *,
                   policy: GapPolicy = "aware", rate_hz: float | None = None,
                   unit: str | None = None, min_samples: int = 3,
                   columns: dict[str, np.ndarray] | None = None) -> Series:
    """One sensor of a recording as a :class:`Series`.

    Parameters
    ----------
    rec : Recording
        The open recording.
    sensor : int, str or SensorInfo
        Which sensor (see :meth:`Recording.sensor`).
    policy : {'aware', 'longest', 'interpolate'}
        Gap policy (module docstring).
    rate_hz : float, optional
        Sample rate to use, Hz; default: measured if resolved, else nominal.
    unit : str, optional
        ``rad/s`` or ``deg/s`` for a gyroscope, ``m/s^2`` or ``g`` for an accelerometer;
        default the descriptor's SI unit.
    min_samples : int
        Fewer recorded samples than this is an error.
    columns : dict of str to ndarray, optional
        The sensor's columns :data:`SERIES_COLUMNS` if they were already read (with
        :meth:`Recording.sensor_columns`: one pass for several sensors); else they are read
        here.

    Raises
    ------
    SeriesError
        Too few samples, a bad unit or policy, or an interpolation that would make up more
        samples than were recorded.
    """
    if policy not in GAP_POLICIES:
        raise SeriesError(f"gap policy must be one of {', '.join(GAP_POLICIES)}, not {policy!r}")
    s = rec.sensor(sensor)
    label = f"{rec.name}: sensor {s.sensor_id} ({s.chip})"
    out_unit, factor = unit_factor(s.unit, unit)
    cols = columns if columns is not None else rec.columns(s, SERIES_COLUMNS)
    seq, raw, t_ns, flags = cols["seq"], cols["raw"], cols["t_ns"], cols["flags"]
    if seq.size < min_samples:
        raise SeriesError(f"{label} has {seq.size} samples; too few for this analysis")
    temps = _temp_records(rec, s)
    notes: list[str] = []
    rate, source = _choose_rate(rec, s, t_ns, seq, flags, rate_hz, notes)
    increasing = seq.size < 2 or bool(np.all(seq[1:] > seq[:-1]))
    i_min = 0 if increasing else int(np.argmin(seq))
    if i_min >= t_ns.size:
        t_ns = rec.columns(s, ("t_ns",), limit=i_min + 1)["t_ns"]
    t_first_ns, seq_min = int(t_ns[i_min]), int(seq[i_min])
    del t_ns, flags, cols
    if not increasing:
        useq, idx = np.unique(seq, return_index=True)
        if useq.size != seq.size:
            notes.append(f"samples ordered by seq; {seq.size - useq.size} duplicate seq(s) "
                         "dropped")
        else:
            notes.append("samples ordered by seq")
        seq, raw = useq, raw[idx]
    n_axes = min(int(s.n_axes), raw.shape[1])
    axes = tuple(c.lower() for c in s.axis_order[:n_axes]) if len(s.axis_order) >= n_axes \
        else tuple(f"a{k}" for k in range(n_axes))
    scale = s.scale * factor * np.asarray(s.axis_sign[:n_axes], dtype=np.float64)
    # seq increases strictly here: a span of exactly its size is one run (no diff to take)
    runs = np.array([[0, seq.size]], dtype=np.int64) if int(seq[-1] - seq[0]) == seq.size - 1 \
        else runs_from_seq(seq)
    recorded = int(seq.size)
    missing = int(seq[-1] - seq[0] + 1 - recorded)
    seq_runs = np.column_stack((seq[runs[:, 0]], seq[runs[:, 1] - 1] + 1)).astype(np.int64)
    first = int(seq[int(runs[int(np.argmax(runs[:, 1] - runs[:, 0])), 0])]) \
        if policy == "longest" else int(seq[0])
    temp = None if temps is None else replace(
        temps, t_s=temps.t_s - (t_first_ns + round((first - seq_min) * 1e9 / rate)) * 1e-9)
    common = dict(label=label, unit=out_unit, axes=axes, rate_hz=rate, rate_source=source,
                  samples_recorded=recorded, gaps=len(runs) - 1, sensor=s, notes=notes,
                  seq_runs=seq_runs, temperature=temp)
    if len(runs) == 1:
        return Series(values=raw[:, :n_axes], scale=scale, runs=runs, policy="whole",
                      seq_first=int(seq[0]), seq_last=int(seq[-1]), **common)
    if policy == "aware":
        notes.append(f"record has {len(runs) - 1} gap(s) ({missing} samples missing); the "
                     f"gap-aware estimator uses all {recorded} recorded samples")
        return Series(values=raw[:, :n_axes], scale=scale, runs=runs, policy="aware",
                      samples_missing=missing, seq_first=int(seq[0]), seq_last=int(seq[-1]),
                      **common)
    if policy == "longest":
        k = int(np.argmax(runs[:, 1] - runs[:, 0]))
        a, b = (int(v) for v in runs[k])
        notes.append(
            f"record has {len(runs) - 1} gap(s) ({missing} samples missing); analysed the "
            f"longest gap-free stretch, seq {int(seq[a])}..{int(seq[b - 1])} ({b - a} of "
            f"{recorded} samples)")
        return Series(values=raw[a:b, :n_axes], scale=scale,
                      runs=np.array([[0, b - a]], dtype=np.int64), policy="longest",
                      seq_first=int(seq[a]), seq_last=int(seq[b - 1]), **common)
    if missing > recorded:
        raise SeriesError(
            f"{label}: interpolating would make up {missing} samples, more than the {recorded} "
            "recorded; use the gap-aware default")
    full = np.arange(seq[0], seq[-1] + 1)
    rel = (seq - seq[0]).astype(np.float64)
    filled = np.empty((full.size, n_axes), dtype=np.float64)
    for k in range(n_axes):
        filled[:, k] = np.interp(full - seq[0], rel, raw[:, k])
    notes.append(f"{missing} missing samples in {len(runs) - 1} gap(s) filled by linear "
                 "interpolation")
    return Series(values=filled, scale=scale, runs=np.array([[0, full.size]], dtype=np.int64),
                  policy="interpolate", filled=missing, seq_first=int(seq[0]),
                  seq_last=int(seq[-1]), **common)


def _temp_records(rec: Recording, sensor: SensorInfo) -> Temperature | None:
    """The board temperature for ``sensor``, times still in CLOCK_MONOTONIC s: the TEMP records
    of ``sensor`` if it has them, else of the recording's first sensor that has; None when there
    are none. All TEMP records are gathered once per recording (``temps()`` caches them)."""
    src = sensor if sensor.has_temp else next((x for x in rec.sensors if x.has_temp), None)
    if src is None:
        return None
    t = rec.temps()
    t = t[t["sensor_id"] == src.sensor_id]
    if t.size == 0:
        return None
    return Temperature(t_s=t["t_mono_ns"].astype(np.float64) * 1e-9,
                       temp_c=t["raw"].astype(np.float64) * src.temp_scale,
                       source=f"{src.chip} ({src.name}) TEMP", resolution_c=abs(src.temp_scale))


def from_array(values: np.ndarray, rate_hz: float, *, label: str,
               axes: tuple[str, ...] | None = None, unit: str = "arb",
               scale: np.ndarray | float = 1.0, min_samples: int = 3,
               input_type: str = "rate") -> Series:
    """A table's columns (``.npy`` or text, no gaps) as a :class:`Series`.

    Parameters
    ----------
    values : ndarray, shape (L,) or (L, k)
        Samples, time on axis 0 (any real dtype; not copied).
    rate_hz : float
        Sample rate, Hz.
    label : str
        For messages (e.g. the file name).
    axes : tuple of str, optional
        Column names; default ``col0``, ``col1``, ...
    unit : str
        Unit label of the values.
    scale : float or array (k,)
        Multiplier to ``unit``.
    input_type : {'rate', 'phase'}
        Rate samples, or phase (integrated) samples.
    """
    if input_type not in ("rate", "phase"):
        raise SeriesError(f"input type must be 'rate' or 'phase', not {input_type!r}")
    v = values[:, None] if values.ndim == 1 else values
    if v.ndim != 2:
        raise SeriesError(f"{label}: expected a (samples, axes) table, not shape {values.shape}")
    if v.shape[0] < min_samples:
        raise SeriesError(f"{label} has {v.shape[0]} samples; too few for this analysis")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise SeriesError(f"{label}: rate must be positive and finite, not {rate_hz!r}")
    k = v.shape[1]
    names = axes if axes is not None else tuple(f"col{i}" for i in range(k))
    sc = np.broadcast_to(np.asarray(scale, dtype=np.float64), (k,)).copy()
    return Series(label=label, values=v, scale=sc, unit=unit, axes=tuple(names),
                  rate_hz=float(rate_hz), rate_source="option",
                  runs=np.array([[0, v.shape[0]]], dtype=np.int64), policy="whole",
                  samples_recorded=int(v.shape[0]), input_type=input_type)
