"""Benchmark: the overlapping-ADEV kernel (compiled and numpy) against allantools.oadev and an
FFT-autocorrelation route to the same sums.

One session, one seeded 6-axis white-noise record (3 h × 800 Hz by default, float64), one τ grid
(10 per decade up to T/4): ``allantools.oadev`` axis by axis, ``imulog.allan.oadev`` with
``backend="numpy"`` and with ``backend="c"`` (both cores, and one thread for comparison), the
FFT route of ``bench/baselines.py`` (``fft_oadev``, per axis), run ``--repeat`` times
interleaved. The FFT route's rounding error also on a gyro-like record (white + flicker + rate
random walk, where θ wanders far more than on white noise). Also: the largest relative difference between the results, the
peak RSS of each method in a subprocess of its own, a copy bandwidth of this machine and where the
kernel's time goes. Writes a Markdown section to ``--out``; ``make bench`` puts it in
docs/bench.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from imulog import allan

sys.path.insert(0, str(Path(__file__).resolve().parent))
import baselines as bl

METHODS = ("allantools", "numpy", "c", "c, 1 thread", "fft")
DEG = np.pi / 180.0


def record(hours: float, rate: float, axes: int) -> np.ndarray:
    """The seeded input: unit white noise, shape (hours·3600·rate, axes), float64."""
    n = int(hours * 3600 * rate)
    return np.random.default_rng(1).standard_normal((n, axes))


def method(name: str, x: np.ndarray, rate: float, ms: np.ndarray) -> Callable[[], np.ndarray]:
    """A call computing ADEV of every axis of ``x`` at factors ``ms`` by ``name``, shape (K, k)."""
    if name == "allantools":
        import allantools

        def run() -> np.ndarray:
            out = []
            for k in range(x.shape[1]):
                taus, dev, _, _ = allantools.oadev(x[:, k], rate=rate, data_type="freq",
                                                   taus=ms / rate)
                if not np.array_equal(np.rint(taus * rate).astype(np.int64), ms):
                    raise SystemExit("bench: allantools used another τ grid")
                out.append(dev)
            return np.array(out).T
        return run
    if name == "fft":
        return lambda: np.array([bl.fft_oadev(allan.phase(x[:, k], rate), rate, ms)
                                 for k in range(x.shape[1])]).T
    backend = "numpy" if name == "numpy" else "c"
    threads = "1" if name.endswith("1 thread") else ""

    def run_imulog() -> np.ndarray:
        old = os.environ.get("IMULOG_THREADS")
        os.environ["IMULOG_THREADS"] = threads
        try:
            return allan.oadev(x, rate, ms, backend=backend).adev
        finally:
            os.environ.pop("IMULOG_THREADS") if old is None else os.environ.update(
                IMULOG_THREADS=old)
    return run_imulog


def peak_rss_mib() -> float:
    """Peak resident memory of this process, MiB: ``VmHWM`` (Linux; unlike ``ru_maxrss`` it does
    not carry over the parent's peak across fork + exec), else ``ru_maxrss``."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(a: argparse.Namespace) -> int:
    """``--child NAME``: one run of one method; print its peak RSS (MiB) before and after."""
    x = record(a.hours, a.rate, a.axes)
    ms = allan.log_grid(x.shape[0], 10)
    fn = method(a.child, x, a.rate, ms)
    before = peak_rss_mib()
    fn()
    print(json.dumps({"input": before, "peak": peak_rss_mib()}))
    return 0


def copy_bandwidth(mib: int = 512) -> float:
    """Memory bandwidth of one core, GB/s: bytes read + written by a float64 copy of ``mib``."""
    src = np.ones(mib * 2**17)
    dst = np.empty_like(src)
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t)
    return 2 * src.nbytes / best / 1e9


def kernel_split(x: np.ndarray, rate: float, ms: np.ndarray) -> dict[str, float]:
    """Seconds of the compiled kernel on one axis: the phase, and the sums of each group of
    factors (m ≤ 8192: tiles in L2; ≤ 524288: tiles in L3; larger: θ streamed from memory about
    once per τ)."""
    t = time.perf_counter()
    th = allan.phase(x[:, 0], rate, backend="c")
    out = {"phase": time.perf_counter() - t, "theta_mb": th.nbytes / 1e6}
    for name, sel in (("small", ms <= 8192), ("mid", (ms > 8192) & (ms <= 524288)),
                      ("large", ms > 524288)):
        t = time.perf_counter()
        allan.oadev_phase(th, rate, ms[sel], backend="c")
        out[name] = time.perf_counter() - t
        out["n_" + name] = int(sel.sum())
    return out


