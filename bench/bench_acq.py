"""Benchmark: the daemon's acquisition modes on the simulated chips — CPU time and I²C
transactions per sample, samples lost, timestamp error against the simulator's truth.

For every mode this imulogd has (``timer``; ``fifo`` drained on a timer; ``fifo`` on the
watermark edge with the INT lines wired; ``drdy``), at each rate, with and without injected host
stalls (``--stalls`` of ``--stall-ms`` spread over the run; docs/simulator.md "Faults", type
``stall``):

- **real time** (``IMUSIM_CPU=1 imusim --truth`` without ``--virtual-time``), ``--repeat``
  runs, at most ``--jobs`` at once, the repetitions' configurations interleaved so machine noise
  hits every one alike: CPU time per recorded sample, and samples lost (Σ GAP counts); CPU time is only
  meaningful in real time, where the daemon sleeps between reads as it would on the bench.
  With ``--baseline S`` (default 2 s) each repetition also runs S seconds, and CPU per sample
  is the marginal cost (CPU(full) − CPU(short)) / (samples(full) − samples(short)): start-up
  (loading, bring-up, file creation) and exit do not count, as on a daemon that runs for hours;
- **virtual time** (``imusim --virtual-time --truth``; deterministic, so one run): the timestamp
  error against the true sample instants (``tests/truthmatch.py``: RMS and 99.9th percentile of
  ``|t_mono_ns − t_true|``), samples lost, the accounting identity, and I²C transactions per
  sample.

CPU: the simulated chips run inside the daemon's process (LD_PRELOAD), so the process's CPU time
includes the register models, the noise generation and the GPIO edges, whose cost per sample is
the same in every mode. The truth file states both (docs/simulator.md "Truth file"):
``process_cpu_ns`` (the daemon's process, all threads, at its exit) and ``sim_cpu_ns`` (the CPU
time the simulator's handlers spent in it, measured with the thread CPU clock around each one).
The daemon's own CPU is their difference; the targets are judged on it. A transfer's bus time
is the daemon's: in real time the simulated ioctl sleeps it, as a kernel adapter driver blocks
the caller until the transfer's completion interrupt (docs/simulator.md "Bus time"), so every
transfer costs the daemon at least one block and wake-up, as on the bench.

I²C transactions per sample, steady state: the transfers of the ``IMUSIM_TRACE`` log (one
transfer = its messages' lines, which share the transfer's start time in virtual time) from
the daemon's START event on (bring-up, probe, reset and configuration come before it; the
1/s TEMP reads and the final drain at the stop are counted), over the recorded samples of both
chips; the total of the truth file's per-chip ``transfers`` (bring-up included) is shown too.
Writes a Markdown section to ``--out``; ``make bench`` puts it in docs/bench.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware" / "build"
sys.path.insert(0, str(ROOT / "tests"))
# the test helpers, shared with tests/test_acq_truth.py
import truthmatch as tm
from test_acq_truth import GPIO, MODES, Mode, refused

ADDRS = {"gyro": 0x21, "accel": 0x1D}
#: Targets (this benchmark's brief): the FIFO mode's I²C transactions and CPU per sample, loss.
FIFO_MAX_TRANSFERS_PER_SAMPLE = 1 / 16
FIFO_MAX_CPU_VS_TIMER = 1 / 10
#: The FIFO's depth and the host stall it must ride through with no loss (docs/imulogd.md).
FIFO_DEPTH = 32
RIDE_THROUGH_S = 0.030


def auto_watermark(rate_hz: int) -> int:
    """The daemon's default watermark: 32 − ⌈30 ms·ODR⌉ − 3, at most 24 and ODR·1 s."""
    return min(24, FIFO_DEPTH - math.ceil(RIDE_THROUGH_S * rate_hz - 1e-9) - 3, rate_hz)


