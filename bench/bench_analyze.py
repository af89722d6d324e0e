"""Benchmark: `imulog analyze`, `info` and `jitter` on 3 h × 800 Hz inputs, against allantools.

Inputs (made once, in ``--work``):
- a 6-axis float64 ``.npy`` (3 h × 800 Hz, seeded white + flicker + rate-random-walk noise from
  :mod:`imulog.simnoise`);
- two two-chip recordings of the same length made by the unmodified daemon on the simulated
  chips (``imusim --virtual-time`` with ``firmware/sim/scenarios/bench-static.ini``): one in
  timer mode (SAMPLE records only, no DRAIN), one in the daemon's default fifo mode with no INT
  line wired, so each FIFO is drained on the poll timer (one DRAIN record per drain of each
  chip, docs/format.md §3.6).

Each command runs in its own subprocess (so its peak RSS, ``ru_maxrss`` of the child, is its own),
``--repeat`` times, interleaved; allantools.oadev runs on the same 6-axis array and the same τ grid
(10 per decade up to T/4) in the same session. Writes a Markdown section to ``--out``; ``make
bench`` puts it in docs/bench.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from imulog.reader import Recording

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware" / "build"

ALLANTOOLS = """
import sys, time, numpy as np, allantools
from imulog.allan import log_grid
x = np.load(sys.argv[1], mmap_mode="r")
rate = float(sys.argv[2])
m = log_grid(x.shape[0], 10)
t = time.perf_counter()
for k in range(x.shape[1]):
    allantools.oadev(np.asarray(x[:, k]), rate=rate, data_type="freq", taus=m / rate)
