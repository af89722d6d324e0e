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


# ------------------------------------------------------------------- untrusted files (issue 6)
def _claims(n: int, rtype: int = 1, rlen: int = 24) -> bytes:
    """``n`` overlapping block headers, one every 24 bytes, each claiming a 1 MiB payload."""
    nrec = (1 << 20) // rlen
    head = W.SYNC + struct.pack("<IHHII", 0, rtype, rlen, nrec, nrec * rlen)
    return (head * n)[: 24 * n + 8]


def _gyro_blocks(first_seq: int, n_blocks: int, block_seq: int = 0) -> list[bytes]:
    return [W.block(block_seq + k, 1, [W.sample(0, first_seq + 10 * k + i, i, (i, 0, 0))
                                       for i in range(10)]) for k in range(n_blocks)]


def test_crc_combine_identity():
    rng = np.random.default_rng(3)
    for la, lb in ((0, 0), (1, 7), (20, 4096), (300, 5000), (5, 1 << 20)):
        a, b = rng.bytes(la), rng.bytes(lb)
        got = F.gf2_mul(F.x8n(lb), zlib.crc32(a)) ^ zlib.crc32(b)
        assert int(got) == zlib.crc32(a + b)
    counts = np.array([0, 4, 4096, 8, 4])
    tables, idx = F.shift_tables(counts)
    v = rng.integers(0, 2**32, counts.size, dtype=np.uint64).astype(np.uint32)
    assert np.array_equal(F.mul_by_table(tables, idx, v), F.gf2_mul(F.x8n(counts), v))


def test_overlapping_claims_cost_linear_crc_work():
    head = W.header([W.GYRO])
    good = _gyro_blocks(0, 3)
    later = _gyro_blocks(30, 3, block_seq=3)
    bulk = W.block(6, 77, [bytes([77, 0, 64, 0]) + bytes(60)] * 16300)  # ~1 MiB, valid
    b = head + b"".join(good) + _claims(4000) + b"".join(later) + bulk
    r = rec(b)
    assert r.samples(0).seq.tolist() == list(range(60)) and r.unknown_blocks == 1
    assert r.damaged_blocks == 4000 and r.sync_markers == 4007
    assert [p.kind for p in r.problems] == ["damaged_block"]
    p = r.problems[0]
    assert p.offset == len(head) + sum(map(len, good)) and "3999 more" in p.reason
    assert p.reason.startswith("CRC mismatch") and p.skipped_bytes == 24 * 4000
    # Each claim overlaps the next 43 000: the CRC still reads each byte about once.
    assert r.crc_bytes <= len(b) + 20 * r.sync_markers + len(head)


def test_sync_flood_is_one_problem():
    head = W.header([W.GYRO])
    b = head + W.SYNC * 20000 + b"".join(_gyro_blocks(0, 2))
    r = rec(b)
    assert r.damaged_blocks == 20000 and len(r.problems) == 1
    assert r.problems[0].reason.startswith("bad record_len")
    assert len(r.samples(0)) == 20 and r.crc_bytes <= len(b) + 20 * r.sync_markers + len(head)


def test_valid_block_inside_a_valid_block_is_not_read_twice():
    """A CRC-valid block whose payload holds another valid block: the outer one is taken (its
    length is trusted), the inner one skipped; if the outer CRC fails, the inner one is read."""
    head = W.header([W.GYRO])
    inner = W.block(1, 1, [W.sample(0, 5, 5, (5, 5, 5))])
    pad = inner + b"\x00" * ((-len(inner)) % 8)
    outer = W.block(0, 77, [pad[i : i + 8] for i in range(0, len(pad), 8)])
    after = W.block(2, 1, [W.sample(0, 6, 6, (6, 6, 6))])
    r = rec(head + outer + after)
    assert r.unknown_blocks == 1 and r.samples(0).seq.tolist() == [6] and r.damaged_blocks == 0
    bad = bytearray(head + outer + after)
    bad[len(head) + 24] ^= 1  # outer's reserved field: its CRC fails
    r = rec(bytes(bad))
    assert r.samples(0).seq.tolist() == [5, 6] and r.damaged_blocks == 1


