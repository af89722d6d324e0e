"""Benchmark: the cost of the validity checks (``imulog.validity``) on 3 h × 800 Hz × 6 axes.

Input: the two-chip recording of :mod:`bench_analyze` (the unmodified daemon on the simulated
chips, bench-static scene; made once in ``--work``). The series are read and analysed once;
then :func:`imulog.validity.check_recording` (all checks, both chips) and each check alone are
timed ``--repeat`` times in this process (wall clock, medians: the machine is shared), against
the analysis they are added to. Prints a Markdown section (and writes it to ``--out``).
Run by hand, once: it is a measurement, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from bench_analyze import ROOT, make_inputs
from imulog import validity as V
from imulog.analysis import analyze
from imulog.cliutil import load_series


def _median_s(fn, repeat: int) -> float:
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t)
    return statistics.median(runs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=800.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--work", default=str(ROOT / "out" / "bench"))
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    _, rec = make_inputs(Path(a.work), a.hours, a.rate)
    series = load_series(str(rec), sensor=None, rate_hz=None, unit=None, gaps="aware")
    blocks = [V.BlockMeans(s) for s in series]
    t = time.perf_counter()
    analysed = [analyze(s, phase_hook=b)[0] for s, b in zip(series, blocks, strict=True)]
    t_analyze = time.perf_counter() - t
    total = _median_s(lambda: V.check_recording(series, analysed, blocks=blocks), a.repeat)
    alone = _median_s(lambda: V.check_recording(series, analysed), a.repeat)
    windows = [V.WindowMeans(s, b) for s, b in zip(series, blocks, strict=True)]
    parts = {
        "window means and white noise, from the analysis' block means": lambda: [
            V.WindowMeans(s, b) for s, b in zip(series, blocks, strict=True)],
        "window means and white noise, from the samples": lambda: [V.WindowMeans(s)
                                                                   for s in series],
        "motion": lambda: [V.check_motion(s, windows=w) for s, w in zip(series, windows)],
        "bias_step": lambda: [V.check_bias_step(s, windows=w) for s, w in zip(series, windows)],
        "temperature": lambda: [V.check_temperature(s, windows=w)
                                for s, w in zip(series, windows)],
        "stuck_axis": lambda: [V.check_stuck(s) for s in series],
        "saturation": lambda: [V.check_saturation(s) for s in series],
        "record_length, gaps": lambda: [V.check_record_length(s, x) + V.check_gaps(s, x)
                                        for s, x in zip(series, analysed)],
    }
    n = sum(s.n for s in series) // 2
    lines = [
        f"## Validity checks on {a.hours:g} h × {a.rate:g} Hz × 6 axes",
        "",
        f"Command: `python bench/bench_validity.py --out {a.out}` (run once by hand)",
        "",
        (f"Input: the bench-static two-chip recording of `bench_analyze.py` ({n} samples per "
         f"chip); the series read and analysed once ({t_analyze:.2f} s, `analysis.analyze` of "
         "both chips, collecting the block means from the phase), then each call timed "
         f"{a.repeat} times in the process: medians."),
        "",
        "| what | median s |",
        "|---|---|",
        f"| `check_recording` (every check, both chips), as `analyze` calls it | {total:.3f} |",
        f"| the same without the analysis' block means | {alone:.3f} |",
    ]
    lines += [f"| {k} | {_median_s(f, a.repeat):.3f} |" for k, f in parts.items()]
    lines.append("")
    text = "\n".join(lines)
    Path(a.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
