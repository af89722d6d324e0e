"""Golden recordings: the format and the outputs stay what they were, unless changed on purpose.

``tests/data/golden-v1.0.imlog`` is a frozen format 1.0 recording, written by imulogd 0.1.0 under
``imusim --virtual-time`` with ``tests/data/golden.ini`` (a NACK burst gives READ_ERROR events and
a GAP); ``-torn`` is cut inside its last block and ``-flipped`` has one flipped payload byte.
``golden-v1.1.imlog`` is a format 1.1 recording (FIFO gyro with DRAIN records, timer accel)
written by ``tests/data/make_golden_v11.py`` with the independent test writer, with ``-torn``,
``-flipped`` and ``-spliced`` (another recording's header in front of its blocks) variants.
``golden-daemon.imlog`` is imulogd's output for the scene of the 1.0 file.
``tests/data/make-golden`` regenerates them (never the frozen 1.0 files) and the expected JSON
outputs; run it only for an intended change.

Three things are checked:
- today's reader gives the committed outputs for the committed files of both versions (old files
  stay readable);
- the variants are damaged the way they claim;
- today's daemon, same scene and seed, writes the same bytes as ``golden-daemon.imlog``, apart
  from what differs per run by design: the host name, the 1.1 file and recording ids, every
  block's file_tag and the CRCs that cover them (the writer has not drifted from the format).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from simrun import IMULOGD, IMUSIM, ROOT

DATA = ROOT / "tests" / "data"
REGEN = "if the change is intended, run tests/data/make-golden and commit the new files"
ALLAN_TAUS = "0.02,0.05,0.1,0.2"  # as in make-golden


def _same(a: object, b: object, where: str = "$") -> None:
    """Structural equality; floats to 1e-12 relative (BLAS summation order may differ)."""
    if isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, int | float) and isinstance(b, int | float), where
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0), f"{where}: {a} != {b}; {REGEN}"
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{where}: keys differ; {REGEN}"
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{where}: lengths differ; {REGEN}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}; {REGEN}"


NAMES = ["golden-v1.0", "golden-v1.0-torn", "golden-v1.0-flipped",
         "golden-v1.1", "golden-v1.1-torn", "golden-v1.1-flipped"]
CASES = ([(n, c) for n in NAMES for c in ("info", "jitter", "allan", "analyze")]
         + [("golden-v1.1-spliced", c) for c in ("info", "jitter")])


@pytest.mark.parametrize(("name", "command"), CASES)
def test_reader_gives_the_committed_outputs(name: str, command: str) -> None:
    extra = ["--taus", ALLAN_TAUS] if command == "allan" else []
    proc = subprocess.run(
        [sys.executable, "-m", "imulog.cli", command, f"{name}.imlog", "--json", *extra],
        cwd=DATA, capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    expected = json.loads((DATA / f"{name}.{command}.json").read_text())
    _same(json.loads(proc.stdout), expected)


def test_damage_is_what_the_variants_say() -> None:
    """The variants really are damaged the way the docs of this module say (guards make-golden)."""
    info = {n: json.loads((DATA / f"golden-v1.0{n}.info.json").read_text())
            for n in ("", "-torn", "-flipped")}
    assert info[""]["closed_cleanly"] and info[""]["damaged_blocks"] == 0
    assert not info["-torn"]["closed_cleanly"] and info["-torn"]["torn_tail_bytes"] > 0
    assert info["-flipped"]["damaged_blocks"] == 1
    lost = {s["chip"]: s["lost"] for s in info[""]["sensors"]}
    assert lost["MMA8451Q"] > 0 and lost["FXAS21002C"] == 0  # the NACK burst hit the accel


def test_v11_variants_are_what_they_say() -> None:
    info = {n: json.loads((DATA / f"golden-v1.1{n}.info.json").read_text())
            for n in ("", "-torn", "-flipped", "-spliced")}
    good = info[""]
    assert good["format_version"] == "1.1" and good["segment_index"] == 0
    assert good["file_id"] == good["recording_id"]
    assert good["closed_cleanly"] and good["damaged_blocks"] == 0 and good["foreign_blocks"] == 0
    gyro, accel = good["sensors"]
    assert (gyro["acq_mode"], gyro["fifo_watermark"], gyro["int_wired"]) == ("fifo", 25, True)
    assert gyro["drains"]["count"] > 0 and gyro["drains"]["overflows"] == 1
    assert gyro["gaps_estimated"] == 1 and gyro["flags"]["TS_RECONSTRUCTED"] == gyro["samples"]
    assert accel["acq_mode"] == "timer" and accel["poll_period_ns"] > 0
    assert not info["-torn"]["closed_cleanly"] and info["-torn"]["torn_tail_bytes"] > 0
    assert info["-flipped"]["damaged_blocks"] == 1
    sp = info["-spliced"]
    assert sp["recording_id"] != good["recording_id"]
    assert all(s["samples"] == 0 for s in sp["sensors"]) and sp["damaged_blocks"] == 0
    assert sp["damage"]["blocks"] == 0 and sp["foreign_blocks"] > 0
    assert [p["kind"] for p in sp["damage"]["problems"]] == ["foreign_block"]


def _per_run_fields_cleared(b: bytearray) -> bytearray:
    """Zero what differs between two runs by design: the host name (header offset 40, 64 bytes),
    the 1.1 file and recording ids (§1.2), the header CRC, each block's file_tag and CRC."""
    hlen = int.from_bytes(b[12:16], "little")
    n, dlen = int.from_bytes(b[136:138], "little"), int.from_bytes(b[138:140], "little")
    b[40:104] = bytes(64)
    if int.from_bytes(b[10:12], "little") >= 1:
        ext = 144 + n * dlen
        b[ext : ext + 16] = bytes(16)
    b[hlen - 4 : hlen] = bytes(4)
    pos = hlen
    while pos + 32 <= len(b):
        b[pos + 24 : pos + 32] = bytes(8)
        pos += 32 + int.from_bytes(b[pos + 20 : pos + 24], "little")
    return b


def test_writer_has_not_drifted(firmware: Path, tmp_path: Path) -> None:
    path = tmp_path / "again.imlog"
    proc = subprocess.run(
        [str(IMUSIM), "--virtual-time", "--scenario", str(DATA / "golden.ini"), "--",
         str(IMULOGD), "--rate", "100", "--duration", "2", "--quiet", "--out", str(path)],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    new = _per_run_fields_cleared(bytearray(path.read_bytes()))
    old = _per_run_fields_cleared(bytearray((DATA / "golden-daemon.imlog").read_bytes()))
    assert len(new) == len(old), f"length {len(new)} != {len(old)}; {REGEN}"
    if new != old:
        first = next(i for i in range(len(old)) if new[i] != old[i])
        pytest.fail(f"the daemon's output differs from the golden file at byte {first}; {REGEN}")