def transfer_target(rate_hz: int, recorded: int, edges: bool = False) -> tuple[float, str]:
    """The steady-state transactions-per-sample target at a rate, and its reason. 1/16 where
    the 30 ms ride-through leaves a watermark of 16 or more; else (800 Hz: W = 5) the
    ride-through decides and the bound is what drains on time cost: one burst per W samples
    per chip, the 1/s TEMP read, and per chip its first and last drain (which may hold fewer)
    and its standby write at the stop, over the ``recorded`` samples of both chips. With INT
    lines (``edges``) also the early drains that bring the chips' edges together for shared
    wake-ups (docs/imulogd.md, "FIFO mode"): at most one per chip per second
    (``tests/test_acq_truth.py`` checks it; about one per chip in 6-10 s at 800 Hz)."""
    w = auto_watermark(rate_hz)
    if w >= 16:
        return FIFO_MAX_TRANSFERS_PER_SAMPLE, "1/16"
    align = 1 / rate_hz if edges else 0.0  # 2 chips x 1/s over the 2 x ODR samples a second
    return (1 / w + 1 / (2 * rate_hz) + align + 6 / max(recorded, 1),
            (f"1/{w} + TEMP + first/last drains + standby"
            f"{' + alignment' if edges else ''} (ride-through bound, W = {w})"))


@dataclass(frozen=True)
class Config:
    """One benchmark configuration."""

    mode: Mode
    rate: int
    stalls: int

    @property
    def key(self) -> str:
        return f"{self.mode.id}-{self.rate}-{self.stalls}"


@dataclass
class Result:
    """Measurements of one configuration."""

    daemon_us_per_sample: list[float] = field(default_factory=list)
    process_us_per_sample: list[float] = field(default_factory=list)
    sim_us_per_sample: list[float] = field(default_factory=list)
    lost_real: list[int] = field(default_factory=list)
    transfers_per_sample: float = float("nan")
    recorded_virtual: int = 0
    transfers_total_per_sample: float = float("nan")
    lost_virtual: int = 0
    identity_ok: bool = False
    rms_us: float = float("nan")
    p999_us: float = float("nan")
    bound_us: float = float("nan")
    failures: list[str] = field(default_factory=list)

    @property
    def daemon_median(self) -> float:
        """Median of the daemon's own CPU µs per sample over the runs that succeeded (NaN if
        none did)."""
        return median(self.daemon_us_per_sample)


def median(x: Sequence[float]) -> float:
    """The median of ``x``, NaN if it is empty."""
    return statistics.median(x) if x else math.nan


def scenario(stalls: int, stall_ms: float, duration_s: float) -> str:
    """Scene text: the INT wiring and ``stalls`` host stalls spread evenly over the run."""
    faults = "".join(f"[fault]\ntype = stall\nat = {duration_s * (i + 0.5) / stalls:.4f}\n"
                     f"duration = {stall_ms / 1e3:g}\n" for i in range(stalls))
    return GPIO + faults


def command(c: Config, work: Path, tag: str, duration_s: float, virtual: bool) -> list[str]:
    """The imusim + imulogd command of one run; its files are ``work/tag.*``."""
    sim = [str(FW / "imusim"), "--scenario", str(work / f"{c.key}.ini"),
           "--truth", str(work / f"{tag}.truth.json")]
    if virtual:
        sim.insert(1, "--virtual-time")
    return [*sim, "--", str(FW / "imulogd"), "--mode", c.mode.mode, *c.mode.args, "--rate",
            str(c.rate), "--duration", f"{duration_s:g}", "--quiet", "--out",
            str(work / f"{tag}.imlog")]


def run_batch(cmds: Sequence[tuple[str, list[str], dict[str, str], float]], jobs: int,
              work: Path) -> dict[str, str]:
    """Run the commands ``(tag, argv, extra environment, timeout s)``, at most ``jobs`` at once,
    each one's stderr to ``work/TAG.err``.

    Returns, for each run that did not succeed, a one-line reason. A run past its timeout gets
    SIGTERM, which imusim forwards to the daemon.
    """
    failed: dict[str, str] = {}
    pending = list(cmds)
    running: dict[int, tuple[str, subprocess.Popen, float]] = {}
    while pending or running:
        while pending and len(running) < jobs:
            tag, cmd, env, timeout = pending.pop(0)
            with open(work / f"{tag}.err", "wb") as err_file:
                p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err_file,
                                     env={**os.environ, **env})
            running[p.pid] = (tag, p, time.monotonic() + timeout)
        pid, status, _ = os.wait4(-1, os.WNOHANG)
        if pid == 0:
            now = time.monotonic()
            for tag, p, deadline in running.values():
                if now > deadline and tag not in failed:
                    p.terminate()
                    failed[tag] = "did not finish in time (stopped)"
            time.sleep(0.05)
            continue
        if pid not in running:
            continue
        tag, p, _ = running.pop(pid)
        p.returncode = os.waitstatus_to_exitcode(status)
        err = (work / f"{tag}.err").read_text(errors="replace").strip()
        if tag in failed:
            continue
        if p.returncode != 0:
            failed[tag] = f"exit {p.returncode}: {err.splitlines()[-1] if err else ''}"
    return failed


