"""Durability of a recording (format.md §4): what a crash or a full disk leaves is readable.

- kill -9 of ``imusim -- imulogd`` at seeded random instants, in real time (a crash cannot be
  staged in virtual time): the file reads with no problem at all (a torn tail is not one), every
  sample read is one the daemon produced in order, and the samples missing at the tail are at
  most the flush age (1 s: a record is handed to the kernel at most 1 s after its time stamp)
  at the rate, plus a margin for a loaded machine.
- a full filesystem (a 64 KiB tmpfs in a private mount namespace, where ``unshare -m`` and
  ``mount`` are allowed; skipped with the reason elsewhere): exit code 5, one line naming the
  error, and every completed block readable.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from imulog.reader import Recording
from imulog.segments import open_set
from simrun import IMULOGD, IMUSIM

RATE_HZ = 200
TRIALS = 20
#: Tail loss allowed, s: the flush age 1 s + 1.5 s for a loaded machine (a kill -9 keeps what
#: write() handed to the kernel, so the fsync interval does not count; 1 s is the expected worst).
TAIL_S = 2.5


def _check_clean_prefix(path: Path) -> Recording:
    rec = Recording(path)
    assert rec.problems == [], rec.problems
    assert rec.damaged_blocks == 0 and rec.foreign_blocks == 0
    for s in rec.sensors:
        c = rec.columns(s, ("seq", "t_ns"))
        seq, t = c["seq"], c["t_ns"]
        if seq.size:
            g = rec.gaps(s)
            # nothing corrupt accepted: seqs strictly increase, accounted by the GAP records
            assert np.all(np.diff(seq) >= 1)
            assert int(seq[-1]) + 1 - seq.size == int(g["count"].astype(np.int64).sum())
            assert np.all(np.diff(t) > 0)
    return rec


@pytest.mark.parametrize("trial", range(TRIALS))
def test_kill_9_leaves_a_clean_prefix(firmware: Path, tmp_path: Path, trial: int) -> None:
    rnd = random.Random(1000 + trial)
    path = tmp_path / "k.imlog"
    proc = subprocess.Popen(
        [str(IMUSIM), "--", str(IMULOGD), "--rate", str(RATE_HZ), "--quiet", "--out", str(path)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert proc.stdout is not None
        proc.stdout.readline()  # "recording to ...": the header is on disk
        time.sleep(rnd.uniform(0.2, 2.5))
        kill_ns = time.monotonic_ns()  # CLOCK_MONOTONIC, the clock of t_mono_ns (real time)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
        if proc.stdout is not None:
            proc.stdout.close()
    rec = _check_clean_prefix(path)
    assert not rec.closed_cleanly
    for s in rec.sensors:
        last = rec.summary(s).t_max_ns
        if last is None:  # killed before the first flush: allowed only that early
            assert kill_ns - rec.header.t0_mono_ns < TAIL_S * 1e9
            continue
        assert (kill_ns - last) * 1e-9 <= TAIL_S, f"{s.chip}: {(kill_ns - last) * 1e-9:.3f} s lost"


def _can_mount_tmpfs(d: Path) -> str | None:
    if shutil.which("unshare") is None:
        return "unshare(1) not installed"
    r = subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o size=64k tmpfs {d}"],
                       capture_output=True, text=True, check=False)
    return None if r.returncode == 0 else f"cannot mount a tmpfs here: {r.stderr.strip()}"


def _record_on_full_tmpfs(tmp: Path, size: str, *args: str
                          ) -> tuple[subprocess.CompletedProcess, Path]:
    """``imulogd ARGS --out MNT/r.imlog`` in virtual time on a tmpfs of ``size`` in a private
    mount namespace (skipped where that cannot be mounted); its result, and the folder the files
    it left were copied to."""
    mnt, keep = tmp / "mnt", tmp / "kept"
    mnt.mkdir()
    keep.mkdir()
    why = _can_mount_tmpfs(mnt)
    if why:
        pytest.skip(why)
    script = (f"mount -t tmpfs -o size={size} tmpfs {mnt} && "
              f"{IMUSIM} --virtual-time -- {IMULOGD} {' '.join(args)} --quiet "
              f"--out {mnt}/r.imlog; rc=$?; cp {mnt}/*.imlog {keep}; exit $rc")
    return subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True,
                          timeout=120, check=False), keep


def test_full_filesystem_exit_5_and_blocks_readable(firmware: Path, tmp_path: Path) -> None:
    r, keep = _record_on_full_tmpfs(tmp_path, "64k", "--rate", "400", "--duration", "600")
    out = keep / "r.imlog"
    assert r.returncode == 5, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "No space left on device" in lines[0], r.stderr
    rec = _check_clean_prefix(out)
    assert rec.n_blocks > 10 and not rec.closed_cleanly
    assert out.stat().st_size > 60_000  # the filesystem was filled, not refused early


def test_full_filesystem_while_rotating_keeps_every_segment_readable(firmware: Path,
                                                                     tmp_path: Path) -> None:
    """The disk fills in the third 1 MiB segment: exit 5 with one line naming that segment,
    the two rotated segments closed cleanly, and the set reads as one recording."""
    r, keep = _record_on_full_tmpfs(tmp_path, "2600k", "--rate", "800", "--duration", "600",
                                    "--rotate-size", "1M")
    assert r.returncode == 5, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "recording to" not in ln]
    assert len(lines) == 1 and "No space left on device" in lines[0], r.stderr
    assert "r.s002.imlog" in lines[0]
    files = sorted(keep.glob("*.imlog"))
    assert [f.name for f in files] == ["r.imlog", "r.s001.imlog", "r.s002.imlog"]
    for f in files[:2]:
        assert Recording(f).closed_cleanly
    last = Recording(files[2])  # its seqs continue the set's, so not _check_clean_prefix
    assert last.problems == [] and last.damaged_blocks == 0 and last.foreign_blocks == 0
    assert not last.closed_cleanly and last.n_blocks > 10
    whole = open_set(keep)
    assert whole.problems == []
    for s in whole.sensors:
        seq = whole.columns(s, ("seq",))["seq"]
        assert seq.size > 40_000 and np.all(np.diff(seq) == 1)  # nothing lost across the set