def fft_error_gyro(n: int, rate: float, ms: np.ndarray) -> tuple[float, float, int]:
    """The FFT route's largest relative error from the compiled kernel on one gyro-like axis of n
    samples (bench_speedacc's full scene: N = 0.005 °/√s, B = 0.002 °/s, K = 2e-4 °/s/√s, a
    0.3 °/s offset), its error at τ0, and the m of the largest."""
    from imulog.simnoise import simulate

    y = simulate(n, rate, N=0.005 * DEG, B=0.002 * DEG, K=2e-4 * DEG, bias=0.3 * DEG, seed=3)
    th = allan.phase(y, rate)
    r = np.abs(bl.fft_oadev(th, rate, ms) / allan.oadev_phase(th, rate, ms, backend="c").adev - 1)
    return float(r.max()), float(r[0]), int(ms[int(np.argmax(r))])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=800.0)
    ap.add_argument("--axes", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    ap.add_argument("--child", choices=METHODS, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return child(a)
    if not a.out:
        ap.error("--out is required")
    if "c" not in allan.backends():
        raise SystemExit(f"bench: the compiled kernel is not available: {allan.kernel_status()}")

    x = record(a.hours, a.rate, a.axes)
    n = x.shape[0]
    ms = allan.log_grid(n, 10)
    fns = {k: method(k, x, a.rate, ms) for k in METHODS}
    runs: dict[str, list[float]] = {k: [] for k in METHODS}
    results: dict[str, np.ndarray] = {}
    for _ in range(a.repeat):  # interleaved, so that machine noise hits every method alike
        for k, fn in fns.items():
            t = time.perf_counter()
            results[k] = fn()
            runs[k].append(time.perf_counter() - t)
    med = {k: statistics.median(v) for k, v in runs.items()}
    diff = {k: float(np.max(np.abs(results[k] / results["c"] - 1))) for k in METHODS}
    split = kernel_split(x, a.rate, ms)
    gyro_err = fft_error_gyro(n, a.rate, ms)
    bw = copy_bandwidth()
    del x, fns, results
    rss = {}
    for k in METHODS:
        p = subprocess.run([sys.executable, __file__, "--child", k, "--hours", str(a.hours),
                            "--rate", str(a.rate), "--axes", str(a.axes)],
                           capture_output=True, text=True, check=True)
        rss[k] = json.loads(p.stdout.splitlines()[-1])
    input_mib = n * a.axes * 8 / 2**20

    cmd = "make bench  (" + " ".join([os.path.basename(sys.executable), *sys.argv]) + ")"
    lines = [
        "## Overlapping ADEV: compiled kernel, numpy path, allantools",
        "",
        f"Command: `{cmd}`",
        "",
        (f"Input: seeded unit white noise, {a.axes} axes × {a.hours:g} h × {a.rate:g} Hz "
         f"({n} samples per axis; float64, {input_mib:.0f} MiB), {ms.size} τ values (10 per "
         f"decade up to T/4, m = {ms[0]} … {ms[-1]}), the same grid for every method "
         "(allantools is given these τ and checked to use these m). Machine: "
         f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
         f"numpy {np.__version__}; one-core float64 copy bandwidth {bw:.1f} GB/s. "
         f"{a.repeat} runs of each method, interleaved; times are wall clock (the machine is "
         "shared: compare medians and ratios). Peak RSS: `VmHWM` of a separate process "
         "that makes the input and runs the method once (the input alone is the first "
         "column)."),
        "",
        ("| method | median s | runs s | × faster than allantools | peak RSS MiB (input only) "
         "| max rel. difference from `c` |"),
        "|---|---|---|---|---|---|",
    ]
    for k in METHODS:
        label = {"allantools": "allantools.oadev (per axis)", "numpy": "imulog, numpy path",
                 "c": "imulog, compiled kernel", "c, 1 thread": "imulog, compiled, 1 thread",
                 "fft": "FFT autocorrelation (numpy, per axis)"}[k]
        lines.append(
            f"| {label} | {med[k]:.2f} | {', '.join(f'{t:.2f}' for t in runs[k])} | "
            f"{med['allantools'] / med[k]:.1f} | {rss[k]['peak']:.0f} "
            f"({rss[k]['input']:.0f}) | {diff[k]:.1e} |")
    per_tau_gb = split["theta_mb"] / 1e3 * split["n_large"] / max(split["large"], 1e-9)
    lines += [
        "",
        (f"Compiled kernel, both cores: **{med['allantools'] / med['c']:.1f}×** faster than "
         f"allantools.oadev and {med['numpy'] / med['c']:.1f}× faster than the numpy path; "
         f"{med['c, 1 thread'] / med['c']:.2f}× from the second core. Extra memory over the "
         f"input: {rss['c']['peak'] - rss['c']['input']:.0f} MiB (the kernel makes two axes of "
         f"float64 phase per pass over the input, {split['theta_mb'] / 1.048576:.0f} MiB each). "
         f"Where the kernel's time goes, one axis (separate calls, so each includes its own "
         f"start): phase {split['phase'] * 1e3:.0f} ms; the {split['n_small']} τ with m ≤ 8192 "
         f"{split['small'] * 1e3:.0f} ms (tiles in L2); the {split['n_mid']} τ with "
         f"8192 < m ≤ 524288 {split['mid'] * 1e3:.0f} ms (tiles in L3); the {split['n_large']} "
         f"τ with m > 524288 {split['large'] * 1e3:.0f} ms (θ streamed from memory once per τ: "
         f"{per_tau_gb:.0f} GB/s)."),
        "",
        (f"FFT route (`bench/baselines.py` `fft_oadev`: every lag product from one "
         f"autocorrelation, squares from prefix sums, exact window edges): "
         f"{med['fft'] / med['c']:.1f}× the compiled kernel's time for this grid (it pays two "
         f"FFTs of ≥ 2N points per axis whatever the number of τ), and it gives up precision: "
         f"the sum of squared second differences comes out as a difference of sums of θ², so its "
         f"error grows with θ's wander — {diff['fft']:.1e} on this white-noise input, "
         f"{gyro_err[0]:.1e} (at m = {gyro_err[2]}; {gyro_err[1]:.1e} at τ0) on a gyro-like axis "
         f"of the same length (N + B + K, bench_speedacc's scene), against ≤ 1e-12 for the exact "
         "sums. Not offered: slower for the grids used and less exact."),
        "",
    ]
    text = "\n".join(lines)
    Path(a.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