def trace_ns(stamp: str) -> int:
    """A trace line's time, ``SECONDS.NANOSECONDS`` (docs/simulator.md), in ns."""
    sec, _, frac = stamp.partition(".")
    return int(sec) * 1_000_000_000 + int(frac.ljust(9, "0")[:9])


def steady_transfers(trace: Path, t_start_ns: int) -> int:
    """Transfers to either chip in the trace at or after ``t_start_ns`` (the START event).

    The trace has one line per message; in virtual time every transfer takes bus time, so the
    messages of one transfer are the consecutive lines with its start time and address.
    """
    addrs = set(ADDRS.values())
    n = 0
    prev: tuple[str, int] | None = None
    with trace.open() as f:
        for line in f:
            w = line.split(maxsplit=2)
            key = (w[0], int(w[1], 16))
            if key != prev and key[1] in addrs and trace_ns(w[0]) >= t_start_ns:
                n += 1
            prev = key
    return n


def recorded_lost_start(path: Path) -> tuple[int, int, int]:
    """SAMPLE records and Σ GAP counts over both sensors of a recording, and the time (ns) of
    its START event."""
    from imulog.reader import Recording

    with Recording(path) as r:
        ends = r.ends()
        start = next(e.t_mono_ns for e in r.events() if e.name == "START")
        return (sum(e["recorded"] for e in ends.values()),
                sum(e["lost"] for e in ends.values()), start)


def cpu_run(work: Path, tag: str) -> tuple[int, int, int, int]:
    """Recorded samples, samples lost, the process's and the simulator's CPU ns of a run."""
    n, lost, _ = recorded_lost_start(work / f"{tag}.imlog")
    truth = json.loads((work / f"{tag}.truth.json").read_text())
    return n, lost, int(truth["process_cpu_ns"]), int(truth["sim_cpu_ns"])


def measure(configs: list[Config], a: argparse.Namespace, work: Path) -> dict[str, Result]:
    """Real-time repetitions (each a full-length run and, with ``--baseline``, a short one),
    then one virtual-time run per configuration."""
    res = {c.key: Result() for c in configs}
    for c in configs:
        (work / f"{c.key}.ini").write_text(scenario(c.stalls, a.stall_ms, a.duration))
    lengths = {"r": a.duration, **({"b": a.baseline} if a.baseline else {})}
    real = [(f"{c.key}.{x}{k}", command(c, work, f"{c.key}.{x}{k}", d, False),
             {"IMUSIM_CPU": "1"}, d + 60.0)
            for k in range(a.repeat) for x, d in lengths.items() for c in configs]
    failed = run_batch(real, a.jobs, work)
    for c in configs:
        r = res[c.key]
        for k in range(a.repeat):
            tags = [f"{c.key}.{x}{k}" for x in lengths]
            bad = [t for t in tags if t in failed]
            if bad:
                r.failures += [f"real-time run {t.rsplit('.', 1)[1]}: {failed[t]}" for t in bad]
                continue
            n, lost, proc_ns, sim_ns = cpu_run(work, tags[0])
            if len(tags) > 1:  # the marginal cost: fixed start-up and exit costs cancel
                n0, _, proc0, sim0 = cpu_run(work, tags[1])
                n, proc_ns, sim_ns = n - n0, proc_ns - proc0, sim_ns - sim0
            r.process_us_per_sample.append(proc_ns / max(n, 1) / 1e3)
            r.sim_us_per_sample.append(sim_ns / max(n, 1) / 1e3)
            r.daemon_us_per_sample.append((proc_ns - sim_ns) / max(n, 1) / 1e3)
            r.lost_real.append(lost)
    virt = [(f"{c.key}.v", command(c, work, f"{c.key}.v", a.duration, True),
             {"IMUSIM_TRACE": str(work / f"{c.key}.v.trace")}, 60.0 + a.duration / 10)
            for c in configs]
    failed = run_batch(virt, a.jobs, work)
    for c in configs:
        tag, r = f"{c.key}.v", res[c.key]
        if tag in failed:
            r.failures.append(f"virtual-time run: {failed[tag]}")
            continue
        truth = json.loads((work / f"{tag}.truth.json").read_text())
        m = tm.match_recording(work / f"{tag}.imlog", work / f"{tag}.truth.json",
                               bound_ns=c.mode.fallback_bound_ns(c.rate))
        recorded, _, start = recorded_lost_start(work / f"{tag}.imlog")
        total = sum(int(truth["chips"][n]["transfers"]) for n in ADDRS)
        r.transfers_total_per_sample = total / max(recorded, 1)
        r.transfers_per_sample = (steady_transfers(work / f"{tag}.trace", start)
                                  / max(recorded, 1))
        r.recorded_virtual = recorded
        r.lost_virtual = sum(s.lost for s in m.values())
        r.identity_ok = all(s.identity_ok for s in m.values())
        r.rms_us = max(s.stats.rms_us for s in m.values())
        r.p999_us = max(s.stats.p999_abs_us for s in m.values())
        r.bound_us = min(s.stats.bound_us for s in m.values())
    return res


