"""Reader: round trip against the independent test writer, and every damage rule of format.md."""

import io
import struct
import zlib

import numpy as np
import pytest
import recwriter as W

from imulog import format as F
from imulog.reader import Recording, RecordingError


def rec(b: bytes) -> Recording:
    return Recording(io.BytesIO(b))


def test_dtypes_match_format_lengths():
    assert [F.RECORD_TYPES[k][1].itemsize for k in (1, 2, 3, 4, 5)] == [24, 32, 16, 32, 64]
    assert zlib.crc32(b"123456789") == 0xCBF43926


def test_round_trip_every_field(tmp_path):
    b, exp = W.simple_recording(n=1000, gyro_gap_at=400, gap_count=7)
    p = tmp_path / "r.imlog"
    p.write_bytes(b)
    r = Recording(p)  # memory-mapped path
    h = r.header
    assert (h.version_major, h.version_minor) == (1, 0)
    assert h.hostname == "benchpi" and h.daemon_version == "imulogd 0.1.0"
    assert h.t0_real_ns == 1_700_000_000_123_456_789 and h.t0_mono_ns == 5_000_000_000
    assert h.start_time_utc == "2023-11-14T22:13:20.123456Z"
    for sid, w in enumerate((W.GYRO, W.ACCEL)):
        s = r.sensors[sid]
        assert s.sensor_id == sid and s.kind == w.kind and s.chip == w.chip
        assert s.who_am_i == w.who_am_i and s.i2c_bus == w.i2c_bus and s.i2c_addr == w.i2c_addr
        assert s.raw_bits == w.raw_bits and s.odr_hz == w.odr_hz
        assert s.full_scale == w.full_scale and s.scale == w.scale and s.unit == w.unit
        assert s.range_label == w.range_label and s.oversampling == w.oversampling
        assert s.axis_order == "XYZ" and s.axis_sign == w.axis_sign
        assert s.has_temp == bool(w.has_temp) and s.temp_scale == w.temp_scale
        assert list(s.config_regs) == w.config_regs
        smp = r.samples(sid)
        e = exp["samples"][sid]
        assert smp.seq.tolist() == [x[0] for x in e]
        assert smp.t_ns.tolist() == [x[1] for x in e]
        assert smp.raw.tolist() == [list(x[2]) for x in e]
        assert smp.flags.tolist() == [x[3] for x in e]
        assert smp.raw.dtype == np.int16 and smp.raw.shape == (1000, 3)
        assert smp["seq"] is smp.seq and smp["t_mono_ns"] is smp.t_ns
        np.testing.assert_array_equal(r.si(sid), smp.raw * w.scale)
    g = r.gaps(0)
    assert [tuple(int(v) for v in (x["sensor_id"], x["count"], x["t_start_ns"], x["t_end_ns"],
                                    x["seq_first"], x["reason"])) for x in g] == exp["gaps"]
    assert len(r.gaps(1)) == 0
    t = r.temps(0)
    assert [(0, int(x["raw"]), int(x["t_mono_ns"])) for x in t] == exp["temps"]
    assert {k: tuple(v.values()) for k, v in r.ends().items()} == exp["ends"]
    ev = r.events()
    assert [(e.code, e.sensor_id, e.t_mono_ns, e.text) for e in ev] == exp["events"]
    assert ev[0].name == "START"
    assert r.closed_cleanly and r.problems == [] and r.damaged_blocks == 0
    assert r.torn_tail_bytes == 0 and r.unknown_blocks == 0
    r.close()


def test_axis_sign_and_lookup():
    s = W.Sensor(axis_sign=(1, -1, -1))
    w = W.Writer([s])
    w.add(1, [W.sample(0, 0, 10, (100, 200, -300))])
    r = rec(w.bytes())
    np.testing.assert_array_equal(r.si("gyro")[0], np.array([100, -200, 300]) * s.scale)
    assert r.sensor("fxas21002c").sensor_id == 0
    with pytest.raises(KeyError):
        r.sensor("accel")
    assert not r.closed_cleanly  # no END block


def test_header_only():
    b, _ = W.simple_recording(n=50)
    r = Recording(io.BytesIO(b), header_only=True)
    assert len(r.sensors) == 2 and len(r.samples(0)) == 0


def test_torn_tail_every_cut_offset():
    b, _ = W.simple_recording(n=200, block_size=100, close=False)
    full = rec(b)
    n_full = len(full.samples(0)) + len(full.samples(1))
    # Last block: the TEMP block. Cut at every offset inside the last two blocks.
    last = b.rfind(W.SYNC)
    prev = b.rfind(W.SYNC, 0, last)
    for cut in range(prev + 1, len(b)):
        r = rec(b[:cut])
        assert r.damaged_blocks == 0, cut
        assert r.torn_tail_bytes == cut - (prev if cut < last else last), cut
        assert r.problems == []
        n = len(r.samples(0)) + len(r.samples(1))
        assert n == (n_full - 100 if cut < last else n_full)
    assert rec(b).torn_tail_bytes == 0


