"""Benchmark: speed against accuracy of the Allan estimators and noise-term fits (issue #9 §2).

x = compute time of an estimator + fit on a 6-axis record (3 h × 800 Hz by default), measured
on that record (the ``allan.m`` double loop on a fraction, extrapolated linearly in its number of
inner-loop steps); y = error of N, B, K against the generator's truth (:mod:`imulog.simnoise`),
median and spread over ``--seeds`` one-axis records of the same length per scene, and the width
of the stated 68 % interval where a method states one (the project's fit).

Writes a Markdown section (``--out``), PNG figures (``--figures``) and the numbers as JSON next
to the section (same name, ``.json``). ``make bench`` puts the section into docs/bench.md.
``--quick``: a 15-minute record and 3 seeds (the CI smoke check; its times mean nothing).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import baselines as bl
from imulog import allan, analysis, noise
from imulog.series import from_array
from imulog.simnoise import simulate

TERMS = ("N", "B", "K")
FITS = ("slope", "lsq5", "fit")
FIT_LABEL = {"slope": "slope lines (IEEE 952 read-offs)",
             "lsq5": "five-term unweighted LSQ on AVAR",
             "fit": "imulog fit_noise (likelihood, selection, profile CI)"}


@dataclasses.dataclass(frozen=True)
class Scene:
    """A truth: coefficients in deg/s units (N deg/√s, B deg/s, K deg/s/√s), bias deg/s."""

    key: str
    title: str
    N: float
    B: float
    K: float
    bias: float = 0.3

    def truth(self, term: str) -> float:
        return float(getattr(self, term))


#: FXAS21002C-class gyro: N = 0.005 deg/√s (0.3 deg/√h; the datasheet headline density is
#: 0.025 deg/s/√Hz), B = 0.002 deg/s (7.2 deg/h), K = 2e-4 deg/s/√s (43 deg/h/√h: its +½ line
#: crosses the flicker floor at τ ≈ 130 s, so a 3 h record shows it over a decade), a 0.3 deg/s
#: zero-rate offset. The second scene has no rate random walk.
SCENES = (Scene("full", "N + B + K", 0.005, 0.002, 2e-4),
          Scene("noK", "N + B, K absent", 0.005, 0.002, 0.0))


@dataclasses.dataclass(frozen=True)
class Estimator:
    key: str
    label: str
    color: str


ESTIMATORS = (
    Estimator("loop", "allan.m double loop (100 pts to T/2)", "#8c564b"),
    Estimator("allantools", "allantools.oadev (10/decade)", "#e377c2"),
    Estimator("numpy10", "imulog OADEV, numpy path (10/decade)", "#7f7f7f"),
    Estimator("nonoverlap", "non-overlapping ADEV (10/decade)", "#d62728"),
    Estimator("oct", "imulog OADEV, octave", "#1f77b4"),
    Estimator("dec10", "imulog OADEV, 10/decade", "#2ca02c"),
    Estimator("dec30", "imulog OADEV, 30/decade", "#17becf"),
    Estimator("pyr8", "partial overlap, stride ≤ m/8 (10/decade)", "#ff7f0e"),
    Estimator("pyr2", "partial overlap, stride ≤ m/2 (10/decade)", "#bcbd22"),
)
EST = {e.key: e for e in ESTIMATORS}
#: The project's default: `imulog analyze` (OADEV at 10/decade + fit_noise).
DEFAULT = ("dec10", "fit")
#: Estimators whose accuracy is that of another one (the same numbers, checked in the run).
SAME_AS = {"allantools": "dec10", "numpy10": "dec10"}


# ---- curves -------------------------------------------------------------------------------------

@dataclasses.dataclass
class Curve:
    """One estimator's ADEV curve of one axis, and what its fits need."""

    tau: np.ndarray
    adev: np.ndarray
    m: np.ndarray
    kind: str  # EDF kind for baselines.edf_for
    levels: list | None = None
    fit: object | None = None  # set when the project's analyze() made the curve and its fit


