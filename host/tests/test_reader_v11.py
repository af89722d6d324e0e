"""Reader, format 1.1: the header extension and descriptor fields, DRAIN records, GAP flags,
foreign blocks (file_tag), missing first blocks and spliced headers (format.md §1.1-1.2, §2
rules 10-11, §3.6)."""

import io
import struct
import zlib

import numpy as np
import pytest
import recwriter as W

from imulog import format as F
from imulog.reader import Recording, RecordingError
from imulog.series import timestamp_error_ns

FID = 0x0123456789ABCDEF
OTHER = 0x0FEDCBA987654321


def rec(b: bytes) -> Recording:
    return Recording(io.BytesIO(b))


def v11(**kw) -> W.Writer:
    return W.Writer([W.GYRO, W.ACCEL], minor=1, file_id=FID, **kw)


def samples(sid: int, seqs: range) -> list[bytes]:
    return [W.sample(sid, q, 5_000_000_000 + q * 5_000_000, (q, -q, 7)) for q in seqs]


def test_header_extension_and_descriptor_fields():
    gyro = W.Sensor(acq_mode=3, fifo_watermark=25, int_wired=1, poll_period_ns=0,
                    ts_error_bound_ns=40_000)
    w = W.Writer([gyro, W.ACCEL], minor=1, file_id=FID, recording_id=OTHER, segment_index=4)
    w.add(1, samples(0, range(3)))
    r = rec(w.bytes())
    h = r.header
    assert (h.version_major, h.version_minor) == (1, 1)
    assert h.header_len == 480  # 144 + 2 x 152 + 24 + 4, padded to 8
    assert (h.file_id, h.recording_id, h.segment_index) == (FID, OTHER, 4)
    assert h.file_tag == FID & 0xFFFFFFFF
    g, a = r.sensors
    assert (g.acq_mode, g.acq_mode_name, g.fifo_watermark, g.int_wired) == (3, "fifo", 25, True)
    assert (g.poll_period_ns, g.ts_error_bound_ns) == (0, 40_000)
    assert (a.acq_mode_name, a.poll_period_ns, a.ts_error_bound_ns) == ("timer", 2_500_000,
                                                                      1_300_000)
    assert r.problems == [] and len(r.samples(0)) == 3


def test_v10_files_have_no_ids_and_unknown_mode():
    r = rec(W.simple_recording(n=10)[0])
    assert r.header.file_id is None and r.header.segment_index is None
    assert r.header.file_tag == 0
    assert r.sensors[0].acq_mode_name == "unknown" and r.sensors[0].ts_error_bound_ns == 0


def test_longer_v11_descriptor_uses_the_stride():
    w = W.Writer([W.GYRO], minor=1, file_id=FID, desc_len=200)
    w.add(1, samples(0, range(2)))
    r = rec(w.bytes())
    assert r.sensors[0].poll_period_ns == 2_500_000 and len(r.samples(0)) == 2


@pytest.mark.parametrize(("field", "value", "msg"), [
    ("ts_error_bound_ns", -1, "ts_error_bound_ns = -1"),
    ("poll_period_ns", -5, "poll_period_ns = -5"),
    ("int_wired", 2, "int_wired = 2"),
])
def test_impossible_v11_fields_refused(field, value, msg):
    s = W.Sensor(**{field: value})
    with pytest.raises(RecordingError, match=f"invalid header: sensor 0: {msg}"):
        rec(W.header([s], minor=1))


def test_v11_header_without_room_for_the_extension_refused():
    b = bytearray(W.header([W.GYRO], minor=0, desc_len=152))  # 1.0 layout ...
    b[10:12] = struct.pack("<H", 1)                            # ... labelled 1.1
    hlen = len(b)
    b[hlen - 4:] = struct.pack("<I", zlib.crc32(bytes(b[:hlen - 4])))
    with pytest.raises(RecordingError, match=r"no room for the 1\.1 header extension"):
        rec(bytes(b))


