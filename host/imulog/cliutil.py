"""What every ``imulog`` subcommand shares: its errors, input-kind detection, argument types,
output-path checks, the series a command analyses (:func:`load_series`) and the sensor
descriptor as a JSON-ready dict."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from . import format as F
from . import series as S
from . import textio
from .jitter import fit_rate
from .reader import Recording, RecordingError, SensorInfo
from .segments import RecordingSet, open_set

__all__ = [
    "InputError",
    "Parser",
    "UsageError",
    "check_output_path",
    "fmt",
    "is_recording",
    "load_series",
    "nonneg_int",
    "open_recording",
    "positive_float",
    "positive_int",
    "sensor_dict",
    "series_dict",
    "tau_list",
]


class UsageError(Exception):
    """Bad command line (exit 2)."""


class InputError(ValueError):
    """Input file unfit for the request (exit 1)."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise :class:`UsageError` instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def is_recording(path: str | Sequence[str]) -> bool:
    """A ``.imlog`` file, any file that starts with the recording magic, a directory (of
    segments), or several paths (segments of one recording)."""
    if not isinstance(path, str):
        return True
    if os.path.isdir(path):
        return True
    with open(path, "rb") as f:
        return path.endswith(F.SUFFIX) or f.read(len(F.MAGIC)) == F.MAGIC


def open_recording(path: str | Sequence[str]) -> Recording | RecordingSet:
    """Open ``path`` as a recording: one file, a directory of segments or several segment files
    (:func:`imulog.segments.open_set`); RecordingError for a file with a bad magic."""
    paths = [path] if isinstance(path, str) else list(path)
    for p in paths:
        if not is_recording(p):
            raise RecordingError(f"{p}: not an imulog recording (bad magic)")
    return open_set(paths)


