"""``imulog report FILE --out DIR``: the one-page run report a lab can file.

The numbers are those of :func:`imulog.cmd_info.info_report`, :func:`imulog.cmd_jitter.
jitter_report` and :func:`imulog.cmd_analyze.analyze_report` (called once each); this module
draws the figures from those documents and from the recording's own time stamps and TEMP
records (:mod:`imulog.plot`), writes each PNG into DIR and the page (:func:`imulog.report.
build_html`, figures embedded) as ``DIR/report.html``. Options: docs/cli.md.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import __version__
from . import units as U
from .cliutil import UsageError, open_recording
from .cliutil import positive_int as _positive_int
from .cmd_analyze import analyze_report
from .cmd_info import info_report
from .cmd_jitter import jitter_report
from .noise import basis
from .plot import (
    Curve,
    Intervals,
    Line,
    Mark,
    Panel,
    plot_adev,
    plot_intervals,
    plot_lines,
    require_matplotlib,
)
from .report import NAMES, Figure, build_html, eng_forms, fmt_num
from .simnoise import gm_avar

__all__ = ["REPORT_NAME", "add_parser", "adev_panels", "interval_view", "make_report",
           "prepare_out_dir", "run"]

#: The page's file name inside ``--out DIR``.
REPORT_NAME = "report.html"

#: τ (s) at which a term's own line σ = c·√basis(τ) equals its value c (IEEE Std 952
#: read-offs); B has no such τ and is read at the model's minimum (``terms.B.tau_s``).
READ_TAU_S = {"Q": 3.0**0.5, "N": 1.0, "K": 3.0, "R": 2.0**0.5}

EXAMPLE = ("example:\n  imulog report run.imlog --out run-report/   "
           "# then open run-report/report.html")


def prepare_out_dir(out_dir: str, force: bool) -> str:
    """Create ``out_dir`` if absent and check it can take the report, before any work.

    Raises
    ------
    UsageError
        ``out_dir`` is not a directory, is not writable, or already holds a report.html and
        ``force`` is False.
    """
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise UsageError(f"--out {out_dir}: not a directory")
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {out_dir}: cannot create it: {e.strerror or e}") from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise UsageError(f"--out {out_dir}: not writable")
    page = os.path.join(out_dir, REPORT_NAME)
    if os.path.lexists(page) and not force:
        raise UsageError(f"--out {out_dir}: {REPORT_NAME} exists (use --force to replace it)")
    return page


def _slug(name: str) -> str:
    """A file-name-safe form of a sensor name from the file (letters, digits, _ and - only)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name)[:32].strip("_") or "sensor"


