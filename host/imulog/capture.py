"""The serial stream of ``imulogd --serial`` into a recording (docs/format.md, "Serial stream").

The daemon sends the recording's own bytes — the file header, again every second, and every
block — each in one frame: ``COBS(F) 0x00`` where ``F`` is a 16-byte frame header (type,
version, reserved, ``frame_seq``, ``dropped``, ``body_len``), the body and a CRC-32 of the bytes
before it. This module decodes that stream (:class:`FrameReader`: splits at the 0x00 delimiters,
so it resynchronises at the next delimiter after any damage, and counts bad frames by reason),
assembles the blocks into a file (:class:`Assembler`: the first header, then the blocks in
stream order, each written whole, so the file is a valid recording up to its last good block at
any moment) and drives both from a pyserial port (:func:`capture`).

The frame layer is pure and needs no port: :func:`encode_frame` is the inverse of
:func:`decode_frame` (used by the tests, and a reference for other senders).
"""

from __future__ import annotations

import os
import struct
import time
import zlib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from . import format as F

__all__ = [
    "FRAME_BLOCK",
    "FRAME_HEADER",
    "Assembler",
    "CaptureError",
    "CaptureResult",
    "Frame",
    "FrameError",
    "FrameReader",
    "capture",
    "cobs_decode",
    "cobs_encode",
    "decode_frame",
    "encode_frame",
    "segment_path",
    "split_recording",
]

FRAME_HEADER = 1
FRAME_BLOCK = 2
FRAME_VERSION = 1
_HEAD = struct.Struct("<BBHIII")  # type, version, reserved, frame_seq, dropped, body_len
_CRC = struct.Struct("<I")
#: Largest body: a block with the format's largest payload (1 MiB) and its 32-byte header.
MAX_BODY = (1 << 20) + 32
#: Largest frame on the wire without its delimiter (COBS: one byte per 254, plus one).
MAX_WIRE = (_HEAD.size + MAX_BODY + _CRC.size) * 255 // 254 + 2
_MAGIC = b"\x89IMULOG\n"
_SYNC = b"\xa5\x5aIMBLK\r"
_U32 = 1 << 32