def grid_m(key: str, n: int) -> np.ndarray:
    if key == "oct":
        return allan.octave_grid(n)
    if key == "dec30":
        return allan.log_grid(n, 30)
    if key == "loop":
        return bl.allan_m_grid(n)
    return allan.log_grid(n, 10)


def curve(key: str, x: np.ndarray, rate: float, theta: np.ndarray, with_fit: bool) -> Curve:
    """The curve of estimator ``key`` for one axis ``x`` (θ its phase). With ``with_fit`` the
    kernel grids are analysed by the product's own ``analyze()`` (its curve and its fit)."""
    n = x.shape[0]
    m = grid_m(key, n)
    if key in ("oct", "dec10", "dec30"):
        if with_fit:
            ax = analysis.analyze(from_array(x, rate, label="x"), taus=m / rate)[0][0]
            return Curve(ax.adev.tau_s, ax.adev.adev, ax.adev.m, "overlapping", fit=ax.fit)
        r = allan.oadev_phase(theta, rate, m)
        return Curve(r.tau_s, r.adev, r.m, "overlapping")
    if key == "loop":  # the loop's sums, computed fast: θ = cumsum/fs, no leading 0, mean kept
        th = np.cumsum(x) / rate
        r = allan.oadev_phase(th, rate, m)
        return Curve(r.tau_s, r.adev, r.m, "overlapping")
    if key == "nonoverlap":
        ad, _ = bl.nonoverlapping_adev(theta, rate, m)
        return Curve(m / rate, ad, m, "nonoverlapping")
    if key in ("pyr8", "pyr2"):
        mu, ad, lev = bl.pyramid_adev(theta, rate, m, j=int(key[3:]))
        return Curve(mu / rate, ad, mu, "pyramid", levels=lev)
    raise ValueError(f"no curve for estimator {key!r}")


def project_fit(c: Curve, theta: np.ndarray, n: int, rate: float) -> object:
    if c.fit is not None:
        return c.fit
    edf = bl.edf_for(theta, c.m, c.kind, c.levels)
    return noise.fit_noise(c.tau, c.adev**2, edf, n_samples=n, rate_hz=rate)


def estimates(c: Curve, theta: np.ndarray, n: int, rate: float
              ) -> dict[str, dict[str, tuple[float | None, tuple[float, float] | None, str]]]:
    """fit → term → (value or None, 68 % interval or None, status). Status: 'ok', 'none' (the
    method gives no number) or 'negative' (LSQ coefficient < 0: no real value)."""
    out: dict[str, dict] = {}
    rd = noise.slope_readings(c.tau, c.adev)
    out["slope"] = {t: (rd[t].value, None, "ok" if rd[t].value is not None else "none")
                    for t in TERMS}
    co = bl.lsq5(c.tau, c.adev)
    out["lsq5"] = {t: ((math.sqrt(co[t]), None, "ok") if co[t] > 0 else (None, None, "negative"))
                   for t in TERMS}
    # all five LSQ coefficients: which came out negative (no real coefficient: absurd)
    out["lsq5"]["negative"] = [t for t in bl.LSQ_TERMS if co[t] < 0]
    f = project_fit(c, theta, n, rate)
    out["fit"] = {t: ((f.terms[t].value, f.terms[t].ci68, "ok") if f.terms[t].identified
                      else (None, None, "none")) for t in TERMS}
    return out


# ---- timing -------------------------------------------------------------------------------------

