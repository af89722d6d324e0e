"""Smoke check of bench/bench_acq.py (not a measurement, nothing timed): two modes at 200 Hz
for a few seconds write the Markdown section with its table and target lines, and the chart."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from simrun import ROOT


@pytest.mark.usefixtures("firmware")
def test_bench_acq_quick_writes_its_section_and_chart(tmp_path: Path) -> None:
    out, fig = tmp_path / "acq.md", tmp_path / "acq.png"
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_acq.py"), "--duration", "3",
                        "--baseline", "1", "--repeat", "1", "--rates", "200", "--modes",
                        "timer", "fifo", "--jobs", "2", "--out", str(out), "--figure",
                        str(fig)], capture_output=True, text=True, timeout=600, check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    text = out.read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith(("| timer |", "| fifo |"))]
    assert len(rows) == 4  # 2 modes x (no stall, stalls)
    assert "- fifo-200-0: ≤ 1/16 I²C transactions per sample:" in text
    assert "daemon CPU ≤ 1/10 of timer mode's" in text
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 10_000
    assert f"]({fig.as_posix()})" in text  # outside docs/: linked by its path


@pytest.mark.parametrize("flag", ["--out", "--figure"])
def test_an_unwritable_output_is_refused_before_any_run(tmp_path: Path, flag: str) -> None:
    paths = {"--out": str(tmp_path / "acq.md"), "--figure": str(tmp_path / "acq.png")}
    paths[flag] = str(tmp_path / "absent" / "x")
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_acq.py"),
                        *(x for kv in paths.items() for x in kv)],
                       capture_output=True, text=True, timeout=60, check=False)
    assert p.returncode == 2
    assert p.stderr.splitlines()[-1] == (f"bench_acq.py: error: {flag} {paths[flag]}: folder "
                                         f"{tmp_path / 'absent'} does not exist or is not "
                                         "writable")
