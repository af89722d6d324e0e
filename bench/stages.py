"""How long each step of ``make bench`` takes: the run-time budget of the benchmark itself.

``python bench/stages.py run LOG NAME -- CMD ...`` runs CMD, then appends one JSON line
``{"stage", "wall_s", "cpu_s", "status"}`` to LOG (CMD's exit status is passed on; a failed
step is recorded too). ``python bench/stages.py report LOG --out FILE`` writes the Markdown
section: each step's wall-clock and CPU time (children's user + system), the total, and the
total against the 15-minute budget (issue #9: "rerunnable on a laptop in ≤ 15 min").
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

#: The budget of a whole ``make bench`` run, s.
BUDGET_S = 15 * 60.0


def run(log: Path, name: str, cmd: list[str]) -> int:
    """Run ``cmd`` and append its times to ``log``; its exit status."""
    if not cmd:
        raise SystemExit("stages: no command after --")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    try:
        status = subprocess.call(cmd)
    except OSError as e:
        raise SystemExit(f"stages: cannot run {cmd[0]}: {e.strerror}") from None
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    with log.open("a", encoding="utf-8") as f:
        f.write(json.dumps({"stage": name, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
                            "status": status}) + "\n")
    return status


def read_log(log: Path) -> list[dict]:
    """The steps recorded in ``log`` (the last record of each stage name wins)."""
    try:
        text = log.read_text(encoding="utf-8")
    except OSError as e:
        raise SystemExit(f"stages: {log}: {e.strerror}") from None
    steps: dict[str, dict] = {}
    for i, line in enumerate(text.splitlines(), 1):
        try:
            rec = json.loads(line)
            steps[str(rec["stage"])] = {"stage": str(rec["stage"]),
                                        "wall_s": float(rec["wall_s"]),
                                        "cpu_s": float(rec["cpu_s"]),
                                        "status": int(rec["status"])}
        except (ValueError, KeyError, TypeError):
            raise SystemExit(f"stages: {log}:{i}: not a stage record") from None
    return list(steps.values())


def report(log: Path, out: Path) -> None:
    steps = read_log(log)
    total = sum(s["wall_s"] for s in steps)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "## How long `make bench` takes",
        "",
        ("Command: `make bench` (each step timed by `bench/stages.py`). Machine: "
        f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}; "
        f"1-minute load average {load:.1f} at the end."),
        "",
        "| step | wall s | CPU s (user + system) | status |",
        "|---|---|---|---|",
    ]
    for s in steps:
        lines.append(f"| {s['stage']} | {s['wall_s']:.0f} | {s['cpu_s']:.0f} | "
                     f"{'ok' if s['status'] == 0 else 'failed (' + str(s['status']) + ')'} |")
    verdict = "within" if total <= BUDGET_S else "**over**"
    lines += [
        (f"| **total** | **{total:.0f}** ({total / 60:.1f} min) | "
        f"{sum(s['cpu_s'] for s in steps):.0f} | |"),
        "",
        (f"Total {total / 60:.1f} min, {verdict} the {BUDGET_S / 60:.0f}-minute budget on this "
        "machine. The acquisition step runs the daemon in real time (its length is set by its "
        "run durations, not by the CPU); the others scale with the CPU. The first run also "
        "makes the analysis benchmark's 3 h recordings (kept in out/bench for later runs)."),
        "",
    ]
    out.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["run"]:
        if "--" not in args or args.index("--") != 3:
            raise SystemExit("usage: stages.py run LOG NAME -- CMD ...")
        return run(Path(args[1]), args[2], args[4:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rp = sub.add_parser("report")
    rp.add_argument("log")
    rp.add_argument("--out", required=True)
    a = ap.parse_args(args)
    report(Path(a.log), Path(a.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