def test_drains_and_gap_flags():
    w = v11()
    w.add(2, [W.gap(0, 12, 100, 200, 5, 7, F.GAP_FLAG_ESTIMATED)])
    w.add(6, [W.drain(0, 0, 25, 26, F.DRAIN_FLAG_OVERFLOW | F.DRAIN_FLAG_EDGE, 1000, 1400, 900),
              W.drain(1, 25, 20, 20, 0, 2000, 2300, 0)])
    w.add(1, samples(0, range(3)))
    r = rec(w.bytes())
    d = r.drains()
    assert d.dtype == F.DRAIN_DTYPE and len(d) == 2
    assert d["seq_first"].tolist() == [0, 25] and d["n_samples"].tolist() == [25, 20]
    assert d["fifo_count"].tolist() == [26, 20] and d["flags"].tolist() == [3, 0]
    assert d["t_read_start_ns"].tolist() == [1000, 2000]
    assert d["t_read_end_ns"].tolist() == [1400, 2300]
    assert d["t_edge_ns"].tolist() == [900, 0]
    assert r.drains(1)["seq_first"].tolist() == [25]
    g = r.gaps(0)
    assert g["flags"].tolist() == [F.GAP_FLAG_ESTIMATED]
    assert F.code_name(F.GAP_REASONS, g["reason"][0]) == "UNPLUG"
    assert F.STOP_REASONS[F.STOP_ROTATED] == "rotated"
    assert [F.EVENT_CODES[c] for c in (6, 7, 8)] == ["CHIP_LOST", "ROTATE", "STATUS"]


def test_foreign_block_skipped_and_reported():
    w = v11()
    w.add(1, samples(0, range(0, 5)))
    at = len(w.bytes())
    w.add(1, samples(0, range(100, 105)), file_tag=OTHER)  # another recording's block
    w.add(1, samples(0, range(5, 10)))
    r = rec(w.bytes())
    assert r.samples(0).seq.tolist() == list(range(10))  # never read as samples
    assert r.foreign_blocks == 1 and r.damaged_blocks == 0
    kinds = [p.kind for p in r.problems]
    assert "foreign_block" in kinds
    p = r.problems[kinds.index("foreign_block")]
    assert p.offset == at and f"0x{OTHER & 0xFFFFFFFF:08x}" in p.reason
    assert p.skipped_bytes == 32 + 5 * 24
    # the foreign block took a block_seq of the chain: the own blocks jump over it
    assert "block_seq_jump" in kinds


def test_v10_block_tags_are_not_checked():
    w = W.Writer([W.GYRO])  # 1.0
    w.add(1, samples(0, range(3)), file_tag=1234)
    r = rec(w.bytes())
    assert r.problems == [] and len(r.samples(0)) == 3 and r.foreign_blocks == 0


def test_first_blocks_missing():
    w = v11()
    w.seq = 3  # blocks 0..2 are not in the file
    w.add(1, samples(0, range(3)))
    r = rec(w.bytes())
    assert [p.kind for p in r.problems] == ["first_blocks_missing"]
    assert "first block(s) missing" in r.problems[0].reason
    assert r.problems[0].offset == r.header.header_len
    assert len(r.samples(0)) == 3


def test_spliced_header_yields_no_samples():
    """Another recording's header in front of these blocks: every block is foreign."""
    blocks = v11()
    blocks.add(1, samples(0, range(50)))
    blocks.add(4, [W.end(0, 50, 0, 0, 9, 0, 0), W.end(1, 0, 0, 0, 9, 0, 0)])
    body = blocks.bytes()[blocks.parts[0].__len__():]
    spliced = W.header([W.GYRO, W.ACCEL], minor=1, file_id=OTHER) + body
    r = rec(spliced)
    assert len(r.samples(0)) == 0 and r.ends() == {} and not r.closed_cleanly
    assert r.foreign_blocks == 2 and r.n_blocks == 0
    assert [p.kind for p in r.problems] == ["foreign_block"]
    assert "2 block(s)" in r.problems[0].reason


def test_timestamp_error_from_the_stated_mode():
    flags = np.zeros(3, np.uint16)
    timer = W.Sensor(acq_mode=1, poll_period_ns=2_000_000)
    fifo = W.Sensor(acq_mode=3, fifo_watermark=25, int_wired=1, poll_period_ns=0)
    w = W.Writer([timer, fifo], minor=1)
    r = rec(w.bytes())
    assert timestamp_error_ns(r.sensors[0], flags) == 1_000_000.0  # half the stated period
    assert timestamp_error_ns(r.sensors[1], flags) == 0.0          # event-driven
    r10 = rec(W.Writer([W.GYRO]).bytes())
    assert timestamp_error_ns(r10.sensors[0], flags) == 1e9 / (4 * 200.0)  # 1.0: 2 x ODR polls


def test_drains_limit_is_the_first_records() -> None:
    """drains(sensor, limit=k) reads no further than the sensor's first k DRAIN records."""
    from pathlib import Path

    from imulog.reader import Recording

    path = Path(__file__).resolve().parents[2] / "tests" / "data" / "golden-v1.1.imlog"
    with Recording(str(path)) as rec:
        every = rec.drains(0)
        assert every.size > 3
        for k in (0, 1, 3, every.size, every.size + 10):
            part = rec.drains(0, limit=k)
            assert part.dtype == every.dtype and np.array_equal(part, every[:k]), k