def test_flipped_byte_in_block_resyncs():
    b, _ = W.simple_recording(n=900, block_size=300)
    first = b.find(W.SYNC)
    second = b.find(W.SYNC, first + 1)  # first SAMPLE block of the gyro (after the EVENT block)
    bad = bytearray(b)
    bad[second + 40] ^= 0x01  # inside the payload
    r = rec(bytes(bad))
    assert r.damaged_blocks == 1
    p = r.problems[0]
    assert p.offset == second and p.kind == "damaged_block" and "CRC" in p.reason
    third = b.find(W.SYNC, second + 1)
    assert p.skipped_bytes == third - second
    assert len(r.samples(0)) == 600 and len(r.samples(1)) == 900
    assert r.samples(0).seq[0] == 300  # the next block was read
    # The lost block shows as a block_seq jump at the next good block.
    assert [q.kind for q in r.problems] == ["damaged_block", "block_seq_jump"]
    assert r.problems[1].offset == third


def test_flipped_byte_in_sync_and_header_field():
    b, _ = W.simple_recording(n=600, block_size=300)
    first = b.find(W.SYNC)
    second = b.find(W.SYNC, first + 1)
    for off, word in ((second + 2, "sync"), (second + 13, "CRC"), (second + 21, "payload_len")):
        bad = bytearray(b)
        bad[off] ^= 0x40
        r = rec(bytes(bad))
        assert r.damaged_blocks == 1, word
        assert r.problems[0].offset == second
        assert len(r.samples(0)) == 300 and len(r.samples(1)) == 600


def test_garbage_between_blocks_and_block_seq_jump():
    w = W.Writer([W.GYRO])
    w.add(1, [W.sample(0, 0, 10, (1, 2, 3))])
    w.raw(b"\x00" * 13)
    w.seq += 2  # two blocks "lost"
    w.add(1, [W.sample(0, 1, 20, (1, 2, 3))])
    r = rec(w.bytes())
    assert r.damaged_blocks == 1 and r.problems[0].skipped_bytes == 13
    assert [p.kind for p in r.problems] == ["damaged_block", "block_seq_jump"]
    assert len(r.samples(0)) == 2


def test_unknown_block_type_skipped_and_longer_records():
    w = W.Writer([W.GYRO])
    w.add(1, [W.sample(0, 0, 10, (1, 2, 3))])
    w.add(77, [b"\x4d\x00\x08\x00abcd"] * 3)
    w.add(1, [W.sample(0, i, 10 + i, (i, -i, 7), flags=2, extra=b"NEWFIELD") for i in (1, 2)])
    r = rec(w.bytes())
    assert r.unknown_blocks == 1 and r.damaged_blocks == 0
    s = r.samples(0)
    assert s.seq.tolist() == [0, 1, 2] and s.raw[:, 1].tolist() == [2, -1, -2]
    assert s.flags.tolist() == [0, 2, 2]


def test_shorter_record_is_damage():
    w = W.Writer([W.GYRO])
    w.add(1, [W.sample(0, 0, 10, (1, 2, 3))[:20]])
    w.add(1, [W.sample(0, 1, 20, (1, 2, 3))])
    r = rec(w.bytes())
    assert r.damaged_blocks == 1 and "record_len" in r.problems[0].reason
    assert r.samples(0).seq.tolist() == [1]


def test_record_header_mismatch_is_damage():
    w = W.Writer([W.GYRO])
    recs = [W.sample(0, 0, 10, (1, 2, 3)), W.gap(0, 1, 0, 0, 0, 1)[:24]]
    w.add(1, recs)
    r = rec(w.bytes())
    assert r.damaged_blocks == 1 and "record header" in r.problems[0].reason


def test_seq_wrap_unwrapped():
    w = W.Writer([W.GYRO])
    seqs = [2**32 - 2, 2**32 - 1, 2**32, 2**32 + 1]
    w.add(1, [W.sample(0, s, i, (0, 0, 0)) for i, s in enumerate(seqs)])
    assert rec(w.bytes()).samples(0).seq.tolist() == seqs


def test_header_errors():
    good = W.header([W.GYRO])
    with pytest.raises(RecordingError, match="not an imulog recording"):
        rec(b"hello world, this is not it" * 10)
    with pytest.raises(RecordingError, match="not an imulog recording"):
        rec(b"")
    for i in range(0, len(good) - 4, 7):  # flipped byte anywhere in the header
        bad = bytearray(good)
        bad[i] ^= 0x10
        with pytest.raises(RecordingError) as ei:
            rec(bytes(bad))
        msg = str(ei.value)
        assert "\n" not in msg and msg.startswith("<file>:")
    with pytest.raises(RecordingError, match="damaged header: header CRC"):
        bad = bytearray(good)
        bad[50] ^= 1
        rec(bytes(bad))
    with pytest.raises(RecordingError, match=r"unknown format version 2\.0"):
        rec(W.header([W.GYRO], major=2))
    with pytest.raises(RecordingError, match="unknown incompat flags 0x00000004"):
        rec(W.header([W.GYRO], incompat=4))
    rec(W.header([W.GYRO], minor=7, compat=1))  # minor versions and compat flags accepted
    with pytest.raises(RecordingError, match="damaged header"):
        rec(good[:100])
    h = bytearray(good)
    struct.pack_into("<I", h, 12, 100)  # impossible header_len
    with pytest.raises(RecordingError, match="impossible header_len"):
        rec(bytes(h))


def test_longer_descriptor_and_padded_header():
    w = W.Writer([W.GYRO, W.ACCEL], desc_len=160, extra_pad=16)
    w.add(1, [W.sample(1, 0, 5, (1, 2, 3))])
    r = rec(w.bytes())
    assert r.sensors[1].chip == "MMA8451Q" and r.sensors[1].scale == W.ACCEL.scale
    assert r.samples("accel").raw.tolist() == [[1, 2, 3]]
