"""A small pure-Python writer of imulog recordings (1.0 and 1.1), written from docs/format.md
with ``struct``.

It does not use the ``imulog`` package, so reader tests check the reader against an independent
reading of the format document.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

MAGIC = b"\x89IMULOG\n"
SYNC = b"\xa5\x5aIMBLK\r"


def _s(text: str, n: int) -> bytes:
    b = text.encode()
    assert len(b) <= n
    return b + b"\x00" * (n - len(b))


@dataclass
class Sensor:
    kind: int = 1
    who_am_i: int = 0xD7
    chip: str = "FXAS21002C"
    i2c_bus: int = 1
    i2c_addr: int = 0x20
    raw_bits: int = 16
    odr_hz: float = 200.0
    full_scale: float = 250 * math.pi / 180
    scale: float = 0.0078125 * math.pi / 180
    unit: str = "rad/s"
    range_label: str = "250dps"
    oversampling: str = "none"
    axis_order: str = "XYZ"
    axis_sign: tuple[int, int, int] = (1, 1, 1)
    has_temp: int = 1
    temp_scale: float = 1.0
    config_regs: list[tuple[int, int]] = field(
        default_factory=lambda: [(0x0D, 0x03), (0x13, 0x0E), (0x14, 0x00), (0x15, 0x00),
                                 (0x09, 0x00)]
    )
    # 1.1 descriptor fields (format.md §1.1), written when desc_len >= 152
    acq_mode: int = 1
    fifo_watermark: int = 0
    int_wired: int = 0
    poll_period_ns: int = 2_500_000
    ts_error_bound_ns: int = 1_300_000

    def pack(self, sensor_id: int, desc_len: int = 128) -> bytes:
        regs = b"".join(bytes(p) for p in self.config_regs).ljust(16, b"\x00")
        b = (
            struct.pack("<BBBB", sensor_id, self.kind, 3, self.who_am_i)
            + _s(self.chip, 16)
            + struct.pack("<HBB", self.i2c_bus, self.i2c_addr, self.raw_bits)
            + struct.pack("<ddd", self.odr_hz, self.full_scale, self.scale)
            + _s(self.unit, 16) + _s(self.range_label, 16) + _s(self.oversampling, 16)
            + _s(self.axis_order, 4)
            + struct.pack("<bbbB", *self.axis_sign, self.has_temp)
            + struct.pack("<d", self.temp_scale)
            + regs
        )
        assert len(b) == 128
        if desc_len >= 152:
            b += struct.pack("<BBB5xqq", self.acq_mode, self.fifo_watermark, self.int_wired,
                             self.poll_period_ns, self.ts_error_bound_ns)
        return b.ljust(desc_len, b"\x00")


GYRO = Sensor()
ACCEL = Sensor(kind=2, who_am_i=0x1A, chip="MMA8451Q", i2c_addr=0x1D, raw_bits=14,
               odr_hz=200.0, full_scale=2 * 9.80665, scale=9.80665 / 4096, unit="m/s^2",
               range_label="2g", oversampling="high-res", has_temp=0, temp_scale=0.0,
               config_regs=[(0x0E, 0x00), (0x2A, 0x19), (0x2B, 0x02)])


def header(sensors: list[Sensor], *, major: int = 1, minor: int = 0, incompat: int = 0,
           compat: int = 0, t0_real_ns: int = 1_700_000_000_123_456_789,
           t0_mono_ns: int = 5_000_000_000, hostname: str = "benchpi",
           daemon_version: str = "imulogd 0.1.0", desc_len: int | None = None,
           extra_pad: int = 0, file_id: int = 0x0123456789ABCDEF,
           recording_id: int | None = None, segment_index: int = 0) -> bytes:
    """The file header with its CRC; minor >= 1 writes the 1.1 layout (descriptors of 152
    bytes by default, the header extension after them)."""
    n = len(sensors)
    if desc_len is None:
        desc_len = 152 if minor >= 1 else 128
    ext = b""
    if minor >= 1:
        rid = file_id if recording_id is None else recording_id
        ext = struct.pack("<QQII", file_id, rid, segment_index, 0)
    hlen = 144 + n * desc_len + len(ext) + 4
    hlen = (hlen + 7) // 8 * 8 + extra_pad
    fixed = (
        MAGIC
        + struct.pack("<HHIII", major, minor, hlen, compat, incompat)
        + struct.pack("<qq", t0_real_ns, t0_mono_ns)
        + _s(hostname, 64) + _s(daemon_version, 32)
        + struct.pack("<HHI", n, desc_len, 0)
    )
    assert len(fixed) == 144
    body = fixed + b"".join(s.pack(i, desc_len) for i, s in enumerate(sensors)) + ext
    body = body.ljust(hlen - 4, b"\x00")
    return body + struct.pack("<I", zlib.crc32(body))


def block(block_seq: int, record_type: int, records: list[bytes], file_tag: int = 0) -> bytes:
    """One block: all records must have the same length."""
    rlen = len(records[0])
    assert all(len(r) == rlen for r in records)
    payload = b"".join(records)
    head = struct.pack("<IHHIII", block_seq, record_type, rlen, len(records), len(payload),
                       file_tag & 0xFFFFFFFF)
    crc = zlib.crc32(head + payload)
    return SYNC + head + struct.pack("<I", crc) + payload


def sample(sensor_id: int, seq: int, t_ns: int, raw: tuple[int, int, int], flags: int = 0,
           extra: bytes = b"") -> bytes:
    return struct.pack("<BBHIqhhhH", 1, sensor_id, 24 + len(extra), seq & 0xFFFFFFFF, t_ns,
                       *raw, flags) + extra


def gap(sensor_id: int, count: int, t_start: int, t_end: int, seq_first: int,
        reason: int, flags: int = 0) -> bytes:
    return struct.pack("<BBHIqqIHH", 2, sensor_id, 32, count, t_start, t_end, seq_first,
                       reason, flags)


def drain(sensor_id: int, seq_first: int, n_samples: int, fifo_count: int, flags: int,
          t_read_start: int, t_read_end: int, t_edge: int) -> bytes:
    return struct.pack("<BBHIHBBIqqq", 6, sensor_id, 40, seq_first, n_samples, fifo_count,
                       flags, 0, t_read_start, t_read_end, t_edge)


def temp(sensor_id: int, raw: int, t_ns: int) -> bytes:
    return struct.pack("<BBHhHq", 3, sensor_id, 16, raw, 0, t_ns)


def end(sensor_id: int, recorded: int, lost: int, read_errors: int, t_ns: int, retries: int,
        stop_reason: int) -> bytes:
    return struct.pack("<BBHIIIqIHH", 4, sensor_id, 32, recorded, lost, read_errors, t_ns,
                       retries, stop_reason, 0)


def event(sensor_id: int, code: int, t_ns: int, text: str) -> bytes:
    return struct.pack("<BBHHHq", 5, sensor_id, 64, code, 0, t_ns) + _s(text, 48)


class Writer:
    """Builds a recording in memory, with the block order of format.md §4."""

    def __init__(self, sensors: list[Sensor], **hdr):
        self.sensors = sensors
        self.parts = [header(sensors, **hdr)]
        self.seq = 0
        self.file_tag = (hdr.get("file_id", 0x0123456789ABCDEF) & 0xFFFFFFFF
                         if hdr.get("minor", 0) >= 1 else 0)

    def add(self, record_type: int, records: list[bytes], file_tag: int | None = None) -> None:
        tag = self.file_tag if file_tag is None else file_tag
        self.parts.append(block(self.seq, record_type, records, tag))
        self.seq += 1

    def raw(self, data: bytes) -> None:
        self.parts.append(data)

    def bytes(self) -> bytes:
        return b"".join(self.parts)


def simple_recording(n: int = 1000, rate: float = 200.0, *, gyro_gap_at: int | None = None,
                     gap_count: int = 5, block_size: int = 300, close: bool = True,
                     seed: int = 1, **hdr) -> tuple[bytes, dict]:
    """A gyro + accel recording with deterministic pseudo-random counts.

    Returns the bytes and the expected values (per sensor: seq, t, raw lists; gaps; temps).
    """
    import random

    rnd = random.Random(seed)
    w = Writer([GYRO, ACCEL], **hdr)
    t0 = 5_000_000_000
    period = round(1e9 / rate)
    exp: dict = {"samples": {0: [], 1: []}, "gaps": [], "temps": [], "events": []}
    ev = event(0xFF, 1, t0, "start")
    exp["events"].append((1, 0xFF, t0, "start"))
    w.add(5, [ev])
    for sid in (0, 1):
        seq = 0
        for i in range(n):
            if sid == 0 and gyro_gap_at is not None and i == gyro_gap_at:
                seq += gap_count
            t = t0 + seq * period + (sid * 1000)
            raw = (rnd.randint(-300, 300), rnd.randint(-300, 300), rnd.randint(-300, 300) + 4096)
            exp["samples"][sid].append((seq, t, raw, 0))
            seq += 1
    temps = [(0, 25 + (k % 3), t0 + k * 1_000_000_000) for k in range(max(1, n // 200))]
    exp["temps"] = temps
    if gyro_gap_at is not None:
        s_before = exp["samples"][0][gyro_gap_at - 1]
        s_after = exp["samples"][0][gyro_gap_at]
        g = (0, gap_count, s_before[1], s_after[1], s_before[0] + 1, 1)
        exp["gaps"].append(g)
    # Blocks: per flush, GAP before SAMPLE (format.md §4).
    gaps_written = False
    for start in range(0, n, block_size):
        for sid in (0, 1):
            chunk = exp["samples"][sid][start:start + block_size]
            if sid == 0 and exp["gaps"] and not gaps_written and any(
                    c[0] >= exp["gaps"][0][4] for c in chunk):
                w.add(2, [gap(*exp["gaps"][0])])
                gaps_written = True
            w.add(1, [sample(sid, s, t, r, f) for s, t, r, f in chunk])
    w.add(3, [temp(*x) for x in temps])
    if close:
        t_end = t0 + n * period + 10 * period
        lost0 = gap_count if gyro_gap_at is not None else 0
        w.add(4, [end(0, n, lost0, 2, t_end, 1, 1), end(1, n, 0, 0, t_end, 0, 1)])
        exp["ends"] = {0: (n, lost0, 2, t_end, 1, 1), 1: (n, 0, 0, t_end, 0, 1)}
    return w.bytes(), exp


def array_recording(raws: dict[int, np.ndarray], seqs: dict[int, np.ndarray], rate: float,
                    sensors: list[Sensor] | None = None, block_size: int = 4096,
                    t_jitter_ns: dict[int, np.ndarray] | None = None, **hdr) -> bytes:
    """A recording of given raw counts (sensor id → int16 (N, 3)) at given seq numbers (sensor
    id → int (N,)), t = t0 + seq · period (+ jitter), built with numpy (fast for large N). No GAP
    or END records: a test of the analysis, not of the accounting."""
    sensors = sensors or [GYRO, ACCEL]
    w = Writer(sensors, **hdr)
    t0 = 5_000_000_000
    period = 1e9 / rate
    dt = np.dtype([("type", "u1"), ("sensor_id", "u1"), ("len", "<u2"), ("seq", "<u4"),
                   ("t", "<i8"), ("raw", "<i2", (3,)), ("flags", "<u2")])
    for sid, raw in raws.items():
        seq = np.asarray(seqs[sid], dtype=np.int64)
        rec = np.zeros(seq.size, dtype=dt)
        rec["type"], rec["sensor_id"], rec["len"] = 1, sid, 24
        rec["seq"] = seq & 0xFFFFFFFF
        t = t0 + np.rint(seq * period).astype(np.int64)
        if t_jitter_ns is not None and sid in t_jitter_ns:
            t = t + t_jitter_ns[sid].astype(np.int64)
        rec["t"] = t
        rec["raw"] = raw
        for a in range(0, seq.size, block_size):
            chunk = rec[a:a + block_size].tobytes()
            n = min(block_size, seq.size - a)
            head = struct.pack("<IHHIII", w.seq, 1, 24, n, n * 24, w.file_tag)
            w.raw(SYNC + head + struct.pack("<I", zlib.crc32(chunk, zlib.crc32(head))) + chunk)
            w.seq += 1
    return w.bytes()
