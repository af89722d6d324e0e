"""The end-to-end acceptance suite: one test per scenario of ``tests/acceptance/scenarios/``.

Each scenario (``NAME.ini``, an imusim scenario, and ``NAME.expect.toml``, the run and the
assertions; docs/acceptance-suite.md) runs the unmodified ``imulogd`` under ``imusim
--virtual-time --truth``; the recording then goes through the ``imulog`` CLI (``--json``) and
every assertion group the expect file names is checked against the truth file
(``acceptance_checks``). All failures of a scenario are reported together, with the seed and the
command line that reproduce the run. ``make acceptance`` runs this module alone and writes
``out/acceptance.xml`` (JUnit).
"""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest
from acceptance_checks import CHECKERS, Run, check_stderr
from acceptance_expect import CHECKS, Expect, load_expect
from simrun import IMULOGD, IMUSIM, ROOT, run_to_end

SCENARIOS = Path(__file__).resolve().parent / "scenarios"


def _scenarios() -> list[object]:
    """One parameter per expect file, named by the scenario; a bad file fails the collection
    with its message (file and key)."""
    return [pytest.param(e, id=e.name)
            for e in (load_expect(p) for p in sorted(SCENARIOS.glob("*.expect.toml")))]


def command(e: Expect, out_dir: Path) -> list[str]:
    """The run: imusim (virtual time, the seed, the scenario, a truth file) around imulogd."""
    return [str(IMUSIM), "--virtual-time", "--seed", str(e.seed), "--scenario", str(e.scenario),
            "--truth", str(out_dir / f"{e.name}.truth.json"), "--", str(IMULOGD),
            *e.daemon_args(), "--quiet", "--out", str(out_dir / f"{e.name}.imlog")]


def rerun_line(e: Expect) -> str:
    """The command that reproduces the run from the repository root, into out/acceptance."""
    cmd = command(e, ROOT / "out" / "acceptance")
    rel = [str(Path(c).relative_to(ROOT)) if c.startswith(str(ROOT)) else c for c in cmd]
    rec = f"out/acceptance/{e.name}.imlog"
    return (f"mkdir -p out/acceptance && rm -f {rec} && {shlex.join(rel)} && "
            f".venv/bin/imulog info {rec}")


def report(e: Expect, failures: dict[str, list[str]], run: Run) -> str:
    """The failure message: the scenario, its seed, what failed, how to rerun it."""
    lines = [f"scenario {e.name} (seed {e.seed}): {e.description}"]
    for group, fails in failures.items():
        lines += [f"  [{group}] {f}" for f in fails]
    lines += [f"  files of this run: {run.rec.parent}",
              f"  rerun: {rerun_line(e)}"]
    return "\n".join(lines)


@pytest.mark.parametrize("expect", _scenarios())
def test_scenario(firmware: Path, tmp_path: Path, expect: Expect) -> None:
    """Run the scenario, apply every assertion group its expect file names, report them all."""
    e = expect
    cmd = command(e, tmp_path)
    proc = run_to_end(cmd, e.timeout_s, f"scenario {e.name} (seed {e.seed}): {shlex.join(cmd)}")
    run = Run(e, proc, tmp_path / f"{e.name}.imlog", tmp_path / f"{e.name}.truth.json")
    failures: dict[str, list[str]] = {}
    if e.exit_code == 0 and proc.returncode != 0:
        failures["exit"] = [f"imulogd exit {proc.returncode}: {proc.stderr.strip()[-600:]}"]
        pytest.fail(report(e, failures, run), pytrace=False)
    for group in (g for g in CHECKS if g in e.checks):
        try:
            fails = CHECKERS[group](run)
        except AssertionError as err:  # a host command failed: the group cannot be judged
            fails = [str(err)]
        if fails:
            failures[group] = fails
    if bad := check_stderr(run):
        failures.setdefault("exit", []).extend(bad)
    for m in run.match.values() if e.exit_code == 0 else ():
        print(f"{e.name}: {m.describe()}")
    unexpected = {g: f for g, f in failures.items() if g not in e.known}
    if unexpected:
        pytest.fail(report(e, unexpected, run), pytrace=False)
    fixed = sorted(set(e.known) - set(failures))
    if fixed:
        pytest.fail(f"scenario {e.name} (seed {e.seed}): the known failure of {fixed} "
                    f"({'; '.join(e.known[g] for g in fixed)}) no longer happens: remove it "
                    "from [known]", pytrace=False)
    if e.known:
        pytest.xfail(report(e, failures, run) + "\n  known: " + "; ".join(e.known.values()))