def test_many_problems_are_capped_and_counted():
    from imulog.reader import MAX_PROBLEMS

    head = W.header([W.GYRO])
    parts = [W.block(k, 1, [W.sample(0, k, k, (0, 0, 0))]) + b"\x00" * 4 for k in range(1500)]
    r = rec(head + b"".join(parts))
    assert r.damaged_blocks == 1500 and len(r.samples(0)) == 1500
    assert len(r.problems) == MAX_PROBLEMS + 1 and r.problems[-1].kind == "truncated"
    assert r.problems_total == 1500
    assert r.problems[-1].reason == "500 more problem(s) not listed"


@pytest.mark.parametrize("field,value,fmt,offset", [
    ("odr_hz", 0.0, "<d", 24), ("odr_hz", float("nan"), "<d", 24),
    ("odr_hz", float("inf"), "<d", 24), ("odr_hz", -800.0, "<d", 24),
    ("odr_hz", 1e300, "<d", 24), ("scale", 0.0, "<d", 40), ("full_scale", float("nan"), "<d", 32),
    ("temp_scale", float("inf"), "<d", 104), ("n_axes", 2, "<B", 2), ("raw_bits", 0, "<B", 23),
    ("axis_sign", 0, "<b", 101), ("has_temp", 7, "<B", 103),
])
def test_nonsense_descriptor_fields_are_refused(field, value, fmt, offset):
    h = bytearray(W.header([W.GYRO, W.ACCEL]))
    struct.pack_into(fmt, h, 144 + 128 + offset, value)  # sensor 1
    struct.pack_into("<I", h, len(h) - 4, zlib.crc32(bytes(h[:-4])))
    with pytest.raises(RecordingError) as ei:
        rec(bytes(h))
    msg = str(ei.value)
    assert "\n" not in msg and f"sensor 1: {field} = " in msg and "invalid header" in msg


@pytest.mark.parametrize("order", ["XY", "", "XXZ", "\x1b[2J"])
def test_axis_order_must_name_three_axes(order):
    with pytest.raises(RecordingError, match="axis_order") as ei:
        rec(W.header([W.Sensor(axis_order=order)]))
    assert "\x1b" not in str(ei.value)


def test_columns_summary_and_both_copy_paths(monkeypatch):
    import imulog.reader as R

    b, exp = W.simple_recording(n=700, gyro_gap_at=300, gap_count=3, block_size=64)
    w = W.Writer([W.GYRO])
    seqs = [2**32 - 3, 2**32 - 2, 2**32 + 5, 2**32 + 6]  # a wrap inside the sensor's stream
    w.add(1, [W.sample(0, s, 100 + i, (i, 2 * i, -i), flags=i % 4) for i, s in enumerate(seqs)])
    m = W.Writer([W.GYRO, W.ACCEL])  # sensors taking turns, one sensor, and mixed order
    patterns = ([0, 1] * 20, [1, 0] * 20 + [1], [0] * 30, [0, 0, 1, 0, 1, 1] * 7, [1] * 17 + [0],
                [0, 1] * 5 + [1, 0] * 5)
    for k, pattern in enumerate(patterns):
        m.add(1, [W.sample(sid, 1000 * k + i, 10 * k + i, (k, i, sid), flags=sid)
                  for i, sid in enumerate(pattern)])
    for sid in (0, 1):
        want = [1000 * k + i for k, pat in enumerate(patterns) for i, x in enumerate(pat)
                if x == sid]
        assert rec(m.bytes()).columns(sid, ("seq",))["seq"].tolist() == want
    for data in (b, w.bytes(), m.bytes()):
        results = []
        for slice_min, chunk in ((16, 1 << 20), (1, 7), (10**9, 5)):
            monkeypatch.setattr(R, "_SLICE_MIN_RECORDS", slice_min)
            monkeypatch.setattr(R, "_CHUNK_RECORDS", chunk)
            r = rec(data)
            cols = r.columns("gyro", ("seq", "t_mono_ns", "raw", "flags"))
            smp = r.samples(0)
            assert cols["seq"].dtype == np.int64 and cols["raw"].dtype == np.int16
            assert cols["t_mono_ns"].dtype == np.int64 and cols["flags"].dtype == np.uint16
            for k in ("seq", "raw", "flags"):
                assert np.array_equal(cols[k], smp[k])
            assert np.array_equal(cols["t_mono_ns"], smp.t_ns)
            assert list(r.columns(0, ("raw",))) == ["raw"]
            sm = r.summary(0)
            assert sm.samples == len(smp) and sm.t_min_ns == smp.t_ns.min()
            assert sm.t_max_ns == smp.t_ns.max() and sm.seq_last == smp.seq.max()
            assert sm.flags == {n: int(np.count_nonzero(smp.flags & bit))
                                for bit, n in F.FLAG_NAMES.items()}
            results.append([cols[k].tolist() for k in ("seq", "raw", "flags")])
            a1 = r.columns(1, ("raw", "seq")) if len(r.sensors) > 1 else None
            if a1 is not None:
                smp1 = r.samples(1)
                assert np.array_equal(a1["raw"], smp1.raw) and np.array_equal(a1["seq"], smp1.seq)
                results[-1].append(a1["seq"].tolist())
        assert results[0] == results[1] == results[2]
    assert rec(w.bytes()).summary(0).seq_last == 2**32 + 6
    assert rec(b).samples(0).seq.tolist() == [x[0] for x in exp["samples"][0]]
    with pytest.raises(KeyError, match="no sample field"):
        rec(b).columns(0, ("nope",))