def interval_view(title: str, t_ns: np.ndarray, seq: np.ndarray, t0_ns: int,
                  period_s: float | None, time_bins: int = 600,
                  hist_bins: int = 120) -> Intervals:
    """The data of one sensor's interval figure (:class:`imulog.plot.Intervals`).

    Parameters
    ----------
    title : str
        Figure title.
    t_ns, seq : ndarray of int64, shape (N,)
        Sample times (ns, CLOCK_MONOTONIC) and unwrapped seq numbers, file order.
    t0_ns : int
        The recording's start (header ``t0_mono_ns``), the origin of the time axis.
    period_s : float or None
        The reference period drawn on both panels (the measured one), s.
    time_bins, hist_bins : int
        Bins of the interval-over-time envelope and of the histogram.

    Returns
    -------
    Intervals
        Intervals (s) between samples whose seq differs by 1, as ``imulog jitter`` counts them;
        the histogram spans the shortest interval to 20 times the 99.9th percentile's distance
        from the median (longer ones are counted in the last bin, ``over``); drops are the seq
        jumps, at the time of the sample before each.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    s = np.asarray(seq, dtype=np.int64)
    dseq = np.diff(s)
    step1 = dseq == 1
    iv = np.diff(t)[step1].astype(np.float64) * 1e-9
    at = (t[1:][step1] - t0_ns).astype(np.float64) * 1e-9
    jump = dseq > 1
    drop_t = (t[:-1][jump] - t0_ns).astype(np.float64) * 1e-9
    drop_n = dseq[jump] - 1
    empty = np.empty(0)
    if iv.size == 0:
        return Intervals(title, period_s, empty, empty, 0, empty, empty, empty, empty, drop_t,
                         drop_n)
    lo = float(iv.min())
    med, p999 = (float(x) for x in np.percentile(iv, [50.0, 99.9]))
    hi = min(float(iv.max()), med + 20.0 * (p999 - med))
    if hi <= lo:
        hi = lo + max(abs(lo) * 1e-6, 1e-9)
    edges = np.linspace(lo, hi, hist_bins + 1)
    counts = np.histogram(np.minimum(iv, hi), edges)[0]
    over = int(np.count_nonzero(iv > hi))
    t_edges = np.linspace(float(at.min()), float(at.max()) + 1e-9, time_bins + 1)
    idx = np.clip(np.searchsorted(t_edges, at, side="right") - 1, 0, time_bins - 1)
    n = np.bincount(idx, minlength=time_bins)
    full = n > 0
    mean = np.full(time_bins, np.nan)
    mean[full] = np.bincount(idx, iv, minlength=time_bins)[full] / n[full]
    order = np.argsort(idx, kind="stable")
    vals = iv[order]
    starts = np.searchsorted(idx[order], np.arange(time_bins))[full]
    lo_b, hi_b = np.full(time_bins, np.nan), np.full(time_bins, np.nan)
    lo_b[full] = np.minimum.reduceat(vals, starts)
    hi_b[full] = np.maximum.reduceat(vals, starts)
    centres = 0.5 * (t_edges[:-1] + t_edges[1:])
    return Intervals(title, period_s, edges, counts, over, centres, lo_b, mean, hi_b, drop_t,
                     drop_n)


def adev_panels(an: dict[str, Any], sensor_id: int) -> list[Panel]:
    """One log-log panel per axis of a sensor of an ``analyze_report`` document: the ADEV with
    its 68 % band, the fitted model, each identified term's line and its read-off point
    annotated with the value in engineering units (:func:`imulog.report.eng_forms`)."""
    panels = []
    for a in (x for x in an["axes"] if x["sensor_id"] == sensor_id):
        ad = a["adev"]
        tau = np.asarray(ad["tau_s"], dtype=float)
        p = Panel(f"axis {a['name']}", a["unit"], [Curve(
            f"{a['name']} σ(τ), 68 % band", tau, ad["adev"], lo=ad["ci68"]["lo"],
            hi=ad["ci68"]["hi"])])
        model = a["model"]
        if model is not None:
            p.curves.append(Curve(f"model {'+'.join(model['selected'])}", tau,
                                  np.sqrt(np.asarray(model["avar"], dtype=float)), kind="model"))
            for g, k in enumerate(U.TERMS, start=1):
                t = a["terms"][k]
                if k not in model["selected"] or not t["identified"]:
                    continue
                p.curves.append(Curve(f"{k} {NAMES[k]}", tau,
                                      t["value"] * np.sqrt(basis(k, tau)), kind="term", group=g))
                at = READ_TAU_S.get(k, t.get("tau_s"))
                if at is None or not tau[0] <= at <= tau[-1]:
                    continue  # read outside the analysed τ: the value is in the table
                v, u = eng_forms(k, t["value"], a["unit"])[0]
                p.marks.append(Mark(at, float(t["value"] * np.sqrt(basis(k, np.array([at])))[0]),
                                    f"{k} = {fmt_num(v)} {u}", group=g))
            gm = a.get("gauss_markov")
            if gm is not None and gm["sigma"]["identified"] and gm["tau_c"]["identified"]:
                p.curves.append(Curve("Gauss–Markov bias", tau, np.sqrt(gm_avar(
                    tau, gm["sigma"]["value"], gm["tau_c"]["value"])), kind="term",
                    group=len(U.TERMS) + 1))
        panels.append(p)
    return panels


def _figure(out_dir: str, key: str, section: str, sensor_id: int | None, file: str,
            caption: str) -> Figure:
    with open(os.path.join(out_dir, file), "rb") as f:
        return Figure(key, section, sensor_id, file, caption, f.read())


def _figures(path: str | list[str], out_dir: str, info: dict[str, Any], jit: dict[str, Any],
             an: dict[str, Any]) -> list[Figure]:
    """Draw every figure into ``out_dir``; returns them in page order."""
    figs = []
    t0 = int(info["t0_mono_ns"])
    temps = []
    with open_recording(path) as rec:
        for js in jit["sensors"]:
            s = rec.sensor(js["sensor_id"])
            c = rec.columns(s, ("t_ns", "seq"))
            rate = js["rate_measured_hz"] or js["rate_nominal_hz"]
            who = f"{s.chip} ({s.name})"
            iv = interval_view(f"{who}: sample intervals", c["t_ns"], c["seq"], t0,
                               None if not rate else 1.0 / rate)
            del c
            file = f"jitter-{s.sensor_id}-{_slug(s.name)}.png"
            plot_intervals(os.path.join(out_dir, file), iv)
            figs.append(_figure(out_dir, f"jitter-{s.sensor_id}", "jitter", s.sensor_id, file,
                                f"{who}: interval histogram and interval over the run "
                                f"({int(iv.counts.sum())} intervals, {iv.drop_t_s.size} "
                                f"drop(s) marked)"))
            if s.has_temp:
                tn, tc = rec.temps_c(s)
                if tc.size:
                    temps.append(Line(who, (tn - t0) * 1e-9, tc))
    for sd in an["sensors"]:
        sid = sd["sensor_id"]
        file = f"adev-{sid}-{_slug(sd['name'])}.png"
        who = f"{sd['chip']} ({sd['name']})"
        plot_adev(os.path.join(out_dir, file), adev_panels(an, sid),
                  title=f"{who}: Allan deviation, 68 % band, fitted model and terms")
        figs.append(_figure(out_dir, f"adev-{sid}", "adev", sid, file,
                            f"{who}: Allan deviation of each axis with its 68 % band, the "
                            "fitted model, each identified term's line and read-off point"))
    if temps:
        file = "temperature.png"
        plot_lines(os.path.join(out_dir, file), temps, "Temperature over the run",
                   "time since the recording's start [s]", "temperature [°C]")
        figs.append(_figure(out_dir, "temperature", "temperature", None, file,
                            "Temperature over the run (TEMP records)"))
    return figs


def make_report(path: str | list[str], out_dir: str, *, force: bool = False,
                per_decade: int = 10, gaps: str = "aware", psd: bool = False,
                gauss_markov: bool = False, progress: bool = False) -> dict[str, Any]:
    """Write ``out_dir/report.html`` and its figures (PNG) for one recording.

    Parameters
    ----------
    path : str or list of str
        A recording, a directory of its segments or the segment files.
    out_dir : str
        Where the page and the figures go; created if absent.
    force : bool
        Replace an existing report.html (otherwise refused).
    per_decade, gaps, psd, gauss_markov
        As for ``analyze_report`` (``imulog analyze --per-decade K --gaps P --psd
        --gauss-markov``).
    progress : bool
        A progress line on a terminal while the recording is read and analysed.

    Returns
    -------
    dict
        ``{"report": path of the page, "figures": [paths of the PNGs]}``.

    Raises
    ------
    PlotError
        matplotlib (the ``plot`` extra) is missing, or a figure cannot be written.
    UsageError
        ``out_dir`` cannot take the report (see :func:`prepare_out_dir`).
    """
    require_matplotlib("imulog report")
    page = prepare_out_dir(out_dir, force)
    info = info_report(path)
    jit = jitter_report(path, progress=progress)
    an = analyze_report(path, progress=progress, per_decade=per_decade, gaps=gaps, psd=psd,
                        gauss_markov=gauss_markov)
    figs = _figures(path, out_dir, info, jit, an)
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    text = build_html(info, jit, an, figs, tool=f"imulog {__version__}", generated_utc=now)
    tmp = os.path.join(out_dir, f".{REPORT_NAME}.partial")
    try:  # the page appears whole or not at all (and a failed run leaves none to refuse)
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, page)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    return {"report": page, "figures": [os.path.join(out_dir, f.file) for f in figs]}


def add_parser(sub: Any) -> None:
    """Register ``report`` on the subparsers ``sub`` of the ``imulog`` parser."""
    p = sub.add_parser("report", help="one-page HTML report with figures (needs matplotlib)",
                       description="Write DIR/report.html (figures embedded, PNGs beside it):\n"
                                   "run summary, timing, Allan deviation and noise terms with\n"
                                   "intervals in engineering units, warnings, temperature.",
                       epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", nargs="+", help="a recording; several segment files of one "
                                           "recording, or a directory of them, are one recording")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for report.html and its PNG figures (created if absent)")
    p.add_argument("--force", action="store_true", help="replace an existing report.html")
    p.add_argument("--per-decade", type=_positive_int, default=10, metavar="K",
                   help="log-spaced tau grid, K points per decade (default 10)")
    p.add_argument("--gaps", choices=("aware", "longest", "interpolate"), default="aware",
                   help="recordings with gaps: as for analyze (default aware)")
    p.add_argument("--psd", action="store_true", help="also N from a Welch PSD, as analyze")
    p.add_argument("--gauss-markov", action="store_true",
                   help="also a first-order Gauss-Markov bias, as analyze")


def run(args: argparse.Namespace) -> None:
    """The ``report`` command: make the report, print where it is."""
    files: Sequence[str] = args.file
    path: str | list[str] = files[0] if len(files) == 1 else list(files)
    r = make_report(path, args.out, force=args.force, per_decade=args.per_decade,
                    gaps=args.gaps, psd=args.psd, gauss_markov=args.gauss_markov,
                    progress=not getattr(args, "quiet", False))
    print(f"report: {r['report']} ({len(r['figures'])} figures beside it)")