print(time.perf_counter() - t)
"""


INPROC = """
import sys, time
from imulog.cmd_analyze import analyze_report
t = time.perf_counter()
analyze_report(sys.argv[1], rate_hz=float(sys.argv[2]))
print(time.perf_counter() - t)
"""


# A recording's analyze_report() inside the process, and its reading alone (what
# analyze_report does first).
INPROC_REC = """
import sys, time
from imulog.cmd_analyze import analyze_report
t = time.perf_counter()
analyze_report(sys.argv[1])
print(time.perf_counter() - t)
"""
READING = """
import sys, time
from imulog.cliutil import load_series
t = time.perf_counter()
load_series(sys.argv[1], sensor=None, rate_hz=None, unit=None, gaps="aware")
print(time.perf_counter() - t)
"""


def child(cmd: list[str]) -> tuple[float, str]:
    """Run ``cmd``; (wall s, stdout)."""
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"bench: {' '.join(cmd)} failed: {p.stderr.strip()}")
    return dt, p.stdout


def rss_of(cmd: list[str]) -> float:
    """Peak RSS of one run of ``cmd`` alone, MiB (via a wrapper process that reports it)."""
    wrap = ("import resource, subprocess, sys\n"
            "subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, check=True)\n"
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
    out = subprocess.run([sys.executable, "-c", wrap, *cmd], capture_output=True, text=True,
                         check=True).stdout
    return int(out.split()[-1]) / 1024.0


def make_recording(work: Path, hours: float, rate: float, mode: str) -> Path:
    """The two-chip recording of ``mode`` (timer or fifo), made once in ``work``."""
    rec = work / f"bench-2chip-{mode}-{hours:g}h.imlog"
    if not rec.exists():
        subprocess.run([str(FW / "imusim"), "--virtual-time", "--scenario",
                        str(ROOT / "firmware/sim/scenarios/bench-static.ini"), "--",
                        str(FW / "imulogd"), "--mode", mode, "--rate", f"{rate:g}",
                        "--duration", f"{hours * 3600:g}", "--quiet", "--out", str(rec)],
                       check=True, capture_output=True)
    return rec


def make_inputs(work: Path, hours: float, rate: float) -> tuple[Path, Path, Path]:
    from imulog.simnoise import simulate

    work.mkdir(parents=True, exist_ok=True)
    npy = work / f"bench-6axis-{hours:g}h.npy"
    n = int(hours * 3600 * rate)
    if not npy.exists():
        arr = np.lib.format.open_memmap(npy, mode="w+", dtype=np.float64, shape=(n, 6))
        for k in range(6):
            arr[:, k] = simulate(n, rate, N=4.4e-4, B=1e-4, K=2e-6, seed=100 + k)
        arr.flush()
        del arr
    return npy, make_recording(work, hours, rate, "timer"), make_recording(work, hours, rate,
                                                                            "fifo")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=800.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--work", default=str(ROOT / "out" / "bench"))
    ap.add_argument("--no-allantools", action="store_true")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    npy, rec, fifo = make_inputs(Path(a.work), a.hours, a.rate)
    imulog = [sys.executable, "-m", "imulog.cli"]
    cmds = {
        "analyze .npy (6 axes)": [*imulog, "analyze", str(npy), "--rate", f"{a.rate:g}",
                                  "--json"],
        "analyze recording (2 chips, timer)": [*imulog, "analyze", str(rec), "--json"],
        "info recording (timer)": [*imulog, "info", str(rec), "--json"],
        "jitter recording (timer)": [*imulog, "jitter", str(rec), "--json"],
        "analyze recording (2 chips, fifo)": [*imulog, "analyze", str(fifo), "--json"],
        "info recording (fifo)": [*imulog, "info", str(fifo), "--json"],
        "jitter recording (fifo)": [*imulog, "jitter", str(fifo), "--json"],
    }
    runs: dict[str, list[float]] = {k: [] for k in cmds}
    outs: dict[str, str] = {}
    for _ in range(a.repeat):  # interleaved, so machine noise hits every command alike
        for k, c in cmds.items():
            dt, out = child(c)
            runs[k].append(dt)
            outs[k] = out
    rss = {k: rss_of(c) for k, c in cmds.items()}
    # The analysis itself, timed inside the process (no interpreter start-up or imports), as
    # allantools' oadev is timed: the like-for-like comparison.
    inproc: list[float] = []
    for _ in range(a.repeat):
        p = subprocess.run([sys.executable, "-c", INPROC, str(npy), f"{a.rate:g}"],
                           capture_output=True, text=True, check=True)
        inproc.append(float(p.stdout.split()[-1]))
    split: list[tuple[float, float]] = []  # (reading, whole analyze_report), separate processes
    for _ in range(a.repeat):
        t_read, t_all = (float(subprocess.run([sys.executable, "-c", code, str(fifo)],
                                              capture_output=True, text=True,
                                              check=True).stdout.split()[-1])
                         for code in (READING, INPROC_REC))
        split.append((t_read, t_all))
    at_runs: list[float] = []
    if not a.no_allantools:
        for _ in range(max(1, a.repeat // 3)):
            p = subprocess.run([sys.executable, "-c", ALLANTOOLS, str(npy), f"{a.rate:g}"],
                               capture_output=True, text=True, check=True)
            at_runs.append(float(p.stdout.split()[-1]))
    med = {k: statistics.median(v) for k, v in runs.items()}
    doc = json.loads(outs["analyze .npy (6 axes)"])
    n_tau = len(doc["axes"][0]["adev"]["tau_s"])
    fs = Recording(fifo, header_only=True).sensors[0]
    sizes = {"npy": npy.stat().st_size / 2**20, "timer": rec.stat().st_size / 2**20,
             "fifo": fifo.stat().st_size / 2**20}

    cmd = "make bench  (" + " ".join([os.path.basename(sys.executable), *sys.argv]) + ")"
    lines = [
        "## `imulog analyze`, `info`, `jitter` on 3 h × 800 Hz",
        "",
        f"Command: `{cmd}`",
        "",
        (f"Inputs: a 6-axis float64 `.npy`, {a.hours:g} h × {a.rate:g} Hz "
         f"({int(a.hours * 3600 * a.rate)} samples per axis, {sizes['npy']:.0f} MiB), seeded "
         "white + flicker + random-walk noise; two two-chip recordings of the same length "
         "written by `imulogd` under `imusim --virtual-time` (bench-static scene): `--mode "
         f"timer` (SAMPLE records only, {sizes['timer']:.0f} MiB) and `--mode fifo`, the "
         "daemon's default, with no INT line wired, so the FIFOs are drained on the poll timer "
         f"(watermark {fs.fifo_watermark}, a drain every {fs.poll_period_ns * 1e-6:g} ms per "
         f"chip, each with a DRAIN record: {sizes['fifo']:.0f} MiB). τ grid: 10 per decade up "
         f"to T/4 ({n_tau} τ). Machine: "
         f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
         f"numpy {np.__version__}. Each command is a fresh process (`python -m imulog.cli ...`,"
         f" start-up and reading included), {a.repeat} runs interleaved; wall-clock medians "
         "(this machine is shared: compare medians and ratios). Peak RSS: `ru_maxrss` of one "
         "separate run (memory-mapped file pages that were touched count)."),
        "",
        "| command | median s | runs s | target s | peak RSS MiB | RSS / input size |",
        "|---|---|---|---|---|---|",
    ]
    targets = {"analyze .npy (6 axes)": "≤ 2.5", "analyze recording (2 chips, timer)": "≤ 2.5",
               "info recording (timer)": "≤ 1", "jitter recording (timer)": "≤ 3",
               "analyze recording (2 chips, fifo)": "≤ 2.5", "info recording (fifo)": "",
               "jitter recording (fifo)": ""}
    for k in cmds:
        size = sizes["npy" if ".npy" in k else "fifo" if "fifo" in k else "timer"]
        lines.append(f"| {k} | {med[k]:.2f} | {', '.join(f'{t:.2f}' for t in runs[k])} | "
                     f"{targets[k]} | {rss[k]:.0f} | {rss[k] / size:.2f} |")
    ip = statistics.median(inproc)
    lines.append(f"| `analyze_report()` of the .npy, inside the process | {ip:.2f} | "
                 f"{', '.join(f'{t:.2f}' for t in inproc)} | | | |")
    rd = statistics.median(v[0] for v in split)
    tot = statistics.median(v[1] for v in split)
    lines.append(f"| `analyze_report()` of the fifo recording, inside the process | {tot:.2f} | "
                 f"{', '.join(f'{v[1]:.2f}' for v in split)} | | | |")
    lines.append(f"| of which reading it (`load_series()` alone) | {rd:.2f} | "
                 f"{', '.join(f'{v[0]:.2f}' for v in split)} | | | |")
    if at_runs:
        at = statistics.median(at_runs)
        lines.append(f"| allantools.oadev, same 6 axes and τ grid (ADEV only) | {at:.2f} | "
                     f"{', '.join(f'{t:.2f}' for t in at_runs)} | | | |")
        lines += ["", (f"`imulog analyze` of the 6-axis `.npy` (ADEV, intervals, α, EDF, the "
                       f"noise-term fit and the readings) against allantools.oadev's ADEV alone "
                       f"on the same data and grid: **{at / ip:.1f}×** faster timed alike (inside "
                       f"the process; target ≥ 15×), {at / med['analyze .npy (6 axes)']:.1f}× "
                       "counting the `imulog` command's start-up (≈ 0.2 s of interpreter and "
                       "imports) as well. Memory target: peak RSS ≤ 2× the input file.")]
    lines.append("")
    with open(a.out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