class FrameError(ValueError):
    """Bytes between two delimiters that are not a frame; ``reason`` is ``cobs``, ``length``,
    ``version`` or ``crc``."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class CaptureError(Exception):
    """The capture cannot start or go on (port, output file); one line for the user."""


@dataclass(frozen=True)
class Frame:
    """One good frame: its type, ``frame_seq``, the daemon's count of frames it ``dropped``
    before this one, and the body (a file header or one block, the recording's bytes)."""

    type: int
    seq: int
    dropped: int
    body: bytes


def cobs_encode(data: bytes) -> bytes:
    """COBS (Cheshire & Baker 1999) of ``data``: no zero byte in the result, no delimiter."""
    out = bytearray()
    # Each zero-free chunk: its code (length + 1, < 0xFF) stands for it and the zero after it
    # (none after the last); a chunk of 254 or more goes out in 0xFF blocks, no zero implied.
    for chunk in data.split(b"\x00"):
        while len(chunk) >= 254:
            out.append(0xFF)
            out += chunk[:254]
            chunk = chunk[254:]
        out.append(len(chunk) + 1)
        out += chunk
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of :func:`cobs_encode`; :class:`FrameError` (``cobs``) for a zero byte or a code
    that runs past the end."""
    if b"\x00" in data:
        raise FrameError("cobs", "zero byte inside a COBS frame")
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        j = i + code
        if j > n:
            raise FrameError("cobs", f"COBS code {code} at byte {i} runs past the frame end")
        out += data[i + 1:j]
        i = j
        if code < 0xFF and i < n:
            out.append(0)
    return bytes(out)


def encode_frame(ftype: int, seq: int, dropped: int, body: bytes) -> bytes:
    """The wire bytes of one frame, delimiter included."""
    if ftype not in (FRAME_HEADER, FRAME_BLOCK) or len(body) > MAX_BODY:
        raise ValueError(f"frame type {ftype} or body length {len(body)} out of range")
    f = _HEAD.pack(ftype, FRAME_VERSION, 0, seq % _U32, dropped % _U32, len(body)) + body
    return cobs_encode(f + _CRC.pack(zlib.crc32(f))) + b"\x00"


def decode_frame(wire: bytes) -> Frame:
    """One frame from its wire bytes (no delimiter); :class:`FrameError` if it is not one."""
    if len(wire) > MAX_WIRE:
        raise FrameError("length", f"{len(wire)} bytes between delimiters: longer than any frame")
    f = cobs_decode(wire)
    if len(f) < _HEAD.size + _CRC.size:
        raise FrameError("length", f"{len(f)} bytes: shorter than a frame header and CRC")
    ftype, version, _, seq, dropped, body_len = _HEAD.unpack_from(f)
    if len(f) != _HEAD.size + body_len + _CRC.size:
        raise FrameError("length", f"body_len {body_len} does not match the frame's "
                                   f"{len(f)} bytes")
    if _CRC.unpack_from(f, len(f) - _CRC.size)[0] != zlib.crc32(memoryview(f)[:-_CRC.size]):
        raise FrameError("crc", "frame CRC mismatch")
    if version != FRAME_VERSION or ftype not in (FRAME_HEADER, FRAME_BLOCK):
        raise FrameError("version", f"frame version {version} type {ftype} unknown")
    return Frame(ftype, seq, dropped, f[_HEAD.size:-_CRC.size])


class FrameReader:
    """Frames from a byte stream fed in pieces of any size.

    Every run of bytes between two 0x00 delimiters is one candidate; one that does not decode
    is counted in :attr:`bad` by reason and skipped, so the reader is back in step at the next
    delimiter (garbage, a dropped byte or a flipped bit cost the frame they hit). A run longer
    than any frame is counted once and skipped up to the next delimiter. Empty runs (several
    delimiters in a row) are not frames and are ignored.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._skipping = False  # inside an over-long run, already counted
        self.bad: Counter[str] = Counter()

    def feed(self, data: bytes) -> list[Frame]:
        """The frames completed by ``data``, in order."""
        self._buf += data
        if b"\x00" not in data:
            if len(self._buf) > MAX_WIRE:
                if not self._skipping:
                    self.bad["length"] += 1
                self._skipping = True
                self._buf.clear()
            return []
        *runs, rest = bytes(self._buf).split(b"\x00")
        self._buf = bytearray(rest)
        out = []
        for run in runs:
            if self._skipping:  # the tail of an over-long run
                self._skipping = False
                continue
            if not run:
                continue
            try:
                out.append(decode_frame(run))
            except FrameError as e:
                self.bad[e.reason] += 1
        return out


def split_recording(data: bytes) -> tuple[bytes, list[bytes]]:
    """The file header and the blocks of an undamaged recording, in file order: the bodies of
    the frames ``imulogd --serial`` sends for it (to replay a file as a stream, or to compare a
    capture with the daemon's file). :class:`ValueError` if the blocks do not tile the file."""
    if len(data) < 16 or data[:8] != _MAGIC:
        raise ValueError("not an imulog recording")
    hlen = struct.unpack_from("<I", data, 12)[0]
    blocks, pos = [], hlen
    while pos < len(data):
        if data[pos:pos + 8] != _SYNC or pos + 32 > len(data):
            raise ValueError(f"no whole block at offset {pos}")
        end = pos + 32 + struct.unpack_from("<I", data, pos + 20)[0]
        if end > len(data):
            raise ValueError(f"the block at offset {pos} runs past the end")
        blocks.append(data[pos:end])
        pos = end
    return data[:hlen], blocks


def segment_path(first: Path, index: int) -> Path:
    """Path of segment ``index`` (>= 1) of a recording whose first file is ``first``: the
    daemon's naming (docs/imulogd.md), ``NAME.sKKK.imlog``, or ``.sKKK`` appended."""
    name = first.name
    if name.endswith(".imlog"):
        return first.with_name(f"{name[:-6]}.s{index:03d}.imlog")
    return first.with_name(f"{name}.s{index:03d}")


@dataclass(frozen=True)
class _HeaderId:
    """What identifies a file header: its bytes, and in 1.1 its recording and segment."""

    raw: bytes
    recording_id: int | None
    segment_index: int
    file_tag: int | None = None  #: 1.1: low 32 bits of file_id, carried by every block


def _header_id(body: bytes) -> _HeaderId | None:
    """The identity of a file-header frame's body, or None if it is not a valid header
    (magic, length and CRC; docs/format.md §1)."""
    if len(body) < F.HEADER_FIXED_LEN + 4 or body[:8] != _MAGIC:
        return None
    _, minor, hlen = struct.unpack_from("<HHI", body, 8)
    if hlen != len(body) or zlib.crc32(body[:-4]) != _CRC.unpack_from(body, hlen - 4)[0]:
        return None
    n, dlen = struct.unpack_from("<HH", body, 136)
    ext = F.HEADER_FIXED_LEN + n * dlen
    if minor < 1 or ext + 24 + 4 > hlen:
        return _HeaderId(body, None, 0)
    file_id, rec_id, seg = struct.unpack_from("<QQI", body, ext)
    return _HeaderId(body, rec_id, seg, file_id & 0xFFFFFFFF)


@dataclass
class CaptureResult:
    """What a capture did (the ``imulog capture --json`` document, docs/cli.md)."""

    files: list[str] = field(default_factory=list)
    frames: int = 0                 #: good frames
    header_frames: int = 0
    block_frames: int = 0
    blocks_written: int = 0
    samples: int = 0                #: SAMPLE records in the blocks written
    bytes_in: int = 0               #: bytes read from the port
    bad_frames: Counter[str] = field(default_factory=Counter)
    missing_frames: int = 0         #: frame_seq numbers never received
    daemon_dropped: int = 0         #: of those, frames the daemon dropped (its counter)
    before_header: int = 0          #: block frames before the first header (skipped)
    ended: bool = False             #: the END block of the recording arrived
    stop: str = ""                  #: why the capture stopped
    link_lost: bool = False         #: stopped because the link went away

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        bad = sum(self.bad_frames.values())
        return {
            "files": self.files, "frames": self.frames, "header_frames": self.header_frames,
            "block_frames": self.block_frames, "blocks_written": self.blocks_written,
            "samples": self.samples, "bytes_in": self.bytes_in, "bad_frames": bad,
            "bad_frames_by_reason": dict(sorted(self.bad_frames.items())),
            "missing_frames": self.missing_frames, "daemon_dropped": self.daemon_dropped,
            "lost_on_link": max(0, self.missing_frames - self.daemon_dropped),
            "before_header": self.before_header, "ended": self.ended, "stop": self.stop,
            "link_lost": self.link_lost,
        }

    def summary(self) -> str:
        """One line for the user."""
        bad = sum(self.bad_frames.values())
        why = ", ".join(f"{k} {v}" for k, v in sorted(self.bad_frames.items()))
        out = ", ".join(self.files) if self.files else "no file (no header received)"
        return (f"capture: {out}: {self.blocks_written} blocks ({self.samples} samples) from "
                f"{self.frames} frames; bad frames {bad}{f' ({why})' if why else ''}, missing "
                f"frames {self.missing_frames} (daemon dropped {self.daemon_dropped}); "
                f"stopped: {self.stop}")


class Assembler:
    """Good frames in, recording files out (docs/format.md, "Serial stream", receiver rules).

    The first valid header frame creates ``out`` (never overwriting) and is written first;
    repeats of the same header are skipped; block frames are appended whole, in stream order.
    A header of the next segment of the same recording closes the file and continues in
    :func:`segment_path`; a header of another recording ends the capture. Block frames before
    the first header are counted and skipped. ``frame_seq`` jumps are counted as missing
    frames, and the daemon's ``dropped`` counter tells how many of them it dropped itself.
    """

    def __init__(self, out: Path, result: CaptureResult) -> None:
        self.out = Path(out)
        self.result = result
        self._fd: int | None = None
        self._hdr: _HeaderId | None = None
        self._last: Frame | None = None

    def _open(self, path: Path, hdr: _HeaderId) -> None:
        self.close()
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o640)
        except FileExistsError:
            raise CaptureError(f"{path}: exists (refusing to overwrite it)") from None
        except OSError as e:
            raise CaptureError(f"{path}: {e.strerror}") from None
        self._hdr = hdr
        self.result.files.append(str(path))
        self._write(hdr.raw)

    def _write(self, data: bytes) -> None:
        assert self._fd is not None
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view):]

    def _count_seq(self, f: Frame) -> None:
        last = self._last
        self._last = f
        if last is None:
            return
        gap = (f.seq - last.seq - 1) % _U32
        if gap >= _U32 // 2:  # seq went back: a new stream (the daemon restarted)
            return
        self.result.missing_frames += gap
        self.result.daemon_dropped += min(gap, (f.dropped - last.dropped) % _U32)

    def frame(self, f: Frame) -> bool:
        """Take one good frame; True when the capture should stop (the recording ended, or
        the stream began another one: :attr:`CaptureResult.stop` says which)."""
        r = self.result
        r.frames += 1
        self._count_seq(f)
        if f.type == FRAME_HEADER:
            r.header_frames += 1
            return self._header(f.body)
        r.block_frames += 1
        if self._fd is None:
            r.before_header += 1
            return False
        if self._foreign(f.body):  # another file's block (format.md §2): never written
            r.bad_frames["foreign"] += 1
            return False
        self._write(f.body)
        r.blocks_written += 1
        if f.body[:8] != _SYNC or len(f.body) < 32:
            return False
        rtype, _, n = struct.unpack_from("<HHI", f.body, 12)
        if rtype == F.REC_SAMPLE:
            r.samples += n
        if rtype == F.REC_END and n and len(f.body) >= 64:
            stop_reason = struct.unpack_from("<H", f.body, 32 + 28)[0]
            if stop_reason != F.STOP_ROTATED:
                r.ended = True
                r.stop = "the recording ended (END records received)"
                return True
        return False

    def _foreign(self, body: bytes) -> bool:
        """A block whose ``file_tag`` (offset 24) is not the current 1.1 file's."""
        tag = self._hdr.file_tag if self._hdr is not None else None
        if tag is None or len(body) < 32 or body[:8] != _SYNC:
            return False
        return struct.unpack_from("<I", body, 24)[0] != tag

    def _header(self, body: bytes) -> bool:
        hdr = _header_id(body)
        if hdr is None:  # CRC-valid frame, but not a header: a sender bug
            self.result.bad_frames["header"] += 1
            return False
        cur = self._hdr
        if cur is None:
            self._open(self.out, hdr)
            return False
        if hdr.raw == cur.raw:
            return False
        if (hdr.recording_id is not None and hdr.recording_id == cur.recording_id
                and hdr.segment_index == cur.segment_index + 1):
            self._open(segment_path(self.out, hdr.segment_index), hdr)
            return False
        self.result.stop = "the stream began another recording (a new header)"
        return True

    def close(self) -> None:
        """Close the current file (complete up to its last block)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


class Port(Protocol):
    """What :func:`capture` needs of a pyserial ``Serial``."""

    @property
    def in_waiting(self) -> int: ...  # pragma: no cover
    def read(self, size: int = 1) -> bytes: ...  # pragma: no cover
    def close(self) -> None: ...  # pragma: no cover


def _open_port(port: str, baud: int) -> Port:
    import serial  # pyserial

    try:
        return serial.serial_for_url(port, baud, timeout=0.1)
    except (serial.SerialException, ValueError) as e:
        raise CaptureError(f"cannot open serial port {port}: {e}") from None


def capture(port: str, baud: int, out: str | os.PathLike[str], *,
            duration_s: float | None = None, idle_timeout_s: float = 10.0,
            on_progress: Callable[[CaptureResult, float], None] | None = None,
            on_open: Callable[[], None] | None = None,
            open_port: Callable[[str, int], Port] = _open_port,
            clock: Callable[[], float] = time.monotonic) -> CaptureResult:
    """Capture the stream on ``port`` at ``baud`` into ``out`` until the recording ends, the
    duration (s) is over, Ctrl-C, or the link goes away (the port disappears, EOF, or no byte
    for ``idle_timeout_s``). Always returns the result with the file(s) closed and complete to
    their last good block; :class:`CaptureError` if the port or the file cannot be opened.
    ``on_open()`` is called once the port is open, ``on_progress(result, elapsed_s)`` after
    every read."""
    import serial  # pyserial

    result = CaptureResult()
    ser = open_port(port, baud)
    if on_open:
        on_open()
    asm = Assembler(Path(out), result)
    reader = FrameReader()
    t0 = last_data = clock()
    try:
        while True:
            now = clock()
            if duration_s is not None and now - t0 >= duration_s:
                result.stop = f"--duration {duration_s:g} s reached"
                break
            if now - last_data >= idle_timeout_s:
                result.stop = (f"no data for {idle_timeout_s:g} s (--idle-timeout): the link "
                               "is down (cable cut?)")
                result.link_lost = True
                break
            try:
                data = ser.read(max(1, ser.in_waiting))
            except (serial.SerialException, OSError) as e:
                result.stop = f"serial port {port} went away (cable cut?): {e}"
                result.link_lost = True
                break
            if data:
                last_data = clock()
                result.bytes_in += len(data)
                done = False
                for f in reader.feed(data):
                    if asm.frame(f):
                        done = True
                        break
                result.bad_frames.update(reader.bad)
                reader.bad.clear()
                if done:
                    break
            if on_progress:
                on_progress(result, clock() - t0)
    except KeyboardInterrupt:
        result.stop = "interrupted (Ctrl-C)"
    finally:
        asm.close()
        ser.close()
    return result