def check_output_path(path: str, what: str) -> None:
    """Raise UsageError now, before any work, if ``path`` cannot be written (its folder is missing
    or not writable, or it is a folder)."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise UsageError(f"{what} {path}: is a directory")
    if not os.path.isdir(folder):
        raise UsageError(f"{what} {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise UsageError(f"{what} {path}: not writable")


def fmt(v: Any, spec: str = "") -> str:
    """``format(v, spec)``, or ``-`` for None."""
    return "-" if v is None else format(v, spec)


def sensor_dict(s: SensorInfo) -> dict[str, Any]:
    """The descriptor fields of a sensor (docs/cli.md, ``info``)."""
    return {
        "sensor_id": s.sensor_id,
        "name": s.name,
        "chip": s.chip,
        "who_am_i": s.who_am_i,
        "who_am_i_hex": f"0x{s.who_am_i:02X}",
        "i2c_bus": s.i2c_bus,
        "i2c_addr": s.i2c_addr,
        "i2c_addr_hex": f"0x{s.i2c_addr:02X}",
        "odr_hz": s.odr_hz,
        "range_label": s.range_label,
        "full_scale": s.full_scale,
        "oversampling": s.oversampling,
        "scale": s.scale,
        "unit": s.unit,
        "raw_bits": s.raw_bits,
        "axis_order": s.axis_order,
        "axis_sign": list(s.axis_sign),
        "has_temp": s.has_temp,
        "temp_scale": s.temp_scale,
        "config_regs": [list(p) for p in s.config_regs],
    }


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return v


def _int_at_least(text: str, low: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}: {text!r}")
    return v


def positive_int(text: str) -> int:
    """argparse type: an integer ≥ 1."""
    return _int_at_least(text, 1)


def nonneg_int(text: str) -> int:
    """argparse type: an integer ≥ 0."""
    return _int_at_least(text, 0)


def tau_list(text: str) -> list[float]:
    """argparse type: comma-separated positive τ values, s."""
    return [positive_float(t.strip()) for t in text.split(",") if t.strip()] or [
        positive_float(text)]


def column_list(text: str) -> list[int | str]:
    """argparse type: comma-separated column indices (0-based) or names."""
    cols: list[int | str] = []
    for c in (c.strip() for c in text.split(",")):
        if not c:
            raise argparse.ArgumentTypeError(f"empty column in {text!r}")
        cols.append(int(c) if c.isdigit() else c)
    return cols


def load_series(path: str | list[str], *, sensor: str | None, rate_hz: float | None,
                unit: str | None, gaps: str, input_type: str = "rate",
                time_column: int | None = None, columns: Sequence[int | str] | None = None,
                default_units: dict[str, str] | None = None) -> list[S.Series]:
    """The series a command analyses: every sensor of a recording (or ``sensor``), or the data
    columns of a ``.npy``/text table (which needs ``rate_hz``, or a ``time_column`` to measure
    it from)."""
    if is_recording(path):
        if input_type != "rate":
            raise UsageError("--input-type phase is only for .npy/text input")
        if time_column is not None or columns is not None:
            raise UsageError("--time-column and --columns are only for .npy/text input")
        rec = open_recording(path)
        if sensor is None:
            chosen = list(rec.sensors)
        else:
            try:
                chosen = [rec.sensor(sensor)]
            except KeyError as e:
                raise InputError(str(e.args[0])) from None
        out = []
        with rec:  # the series hold copies: the file's pages are released before the analysis
            cols = rec.sensor_columns(chosen, S.SERIES_COLUMNS)  # one pass for every sensor
            for s in chosen:
                want = unit if unit is not None else (default_units or {}).get(s.unit)
                if (unit is not None and len(chosen) > 1
                        and S.UNITS.get(s.unit, {}).get(unit) is None):
                    want = (default_units or {}).get(s.unit)  # --unit deg/s: accel unchanged
                out.append(S.from_recording(rec, s, policy=gaps,  # type: ignore[arg-type]
                                            rate_hz=rate_hz, unit=want,
                                            columns=cols.pop(s.sensor_id)))
        return out
    if sensor is not None:
        raise UsageError("--sensor is only for recordings")
    # NaN/inf are found by the phase computation, which reads every sample anyway
    data = textio.load(path, time_column=time_column, columns=columns, check_finite=False)
    notes: list[str] = []
    if rate_hz is None:
        if data.t_s is None:
            raise UsageError("--rate HZ (or --time-column K to measure it) is required for "
                             ".npy/text input")
        fit = fit_rate(np.asarray((data.t_s - data.t_s[0]) * 1e9),
                       np.arange(data.t_s.size, dtype=np.int64))
        if fit is None:
            raise InputError(f"{path}: the rate cannot be measured from the time column")
        rate_hz = fit.rate_hz
        notes.append(f"rate {rate_hz:.9g} Hz measured from the time column (±"
                     f"{fit.uncertainty_ppm:.3g} ppm)")
    s = S.from_array(data.values, rate_hz, label=path, axes=data.names, unit=unit or "arb",
                     input_type=input_type)
    head = np.asarray(data.values[:100_000])
    if head.shape[0] >= 3:
        rising = np.all(np.diff(head, axis=0) > 0, axis=0)
        for name in (n for n, r in zip(data.names, rising, strict=True) if r):
            notes.append(f"column {name} increases at every row, like a time column: give it "
                         "with --time-column so that it is not analysed as an axis")
    s.notes.extend(notes)
    return [s]


def series_dict(s: S.Series) -> dict[str, Any]:
    """The ``sensors[]`` entry of a series (descriptor fields + what was analysed)."""
    base = sensor_dict(s.sensor) if s.sensor is not None else {
        "sensor_id": None, "name": None, "chip": None}
    if s.sensor is not None:
        base["descriptor_unit"] = base["unit"]
    base["unit"] = s.unit
    base.update({
        "rate_hz": s.rate_hz, "rate_source": s.rate_source, "tau0_s": s.tau0_s,
        "n_samples": s.n, "record_s": s.record_s,
        "stretch": None if s.sensor is None else {
            "seq_first": s.seq_first, "seq_last": s.seq_last, "gaps": s.gaps,
            "samples_missing": s.samples_missing, "samples_recorded": s.samples_recorded,
            "policy": s.policy, "filled": s.filled},
        "notes": list(s.notes),
    })
    return base