COMMAND = "make bench  (" + " ".join([os.path.basename(sys.executable), *sys.argv]) + ")"


def verdict(ok: bool) -> str:
    return "pass" if ok else "**FAIL**"


def report(configs: list[Config], res: dict[str, Result], missing: list[str],
           a: argparse.Namespace) -> list[str]:
    """The Markdown section."""
    cmd = COMMAND
    lines = [
        "## Acquisition: CPU, I²C transactions, loss and timestamp error per mode",
        "",
        f"Command: `{cmd}`",
        "",
        (f"Both simulated chips (default scene, INT1 lines wired: gyro line 17, accel line 22), "
         f"{a.duration:g} s per run, with no stall and with {a.stalls} host stalls of "
         f"{a.stall_ms:g} ms spread over the run. CPU µs per recorded sample, real time, "
         f"{a.repeat} runs, at most {a.jobs} at once, configurations interleaved: median "
         "(runs); "
         + (f"marginal: (CPU of the {a.duration:g} s run − CPU of a {a.baseline:g} s run) / "
            "(samples − samples), so start-up and exit do not count. " if a.baseline else
            "the whole run's CPU / its samples (start-up and exit included). ")
         + "*Daemon* = the daemon's own CPU: the process's CPU time at exit "
         "(`process_cpu_ns` of the truth file) minus what the simulator's handlers spent in "
         "it (`sim_cpu_ns`: chip models, noise, GPIO edges, measured with the thread CPU clock "
         "around each handler; docs/simulator.md \"Truth file\"); *process* and *sim* are "
         "those two. Lost (real time): Σ GAP counts of each run; it depends on scheduling "
         f"({os.cpu_count()} CPUs shared by up to {a.jobs} daemons and whatever else the "
         "machine runs), the virtual-time column does not. Virtual time (deterministic, one "
         "run): I²C transactions per recorded sample (both chips) in the steady state (from "
         "the START event on: every drain or read, the 1/s TEMP reads and the final drain, "
         "counted in the `IMUSIM_TRACE` log, one transfer = its messages' lines, which share "
         "the transfer's start time) and in all (the truth file's per-chip `transfers`, "
         "bring-up included), samples lost, the accounting identity against the simulator's "
         "truth and the timestamp error `t_mono_ns − true instant`, worse of the two chips. "
         f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, "
         f"Python {platform.python_version()}."),
        "",
        ("| mode | rate Hz | stalls | daemon CPU µs/sample | process | sim | "
         "I²C transfers/sample steady | all | lost (real) | lost (virtual) | identity | "
         "error RMS µs | error p99.9 µs | bound µs | failed runs |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in configs:
        r = res[c.key]
        runs = ", ".join(f"{x:.2f}" for x in r.daemon_us_per_sample)
        ident = "—" if math.isnan(r.bound_us) else "ok" if r.identity_ok else "**broken**"
        lines.append(
            f"| {c.mode.id} | {c.rate} | {c.stalls} | {r.daemon_median:.2f} ({runs}) | "
            f"{median(r.process_us_per_sample):.2f} | {median(r.sim_us_per_sample):.2f} | "
            f"{r.transfers_per_sample:.4f} | {r.transfers_total_per_sample:.4f} | "
            f"{', '.join(map(str, r.lost_real))} | "
            f"{r.lost_virtual} | {ident} | {r.rms_us:.1f} | {r.p999_us:.1f} | "
            f"{r.bound_us:.1f} | {'; '.join(r.failures)} |")
    if missing:
        lines += ["", "Not built into this imulogd (refused as such), so not measured: "
                  + ", ".join(f"`{x}`" for x in missing) + "."]
    lines += ["", ("Targets (fifo mode): ≤ 1/16 steady-state I²C transactions per sample, "
                   "daemon CPU ≤ 1/10 of timer mode's at the same rate and stalls, 0 lost. At "
                   "800 Hz the transaction target cannot hold together with the 30 ms "
                   "ride-through with zero loss (a 32-sample FIFO holds 40 ms; 30 ms is 24 "
                   "samples, so the watermark is 32 − 24 − 3 = 5): there the ride-through is "
                   "kept and the transaction target is its bound, one burst per 5 samples per "
                   "chip (docs/imulogd.md \"Acquisition modes\"). The CPU target cannot hold "
                   "there either: W = 5 makes fifo mode wake ODR/5 = 160 times a second "
                   "against timer mode's 2 × ODR polls, a ratio of 1/10 for the wake-ups and "
                   "transfers alone, and the work per sample (stamping, recording) comes on "
                   "top in both modes. With the INT lines the chips whose watermark edges are "
                   "due together share one wake-up (the other edges are read from the kernel's "
                   "queue), so a drain costs about what a timer drain does while its stamps stay "
                   "exact; bringing the chips' edges together costs one early drain per chip "
                   "now and then (at most one per chip per second: in the 800 Hz bound)."),
              ""]
    fifo = [c for c in configs if c.mode.mode == "fifo"]
    if not fifo:
        lines.append("- fifo mode: not built, the targets below cannot be checked yet.")
    for c in fifo:
        r = res[c.key]
        timer = res.get(f"timer-{c.rate}-{c.stalls}")
        lost_ok = not r.failures and max(r.lost_real, default=0) == 0 and r.lost_virtual == 0
        target, why = transfer_target(c.rate, r.recorded_virtual, bool(c.mode.args))
        lines.append(f"- {c.key}: ≤ {why} I²C transactions per sample: "
                     f"{r.transfers_per_sample:.4f} "
                     f"{verdict(r.transfers_per_sample <= target)};"
                     f" 0 lost: {verdict(lost_ok)}")
        if timer is not None:
            ratio = r.daemon_median / timer.daemon_median
            lines[-1] += (f"; daemon CPU ≤ 1/10 of timer mode's: {ratio:.3f} "
                          f"{verdict(ratio <= FIFO_MAX_CPU_VS_TIMER)}")
    lines.append("")
    return lines


#: Errors below this are drawn at it (the edge-stamped modes are exact in the simulator).
FIG_ERROR_FLOOR_US = 0.1


def figure(configs: list[Config], res: dict[str, Result], path: Path, footer: str) -> None:
    """The acquisition speed–accuracy chart: timestamp error p99.9 (virtual time) against the
    daemon's CPU per sample (real time) and against I²C transactions per sample, per mode and
    rate, with and without stalls; runs that lost samples are labelled with the count."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"timer": "tab:red", "fifo": "tab:blue", "fifo-int": "tab:green",
               "drdy": "tab:purple"}
    markers = {200: "o", 400: "s", 800: "^"}
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), sharey=True)
    for c in configs:
        r = res[c.key]
        y = max(r.p999_us, FIG_ERROR_FLOOR_US) if not math.isnan(r.p999_us) else math.nan
        lost = max(max(r.lost_real, default=0), r.lost_virtual)
        for ax, x in ((axes[0], r.daemon_median), (axes[1], r.transfers_per_sample)):
            if math.isnan(x) or math.isnan(y):
                continue
            col = colours.get(c.mode.id, "black")
            ax.scatter([x], [y], marker=markers.get(c.rate, "D"), s=60,
                       facecolors=col if c.stalls == 0 else "none", edgecolors=col)
            if lost:  # stalled runs labelled above the point, the others below
                ax.annotate(f"{c.rate} Hz{' st' if c.stalls else ''}: lost {lost}", (x, y),
                            textcoords="offset points", fontsize=6, color=col,
                            xytext=(6, 5 + 7 * (c.rate // 400)) if c.stalls
                            else (6, -9 - 7 * (c.rate // 400)))
    axes[0].set_xlabel("daemon CPU per recorded sample, µs (real time, median)")
    axes[1].set_xlabel("I²C transactions per recorded sample (steady state)")
    axes[0].set_ylabel(f"timestamp error p99.9, µs (virtual time; < {FIG_ERROR_FLOOR_US:g} "
                       "drawn at it)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    handles = [plt.Line2D([], [], color=col, marker="o", ls="", label=m)
               for m, col in colours.items() if any(c.mode.id == m for c in configs)]
    handles += [plt.Line2D([], [], color="grey", marker=mk, ls="", label=f"{r} Hz")
                for r, mk in markers.items() if any(c.rate == r for c in configs)]
    handles += [plt.Line2D([], [], color="grey", marker="o", ls="", label="no stall"),
                plt.Line2D([], [], color="grey", marker="o", ls="", mfc="none",
                           label="with stalls")]
    axes[1].legend(handles=handles, fontsize=8, loc="best")
    fig.suptitle("Acquisition modes: cost against timestamp accuracy (lower left is better)")
    fig.text(0.01, 0.01, footer, fontsize=7, color="dimgrey")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="seconds per run (20)")
    ap.add_argument("--rates", type=int, nargs="+", default=[200, 400, 800])
    ap.add_argument("--modes", nargs="+", default=[m.id for m in MODES],
                    help="timer fifo fifo-int drdy (those built in are run)")
    ap.add_argument("--stalls", type=int, default=10, help="stalls per stalled run (10)")
    ap.add_argument("--stall-ms", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", type=float, default=2.0,
                    help="seconds of a short run per repetition whose CPU time is subtracted, "
                    "so start-up and exit do not count per sample; 0 = off (2)")
    ap.add_argument("--jobs", type=int, default=6, help="real-time runs at once (6)")
    ap.add_argument("--work", default=None, help="keep the runs' files here (default: a "
                    "temporary directory)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "acq-speedacc.png"),
                    help="the speed–accuracy chart (PNG; docs/figures/acq-speedacc.png); "
                    "'' = none")
    a = ap.parse_args()
    if a.repeat < 1 or a.jobs < 1 or a.duration <= 0 or a.stalls < 1:
        ap.error("--repeat, --jobs and --stalls must be >= 1, --duration > 0")
    if not 0 <= a.baseline < a.duration:
        ap.error("--baseline must be >= 0 and shorter than --duration")
    by_id = {m.id: m for m in MODES}
    unknown = [x for x in a.modes if x not in by_id]
    if unknown:
        ap.error(f"unknown mode {unknown[0]!r} (have {', '.join(by_id)})")
    for what, path in (("--out", a.out), ("--figure", a.figure)):
        folder = Path(path).resolve().parent if path else None
        if folder is not None and not (folder.is_dir() and os.access(folder, os.W_OK)):
            ap.error(f"{what} {path}: folder {folder} does not exist or is not writable")
    modes = [by_id[x] for x in a.modes]
    missing = [m.id for m in modes if refused(m.mode)]
    configs = [Config(m, r, s) for m in modes if m.id not in missing for r in a.rates
               for s in (0, a.stalls)]
    with tempfile.TemporaryDirectory(prefix="bench-acq-") as tmp:
        work = Path(a.work) if a.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        res = measure(configs, a, work)
    lines = report(configs, res, missing, a)
    if a.figure:
        fig_path = Path(a.figure).resolve()
        footer = (f"{COMMAND}; "
                  f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.node() or 'host'}")
        figure(configs, res, fig_path, footer)
        try:
            rel = fig_path.relative_to(ROOT / "docs")
        except ValueError:
            rel = fig_path
        image = (f"![Acquisition: timestamp error against CPU and I²C transactions per "
                 f"sample]({rel.as_posix()})")
        caption = (f"*Figure: made by `{COMMAND}` on {platform.machine()}, {os.cpu_count()} "
                   "CPUs. Left: the daemon's CPU per sample; right: I²C transactions per "
                   "sample; both against the timestamp error p99.9 against the true instants "
                   "(filled: no stall, hollow: with stalls; a label gives samples lost).*")
        lines += [image, "", caption, ""]
    text = "\n".join(lines)
    Path(a.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
