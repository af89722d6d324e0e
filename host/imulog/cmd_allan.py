"""``imulog allan``: overlapping Allan deviation per axis, with confidence intervals.

The analysis is :mod:`imulog.series` (samples → evenly spaced series, loaded by
:func:`imulog.cliutil.load_series`) and :func:`imulog.analysis.adev_axes`; this module only
builds the JSON-ready document and prints it. Fields: docs/cli.md.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from .analysis import GridError, adev_axes, grid
from .cliutil import InputError, fmt, load_series, series_dict
from .plot import Curve, Panel, plot_adev

__all__ = ["allan_report", "plot_allan", "print_allan"]

#: Default display unit per descriptor SI unit for ``allan`` (gyroscope curves in deg/s).
ALLAN_UNITS = {"rad/s": "deg/s"}


def allan_report(path: str | list[str], sensor: str | None = None, per_decade: int = 10,
                 taus: Sequence[float] | None = None, rate_hz: float | None = None,
                 unit: str | None = None, gaps: str = "aware", input_type: str = "rate",
                 time_column: int | None = None,
                 columns: Sequence[int | str] | None = None) -> dict[str, Any]:
    """What ``imulog allan`` prints, as a JSON-ready dict (fields in docs/cli.md)."""
    out: dict[str, Any] = {"file": path, "input_type": input_type, "sensors": [], "axes": []}
    for s in load_series(path, sensor=sensor, rate_hz=rate_hz, unit=unit, gaps=gaps,
                         input_type=input_type, time_column=time_column, columns=columns,
                         default_units=ALLAN_UNITS):
        try:
            m, notes = grid(s, per_decade, taus)
        except GridError as e:
            raise InputError(str(e)) from None
        d = series_dict(s)
        d["notes"].extend(notes)
        axes = adev_axes(s, m)
        for a in axes:
            d["notes"].extend(a.notes)
            out["axes"].append({
                "name": a.name, "sensor": d["name"], "sensor_id": d["sensor_id"],
                "chip": d["chip"], "unit": a.unit, "tau_s": a.tau_s.tolist(),
                "adev": a.adev.tolist(), "n_terms": a.n_terms.tolist(), "m": a.m.tolist(),
                "alpha": a.alpha.tolist(), "alpha_identified": a.alpha_direct.tolist(),
                "edf": a.edf.tolist(),
                "ci68": {"lo": a.ci68[0].tolist(), "hi": a.ci68[1].tolist()},
                "ci95": {"lo": a.ci95[0].tolist(), "hi": a.ci95[1].tolist()},
            })
        out["sensors"].append(d)
    return out


def _title(r: dict[str, Any], s: dict[str, Any]) -> str:
    who = s["chip"] or os.path.basename(r["file"])
    return f"{who}: {s['n_samples']} samples, {s['record_s']:.6g} s"


def print_allan(r: dict[str, Any]) -> None:
    """Text output of ``imulog allan``: one table per sensor."""
    for i, s in enumerate(r["sensors"]):
        if i:
            print()
        axes = [a for a in r["axes"] if a["sensor_id"] == s["sensor_id"]]
        print(f"# overlapping Allan deviation, {_title(r, s)}, tau0 {s['tau0_s']:.9g} s "
              f"({s['rate_source']} rate {s['rate_hz']:.6f} Hz); [lo, hi]: 68 % interval")
        for note in s["notes"]:
            print(f"# note: {note}")
        pre = f"{s['name']} " if s["name"] else ""
        cols = [f"{'tau [s]':>12}"]
        for a in axes:
            head = f"{pre}{a['name']} [{a['unit']}]"
            cols += [f"{head:>14}", f"{'lo':>11}", f"{'hi':>11}"]
        print(" ".join([*cols, f"{'n_terms':>10}", f"{'edf':>9}", f"{'alpha':>5}"]))
        for k, t in enumerate(axes[0]["tau_s"]):
            row = [f"{t:12.6g}"]
            for a in axes:
                row += [f"{a['adev'][k]:14.6e}", f"{a['ci68']['lo'][k]:11.4e}",
                        f"{a['ci68']['hi'][k]:11.4e}"]
            a0 = axes[0]
            print(" ".join([*row, f"{a0['n_terms'][k]:10d}", f"{fmt(a0['edf'][k], '9.4g')}",
                            f"{a0['alpha'][k]:5d}"]))


def plot_allan(r: dict[str, Any], out: str) -> None:
    """The ``--plot`` figure: one panel per sensor, each axis with its 68 % band."""
    panels = []
    for s in r["sensors"]:
        axes = [a for a in r["axes"] if a["sensor_id"] == s["sensor_id"]]
        panels.append(Panel(_title(r, s), axes[0]["unit"], [
            Curve(a["name"], a["tau_s"], a["adev"], lo=a["ci68"]["lo"], hi=a["ci68"]["hi"],
                  group=g) for g, a in enumerate(axes)]))
    plot_adev(out, panels, title="Overlapping Allan deviation (band: 68 % interval)")
