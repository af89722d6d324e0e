"""Figures (need the ``plot`` extra: matplotlib, imported only when a figure is drawn).

Log-log Allan deviation panels (:func:`plot_adev`, with read-off points annotated), the
sample-interval figure of one sensor (:func:`plot_intervals`: histogram and interval over time,
drops marked) and lines over the run (:func:`plot_lines`, e.g. temperature). Each writes one
image file with the Agg backend (no display needed).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Curve", "Intervals", "Line", "Mark", "Panel", "PlotError", "check_plot_path",
           "plot_adev", "plot_intervals", "plot_lines", "require_matplotlib"]

#: Image formats the Agg backend writes, by suffix.
FORMATS = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".tif", ".tiff", ".eps", ".ps", ".webp")


class PlotError(RuntimeError):
    """matplotlib is missing or the figure cannot be written."""


@dataclass
class Curve:
    """One line of a panel.

    ``kind``: ``"data"`` (markers, with the band ``lo``…``hi`` shaded if given), ``"model"``
    (solid line) or ``"term"`` (dashed line of one noise term).
    """

    label: str
    tau_s: Sequence[float]
    adev: Sequence[float]
    kind: str = "data"
    lo: Sequence[float] | None = None
    hi: Sequence[float] | None = None
    group: int = 0  # curves of one group (an axis) share a colour


@dataclass
class Mark:
    """A read-off point of a panel: σ(τ) marked with a ring and annotated with ``text``."""

    tau_s: float
    adev: float
    text: str
    group: int = 0


@dataclass
class Panel:
    """One log-log panel: title, unit of σ, curves and read-off points."""

    title: str
    unit: str
    curves: list[Curve] = field(default_factory=list)
    marks: list[Mark] = field(default_factory=list)


@dataclass
class Intervals:
    """What the sample-interval figure of one sensor shows; every time in s.

    ``edges_s``/``counts``: histogram of the intervals between samples whose seq differs by 1
    (``counts[-1]`` also holds the ``over`` intervals beyond ``edges_s[-1]``). ``t_s`` (time-bin
    centres since the recording's start) with ``lo_s``, ``mean_s``, ``hi_s``: the shortest, mean
    and longest interval in each time bin (NaN where a bin has none). ``drop_t_s``/``drop_n``:
    where samples were dropped (the time of the last sample before each seq jump) and how many.
    """

    title: str
    period_s: float | None
    edges_s: np.ndarray
    counts: np.ndarray
    over: int
    t_s: np.ndarray
    lo_s: np.ndarray
    mean_s: np.ndarray
    hi_s: np.ndarray
    drop_t_s: np.ndarray
    drop_n: np.ndarray


@dataclass
class Line:
    """One line of :func:`plot_lines`: ``y`` over ``x``."""

    label: str
    x: Sequence[float]
    y: Sequence[float]


def require_matplotlib(what: str) -> None:
    """Raise PlotError (one line: what needs it and how to install the ``plot`` extra) when
    matplotlib cannot be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise PlotError(f"{what} needs matplotlib, the plot extra: "
                        "pip install './host[plot]' (or pip install 'imulog[plot]')") from None


def check_plot_path(out: str | os.PathLike) -> None:
    """Raise PlotError before any work if matplotlib is missing or the suffix is not an image
    format the figure can be written in."""
    suffix = os.path.splitext(os.fspath(out))[1].lower()
    if suffix not in FORMATS:
        raise PlotError(f"cannot write plot {os.fspath(out)}: unknown image format "
                        f"{suffix or '(none)'} (use one of {', '.join(FORMATS)})")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise PlotError("--plot needs matplotlib: pip install 'imulog[plot]'") from None


def _pyplot(out: str | os.PathLike) -> Any:
    """matplotlib.pyplot on the Agg backend, after :func:`check_plot_path`."""
    check_plot_path(out)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: str | os.PathLike) -> None:
    """Lay out and write ``fig``; PlotError (one line) if the file cannot be written."""
    fig.tight_layout()
    try:
        fig.savefig(out)
    except (OSError, ValueError) as e:
        raise PlotError(f"cannot write plot {os.fspath(out)}: {e}") from None


