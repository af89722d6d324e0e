"""Benchmark: the daemon's acquisition modes on the simulated chips — CPU time and I²C
transactions per sample, samples lost, timestamp error against the simulator's truth.

For every mode this imulogd has (``timer``; ``fifo`` drained on a timer; ``fifo`` on the
watermark edge with the INT lines wired; ``drdy``), at each rate, with and without injected host
stalls (``--stalls`` of ``--stall-ms`` spread over the run; docs/simulator.md "Faults", type
``stall``):

- **real time** (``imusim`` without ``--virtual-time``), ``--repeat`` runs, at most ``--jobs``
  at once, the repetitions' configurations interleaved so machine noise hits every one alike:
  CPU time per sample = the daemon process's ``ru_utime + ru_stime`` (from ``wait4`` of the
  ``imusim`` wrapper, which waits for it) / recorded samples, and samples lost (Σ GAP counts);
  CPU time is only meaningful in real time, where the daemon sleeps between reads as it would
  on the bench;
- **virtual time** (``imusim --virtual-time --truth``; deterministic, so one run): the timestamp
  error against the true sample instants (``tests/truthmatch.py``: RMS and 99.9th percentile of
  ``|t_mono_ns − t_true|``), samples lost, the accounting identity, and I²C transactions per
  sample — the truth file's per-chip ``transfers`` where the simulator writes them, else counted
  from the ``IMUSIM_TRACE`` transaction log of the same run.

The simulated chips run inside the daemon's process (LD_PRELOAD), so the CPU time includes the
register models: compare modes with each other, not with hardware. Writes a Markdown section to
``--out``; ``make bench`` puts it in docs/bench.md.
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

    cpu_us_per_sample: list[float] = field(default_factory=list)
    lost_real: list[int] = field(default_factory=list)
    transfers_per_sample: float = float("nan")
    transfers_source: str = ""
    lost_virtual: int = 0
    identity_ok: bool = False
    rms_us: float = float("nan")
    p999_us: float = float("nan")
    bound_us: float = float("nan")
    failures: list[str] = field(default_factory=list)

    @property
    def cpu_median(self) -> float:
        """Median CPU µs per sample of the runs that succeeded (NaN if none did)."""
        return statistics.median(self.cpu_us_per_sample) if self.cpu_us_per_sample else math.nan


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
              work: Path) -> tuple[dict[str, float], dict[str, str]]:
    """Run the commands ``(tag, argv, extra environment, timeout s)``, at most ``jobs`` at once,
    each one's stderr to ``work/TAG.err``.

    Returns the CPU seconds (user + system) of each run that succeeded, and for each that did
    not a one-line reason. Each process is reaped with ``wait4``, whose resource usage covers
    the process and the children it waited for (imusim waits for imulogd); one past its timeout
    gets SIGTERM, which imusim forwards to the daemon.
    """
    cpu: dict[str, float] = {}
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
        pid, status, ru = os.wait4(-1, os.WNOHANG)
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
            continue
        cpu[tag] = ru.ru_utime + ru.ru_stime
    return cpu, failed


def count_transfers(truth: dict, trace: Path) -> tuple[dict[str, int], str]:
    """Transfers per chip: the truth file's ``transfers`` if it has them, else the trace's.

    The trace has one line per message; in virtual time every transfer takes bus time, so the
    messages of one transfer are the consecutive lines with its start time and address.
    """
    chips = truth.get("chips", {})
    if all("transfers" in chips.get(n, {}) for n in ADDRS):
        return {n: int(chips[n]["transfers"]) for n in ADDRS}, "truth"
    by_addr = {a: 0 for a in ADDRS.values()}
    prev: tuple[str, int] | None = None
    with trace.open() as f:
        for line in f:
            w = line.split(maxsplit=2)
            key = (w[0], int(w[1], 16))
            if key != prev and key[1] in by_addr:
                by_addr[key[1]] += 1
            prev = key
    return {n: by_addr[a] for n, a in ADDRS.items()}, "trace"


def recorded_and_lost(path: Path) -> tuple[int, int]:
    """SAMPLE records and Σ GAP counts over both sensors of a recording."""
    from imulog.reader import Recording

    with Recording(path) as r:
        ends = r.ends()
        return (sum(e["recorded"] for e in ends.values()),
                sum(e["lost"] for e in ends.values()))


def measure(configs: list[Config], a: argparse.Namespace, work: Path) -> dict[str, Result]:
    """Real-time repetitions, then one virtual-time run per configuration."""
    res = {c.key: Result() for c in configs}
    for c in configs:
        (work / f"{c.key}.ini").write_text(scenario(c.stalls, a.stall_ms, a.duration))
    real = [(f"{c.key}.r{k}", command(c, work, f"{c.key}.r{k}", a.duration, False), {},
             a.duration + 60.0) for k in range(a.repeat) for c in configs]
    cpu, failed = run_batch(real, a.jobs, work)
    for c in configs:
        r = res[c.key]
        for k in range(a.repeat):
            tag = f"{c.key}.r{k}"
            if tag in failed:
                r.failures.append(f"real-time run {k + 1}: {failed[tag]}")
                continue
            n, lost = recorded_and_lost(work / f"{tag}.imlog")
            r.cpu_us_per_sample.append(cpu[tag] / max(n, 1) * 1e6)
            r.lost_real.append(lost)
    virt = [(f"{c.key}.v", command(c, work, f"{c.key}.v", a.duration, True),
             {"IMUSIM_TRACE": str(work / f"{c.key}.v.trace")}, 60.0 + a.duration / 10)
            for c in configs]
    _, failed = run_batch(virt, a.jobs, work)
    for c in configs:
        tag, r = f"{c.key}.v", res[c.key]
        if tag in failed:
            r.failures.append(f"virtual-time run: {failed[tag]}")
            continue
        truth = json.loads((work / f"{tag}.truth.json").read_text())
        m = tm.match_recording(work / f"{tag}.imlog", work / f"{tag}.truth.json",
                               bound_ns=c.mode.fallback_bound_ns(c.rate))
        transfers, r.transfers_source = count_transfers(truth, work / f"{tag}.trace")
        recorded = sum(s.recorded for s in m.values())
        r.transfers_per_sample = sum(transfers.values()) / max(recorded, 1)
        r.lost_virtual = sum(s.lost for s in m.values())
        r.identity_ok = all(s.identity_ok for s in m.values())
        r.rms_us = max(s.stats.rms_us for s in m.values())
        r.p999_us = max(s.stats.p999_abs_us for s in m.values())
        r.bound_us = min(s.stats.bound_us for s in m.values())
    return res


def verdict(ok: bool) -> str:
    return "pass" if ok else "**FAIL**"


def report(configs: list[Config], res: dict[str, Result], missing: list[str],
           a: argparse.Namespace) -> list[str]:
    """The Markdown section."""
    cmd = "make bench  (" + " ".join([os.path.basename(sys.executable), *sys.argv]) + ")"
    lines = [
        "## Acquisition: CPU, I²C transactions, loss and timestamp error per mode",
        "",
        f"Command: `{cmd}`",
        "",
        (f"Both simulated chips (default scene, INT1 lines wired: gyro line 17, accel line 22), "
         f"{a.duration:g} s per run, with no stall and with {a.stalls} host stalls of "
         f"{a.stall_ms:g} ms spread over the run. CPU µs per sample: `ru_utime + ru_stime` of "
         f"the daemon's process (the simulated chips run inside it) / recorded samples, real "
         f"time, {a.repeat} runs, at most {a.jobs} at once, configurations interleaved: median "
         f"(runs). Lost (real time): Σ GAP counts of each run; it depends on scheduling "
         f"({os.cpu_count()} CPUs shared by up to {a.jobs} daemons and whatever else the "
         "machine runs), the virtual-time column does not. Virtual time (deterministic, one "
         "run): I²C transactions per recorded sample (both chips), samples lost, the "
         "accounting identity against the simulator's truth and the timestamp error "
         "`t_mono_ns − true instant`, worse of the two chips. Machine: "
         f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}."),
        "",
        ("| mode | rate Hz | stalls | CPU µs/sample | I²C transfers/sample | lost (real) | "
         "lost (virtual) | identity | error RMS µs | error p99.9 µs | bound µs | failed runs |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in configs:
        r = res[c.key]
        runs = ", ".join(f"{x:.2f}" for x in r.cpu_us_per_sample)
        ident = "—" if math.isnan(r.bound_us) else "ok" if r.identity_ok else "**broken**"
        lines.append(
            f"| {c.mode.id} | {c.rate} | {c.stalls} | {r.cpu_median:.2f} ({runs}) | "
            f"{r.transfers_per_sample:.3f} | {', '.join(map(str, r.lost_real))} | "
            f"{r.lost_virtual} | {ident} | {r.rms_us:.1f} | {r.p999_us:.1f} | "
            f"{r.bound_us:.1f} | {'; '.join(r.failures)} |")
    sources = {res[c.key].transfers_source for c in configs} - {""}
    lines += ["", ("I²C transactions counted from " + " and ".join(
        {"truth": "the truth file's per-chip `transfers`",
         "trace": "the `IMUSIM_TRACE` log (one transfer = its messages' lines, which share "
                  "the transfer's start time in virtual time)"}[s] for s in sorted(sources)) + ".")]
    if missing:
        lines += ["", "Not built into this imulogd (refused as such), so not measured: "
                  + ", ".join(f"`{x}`" for x in missing) + "."]
    lines += ["", "Targets:", ""]
    fifo = [c for c in configs if c.mode.mode == "fifo"]
    if not fifo:
        lines.append("- fifo mode: not built, the targets below cannot be checked yet.")
    for c in fifo:
        r = res[c.key]
        timer = res.get(f"timer-{c.rate}-{c.stalls}")
        lost_ok = not r.failures and max(r.lost_real, default=0) == 0 and r.lost_virtual == 0
        lines.append(f"- {c.key}: ≤ 1/16 I²C transactions per sample: "
                     f"{r.transfers_per_sample:.3f} "
                     f"{verdict(r.transfers_per_sample <= FIFO_MAX_TRANSFERS_PER_SAMPLE)};"
                     f" 0 lost: {verdict(lost_ok)}")
        if timer is not None:
            ratio = r.cpu_median / timer.cpu_median
            lines[-1] += (f"; CPU ≤ 1/10 of timer mode's: {ratio:.3f} "
                          f"{verdict(ratio <= FIFO_MAX_CPU_VS_TIMER)}")
    lines.append("")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per run (30)")
    ap.add_argument("--rates", type=int, nargs="+", default=[200, 400, 800])
    ap.add_argument("--modes", nargs="+", default=[m.id for m in MODES],
                    help="timer fifo fifo-int drdy (those built in are run)")
    ap.add_argument("--stalls", type=int, default=10, help="stalls per stalled run (10)")
    ap.add_argument("--stall-ms", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=6, help="real-time runs at once (6)")
    ap.add_argument("--work", default=None, help="keep the runs' files here (default: a "
                    "temporary directory)")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    if a.repeat < 1 or a.jobs < 1 or a.duration <= 0 or a.stalls < 1:
        ap.error("--repeat, --jobs and --stalls must be >= 1, --duration > 0")
    by_id = {m.id: m for m in MODES}
    unknown = [x for x in a.modes if x not in by_id]
    if unknown:
        ap.error(f"unknown mode {unknown[0]!r} (have {', '.join(by_id)})")
    modes = [by_id[x] for x in a.modes]
    missing = [m.id for m in modes if refused(m.mode)]
    configs = [Config(m, r, s) for m in modes if m.id not in missing for r in a.rates
               for s in (0, a.stalls)]
    with tempfile.TemporaryDirectory(prefix="bench-acq-") as tmp:
        work = Path(a.work) if a.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        res = measure(configs, a, work)
    text = "\n".join(report(configs, res, missing, a))
    Path(a.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
