"""bench/stages.py: the step timer of ``make bench`` records each step (also a failed one) and
reports the total against the 15-minute budget. Nothing here is timed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STAGES = [sys.executable, str(ROOT / "bench" / "stages.py")]


def test_steps_are_logged_with_their_status_and_reported(tmp_path):
    log = tmp_path / "s.jsonl"
    ok = subprocess.run([*STAGES, "run", str(log), "one", "--", sys.executable, "-c",
                         "sum(range(10**6))"], check=False)
    bad = subprocess.run([*STAGES, "run", str(log), "two", "--", sys.executable, "-c",
                          "raise SystemExit(3)"], check=False)
    assert (ok.returncode, bad.returncode) == (0, 3)
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    assert [(r["stage"], r["status"]) for r in recs] == [("one", 0), ("two", 3)]
    assert all(r["wall_s"] >= 0 and r["cpu_s"] >= 0 for r in recs)
    out = tmp_path / "s.md"
    subprocess.run([*STAGES, "report", str(log), "--out", str(out)], check=True,
                   capture_output=True)
    text = out.read_text()
    assert "| one |" in text and "failed (3)" in text and "15-minute budget" in text
    assert "within" in text  # two tiny steps


@pytest.mark.parametrize("content", ["not json\n", '{"stage": "x"}\n'])
def test_a_damaged_log_is_one_line_naming_the_line(tmp_path, content):
    log = tmp_path / "s.jsonl"
    log.write_text(content)
    p = subprocess.run([*STAGES, "report", str(log), "--out", str(tmp_path / "o.md")],
                       check=False, capture_output=True, text=True)
    assert p.returncode != 0 and p.stderr.strip() == f"stages: {log}:1: not a stage record"


def test_a_missing_command_is_an_error(tmp_path):
    p = subprocess.run([*STAGES, "run", str(tmp_path / "l"), "x", "--",
                        str(tmp_path / "absent")], check=False, capture_output=True, text=True)
    assert p.returncode != 0 and "cannot run" in p.stderr and p.stderr.count("\n") == 1
