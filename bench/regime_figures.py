"""Figures of docs/methods.md, "Where each method breaks": each method on the failure regime
that breaks it, against the known truth.

Three PNG files (``--out``, default docs/figures):

- ``regime-oadev.png``: the OADEV estimator. (a) float32 samples with a bias 10⁴ times the
  noise: the relative error of the project's ADEV and of a float32 running sum, against the
  same samples in extended precision; (b) a record with twelve gaps of up to 30 s: gap-aware
  and interpolated ADEV against the truth, with the gap-aware 95 % intervals.
- ``regime-fit.png``: the noise fit. (a) a Gauss–Markov hump read without and with the
  Gauss–Markov candidates; (b) a temperature ramp too weak for the temperature check: the
  N + K and N + R models both follow the curve; (c) an undithered angle quantiser coarser than
  the noise: the white-phase Q + N model the fit keeps, and the curve.
- ``regime-checks.png``: the checks. (a) the white-noise σ of the window means of quantised
  samples, plain and grouped median, against the truth; (b) the white level of rounded noise
  against where the bias falls between two counts: why a noise below 0.6 counts is flagged.

Seeded and deterministic; about half a minute. Every figure names this command and the
machine it ran on. Run: ``python bench/regime_figures.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
from dataclasses import replace
from pathlib import Path
from statistics import NormalDist

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from imulog import allan
from imulog import validity as V
from imulog.analysis import MIN_NOISE_COUNTS, analyze
from imulog.noise import basis, fit_noise
from imulog.series import Series, from_array
from imulog.simnoise import simulate, theory_avar

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180.0
LSB = 0.0078125 * DEG  # FXAS21002C count at 250 dps, rad/s
N_GYRO = 0.025 * DEG  # rad/s·√s
B_GYRO = 0.006 * DEG  # rad/s
K_GYRO = 1e-4 * DEG  # rad/s/√s
RATE = 100.0


def _footer(fig: plt.Figure, args: list[str]) -> None:
    cmd = " ".join(["python", "bench/regime_figures.py", *args])
    where = (f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()} "
             f"{platform.release()}, Python {platform.python_version()}, numpy {np.__version__}")
    fig.text(0.01, 0.005, f"made by: {cmd}    machine: {where}", fontsize=7, color="0.35")


def _counts(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x / LSB), -32768, 32767).astype(np.int16)


def _series(counts: np.ndarray, runs: np.ndarray | None = None, missing: int = 0) -> Series:
    s = from_array(counts, RATE, label="regime", scale=LSB, unit="rad/s")
    if runs is None:
        return s
    return replace(s, runs=runs, policy="aware", gaps=runs.shape[0] - 1,
                   samples_missing=missing)


def _loglog(ax: plt.Axes, title: str, ylabel: str = "ADEV (°/s)") -> None:
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("τ (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)


# ---------------------------------------------------------------------------------------------
# OADEV


def oadev_figure(out: Path, args: list[str]) -> None:
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    # (a) float32, bias 10⁴ σ
    n = 60_000
    sigma = 1e-3 * math.sqrt(RATE)
    x = simulate(n, RATE, N=1e-3, B=2e-4, seed=1)
    x32 = (x - x.mean() + 1e4 * sigma).astype(np.float32)
    m = allan.log_grid(n)
    _, theta, mean = next(allan.phases(x32[:, None], RATE))
    xl = x32.astype(np.longdouble) - np.longdouble(mean)
    ref = np.asarray(np.concatenate(([0], np.cumsum(xl))) / np.longdouble(RATE), np.float64)
    exact = allan.oadev_phase(ref, RATE, m).adev
    good = allan.oadev_phase(theta, RATE, m).adev
    naive = np.concatenate(([0.0], np.cumsum(x32, dtype=np.float32))).astype(np.float64) / RATE
    bad = allan.oadev_phase(naive, RATE, m).adev
    tau = m / RATE
    a.plot(tau, np.abs(good / exact - 1) + 1e-17, "o-", ms=3,
           label="imulog (mean removed, float64 blocks + TwoSum)")
    a.plot(tau, np.abs(bad / exact - 1), "s-", ms=3, label="float32 running sum of the samples")
    a.axhline(np.finfo(np.float64).eps, color="0.5", ls=":", lw=1)
    a.text(tau[0], np.finfo(np.float64).eps * 1.5, "float64 ε", fontsize=7, color="0.4")
    _loglog(a, "(a) float32 samples, bias = 10⁴ × the noise of one sample (10 min, 100 Hz)",
            "|ADEV / exact − 1|")
    a.legend(fontsize=7)
    # (b) gaps
    rng = np.random.default_rng(3)
    span = 60_000
    seq = np.arange(span)
    cuts = np.sort(rng.choice(np.arange(1000, span - 1000), 12, replace=False))
    for c, k in zip(cuts, rng.integers(1, 3001, 12), strict=True):
        seq[c:] += k
    full = simulate(int(seq[-1]) + 1, RATE, N=N_GYRO, B=B_GYRO, K=K_GYRO, seed=3)
    counts = _counts(full[seq])
    brk = np.flatnonzero(np.diff(seq) != 1) + 1
    runs = np.column_stack((np.concatenate(([0], brk)), np.concatenate((brk, [span]))))
    (aware,), _ = analyze(_series(counts[:, None], runs, int(seq[-1]) + 1 - span))
    filled = np.interp(np.arange(seq[-1] + 1), seq, counts.astype(np.float64))
    (interp,), _ = analyze(_series(filled[:, None]))
    ad = aware.adev
    truth = np.sqrt(theory_avar(ad.tau_s, N=N_GYRO, B=B_GYRO, K=K_GYRO)
                    + LSB**2 / 12 / RATE / ad.tau_s)
    b.fill_between(ad.tau_s, ad.ci95[0] / DEG, ad.ci95[1] / DEG, alpha=0.25,
                   label="gap-aware, 95 % interval")
    b.plot(ad.tau_s, ad.adev / DEG, "o", ms=3, label="gap-aware (default)")
    b.plot(interp.adev.tau_s, interp.adev.adev / DEG, "s", ms=3,
           label=f"interpolated ({100 * (seq[-1] + 1 - span) / (seq[-1] + 1):.2g} % made up)")
    b.plot(ad.tau_s, truth / DEG, "k-", lw=1, label="truth")
    _loglog(b, "(b) 12 gaps of up to 30 s in 10 min: the gaps check warns either way")
    b.legend(fontsize=7)
    _footer(fig, args)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(out / "regime-oadev.png", dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# The noise fit


def _curve(ax: plt.Axes, aa, label: str = "ADEV, 95 % interval") -> None:
    ad = aa.adev
    ax.errorbar(ad.tau_s, ad.adev / DEG, yerr=[(ad.adev - ad.ci95[0]) / DEG,
                                                (ad.ci95[1] - ad.adev) / DEG],
                fmt="o", ms=3, lw=0.8, color="C0", label=label)


def fit_figure(out: Path, args: list[str]) -> None:
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.6))
    # (a) a Gauss–Markov hump, no flicker
    n = 360_000
    gm = (0.01 * DEG, 20.0)
    x = simulate(n, RATE, N=N_GYRO, gm=gm, seed=70)
    (plain,), _ = analyze(_series(_counts(x)[:, None]))
    (with_gm,), _ = analyze(_series(_counts(x)[:, None]), gauss_markov=True)
    tau = plain.adev.tau_s
    _curve(a, plain)
    a.plot(tau, np.sqrt(theory_avar(tau, N=N_GYRO, gm=gm)) / DEG, "k-", lw=1, label="truth")
    a.plot(tau, np.sqrt(plain.fit.model_avar(tau)) / DEG, "--", color="C3",
           label=f"fit without GM: {'+'.join(plain.fit.selected)}")
    a.plot(tau, np.sqrt(with_gm.fit.model_avar(tau)) / DEG, "-.", color="C2",
           label=f"fit with --gauss-markov: {'+'.join(with_gm.fit.selected)}")
    bt = plain.fit.terms["B"]
    a.text(0.03, 0.04, "B: " + ("identified" if bt.identified else
                                "not identified (a Gauss–Markov bias fits better)"),
           transform=a.transAxes, fontsize=7)
    _loglog(a, "(a) Gauss–Markov hump (σ 0.01 °/s, T_c 20 s), no flicker, 1 h")
    a.legend(fontsize=7, loc="upper right")
    # (b) a weak temperature ramp: K or R
    n = 60_000
    t = np.arange(n) / RATE
    x = simulate(n, RATE, N=N_GYRO, B=B_GYRO, K=K_GYRO, seed=1000) \
        + 0.02 * DEG * 10.0 * t / 600.0
    (aa,), _ = analyze(_series(_counts(x)[:, None]))
    ad = aa.adev
    r_true = 0.02 * DEG * 10.0 / 600.0
    _curve(b, aa)
    b.plot(ad.tau_s, np.sqrt(theory_avar(ad.tau_s, N=N_GYRO, B=B_GYRO, K=K_GYRO, R=r_true)
                             + LSB**2 / 12 / RATE / ad.tau_s) / DEG, "k-", lw=1,
           label="truth (ramp R = tempco · dT/dt)")
    for terms, style, colour in ((("N", "K"), "--", "C3"), (("N", "R"), "-.", "C2")):
        f = fit_noise(ad.tau_s, ad.adev**2, ad.edf, n_samples=n, rate_hz=RATE, terms=terms)
        k = terms[1]
        tk = f.terms[k]
        lab = (f"{'+'.join(f.selected)} (deviance {f.deviance:.3g})"
               + (f": {k} 95 % [{tk.ci95[0]:.2g}, {tk.ci95[1]:.2g}]" if tk.identified else ""))
        b.plot(ad.tau_s, np.sqrt(f.model_avar(ad.tau_s)) / DEG, style, color=colour, label=lab)
    b.text(0.03, 0.04, f"selected: {'+'.join(aa.fit.selected)}; true K {K_GYRO:.2g}, "
           f"true R {r_true:.2g} (rad/s units)", transform=b.transAxes, fontsize=7)
    _loglog(b, "(b) 10 °C ramp, tempco 0.02 °/s/°C (below the check's power), 10 min")
    b.legend(fontsize=7, loc="upper center")
    # (c) an undithered coarse angle quantiser
    x = simulate(n, RATE, N=0.004 * DEG, bias=-0.2 * DEG, seed=1)
    step = 20 * LSB / RATE
    th = np.concatenate(([0.0], np.cumsum(x) / RATE))
    rate = np.diff(np.rint(th / step)) * step * RATE
    (aa,), _ = analyze(_series(_counts(rate)[:, None]))
    ad = aa.adev
    q_true = step / math.sqrt(12.0)
    _curve(c, aa)
    c.plot(ad.tau_s, np.sqrt(theory_avar(ad.tau_s, Q=q_true, N=0.004 * DEG)) / DEG, "k-",
           lw=1, label="white-phase model at the true Q = step/√12")
    c.plot(ad.tau_s, np.sqrt(aa.fit.model_avar(ad.tau_s)) / DEG, "--", color="C3",
           label=f"fit: {'+'.join(aa.fit.selected)}"
                 + ("" if not aa.warnings else " (warned)"))
    for k in ("Q", "N"):
        tk = aa.fit.terms[k]
        if tk.identified:
            truth = q_true if k == "Q" else 0.004 * DEG
            c.plot(ad.tau_s, tk.value * np.sqrt(basis(k, ad.tau_s)) / DEG, ":", lw=0.8,
                   label=f"{k} {tk.value:.3g} [{tk.ci95[0]:.3g}, {tk.ci95[1]:.3g}], "
                         f"truth {truth:.3g}")
    _loglog(c, "(c) delta-angle output, step 4× the noise of one increment, 10 min")
    c.legend(fontsize=7, loc="upper right")
    _footer(fig, args)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(out / "regime-fit.png", dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# The checks


def checks_figure(out: Path, args: list[str]) -> None:
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    # (a) σ of the window means, plain and grouped median
    levels = np.array([0.3, 0.4, 0.5, 0.65, 0.8, 1.0, 1.3, 1.6, 2.0, 3.0, 4.0, 6.0, 10.0])
    plain, grouped = [], []
    for sc in levels:
        rp, rg = [], []
        for seed in range(6):
            c = _counts(simulate(60_000, RATE, N=sc * LSB / math.sqrt(RATE), bias=0.3 * DEG,
                                 seed=seed))
            s = _series(c[:, None])
            g = V.window_grid(s)
            bm = V._block_means(s, 0, g)
            true = float(np.std(bm))  # the block means of white noise are white
            rp.append(V._white_sigma(bm, g) / true)
            rg.append(V._white_sigma(bm, g, LSB / g.block) / true)
        plain.append((min(rp), max(rp)))
        grouped.append((min(rg), max(rg)))
    p, q = np.array(plain), np.array(grouped)
    a.fill_between(levels, p[:, 0], p[:, 1], alpha=0.35, color="C3",
                   label="plain median of |Δ block mean| (before)")
    a.fill_between(levels, q[:, 0], q[:, 1], alpha=0.5, color="C0",
                   label="grouped median (now)")
    a.axhline(1.0, color="k", lw=0.8)
    a.set_xscale("log")
    a.set_xlabel("white noise of one sample (counts)")
    a.set_ylabel("estimated / true σ of a block mean")
    a.set_title("(a) the motion check's noise scale on quantised samples (6 seeds, range)",
                fontsize=9)
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7)
    # (b) the white level of rounded noise against the bias' place between counts
    nd = NormalDist()
    k = np.arange(-40, 41)
    u = np.linspace(0.0, 1.0, 101)
    for sc in (0.2, 0.3, 0.45, 0.6, 1.0):
        ratio = []
        for uu in u:
            cdf = np.array([nd.cdf((kk + 0.5 - uu) / sc) for kk in k])
            pk = np.diff(np.concatenate(([0.0], cdf)))
            mu = float(pk @ k)
            ratio.append(math.sqrt(float(pk @ (k * k)) - mu * mu) / math.sqrt(sc * sc + 1 / 12))
        b.plot(u, ratio, label=f"σ = {sc:g} counts")
    b.axhline(1.0, color="k", lw=0.8)
    b.set_xlabel("where the bias falls between two counts (fraction of a count)")
    b.set_ylabel("σ of the rounded output / √(σ² + 1/12)")
    b.set_title(f"(b) rounded white noise: flagged below {MIN_NOISE_COUNTS:g} counts "
                "(output σ at τ0)", fontsize=9)
    b.grid(True, alpha=0.3)
    b.legend(fontsize=7)
    _footer(fig, args)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(out / "regime-checks.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"),
                    help="folder of the PNG files (default docs/figures)")
    args = list(sys.argv[1:] if argv is None else argv)
    a = ap.parse_args(args)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    shown = [] if Path(a.out).resolve() == (ROOT / "docs" / "figures").resolve() else args
    oadev_figure(out, shown)
    fit_figure(out, shown)
    checks_figure(out, shown)
    print(f"figures: {out}/regime-oadev.png, regime-fit.png, regime-checks.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
