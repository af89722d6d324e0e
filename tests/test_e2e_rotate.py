"""imulogd rotation (docs/imulogd.md "Segments", format.md §4.1): by time, by size, on SIGHUP,
and when the next segment's name is taken. The segments are read back as one recording."""

from __future__ import annotations

import json
import signal
import subprocess
from pathlib import Path

import pytest
from imulog.reader import Recording
from simrun import IMULOGD, IMUSIM, imulog_json, run, run_signalled

RATE = 200


def _vrun(tmp: Path, *args: str, duration: int = 65) -> subprocess.CompletedProcess:
    r = run([IMUSIM, "--virtual-time", "--truth", tmp / "truth.json", "--", IMULOGD,
             "--rate", str(RATE), "--duration", str(duration), "--out", tmp / "run.imlog",
             *args])
    assert r.returncode == 0, r.stderr
    return r


def _segments(tmp: Path) -> list[Path]:
    return sorted(tmp.glob("run*.imlog"))


def _check_set(tmp: Path, n: int) -> dict:
    """n segments named run.imlog, run.s001.imlog, ...: one recording, every sample accounted."""
    files = _segments(tmp)
    assert [f.name for f in files] == ["run.imlog"] + [f"run.s{i:03d}.imlog"
                                                       for i in range(1, n)]
    heads = [imulog_json("info", f) for f in files]
    assert [h["segment_index"] for h in heads] == list(range(n))
    assert len({h["recording_id"] for h in heads}) == 1
    assert len({h["file_id"] for h in heads}) == n
    for h in heads[:-1]:
        assert h["closed_cleanly"] is True
        assert {s["end"]["stop_reason_name"] for s in h["sensors"]} == {"rotated"}
        assert [e["text"] for e in h["events"] if e["name"] == "ROTATE"]
    whole = imulog_json("info", tmp)  # the directory: the set as one recording
    assert whole["damage"]["problems"] == []
    for s in whole["sensors"]:
        assert s["lost"] == 0
        assert s["samples"] == s["last_seq"] + 1  # seq continues across the files
    return whole


@pytest.mark.usefixtures("firmware")
def test_rotate_by_time(tmp_path: Path) -> None:
    _vrun(tmp_path, "--rotate-time", "20s")
    whole = _check_set(tmp_path, 4)  # 0-20, 20-40, 40-60, 60-65 s
    assert whole["duration_s"] == pytest.approx(65, abs=0.1)
    rec = Recording(str(_segments(tmp_path)[1]))
    span = (rec.samples(0).t_ns[-1] - rec.samples(0).t_ns[0]) * 1e-9
    assert span == pytest.approx(20, abs=0.2)


@pytest.mark.usefixtures("firmware")
def test_rotate_by_size(tmp_path: Path) -> None:
    _vrun(tmp_path, "--rotate-size", "1M", "--rate", "800", duration=60)
    files = _segments(tmp_path)
    assert len(files) >= 2
    for f in files[:-1]:  # rotated at the first wake-up past 1 MiB: one drain's blocks more
        assert (1 << 20) <= f.stat().st_size <= (1 << 20) + 64 * 1024, f
    _check_set(tmp_path, len(files))


@pytest.mark.usefixtures("firmware")
def test_sighup_starts_a_segment(tmp_path: Path) -> None:
    out = tmp_path / "run.imlog"
    r = run_signalled([IMUSIM, "--", IMULOGD, "--rate", str(RATE), "--duration", "6",
                       "--out", out], [(2.0, signal.SIGHUP)])
    assert r.returncode == 0, r.stderr
    assert "segment 1: " in r.stderr
    whole = _check_set(tmp_path, 2)
    assert whole["duration_s"] == pytest.approx(6, abs=0.5)


@pytest.mark.usefixtures("firmware")
def test_a_taken_segment_name_leaves_the_recording_in_its_file(tmp_path: Path) -> None:
    taken = tmp_path / "run.s001.imlog"
    taken.write_bytes(b"")
    r = _vrun(tmp_path, "--rotate-time", "20s", duration=45)
    warnings = [ln for ln in r.stderr.splitlines() if "cannot start segment" in ln]
    assert len(warnings) == 1, r.stderr  # reported once, retried quietly every 10 s
    assert "File exists" in warnings[0] and "run.imlog" in warnings[0]
    assert taken.stat().st_size == 0  # someone else's file is not touched
    doc = imulog_json("info", tmp_path / "run.imlog")
    assert doc["duration_s"] == pytest.approx(45, abs=0.1)
    assert {s["end"]["stop_reason_name"] for s in doc["sensors"]} == {"duration"}
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert truth["chips"]["gyro"]["samples"] >= doc["sensors"][0]["samples"]