def test_sensor_columns_one_pass_per_field_limits_and_early_stop(monkeypatch):
    """sensor_columns() gives every sensor's columns() from one pass; a field wanted only for
    the first samples (or a limit) stops the reading once every sensor has them."""
    import imulog.reader as R

    m = W.Writer([W.GYRO, W.ACCEL])  # the sensors' records interleaved in runs, as in fifo mode
    pattern = [0] * 5 + [1] * 4 + [0] * 6 + [1] * 5
    for k in range(40):
        m.add(1, [W.sample(sid, 100 * k + i, 10 * k + i, (k, -i, sid), flags=(k + i) % 8)
                  for i, sid in enumerate(pattern)])
    fields = ("seq", "t_mono_ns", "raw", "flags")
    calls = []
    orig = R.Recording._chunk_fields

    def counting(self, blocks, b0, b1, cum, reads):
        calls.append((b0, b1, tuple(at for at, _ in reads)))
        return orig(self, blocks, b0, b1, cum, reads)

    for slice_min, chunk in ((16, 1 << 20), (1, 7), (10**9, 5)):
        monkeypatch.setattr(R, "_SLICE_MIN_RECORDS", slice_min)
        monkeypatch.setattr(R, "_CHUNK_RECORDS", chunk)
        r = rec(m.bytes())
        full = {sid: r.columns(sid, fields) for sid in (0, 1)}
        both = r.sensor_columns((1, "gyro", 0), fields)
        assert list(both) == [1, 0]
        for sid in (0, 1):
            assert list(both[sid]) == list(fields)
            for f in fields:
                assert both[sid][f].dtype == full[sid][f].dtype
                assert np.array_equal(both[sid][f], full[sid][f]), (sid, f)
        heads = r.sensor_columns((0, 1), {"seq": None, "raw": None, "t_ns": 7, "flags": 3})
        capped = r.sensor_columns((0, 1), {"seq": None, "t_ns": 7}, limit=5)
        for sid in (0, 1):
            h = heads[sid]
            assert np.array_equal(h["seq"], full[sid]["seq"])
            assert np.array_equal(h["raw"], full[sid]["raw"])
            assert np.array_equal(h["t_ns"], full[sid]["t_mono_ns"][:7])
            assert np.array_equal(h["flags"], full[sid]["flags"][:3])
            assert np.array_equal(capped[sid]["seq"], full[sid]["seq"][:5])
            assert np.array_equal(capped[sid]["t_ns"], full[sid]["t_mono_ns"][:5])
            assert r.columns(sid, ("raw", "seq"), limit=0)["raw"].shape == (0, 3)
            assert np.array_equal(r.columns(sid, ("seq",), limit=10**9)["seq"],
                                  full[sid]["seq"])
        calls.clear()
        monkeypatch.setattr(R.Recording, "_chunk_fields", counting)
        r.sensor_columns((0, 1), ("t_ns",), limit=6)
        assert len(calls) == 1  # the first block (11 + 9 records) holds 6 of each: read alone
        calls.clear()
        r.sensor_columns((0, 1), {"seq": None, "t_ns": 6})
        assert calls[0][2] == (4, 8) and all(reads == (4,) for _, _, reads in calls[1:])
        assert len(calls) == (1 if chunk > 800 else 40)
        monkeypatch.setattr(R.Recording, "_chunk_fields", orig)
    with pytest.raises(KeyError, match="no sample field"):
        rec(m.bytes()).sensor_columns((0,), {"seq": None, "nope": 3})


