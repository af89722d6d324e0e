"""End-to-end serial streaming: ``imulogd --serial`` under imusim, ``imulog capture`` with
pyserial, and between them a relay over two pty pairs that damages chosen frames, injects
garbage, stops reading (a blocked link) or cuts the cable (docs/format.md, "Serial stream").

The daemon runs in virtual time, so its samples are the same at every run; the relay works
frame by frame (it forwards each frame whole after its delimiter), which lets it know exactly
which block each damage hits.
"""

from __future__ import annotations

import fcntl
import json
import os
import select
import signal
import struct
import subprocess
import sys
import termios
import threading
import time
import tty
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from imulog.capture import FRAME_BLOCK, decode_frame, split_recording
from imulog.reader import Recording
from simrun import IMULOGD, IMUSIM, run

SAMPLE = 1


@dataclass
class Relay:
    """Copies the daemon's pty to the capture's pty frame by frame, with damage.

    ``damage`` maps the index of a SAMPLE block frame (0 = the first) to ``drop`` (one byte
    removed from its middle) or ``flip`` (one bit of its middle byte flipped, never into a
    zero, which would split it); ``garbage_after`` lists frame indices (all frames) after which
    a run of non-zero junk and a delimiter is sent. ``cut_after``: after that many frames the
    capture side is closed after that many SAMPLE block frames (the cable is cut; the daemon's
    side is still drained).
    ``block_after``: after that many frames the relay stops reading the daemon's side.
    """

    damage: dict[int, str] = field(default_factory=dict)
    garbage_after: tuple[int, ...] = ()
    cut_after: int | None = None
    block_after: int | None = None
    damaged_blocks: list[bytes] = field(default_factory=list)
    frames: int = 0

    def __post_init__(self) -> None:
        self.dm, self.ds = os.openpty()
        self.cm, self.cs = os.openpty()
        tty.setraw(self.ds)
        tty.setraw(self.cs)
        self.daemon_port = os.ttyname(self.ds)
        self.capture_port = os.ttyname(self.cs)
        self.go = threading.Event()
        self.stop = threading.Event()
        self.blocked = threading.Event()
        self._samples_seen = 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _out(self, data: bytes) -> None:
        if self.cm < 0:
            return
        view = memoryview(data)
        while view:
            view = view[os.write(self.cm, view):]

    def _frame(self, run_: bytes) -> None:
        """One run between delimiters, forwarded (perhaps damaged) with its delimiter."""
        try:
            f = decode_frame(run_)
        except ValueError:
            f = None
        wire = bytearray(run_)
        if f is not None and f.type == FRAME_BLOCK and struct.unpack_from("<H", f.body, 12)[0] \
                == SAMPLE:
            how = self.damage.get(self._samples_seen)
            self._samples_seen += 1
            mid = len(wire) // 2
            if how == "drop":
                del wire[mid]
            elif how == "flip":
                bit = next(b for b in range(8) if wire[mid] ^ (1 << b))
                wire[mid] ^= 1 << bit
            if how:
                self.damaged_blocks.append(f.body)
        self._out(bytes(wire) + b"\x00")
        self.frames += 1
        if self.frames - 1 in self.garbage_after:
            self._out(bytes(range(1, 200)) + b"\x00")
        if self.cut_after is not None and self._samples_seen >= self.cut_after and self.cm >= 0:
            # What was on the wire before the cut arrives (a pty drops its unread input at
            # the hang-up, a UART receiver would not): wait until the capture has read it.
            for _ in range(200):
                if not struct.unpack("i", fcntl.ioctl(self.cs, termios.FIONREAD, b"\0" * 4))[0]:
                    break
                self.stop.wait(0.05)
            os.close(self.cm)
            self.cm = -1
        if self.block_after is not None and self.frames >= self.block_after:
            self.blocked.set()

    def _run(self) -> None:
        self.go.wait()
        pending = bytearray()
        while not self.stop.is_set():
            if self.blocked.is_set():
                self.stop.wait(0.05)
                continue
            ready, _, _ = select.select([self.dm], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self.dm, 65536)
            except OSError:  # the daemon closed its side and nothing else holds it
                self.stop.wait(0.05)
                continue
            pending += data
            *runs, rest = bytes(pending).split(b"\x00")
            pending = bytearray(rest)
            for r in runs:
                if r:
                    self._frame(r)

    def close(self) -> None:
        self.go.set()
        self.stop.set()
        self._thread.join(timeout=10)
        for fd in (self.dm, self.ds, self.cm, self.cs):
            if fd >= 0:
                os.close(fd)


