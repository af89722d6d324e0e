"""Benchmark: cost and agreement of the overlapping-ADEV kernels.

Runs the current ``imulog.allan.oadev`` and the previous formulation (time-major (N, K) array,
one temporary per operation, einsum reduction; kept here verbatim as the baseline) side by side,
interleaved, on the same seeded white-noise record, and writes a Markdown table to the file given
by ``--out``. Run through ``make bench``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
import tracemalloc

import numpy as np
from imulog.allan import log_grid, oadev


def oadev_baseline(x: np.ndarray, rate_hz: float, ms: np.ndarray) -> np.ndarray:
    """The estimator as first committed: (N, K) layout, temporaries, einsum."""
    tau0 = 1.0 / rate_hz
    theta = np.empty((x.shape[0] + 1, *x.shape[1:]), dtype=np.float64)
    theta[0] = 0.0
    np.cumsum(x - x.mean(axis=0), axis=0, out=theta[1:])
    theta *= tau0
    n = theta.shape[0]
    adev = np.empty((ms.size, *x.shape[1:]), dtype=np.float64)
    for i, mi in enumerate(ms):
        d = theta[2 * mi :] - 2.0 * theta[mi : n - mi] + theta[: n - 2 * mi]
        tau = mi * tau0
        adev[i] = np.sqrt(np.einsum("i...,i...->...", d, d) / (2.0 * tau * tau * (n - 2 * mi)))
    return adev


def measure(fn, trace: bool) -> tuple[float, float, np.ndarray]:
    """Wall time of one call, its peak traced memory in MiB (0 unless ``trace``), its result.

    Memory is traced in a separate first round only, so tracing costs no timed run anything.
    """
    if trace:
        tracemalloc.start()
    t = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] / 2**20 if trace else 0.0
    if trace:
        tracemalloc.stop()
    return dt, peak, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=800.0)
    ap.add_argument("--axes", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    n = int(a.hours * 3600 * a.rate)
    x = np.random.default_rng(1).standard_normal((n, a.axes))
    ms = log_grid(n + 1, 10)
    runs: dict[str, list[float]] = {"baseline": [], "current": []}
    peaks: dict[str, float] = {}
    results: dict[str, np.ndarray] = {}
    kernels = (("baseline", lambda: oadev_baseline(x, a.rate, ms)),
               ("current", lambda: oadev(x, a.rate, ms).adev))
    for name, fn in kernels:  # untimed round: peak memory and the results
        _, peaks[name], results[name] = measure(fn, trace=True)
    # Timed rounds, the two kernels interleaved so that machine noise hits both alike.
    for _ in range(a.repeat):
        for name, fn in kernels:
            runs[name].append(measure(fn, trace=False)[0])
    med = {k: statistics.median(v) for k, v in runs.items()}
    agree = float(np.max(np.abs(results["current"] / results["baseline"] - 1)))
    tau = ms / a.rate
    theory = np.sqrt(1.0 / a.rate / tau)[:, None]  # unit white noise: sigma * sqrt(tau0 / tau)
    dev = float(np.median(np.abs(results["current"] / theory - 1)))

    cmd = "make bench  (" + " ".join([os.path.basename(sys.executable), *sys.argv]) + ")"
    lines = [
        "## Overlapping ADEV kernel",
        "",
        f"Command: `{cmd}`",
        "",
        (f"Input: seeded unit white noise, {a.axes} axes × {a.hours:g} h × {a.rate:g} Hz "
        f"({n} samples per axis), {ms.size} τ values (10 per decade up to T/4). Machine: "
        f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"numpy {np.__version__}. {a.repeat} runs of each kernel, interleaved; times are wall "
        "clock (this machine is shared, so compare the medians and the ratio, not single runs). "
         "Peak memory: tracemalloc in a separate untimed round."),
        "",
        "| kernel | median s | runs s | peak traced memory MiB |",
        "|---|---|---|---|",
    ]
    for k in ("baseline", "current"):
        lines.append(f"| {k} | {med[k]:.2f} | {', '.join(f'{t:.2f}' for t in runs[k])} "
                     f"| {peaks[k]:.0f} |")
    lines += [
        "",
        (f"Speed-up (baseline / current, medians): **{med['baseline'] / med['current']:.2f}×**. "
        f"Largest relative difference between the two results: {agree:.1e} (rounding order "
         f"only). Median |ADEV / white-noise theory − 1| over all τ and axes: {dev:.3f}."),
        "",
    ]
    with open(a.out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