def timed(fn: Callable[[], object], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def est_runner(key: str, X: np.ndarray, rate: float) -> Callable[[], object]:
    """A call computing estimator ``key``'s ADEV of every axis of X (the timed work)."""
    n = X.shape[0]
    m = grid_m(key, n)
    if key in ("oct", "dec10", "dec30"):
        return lambda: allan.oadev(X, rate, m)
    if key == "numpy10":
        return lambda: allan.oadev(X, rate, m, backend="numpy")
    if key == "allantools":
        import allantools

        return lambda: [allantools.oadev(X[:, k], rate=rate, data_type="freq", taus=m / rate)
                        for k in range(X.shape[1])]

    def per_axis() -> list[Curve]:
        return [curve(key, X[:, k], rate, allan.phase(X[:, k], rate), False)
                for k in range(X.shape[1])]
    return per_axis


def time_loop(X: np.ndarray, rate: float, frac_n: int) -> dict[str, float]:
    """The double loop on the first ``frac_n`` samples of all axes; seconds per inner step, the
    extrapolation to the whole record, and its agreement with the fast equivalent."""
    xf = np.ascontiguousarray(X[:frac_n])
    mf = bl.allan_m_grid(frac_n)
    t, c = time.perf_counter(), time.process_time()
    out = bl.allan_m_loop(xf, rate, mf)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    ref = np.column_stack([allan.oadev_phase(np.cumsum(xf[:, k]) / rate, rate, mf).adev
                           for k in range(xf.shape[1])])
    steps_f = bl.allan_m_terms(frac_n, mf)
    steps = bl.allan_m_terms(X.shape[0], bl.allan_m_grid(X.shape[0]))
    return {"frac_n": frac_n, "frac_s": dt, "steps_frac": steps_f, "steps": steps,
            "s_per_step": dt / steps_f, "extrapolated_s": dt / steps_f * steps,
            "extrapolated_cpu_s": dc / steps_f * steps,
            "max_rel_diff": float(np.max(np.abs(out / ref - 1)))}


def run_timing(a: argparse.Namespace, n: int, scene: Scene) -> dict:
    """Compute times on the 6-axis record: every estimator, every fit of its 6 curves and the
    project's analyze(), in interleaved rounds (so that the load of a shared machine hits them
    alike; allantools and the likelihood fits in one round of three)."""
    rate = a.rate
    X = np.empty((n, 6))
    for k in range(6):
        X[:, k] = simulate(n, rate, N=scene.N, B=scene.B, K=scene.K, bias=scene.bias,
                           seed=10_000 + k)
    ests = [e.key for e in ESTIMATORS if e.key != "loop"]
    if not a.have_allantools:
        ests.remove("allantools")
    ser = from_array(X, rate, label="bench")
    # each estimator's 6 curves (made once: the fits are timed on them; θ is made again inside
    # the likelihood fit's time, which needs it for the EDF's noise identification)
    curves = {k: [curve(SAME_AS.get(k, k), X[:, j], rate, allan.phase(X[:, j], rate), False)
                  for j in range(6)] for k in [e.key for e in ESTIMATORS]}
    jobs: dict[str, tuple[Callable[[], object], int]] = {}
    for k in ests:
        jobs[f"est/{k}"] = (est_runner(k, X, rate), 3 if k == "allantools" else 1)
    for k, cs in curves.items():
        jobs[f"fit/{k}/slope"] = (lambda cs=cs: [noise.slope_readings(c.tau, c.adev)
                                                 for c in cs], 1)
        jobs[f"fit/{k}/lsq5"] = (lambda cs=cs: [bl.lsq5(c.tau, c.adev) for c in cs], 1)
        jobs[f"fit/{k}/fit"] = (
            lambda cs=cs: [project_fit(c, allan.phase(X[:, j], rate), n, rate)
                           for j, c in enumerate(cs)], 3)
    for k in ("oct", "dec10", "dec30"):
        mk = grid_m(k, n)
        jobs[f"analyze/{k}"] = (lambda m=mk: analysis.analyze(ser, taus=m / rate), 1)
    # the product's default call (per_decade=10, no explicit τ): the marked point
    jobs["analyze/default"] = (lambda: analysis.analyze(ser), 1)
    runs: dict[str, list[float]] = {k: [] for k in jobs}
    cpu: dict[str, list[float]] = {k: [] for k in jobs}
    load0 = os.getloadavg()[0]
    for rep in range(a.repeat):
        for k, (fn, every) in jobs.items():
            if rep % every == 0:
                c = time.process_time()
                runs[k] += timed(fn, 1)
                cpu[k].append(time.process_time() - c)
    res: dict = {"est": {}, "fit": {}, "analyze": {}, "load": [load0, os.getloadavg()[0]],
                 "cpu": {"est": {}, "fit": {}, "analyze": {}}}
    for k, v in runs.items():
        group, name = k.split("/", 1)
        res[group][name] = v
        res["cpu"][group][name] = cpu[k]
    res["loop"] = time_loop(X, rate, a.loop_samples)
    res["est"]["loop"] = [res["loop"]["extrapolated_s"]]
    res["cpu"]["est"]["loop"] = [res["loop"]["extrapolated_cpu_s"]]
    # agreement of the estimators whose accuracy is taken from another's numbers
    m10 = grid_m("dec10", n)
    c_ref = allan.oadev(X[:, :1], rate, m10).adev[:, 0]
    agree = {"numpy10": float(np.max(np.abs(
        allan.oadev(X[:, :1], rate, m10, backend="numpy").adev[:, 0] / c_ref - 1)))}
    if a.have_allantools:
        import allantools

        _, dev, _, _ = allantools.oadev(X[:, 0], rate=rate, data_type="freq", taus=m10 / rate)
        agree["allantools"] = float(np.max(np.abs(dev / c_ref - 1)))
    res["agree"] = agree
    return res


def total_time(t: dict, est: str, fit: str, agg: Callable[[list[float]], float] = min
               ) -> float:
    """Seconds for estimator + fit on the 6-axis record, the fastest round of each (``agg``
    picks another statistic); the project's kernel grids with fit_noise: analyze() end to end,
    which shares θ between its steps."""
    if fit == "fit" and est in ("oct", "dec10", "dec30"):
        return agg(t["analyze"]["default" if est == "dec10" else est])
    return agg(t["est"][est]) + agg(t["fit"][f"{est}/{fit}"])


# ---- accuracy -----------------------------------------------------------------------------------

def run_accuracy(a: argparse.Namespace, n: int) -> dict:
    """scene → est → fit → term → list over seeds of [value|None, ci68|None, status]."""
    out: dict = {}
    own = [e.key for e in ESTIMATORS if e.key not in SAME_AS]
    for sc in SCENES:
        per: dict = {k: {f: {t: [] for t in TERMS} for f in FITS} for k in own}
        for k in own:
            per[k]["lsq5"]["negative"] = []
        for seed in range(a.seeds):
            x = simulate(n, a.rate, N=sc.N, B=sc.B, K=sc.K, bias=sc.bias,
                         seed=1000 * (SCENES.index(sc) + 1) + seed)
            theta = allan.phase(x, a.rate)
            for k in own:
                c = curve(k, x, a.rate, theta, True)
                for f, d in estimates(c, theta, n, a.rate).items():
                    for t, v in d.items():
                        if t == "negative":
                            per[k][f][t].append(v)
                            continue
                        per[k][f][t].append([v[0], list(v[1]) if v[1] else None, v[2]])
            print(f"bench_speedacc: scene {sc.key} seed {seed} done", file=sys.stderr)
        for k, src in SAME_AS.items():
            per[k] = per[src]
        out[sc.key] = per
    return out


def summary(vals: list, truth: float) -> dict:
    """Median and 16–84 % range of |relative error| over seeds (missing = no usable number:
    counted, and as an infinite error in the quantiles), signed median, interval width and
    coverage."""
    n = len(vals)
    given = [v for v in vals if v[0] is not None]
    out: dict = {"n": n, "given": len(given),
                 "negative": sum(1 for v in vals if v[2] == "negative")}
    if truth == 0.0:
        return out
    e = np.array([abs(v[0] / truth - 1) if v[0] is not None else np.inf for v in vals])
    out["med_abs"] = float(np.median(e))
    out["p16"], out["p84"] = (float(np.quantile(e, q, method="inverted_cdf"))
                              for q in (0.16, 0.84))
    if given:
        out["med_signed"] = float(np.median([v[0] / truth - 1 for v in given]))
    ci = [v[1] for v in given if v[1] is not None]
    if ci:
        out["ci_half"] = float(np.median([(hi - lo) / 2 / truth for lo, hi in ci]))
        out["coverage"] = sum(1 for lo, hi in ci if lo <= truth <= hi) / len(ci)
    return out


def worst(per_fit: dict, scene: Scene) -> dict:
    """Per seed the worst |relative error| of N, B, K (missing: infinite); median, 16–84 %."""
    e = np.max(np.array([[abs(v[0] / scene.truth(t) - 1) if v[0] is not None else np.inf
                          for v in per_fit[t]] for t in TERMS]), axis=0)
    return {"med_abs": float(np.median(e)),
            "p16": float(np.quantile(e, 0.16, method="inverted_cdf")),
            "p84": float(np.quantile(e, 0.84, method="inverted_cdf"))}


# ---- figures ------------------------------------------------------------------------------------

MARKER = {"slope": "^", "lsq5": "D", "fit": "o"}


def pareto_front(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Points no other point beats in both time and error (finite ones), by time."""
    front, best = [], math.inf
    for x, y in sorted(p for p in pts if math.isfinite(p[1])):
        if y < best:
            front.append((x, y))
            best = y
    return front


def figure_pareto(path: Path, stats: dict, times: dict, footer: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    sc = SCENES[0]
    fig, axs = plt.subplots(2, 2, figsize=(13, 10), sharex=True)
    panels = [(t, f"{t} (truth {sc.truth(t):g} {UNIT[t]})") for t in TERMS] + \
             [("worst", "worst of N, B, K per seed")]
    ests = [e.key for e in ESTIMATORS if e.key in times["est"]]
    for ax, (term, name) in zip(axs.flat, panels, strict=True):
        pts, finite = [], []
        for k in ests:
            for f in FITS:
                s = stats["full"][k][f][term] if term != "worst" else stats["worst"][k][f]
                finite += [v for v in (s["med_abs"], s["p84"]) if math.isfinite(v)]
        top = max(finite) * 3 if finite else 1.0
        for k in ests:
            for f in FITS:
                s = stats["full"][k][f][term] if term != "worst" else stats["worst"][k][f]
                x = total_time(times, k, f)
                y = s["med_abs"] if math.isfinite(s["med_abs"]) else top
                lo, hi = s["p16"], min(s["p84"], top)
                ext = k == "loop"
                ax.errorbar([x], [y], yerr=[[y - min(lo, y)], [max(hi, y) - y]],
                            fmt=MARKER[f], color=EST[k].color, ms=8, capsize=0,
                            mfc="none" if ext else EST[k].color, alpha=0.9)
                if "ci_half" in s and term != "worst":
                    ax.plot([x, x], [y, s["ci_half"]], ":", color=EST[k].color, lw=1)
                    ax.plot([x], [s["ci_half"]], "_", color=EST[k].color, ms=14, mew=2)
                pts.append((x, s["med_abs"]))
                if (k, f) == DEFAULT:
                    ax.plot([x], [y], "*", ms=24, mfc="none", mec="k", mew=1.5)
                    ax.annotate("project default\n(imulog analyze)", (x, y),
                                textcoords="offset points", xytext=(12, -22), fontsize=8)
        fr = pareto_front(pts)
        if fr:
            ax.step([p[0] for p in fr], [p[1] for p in fr], where="post", color="k", lw=0.8,
                    alpha=0.5, zorder=0)
        if any(not math.isfinite(p[1]) for p in pts):
            ax.axhline(top, color="0.8", lw=0.8, zorder=0)
            ax.annotate("↑ no number (or a negative one) in at least half the seeds",
                        (0.01, top), xycoords=("axes fraction", "data"),
                        textcoords="offset points", xytext=(0, 4), fontsize=7, color="0.4")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(name, fontsize=10, pad=14)
        ax.set_ylabel("|relative error|: median, bar 16–84 % of seeds")
        ax.grid(True, which="both", alpha=0.25)
    for ax in axs[1]:
        ax.set_xlabel(f"compute time, s, for {title} (estimator + fit; fastest round)")
    handles = [Line2D([], [], color=e.color, marker="s", ls="", label=e.label)
               for e in ESTIMATORS if e.key in ests]
    handles += [Line2D([], [], color="k", marker=MARKER[f], ls="", mfc="none",
                       label=FIT_LABEL[f]) for f in FITS]
    handles += [Line2D([], [], color="k", marker="_", ls=":", ms=14, mew=2,
                       label="half-width of the stated 68 % interval (median)"),
                Line2D([], [], color="k", lw=0.8, alpha=0.5, label="Pareto front"),
                Line2D([], [], color="#8c564b", marker="s", mfc="none", ls="",
                       label="hollow: time extrapolated from a fraction of the record")]
    fig.legend(handles=handles, loc="upper center", ncol=3, fontsize=8, frameon=False)
    fig.text(0.01, 0.005, footer, fontsize=7, color="0.3")
    fig.tight_layout(rect=(0, 0.02, 1, 0.88))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_absent(path: Path, stats: dict, ests: list[str], footer: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(12, 5.8))
    for ax, (sk, ttl, val) in zip(axs, (
            ("noK", "K absent: seeds with a number for K (wrong)",
             lambda s: s["K"]["given"]),
            ("anymiss", "all present: seeds missing N, B or K",
             lambda s: s)), strict=True):
        grid = np.array([[val(stats[sk][k][f]) for f in FITS] for k in ests], dtype=float)
        nseed = stats["full"][ests[0]]["fit"]["N"]["n"]
        ax.imshow(grid / nseed, cmap="Reds", vmin=0, vmax=1, aspect="auto")
        for i in range(len(ests)):
            for j in range(len(FITS)):
                ax.text(j, i, f"{int(grid[i, j])}/{nseed}", ha="center", va="center",
                        fontsize=8, color="w" if grid[i, j] > nseed / 2 else "k")
        ax.set_xticks(range(len(FITS)), ["slope lines", "5-term LSQ", "fit_noise"])
        ax.set_yticks(range(len(ests)), [EST[k].label for k in ests], fontsize=8)
        ax.set_title(ttl, fontsize=10)
    fig.text(0.01, 0.005, footer, fontsize=7, color="0.3")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


UNIT = {"N": "deg/√s", "B": "deg/s", "K": "deg/s/√s"}


# ---- page ---------------------------------------------------------------------------------------

def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{cpu}, {platform.machine()}, {os.cpu_count()} CPUs, Python "
            f"{platform.python_version()}, numpy {np.__version__}")


def fmt_e(s: dict, key: str, pct: bool = True) -> str:
    v = s.get(key)
    if v is None:
        return "–"
    if not math.isfinite(v):
        return "∞"
    return f"{100 * v:.2g} %" if pct else f"{v:.2g}"


def page(a: argparse.Namespace, n: int, stats: dict, times: dict, figs: list[str],
         cmd: str, mach: str) -> str:
    hours = n / a.rate / 3600
    sc, sk = SCENES
    ests = [e.key for e in ESTIMATORS if e.key in times["est"]]
    lp = times["loop"]
    L = [
        "## Analysis: speed against accuracy of the estimators and fits",
        "",
        f"Command: `{cmd}`",
        "",
        f"Machine: {mach}.",
        "",
        (f"Truth (`imulog.simnoise`, flicker by the Kasdin–Walter filter): scene *{sc.title}*: "
         f"N = {sc.N:g} deg/√s, B = {sc.B:g} deg/s, K = {sc.K:g} deg/s/√s, a {sc.bias:g} deg/s "
         f"offset (an FXAS21002C-class gyro axis); scene *{sk.title}*: the same without K. "
         f"Accuracy: {a.seeds} seeded one-axis records of {hours:g} h × {a.rate:g} Hz per scene "
         "(per-axis accuracy: the axes of a 6-axis record are independent records of this "
         "kind); error = estimate/truth − 1. Time: a 6-axis record of the same length "
         f"({n} samples per axis, float64), {a.repeat} interleaved rounds of every "
         "estimator, fit and `analyze()` call (allantools and the likelihood fits of the "
         "other estimators' curves: one round in three); the chart's time is the fastest "
         "round (the cost without contention), the table gives it and the median. The "
         "CPU s: the least CPU time of the process over the rounds (all threads; less sensitive "
         "to other jobs than wall time; up to twice the wall time of the two-thread kernel). The "
         "machine is shared with other jobs (1-minute load average "
         f"{times['load'][0]:.1f} at the start of the timing, {times['load'][1]:.1f} at its "
         "end, on 2 CPUs): compare ratios, not seconds. The `allan.m` double loop (pure "
         "Python, vectorised across the 6 axes only) ran on the first "
         f"{lp['frac_n']} samples ({lp['frac_s']:.1f} s for {lp['steps_frac']} inner steps, "
         f"{lp['s_per_step'] * 1e6:.2f} µs each) and is extrapolated linearly in its number of "
         f"inner steps, Σ(n − 2m) = {lp['steps']:.3g} for the whole record: "
         f"**{lp['extrapolated_s']:.3g} s**, an extrapolation (hollow markers). Its numbers "
         f"equal the overlapping estimator on θ = cumsum(Ω)/fs to {lp['max_rel_diff']:.1e}; "
         "its accuracy is computed with that equivalent. allantools and the numpy path give "
         "the kernel's numbers on the same grid (max relative difference "
         + ", ".join(f"{k} {v:.1e}" for k, v in times["agree"].items())
         + "), so their accuracy is the kernel's at 10/decade. Fit times include making θ for "
         "the EDF's noise identification; the project's grids with `fit_noise` are timed as "
         "`analyze()` end to end (ADEV, α, EDF, intervals, fit, readings). Spread: 16–84 % of "
         "seeds; a missing or negative value counts as an infinite error."),
        "",
        *[f"![{f}](figures/{f})" for f in figs],
        "",
        ("| estimator | fit | time s, 6 axes: fastest (median) | CPU s | N median (16–84 %) | B median (16–84 %) "
         "| K median (16–84 %) | stated 68 % half-width / coverage | no number (N,B,K) | K printed "
         "when absent |"),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k in ests:
        for f in FITS:
            s = stats["full"][k][f]
            cells = [f"{fmt_e(s[t], 'med_abs')} ({fmt_e(s[t], 'p16')}–{fmt_e(s[t], 'p84')})"
                     for t in TERMS]
            ci = "; ".join(f"{t} ±{fmt_e(s[t], 'ci_half')} / {100 * s[t]['coverage']:.0f} %"
                           for t in TERMS if "ci_half" in s[t]) or "none stated"
            miss = ",".join(str(s[t]["n"] - s[t]["given"]) for t in TERMS)
            neg = sum(s[t]["negative"] for t in TERMS)
            if neg:
                miss += f" ({neg} negative)"
            absent = stats["noK"][k][f]["K"]
            mark = " **(default)**" if (k, f) == DEFAULT else ""
            tt = (f"{total_time(times, k, f):.3g} "
                  f"({total_time(times, k, f, statistics.median):.3g})")
            L.append(f"| {EST[k].label}{mark} | {f} | {tt} | "
                     f"{total_time(times['cpu'], k, f):.3g} | {' | '.join(cells)} | "
                     f"{ci} | {miss} | {absent['given']}/{absent['n']} |")
    L += ["", ("Five-term unweighted LSQ: records (of "
               f"{a.seeds}) with a negative coefficient — no real value, the fit traded one "
               "term against another — among Q, N, B, K, R (truth Q = R = 0):"), "",
          "| estimator | " + " | ".join(f"{sc_.title}: any (Q,N,B,K,R)" for sc_ in SCENES)
          + " |", "|---|" + "---|" * len(SCENES)]
    for k in ests:
        cells = []
        for sc_ in SCENES:
            g = stats["lsq5_negative"][sc_.key][k]
            cells.append(f"{g['any']} ({','.join(str(g[t]) for t in bl.LSQ_TERMS)})")
        L.append(f"| {EST[k].label} | {' | '.join(cells)} |")
    d = stats["full"][DEFAULT[0]][DEFAULT[1]]
    L += ["", (f"Default (`imulog analyze`: OADEV at 10/decade, `fit_noise`): "
               f"{total_time(times, *DEFAULT):.2f} s for the 6 axes (fastest round; median "
               f"{total_time(times, *DEFAULT, statistics.median):.2f} s); median |error| N "
               f"{fmt_e(d['N'], 'med_abs')}, B {fmt_e(d['B'], 'med_abs')}, K "
               f"{fmt_e(d['K'], 'med_abs')}; K identified when absent in "
               f"{stats['noK'][DEFAULT[0]][DEFAULT[1]]['K']['given']} of {a.seeds} records. "
               "docs/methods.md reads this chart: which to choose and where each breaks."), ""]
    return "\n".join(L)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="Markdown section to write")
    ap.add_argument("--figures", default=str(Path(__file__).resolve().parents[1] / "docs"
                                              / "figures"), help="directory for the PNGs")
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=800.0)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--loop-samples", type=int, default=20000,
                    help="samples the allan.m double loop is timed on")
    ap.add_argument("--quick", action="store_true",
                    help="15 min record, 3 seeds, 1 run (CI smoke check)")
    a = ap.parse_args()
    if a.quick:
        a.hours, a.seeds, a.repeat, a.loop_samples = 0.25, 3, 1, 1500
    if a.seeds < 2 or a.repeat < 1 or a.hours <= 0 or a.rate <= 0:
        ap.error("need --seeds >= 2, --repeat >= 1, --hours > 0 and --rate > 0")
    try:
        import allantools  # noqa: F401

        a.have_allantools = True
    except ImportError:
        if not a.quick:
            raise SystemExit("bench_speedacc: allantools is missing (pip install -e "
                             "'host[benchmark]'; make bench does)") from None
        a.have_allantools = False
    n = round(a.hours * 3600 * a.rate)
    figdir = Path(a.figures)
    figdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    times = run_timing(a, n, SCENES[0])
    acc = run_accuracy(a, n)
    stats = {sc.key: {k: {f: {t: summary(acc[sc.key][k][f][t], sc.truth(t)) for t in TERMS}
                          for f in FITS} for k in acc[sc.key]} for sc in SCENES}
    # LSQ: seeds with at least one negative coefficient among the five, and per term
    stats["lsq5_negative"] = {
        sc.key: {k: {"any": sum(1 for v in acc[sc.key][k]["lsq5"]["negative"] if v),
                     **{t: sum(1 for v in acc[sc.key][k]["lsq5"]["negative"] if t in v)
                        for t in bl.LSQ_TERMS}} for k in acc[sc.key]} for sc in SCENES}
    stats["worst"] = {k: {f: worst(acc["full"][k][f], SCENES[0]) for f in FITS}
                      for k in acc["full"]}
    stats["anymiss"] = {k: {f: sum(any(acc["full"][k][f][t][i][0] is None for t in TERMS)
                                   for i in range(a.seeds)) for f in FITS}
                        for k in acc["full"]}
    cmd = "make bench  (" + " ".join([os.path.basename(sys.executable), *sys.argv]) + ")"
    mach = machine()
    day = datetime.date.today().isoformat()
    footer = f"made by: {cmd} · machine: {mach} · {day}"
    title = f"{n / a.rate / 3600:g} h × {a.rate:g} Hz × 6 axes"
    figs = ["speedacc-pareto.png", "speedacc-absent.png"]
    if a.quick:
        figs = [f.replace(".png", "-quick.png") for f in figs]
    figure_pareto(figdir / figs[0], stats, times, footer, title)
    ests = [e.key for e in ESTIMATORS if e.key in times["est"]]
    figure_absent(figdir / figs[1], stats, ests, footer)
    text = page(a, n, stats, times, figs, cmd, mach)
    out = Path(a.out)
    out.write_text(text, encoding="utf-8")
    json_path = out.with_suffix(".json")
    json_path.write_text(json.dumps({"command": cmd, "machine": mach, "n": n, "rate": a.rate,
                                     "seeds": a.seeds, "figures": figs, "times": times,
                                     "stats": stats, "raw": acc},
                                    default=float, allow_nan=True), encoding="utf-8")
    print(text)
    print(f"bench_speedacc: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