@pytest.fixture
def relay_factory():
    made: list[Relay] = []

    def make(**kw) -> Relay:
        r = Relay(**kw)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()


def _daemon(port: str, out: Path, *args: str) -> list[str]:
    return [str(IMUSIM), "--virtual-time", "--seed", "5", "--", str(IMULOGD), "--serial", port,
            "--baud", "921600", "--out", str(out), "--status-interval", "0", *args]


def _start_capture(port: str, out: Path, *args: str) -> subprocess.Popen[str]:
    """``imulog capture`` started and waited for until its port is open."""
    p = subprocess.Popen([sys.executable, "-m", "imulog.cli", "capture", "--port", port,
                          "--baud", "921600", "--out", str(out), "--json", *args],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stderr is not None
    line = p.stderr.readline()
    assert "capturing" in line, line + p.stderr.read()
    return p


def _capture_daemon_run(relay: Relay, tmp_path: Path, exit_status: int) -> tuple[dict, str]:
    """Capture on the relay's far side while the daemon records 10 s into own.imlog (and
    streams); the capture's JSON summary and stderr, after checking both exit statuses."""
    p = _start_capture(relay.capture_port, tmp_path / "cap.imlog", "--idle-timeout", "60")
    relay.go.set()
    d = run(_daemon(relay.daemon_port, tmp_path / "own.imlog", "--duration", "10"))
    assert d.returncode == 0, d.stderr
    out, err = p.communicate(timeout=60)
    assert p.returncode == exit_status, err
    return json.loads(out), err


def _samples(path: Path) -> dict[int, dict[int, tuple]]:
    """Per sensor: seq -> (t_ns, raw x, y, z, flags), as the reader reads them."""
    rec = Recording(path)
    out = {}
    for s in rec.sensors:
        smp = rec.samples(s.sensor_id)
        out[s.sensor_id] = {int(q): (int(t), *map(int, r), int(f)) for q, t, r, f in
                            zip(smp.seq, smp.t_ns, smp.raw, smp.flags, strict=True)}
    return out


def _block_seqs(block: bytes) -> list[tuple[int, int]]:
    """(sensor, seq) of every SAMPLE record in a SAMPLE block."""
    n = struct.unpack_from("<I", block, 16)[0]
    recs = np.frombuffer(block, dtype=np.uint8, count=n * 24, offset=32).reshape(n, 24)
    seqs = recs[:, 4:8].copy().view("<u4").ravel()
    return list(zip(recs[:, 1].tolist(), seqs.tolist(), strict=True))


def test_capture_equals_file_except_the_damaged_frames(tmp_path: Path, relay_factory) -> None:
    """Garbage twice, one dropped byte, one flipped bit: the capture holds every block of the
    daemon's file except the two damaged ones, counts four bad frames and two missing, and
    stops by itself at the END block."""
    relay = relay_factory(damage={2: "drop", 4: "flip"}, garbage_after=(1, 6))
    cap, own = tmp_path / "cap.imlog", tmp_path / "own.imlog"
    doc, err = _capture_daemon_run(relay, tmp_path, 0)
    assert doc["ended"] and doc["bad_frames"] == 4, doc
    assert doc["missing_frames"] == 2 and doc["daemon_dropped"] == 0, doc
    assert "the recording ended" in err and "bad frames 4" in err

    hdr, blocks = split_recording(own.read_bytes())
    assert len(relay.damaged_blocks) == 2
    kept = [b for b in blocks if b not in relay.damaged_blocks]
    assert len(kept) == len(blocks) - 2
    assert cap.read_bytes() == hdr + b"".join(kept)

    got, want = _samples(cap), _samples(own)
    lost = {k for b in relay.damaged_blocks for k in _block_seqs(b)}
    assert lost
    for sid, smp in want.items():
        assert got[sid] == {q: v for q, v in smp.items() if (sid, q) not in lost}


def test_cut_cable_stops_the_capture_with_a_clear_line(tmp_path: Path, relay_factory) -> None:
    """The capture side disappears after the third SAMPLE block: capture stops (exit 3) with
    the file readable up to its last block; the daemon records on, its file complete."""
    relay = relay_factory(cut_after=3)
    cap, own = tmp_path / "cap.imlog", tmp_path / "own.imlog"
    doc, err = _capture_daemon_run(relay, tmp_path, 3)
    assert "went away (cable cut?)" in err
    assert doc["link_lost"] and not doc["ended"] and doc["bad_frames"] == 0
    got, want = _samples(cap), _samples(own)
    assert sum(map(len, got.values())) > 0, json.dumps(doc)
    for sid, smp in got.items():  # a prefix of the daemon's samples
        assert smp == {q: want[sid][q] for q in smp}
        assert sorted(smp) == sorted(want[sid])[:len(smp)]


def test_blocked_link_never_costs_file_samples(tmp_path: Path, relay_factory) -> None:
    """The relay stops reading after the first frame: the stream drops frames (counted on
    stderr and in STREAM_DROP events), the file loses nothing (no gap, exact accounting)."""
    relay = relay_factory(block_after=1)
    relay.go.set()
    own = tmp_path / "own.imlog"
    d = run(_daemon(relay.daemon_port, own, "--duration", "60", "--rate", "800", "--mode",
                    "timer"), timeout=180)
    assert d.returncode == 0, d.stderr
    line = next(ln for ln in d.stderr.splitlines() if "serial " + relay.daemon_port in ln)
    dropped = int(line.rsplit("dropped ", 1)[1])
    assert dropped > 0, line
    rec = Recording(own)
    for s in rec.sensors:
        seq = rec.samples(s.sensor_id).seq
        assert len(rec.gaps(s.sensor_id)) == 0
        assert len(seq) == int(seq[-1]) + 1  # recorded = produced: nothing lost
    texts = [e.text for e in rec.events() if e.code == 9]
    assert texts and texts[-1].startswith("serial stream: ")


@pytest.mark.parametrize("check", [False, True])
def test_baud_that_cannot_carry_the_stream_is_refused(tmp_path: Path, check: bool) -> None:
    """800 Hz x 2 sensors at 115200 baud: refused, naming the rate that would do."""
    cmd = [str(IMULOGD), "--serial", "/dev/ttyS0", "--baud", "115200", "--rate", "800",
           "--mode", "timer", "--out", str(tmp_path)]
    r = run([*cmd, "--check-config"] if check else cmd)
    assert r.returncode == 2
    assert r.stderr.splitlines()[0] == (
        "imulogd: --baud 115200 carries 11.5 kB/s; 800 Hz with 2 sensors needs 43.1 kB/s "
        "(39.2 kB/s + 10 % margin): use 460800 or more")
    assert not list(tmp_path.iterdir())


def test_ctrl_c_closes_the_capture_cleanly(tmp_path: Path, relay_factory) -> None:
    """SIGINT to ``imulog capture`` mid-stream (the daemon in real time, still recording): exit
    0 with its summary, and the file reads with no problem, a prefix of the daemon's samples."""
    relay = relay_factory()
    cap, own = tmp_path / "cap.imlog", tmp_path / "own.imlog"
    p = _start_capture(relay.capture_port, cap, "--idle-timeout", "60")
    relay.go.set()
    d = subprocess.Popen([str(IMUSIM), "--", str(IMULOGD), "--serial", relay.daemon_port,
                          "--baud", "921600", "--out", str(own), "--status-interval", "0",
                          "--duration", "30"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and (not cap.exists() or cap.stat().st_size < 20000):
            time.sleep(0.1)
        assert cap.exists() and cap.stat().st_size >= 20000, "no blocks captured in 20 s"
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        d.send_signal(signal.SIGINT)
        d.communicate(timeout=30)
    assert p.returncode == 0, err
    doc = json.loads(out)
    assert not doc["ended"] and not doc["link_lost"] and doc["bad_frames"] == 0, doc
    assert "Traceback" not in err
    rec = Recording(cap)
    assert rec.problems == [] and rec.damaged_blocks == 0
    got, want = _samples(cap), _samples(own)
    assert sum(map(len, got.values())) > 0
    for sid, smp in got.items():  # what was captured is the daemon's, from its start
        assert smp == {q: want[sid][q] for q in smp}
        assert sorted(smp) == sorted(want[sid])[:len(smp)]