def test_limited_record_reads_are_the_first_records(monkeypatch):
    """drains(sensor, limit) = drains(sensor)[:limit], whatever the chunking."""
    import imulog.reader as R

    w = W.Writer([W.GYRO, W.ACCEL], minor=1, file_id=7)
    for k in range(30):
        w.add(6, [W.drain(sid, 10 * k, 5, 5, 0, 1000 * k + sid, 1000 * k + 50, 0)
                  for sid in ([0, 1, 1] if k % 2 else [1, 0])], file_tag=7)
    for slice_min, chunk in ((16, 1 << 20), (1, 4), (10**9, 3)):
        monkeypatch.setattr(R, "_SLICE_MIN_RECORDS", slice_min)
        monkeypatch.setattr(R, "_CHUNK_RECORDS", chunk)
        r = rec(w.bytes())
        for sid in (0, 1):
            every = r.drains(sid)
            assert every.size == (30 if sid == 0 else 45)
            for k in (0, 1, 2, 7, every.size - 1, every.size, every.size + 3):
                assert np.array_equal(r.drains(sid, limit=k), every[:k]), (sid, k)


def test_events_limit_and_ends_last_wins():
    w = W.Writer([W.GYRO])
    w.add(5, [W.event(0xFF, 1 + k % 5, k, f"e{k}") for k in range(30)])
    w.add(4, [W.end(0, 1, 0, 0, 10, 0, 0), W.end(0, 2, 0, 0, 20, 0, 1)])
    r = rec(w.bytes())
    assert r.n_events == 30 and [e.text for e in r.events(limit=3)] == ["e0", "e1", "e2"]
    assert len(r.events()) == 30
    assert r.ends() == {0: {"recorded": 2, "lost": 0, "read_errors": 0, "t_mono_ns": 20,
                            "retries": 0, "stop_reason": 1}}


def test_unknown_sensor_records_reported():
    w = W.Writer([W.GYRO])
    w.add(1, [W.sample(0, 0, 1, (0, 0, 0)), W.sample(9, 0, 1, (0, 0, 0))])
    r = rec(w.bytes())
    assert [p.kind for p in r.problems] == ["unknown_sensor"] and "[9]" in r.problems[0].reason
    assert len(r.samples(0)) == 1


def test_dense_and_sparse_prefix_crc_paths_agree(monkeypatch):
    import imulog.reader as R

    head = W.header([W.GYRO])
    tiny = [W.block(k, 1, [W.sample(0, k, k, (k, 0, 0))]) for k in range(300)]
    data = head + b"".join(tiny[:100]) + _claims(50) + b"\x01" * 3 + b"".join(tiny[100:])
    bad = bytearray(data)
    bad[len(head) + 40] ^= 4  # one tiny block damaged
    for b in (data, bytes(bad)):
        got = []
        for gap in (1, 10**12):  # every CRC from the vectorised path, then all from zlib
            monkeypatch.setattr(R, "_DENSE_GAP", gap)
            monkeypatch.setattr(R, "_SEGMENT", 64)
            monkeypatch.setattr(R, "_DENSE_BATCH", 5)
            r = rec(b)
            got.append((r.samples(0).seq.tolist(), r.damaged_blocks, r.problems))
        assert got[0] == got[1]
    assert got[0][0] == [k for k in range(300) if k != 0] and got[0][1] == 1 + 50
    r = rec(b)
    pos = np.arange(0, len(b), 37)
    monkeypatch.setattr(R, "_DENSE_GAP", 1)
    assert np.array_equal(r._prefix_registers_dense(pos),
                          np.array([zlib.crc32(b[:p]) ^ 0xFFFFFFFF for p in pos.tolist()],
                                   dtype=np.uint32))
