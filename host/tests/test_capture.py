"""imulog.capture: COBS and the frame layer, the frame reader's resync, the assembler's
recording, and the capture loop over a scripted port (docs/format.md, "Serial stream")."""

from __future__ import annotations

import json
import random
import struct
import zlib
from pathlib import Path

import pytest
import serial

from imulog import capture as C
from imulog.cli import main
from imulog.reader import Recording

DATA = Path(__file__).resolve().parents[2] / "tests" / "data"
GOLDEN = DATA / "golden-v1.1.imlog"  # 26 blocks of every type, ending with END


def _split(path: Path) -> tuple[bytes, list[bytes]]:
    return C.split_recording(path.read_bytes())


def _stream(header: bytes, blocks: list[bytes], every: int = 5) -> list[bytes]:
    """The frames a daemon would send: the header first and again every ``every`` blocks."""
    frames, seq = [C.encode_frame(C.FRAME_HEADER, 0, 0, header)], 1
    for i, b in enumerate(blocks):
        if i and i % every == 0:
            frames.append(C.encode_frame(C.FRAME_HEADER, seq, 0, header))
            seq += 1
        frames.append(C.encode_frame(C.FRAME_BLOCK, seq, 0, b))
        seq += 1
    return frames


@pytest.mark.parametrize(("data", "enc"), [
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (b"", b"\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
])
def test_cobs_vectors(data: bytes, enc: bytes) -> None:
    """The published examples (and this encoder's 0x01 after a full 0xFF block, as in C)."""
    assert C.cobs_encode(data) == enc
    assert C.cobs_decode(enc) == data


def test_cobs_round_trip_and_worst_case() -> None:
    rnd = random.Random(3)
    for n in (1, 253, 254, 255, 508, 509, 5000):
        for zeros in (0.0, 0.05, 1.0):
            data = bytes(0 if rnd.random() < zeros else rnd.randrange(1, 256) for _ in range(n))
            enc = C.cobs_encode(data)
            assert b"\x00" not in enc and C.cobs_decode(enc) == data
            assert len(enc) <= n + n // 254 + 1
            if zeros == 0.0:
                assert len(enc) == n + n // 254 + 1
    assert C.cobs_decode(b"\xff" + bytes(range(1, 255))) == bytes(range(1, 255))


def test_frame_layout_is_the_documented_one() -> None:
    """u8 type, u8 version 1, u16 0, u32 frame_seq, u32 dropped, u32 body_len, body, CRC-32."""
    wire = C.encode_frame(C.FRAME_BLOCK, 0x01020304, 5, b"abc")
    assert wire[-1] == 0 and b"\x00" not in wire[:-1]
    f = C.cobs_decode(wire[:-1])
    head = struct.pack("<BBHIII", 2, 1, 0, 0x01020304, 5, 3) + b"abc"
    assert f == head + struct.pack("<I", zlib.crc32(head))
    assert C.decode_frame(wire[:-1]) == C.Frame(2, 0x01020304, 5, b"abc")


def test_every_damage_is_a_frame_error() -> None:
    wire = C.encode_frame(C.FRAME_HEADER, 9, 0, bytes(range(40)))[:-1]
    for i in range(len(wire)):
        for bit in range(8):
            bad = bytearray(wire)
            bad[i] ^= 1 << bit
            with pytest.raises(C.FrameError):
                C.decode_frame(bytes(bad))
        with pytest.raises(C.FrameError):
            C.decode_frame(wire[:i] + wire[i + 1:])
        with pytest.raises(C.FrameError):
            C.decode_frame(wire[:i])
    with pytest.raises(C.FrameError, match="longer than any frame") as e:
        C.decode_frame(b"\x01" * (C.MAX_WIRE + 1))
    assert e.value.reason == "length"


def test_reader_resyncs_after_garbage_in_any_pieces() -> None:
    good = [C.encode_frame(C.FRAME_BLOCK, i, 0, bytes([i + 1]) * 300) for i in range(4)]
    stream = (b"\x07\x08partial" + b"\x00" + good[0] + b"junk!" + b"\x00\x00" + good[1]
              + bytes(range(1, 90)) + b"\x00" + good[2] + good[3])
    for piece in (1, 7, len(stream)):
        r = C.FrameReader()
        frames = [f for k in range(0, len(stream), piece) for f in r.feed(stream[k:k + piece])]
        assert [f.seq for f in frames] == [0, 1, 2, 3]
        assert sum(r.bad.values()) == 3


def test_reader_counts_an_overlong_run_once() -> None:
    r = C.FrameReader()
    chunk = b"\x05" * 65536
    for _ in range(C.MAX_WIRE // len(chunk) + 3):
        assert r.feed(chunk) == []
    frame = C.encode_frame(C.FRAME_HEADER, 1, 0, b"x")
    assert [f.seq for f in r.feed(b"\x05\x00" + frame)] == [1]
    assert r.bad == {"length": 1}


def test_assembler_writes_the_file_again(tmp_path: Path) -> None:
    """Header repeats skipped, blocks in order: the same bytes; the END block ends it."""
    header, blocks = _split(GOLDEN)
    res = C.CaptureResult()
    asm = C.Assembler(tmp_path / "c.imlog", res)
    done = [asm.frame(C.decode_frame(w[:-1])) for w in _stream(header, blocks)]
    asm.close()
    assert done == [False] * (len(done) - 1) + [True]
    assert (tmp_path / "c.imlog").read_bytes() == GOLDEN.read_bytes()
    assert res.ended and res.blocks_written == len(blocks) and res.missing_frames == 0
    assert res.samples == sum(len(Recording(GOLDEN).samples(s.sensor_id))
                              for s in Recording(GOLDEN).sensors)


def test_assembler_skips_another_files_block(tmp_path: Path) -> None:
    """A block spliced in from another recording (its file_tag is not this header's) is counted
    as a foreign bad frame and never written: the file is the daemon's own."""
    header, blocks = _split(GOLDEN)
    tag = struct.unpack_from("<I", blocks[0], 24)[0]
    foreign = _retag(blocks[2], tag ^ 0x5A5A5A5A)
    res = C.CaptureResult()
    asm = C.Assembler(tmp_path / "c.imlog", res)
    mixed = [*blocks[:3], foreign, *blocks[3:]]
    for w in _stream(header, mixed):
        asm.frame(C.decode_frame(w[:-1]))
    asm.close()
    assert res.bad_frames == {"foreign": 1}
    assert (tmp_path / "c.imlog").read_bytes() == GOLDEN.read_bytes()


def test_assembler_counts_missing_and_dropped_frames(tmp_path: Path) -> None:
    header, blocks = _split(GOLDEN)
    res = C.CaptureResult()
    asm = C.Assembler(tmp_path / "c.imlog", res)
    asm.frame(C.Frame(C.FRAME_BLOCK, 0, 0, blocks[0]))  # before any header: skipped
    asm.frame(C.Frame(C.FRAME_HEADER, 1, 0, header))
    asm.frame(C.Frame(C.FRAME_BLOCK, 2, 0, blocks[1]))
    asm.frame(C.Frame(C.FRAME_BLOCK, 6, 2, blocks[2]))  # 3 missing, 2 of them the daemon's
    asm.close()
    assert res.before_header == 1 and res.missing_frames == 3 and res.daemon_dropped == 2
    assert res.as_dict()["lost_on_link"] == 1
    assert (tmp_path / "c.imlog").read_bytes() == header + blocks[1] + blocks[2]


def _header_variant(header: bytes, *, recording_id: int | None = None,
                    segment: int | None = None) -> bytes:
    h = bytearray(header)
    n, dlen = struct.unpack_from("<HH", h, 136)
    ext = 144 + n * dlen
    if recording_id is not None:
        struct.pack_into("<Q", h, ext + 8, recording_id)
    if segment is not None:
        struct.pack_into("<Q", h, ext, 0xABCDEF)  # a new file_id
        struct.pack_into("<I", h, ext + 16, segment)
    struct.pack_into("<I", h, len(h) - 4, zlib.crc32(h[:-4]))
    return bytes(h)


def _retag(block: bytes, tag: int) -> bytes:
    """The block with another file_tag and its CRC remade (bytes [8, 28) + payload)."""
    b = bytearray(block)
    struct.pack_into("<I", b, 24, tag)
    struct.pack_into("<I", b, 28, zlib.crc32(bytes(b[8:28]) + bytes(b[32:])))
    return bytes(b)


def test_assembler_follows_segments_and_stops_at_another_recording(tmp_path: Path) -> None:
    header, blocks = _split(GOLDEN)
    res = C.CaptureResult()
    out = tmp_path / "c.imlog"
    asm = C.Assembler(out, res)
    assert not asm.frame(C.Frame(C.FRAME_HEADER, 0, 0, header))
    assert not asm.frame(C.Frame(C.FRAME_BLOCK, 1, 0, blocks[0]))
    seg1 = _header_variant(header, segment=1)
    assert not asm.frame(C.Frame(C.FRAME_HEADER, 2, 0, seg1))
    seg1_block = _retag(blocks[1], 0xABCDEF)  # a segment's blocks carry its own file id
    assert not asm.frame(C.Frame(C.FRAME_BLOCK, 3, 0, seg1_block))
    other = _header_variant(header, recording_id=42)
    assert asm.frame(C.Frame(C.FRAME_HEADER, 4, 0, other))
    asm.close()
    assert "another recording" in res.stop
    assert res.files == [str(out), str(tmp_path / "c.s001.imlog")]
    assert (tmp_path / "c.s001.imlog").read_bytes() == seg1 + seg1_block
    assert not res.bad_frames
    assert C.segment_path(Path("/a/run"), 12) == Path("/a/run.s012")


def test_split_recording_refuses_what_is_not_whole_blocks() -> None:
    header, blocks = _split(GOLDEN)
    assert header + b"".join(blocks) == GOLDEN.read_bytes() and len(blocks) == 26
    with pytest.raises(ValueError, match="not an imulog recording"):
        C.split_recording(b"hello")
    with pytest.raises(ValueError, match="runs past the end"):
        C.split_recording(GOLDEN.read_bytes()[:-1])
    with pytest.raises(ValueError, match="no whole block at offset 480"):
        C.split_recording(header + b"x" * 40)


def test_assembler_refuses_to_overwrite(tmp_path: Path) -> None:
    header, _ = _split(GOLDEN)
    out = tmp_path / "c.imlog"
    out.write_bytes(b"mine")
    with pytest.raises(C.CaptureError, match="exists"):
        C.Assembler(out, C.CaptureResult()).frame(C.Frame(C.FRAME_HEADER, 0, 0, header))
    assert out.read_bytes() == b"mine"


class FakePort:
    """Reads return the scripted chunks in turn (an exception is raised), then nothing."""

    def __init__(self, chunks: list[bytes | BaseException], clock: list[float]) -> None:
        self.chunks = chunks
        self.clock = clock
        self.closed = False

    @property
    def in_waiting(self) -> int:
        return 0

    def read(self, size: int = 1) -> bytes:
        self.clock[0] += 0.1  # each read takes a tenth of a (fake) second
        if not self.chunks:
            return b""
        c = self.chunks.pop(0)
        if isinstance(c, BaseException):
            raise c
        return c

    def close(self) -> None:
        self.closed = True


def _run(tmp_path: Path, chunks: list[bytes | BaseException], **kw) -> tuple[C.CaptureResult,
                                                                              FakePort]:
    t = [0.0]
    port = FakePort(chunks, t)
    res = C.capture("fake", 921600, tmp_path / "c.imlog", open_port=lambda p, b: port,
                    clock=lambda: t[0], **kw)
    return res, port


def test_capture_stops_at_end_and_keeps_every_block(tmp_path: Path) -> None:
    header, blocks = _split(GOLDEN)
    wire = b"".join(_stream(header, blocks))
    chunks: list[bytes | BaseException] = [wire[k:k + 1000] for k in range(0, len(wire), 1000)]
    res, port = _run(tmp_path, chunks)
    assert res.ended and port.closed and res.bytes_in == len(wire)
    assert (tmp_path / "c.imlog").read_bytes() == GOLDEN.read_bytes()


@pytest.mark.parametrize(("event", "stop", "lost"), [
    (serial.SerialException("device reports readiness to read but returned no data"),
     "went away (cable cut?)", True),
    (KeyboardInterrupt(), "interrupted (Ctrl-C)", False),
    (None, "no data for 2 s", True),
])
def test_capture_stops_cleanly_mid_recording(tmp_path: Path, event: BaseException | None,
                                             stop: str, lost: bool) -> None:
    """Port gone, Ctrl-C, silence: the file holds every whole block received so far."""
    header, blocks = _split(GOLDEN)
    wire = b"".join(_stream(header, blocks[:6]))
    part = wire + C.encode_frame(C.FRAME_BLOCK, 99, 0, blocks[6])[:50]  # a frame cut short
    chunks: list[bytes | BaseException] = [part] + ([event] if event else [])
    res, _ = _run(tmp_path, chunks, idle_timeout_s=2.0)
    assert stop in res.stop and res.link_lost is lost and not res.ended
    assert (tmp_path / "c.imlog").read_bytes() == header + b"".join(blocks[:6])
    rec = Recording(tmp_path / "c.imlog")
    assert rec.sensors and not rec.problems


def test_capture_duration(tmp_path: Path) -> None:
    header, _ = _split(GOLDEN)
    res, _ = _run(tmp_path, [C.encode_frame(C.FRAME_HEADER, 0, 0, header)] + [b"\x00"] * 100,
                  duration_s=1.0)
    assert res.stop == "--duration 1 s reached" and not res.link_lost
    assert (tmp_path / "c.imlog").read_bytes() == header


def test_cli_capture_without_a_sender(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Nothing arrives on a pyserial loop:// port: no header, no file, exit 1, one summary."""
    out = tmp_path / "c.imlog"
    rc = main(["capture", "--port", "loop://", "--baud", "921600", "--out", str(out),
               "--idle-timeout", "0.3", "--json"])
    cap = capsys.readouterr()
    assert rc == 1 and not out.exists()
    assert "imulog: capture: no file (no header received)" in cap.err
    assert json.loads(cap.out)["link_lost"] is True


def test_cli_capture_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["capture", "--port", "loop://", "--baud", "0", "--out",
                 str(tmp_path / "c.imlog")]) == 2
    assert "--baud 0: must be a positive line rate" in capsys.readouterr().err
    assert main(["capture", "--port", "/nonexistent/tty", "--baud", "9600", "--out",
                 str(tmp_path / "c.imlog")]) == 1
    assert "cannot open serial port /nonexistent/tty" in capsys.readouterr().err
    assert main(["capture", "--port", "loop://", "--baud", "9600", "--out",
                 str(tmp_path / "no" / "c.imlog")]) == 2