def plot_adev(out: str | os.PathLike, panels: Sequence[Panel], title: str) -> None:
    """Write a log-log ADEV figure, one panel per entry of ``panels`` (a sensor or an axis).

    Raises
    ------
    PlotError
        matplotlib is not installed, or the file cannot be written.
    """
    plt = _pyplot(out)
    fig, axs = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 5), dpi=100,
                            squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    try:
        for ax, p in zip(axs[0], panels, strict=True):
            for c in p.curves:
                col = colours[c.group % len(colours)]
                t, a = np.asarray(c.tau_s), np.asarray(c.adev)
                if c.kind == "data":
                    ax.loglog(t, a, marker=".", linestyle="", color=col, label=c.label)
                    if c.lo is not None and c.hi is not None:
                        ax.fill_between(t, np.asarray(c.lo), np.asarray(c.hi), color=col,
                                        alpha=0.2, linewidth=0)
                elif c.kind == "model":
                    ax.loglog(t, a, linestyle="-", color=col, linewidth=1.2, label=c.label)
                else:
                    ax.loglog(t, a, linestyle="--", color=col, linewidth=0.8, alpha=0.7,
                              label=c.label)
            data = [np.asarray(c.lo if c.lo is not None else c.adev, dtype=float)
                    for c in p.curves if c.kind == "data"]
            data += [np.asarray(c.hi if c.hi is not None else c.adev, dtype=float)
                     for c in p.curves if c.kind == "data"]
            pos = np.concatenate([d[np.isfinite(d) & (d > 0)] for d in data]) if data else []
            if len(pos):  # the data set the scale; a term's line may leave it at the ends
                ax.set_ylim(float(np.min(pos)) / 2.0, float(np.max(pos)) * 2.0)
            for m in p.marks:
                col = colours[m.group % len(colours)]
                ax.loglog([m.tau_s], [m.adev], marker="o", markersize=8, markerfacecolor="none",
                          markeredgecolor=col, linestyle="")
                ax.annotate(m.text, (m.tau_s, m.adev), xytext=(7, 7),
                            textcoords="offset points", fontsize="small", color=col,
                            bbox={"boxstyle": "round", "fc": "white", "ec": col, "alpha": 0.8})
            ax.set_xlabel("averaging time τ [s]")
            ax.set_ylabel(f"Allan deviation σ(τ) [{p.unit}]")
            ax.set_title(p.title)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize="small")
        fig.suptitle(title)
        _save(fig, out)
    finally:
        plt.close(fig)


def plot_intervals(out: str | os.PathLike, iv: Intervals) -> None:
    """Write the sample-interval figure of one sensor: the histogram of the intervals (log
    count) and the interval over the run (min–max band and mean per time bin), with the period
    as a reference line and each drop marked by a red line at its time; intervals in ms.

    Raises
    ------
    PlotError
        matplotlib is not installed, or the file cannot be written.
    """
    plt = _pyplot(out)
    fig, (ah, at) = plt.subplots(1, 2, figsize=(13, 4.5), dpi=100)
    try:
        ms = np.asarray(iv.edges_s) * 1e3
        if iv.counts.size:
            ah.stairs(np.asarray(iv.counts), ms, fill=True, alpha=0.6)
            ah.set_yscale("log")
            if iv.over:
                ah.text(0.98, 0.95, f"{iv.over} interval(s) beyond {ms[-1]:.4g} ms are in the "
                        "last bin", transform=ah.transAxes, ha="right", va="top",
                        fontsize="small")
        ah.set_xlabel("interval between consecutive samples [ms]")
        ah.set_ylabel("count")
        ah.set_title("interval histogram")
        t = np.asarray(iv.t_s)
        at.fill_between(t, np.asarray(iv.lo_s) * 1e3, np.asarray(iv.hi_s) * 1e3, alpha=0.3,
                        linewidth=0, label="min–max per bin")
        at.plot(t, np.asarray(iv.mean_s) * 1e3, linewidth=0.8, label="mean per bin")
        if iv.drop_t_s.size:
            at.vlines(np.asarray(iv.drop_t_s), 0, 1, transform=at.get_xaxis_transform(),
                      colors="red", linewidth=0.8,
                      label=f"drops: {iv.drop_t_s.size} ({int(np.sum(iv.drop_n))} samples)")
        for a in (ah, at):
            if iv.period_s is not None:
                line = a.axvline if a is ah else a.axhline
                line(iv.period_s * 1e3, color="black", linestyle=":", linewidth=0.8,
                     label=f"period {iv.period_s * 1e3:.6g} ms")
            a.grid(True, alpha=0.3)
            a.legend(fontsize="small", loc="upper left")
        at.set_xlabel("time since the recording's start [s]")
        at.set_ylabel("interval [ms]")
        at.set_title("interval over the run")
        fig.suptitle(iv.title)
        _save(fig, out)
    finally:
        plt.close(fig)


def plot_lines(out: str | os.PathLike, lines: Sequence[Line], title: str, xlabel: str,
               ylabel: str) -> None:
    """Write one panel of lines (markers at the points), e.g. temperature over the run.

    Raises
    ------
    PlotError
        matplotlib is not installed, or the file cannot be written.
    """
    plt = _pyplot(out)
    fig, ax = plt.subplots(figsize=(9, 4), dpi=100)
    try:
        for ln in lines:
            ax.plot(np.asarray(ln.x), np.asarray(ln.y), marker=".", markersize=3, linewidth=0.8,
                    label=ln.label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        _save(fig, out)
    finally:
        plt.close(fig)
