"""Constants and little-endian record layouts of the imulog recording format v1.1 (and 1.0).

Everything byte-level about ``docs/format.md`` lives here: magic and sync markers, header and
descriptor layouts, record type codes, structured numpy dtypes mirroring the records, and the names
of flags, gap reasons, stop reasons and event codes. The reader and the test writer both use it.
"""

from __future__ import annotations

import numpy as np

#: File magic, ``\\x89IMULOG\\n`` (format.md §1).
MAGIC = b"\x89IMULOG\n"
#: File name suffix of a recording (format.md); such a file is always read as a recording.
SUFFIX = ".imlog"
#: Block sync marker, ``\\xA5\\x5AIMBLK\\r`` (format.md §2).
SYNC = b"\xa5\x5aIMBLK\r"

#: Major version this reader understands.
VERSION_MAJOR = 1
#: Minor version this reader was written for (any minor of a known major is accepted).
VERSION_MINOR = 1
#: Incompatible-feature bits this reader understands (none in 1.0).
KNOWN_INCOMPAT_FLAGS = 0

#: Length of the fixed part of the file header, bytes.
HEADER_FIXED_LEN = 144
#: Maximum ``header_len``, bytes.
HEADER_MAX_LEN = 65536
#: Minimum sensor descriptor length in version 1, bytes.
SENSOR_DESC_MIN_LEN = 128
#: Descriptor length that holds the 1.1 fields (format.md §1.1), bytes.
SENSOR_DESC_V11_LEN = 152
#: Length of the 1.1 header extension after the descriptors (format.md §1.2), bytes.
HEADER_EXT_LEN = 24
#: Maximum number of sensors.
MAX_SENSORS = 16
#: Largest ``odr_hz`` a reader accepts, Hz (reader rules in format.md; MEMS IMUs run at most a
#: few tens of kHz).
MAX_ODR_HZ = 1e6

#: Length of a block header, bytes.
BLOCK_HEADER_LEN = 32
#: Maximum block payload, bytes.
MAX_PAYLOAD = 1_048_576

# Record type codes (format.md §3).
REC_SAMPLE = 1
REC_GAP = 2
REC_TEMP = 3
REC_END = 4
REC_EVENT = 5
REC_DRAIN = 6

#: No sensor (``sensor_id`` of records not tied to a sensor).
SENSOR_NONE = 0xFF

# Sensor kinds (format.md §1.1).
KIND_GYRO = 1
KIND_ACCEL = 2
KIND_NAMES = {KIND_GYRO: "gyro", KIND_ACCEL: "accel"}

# SAMPLE flags (format.md §3.1).
FLAG_OVERWRITE = 1 << 0
FLAG_RETRIED = 1 << 1
FLAG_TS_RECONSTRUCTED = 1 << 2
FLAG_NAMES = {
    FLAG_OVERWRITE: "OVERWRITE",
    FLAG_RETRIED: "RETRIED",
    FLAG_TS_RECONSTRUCTED: "TS_RECONSTRUCTED",
}

#: GAP reasons (format.md §3.2); other values are shown by number.
GAP_REASONS = {
    1: "OVERWRITE",
    2: "READ_ERROR",
    3: "FIFO_OVERFLOW",
    4: "CHIP_RESET",
    5: "WRITER_BACKLOG",
    6: "HOST_STALL",
    7: "UNPLUG",
}

#: GAP reasons after which the chip's clock restarted (it was re-initialised: a new run).
RESTART_REASONS = (4, 7)

# GAP flags (1.1, format.md §3.2).
GAP_FLAG_ESTIMATED = 1 << 0

# DRAIN flags (format.md §3.6).
DRAIN_FLAG_OVERFLOW = 1 << 0
DRAIN_FLAG_EDGE = 1 << 1

# Acquisition modes of a 1.1 sensor descriptor (format.md §1.1).
ACQ_UNKNOWN = 0
ACQ_TIMER = 1
ACQ_DRDY = 2
ACQ_FIFO = 3
ACQ_MODES = {ACQ_UNKNOWN: "unknown", ACQ_TIMER: "timer", ACQ_DRDY: "drdy", ACQ_FIFO: "fifo"}

#: END stop reasons (format.md §3.4).
STOP_REASONS = {
    0: "duration",
    1: "SIGINT",
    2: "SIGTERM",
    3: "io_error",
    4: "chip_error",
    5: "rotated",
}

#: END stop reason of a segment followed by the next one (format.md §3.4).
STOP_ROTATED = 5

#: EVENT codes (format.md §3.5).
EVENT_CODES = {
    1: "START",
    2: "STOP",
    3: "READ_ERROR",
    4: "CHIP_REINIT",
    5: "WRITE_ERROR",
    6: "CHIP_LOST",
    7: "ROTATE",
    8: "STATUS",
    9: "STREAM_DROP",
}


def code_name(table: dict[int, str], code: int) -> str:
    """Name of ``code`` in ``table``, or the number as text if unknown."""
    return table.get(int(code), str(int(code)))


def flag_names(flags: int) -> list[str]:
    """Names of the set SAMPLE flag bits (unknown bits as ``bitN``)."""
    out = []
    for bit in range(16):
        if flags & (1 << bit):
            out.append(FLAG_NAMES.get(1 << bit, f"bit{bit}"))
    return out


#: Fixed part of the file header (format.md §1), 144 bytes.
HEADER_DTYPE = np.dtype(
    [
        ("magic", "S8"),
        ("version_major", "<u2"),
        ("version_minor", "<u2"),
        ("header_len", "<u4"),
        ("compat_flags", "<u4"),
        ("incompat_flags", "<u4"),
        ("t0_real_ns", "<i8"),
        ("t0_mono_ns", "<i8"),
        ("hostname", "V64"),
        ("daemon_version", "V32"),
        ("n_sensors", "<u2"),
        ("sensor_desc_len", "<u2"),
        ("reserved", "<u4"),
    ]
)

#: Sensor descriptor (format.md §1.1), 128 bytes in 1.0.
SENSOR_DESC_DTYPE = np.dtype(
    [
        ("sensor_id", "u1"),
        ("kind", "u1"),
        ("n_axes", "u1"),
        ("who_am_i", "u1"),
        ("chip", "V16"),
        ("i2c_bus", "<u2"),
        ("i2c_addr", "u1"),
        ("raw_bits", "u1"),
        ("odr_hz", "<f8"),
        ("full_scale", "<f8"),
        ("scale", "<f8"),
        ("unit", "V16"),
        ("range_label", "V16"),
        ("oversampling", "V16"),
        ("axis_order", "V4"),
        ("axis_sign", "i1", (3,)),
        ("has_temp", "u1"),
        ("temp_scale", "<f8"),
        ("config_regs", "u1", (16,)),
    ]
)

#: The 1.1 part of a sensor descriptor (format.md §1.1, offsets 128..151).
SENSOR_DESC_V11_DTYPE = np.dtype(
    {
        "names": ["acq_mode", "fifo_watermark", "int_wired", "poll_period_ns",
                  "ts_error_bound_ns"],
        "formats": ["u1", "u1", "u1", "<i8", "<i8"],
        "offsets": [128, 129, 130, 136, 144],
        "itemsize": SENSOR_DESC_V11_LEN,
    }
)

#: The 1.1 header extension (format.md §1.2), 24 bytes right after the descriptors.
HEADER_EXT_DTYPE = np.dtype(
    [("file_id", "<u8"), ("recording_id", "<u8"), ("segment_index", "<u4"), ("reserved", "<u4")]
)

#: Block header (format.md §2), 32 bytes.
BLOCK_HEADER_DTYPE = np.dtype(
    [
        ("sync", "S8"),
        ("block_seq", "<u4"),
        ("record_type", "<u2"),
        ("record_len", "<u2"),
        ("n_records", "<u4"),
        ("payload_len", "<u4"),
        ("file_tag", "<u4"),
        ("crc", "<u4"),
    ]
)

_REC_HEAD = [("type", "u1"), ("sensor_id", "u1"), ("len", "<u2")]

#: SAMPLE record (format.md §3.1), 24 bytes.
SAMPLE_DTYPE = np.dtype(
    [*_REC_HEAD, ("seq", "<u4"), ("t_mono_ns", "<i8"), ("raw", "<i2", (3,)), ("flags", "<u2")]
)
#: GAP record (format.md §3.2), 32 bytes.
GAP_DTYPE = np.dtype(
    [
        *_REC_HEAD,
        ("count", "<u4"),
        ("t_start_ns", "<i8"),
        ("t_end_ns", "<i8"),
        ("seq_first", "<u4"),
        ("reason", "<u2"),
        ("flags", "<u2"),
    ]
)
#: TEMP record (format.md §3.3), 16 bytes.
TEMP_DTYPE = np.dtype(
    [*_REC_HEAD, ("raw", "<i2"), ("reserved", "<u2"), ("t_mono_ns", "<i8")]
)
#: END record (format.md §3.4), 32 bytes.
END_DTYPE = np.dtype(
    [
        *_REC_HEAD,
        ("recorded", "<u4"),
        ("lost", "<u4"),
        ("read_errors", "<u4"),
        ("t_mono_ns", "<i8"),
        ("retries", "<u4"),
        ("stop_reason", "<u2"),
        ("reserved", "<u2"),
    ]
)
#: EVENT record (format.md §3.5), 64 bytes.
EVENT_DTYPE = np.dtype(
    [
        *_REC_HEAD,
        ("code", "<u2"),
        ("reserved", "<u2"),
        ("t_mono_ns", "<i8"),
        ("text", "V48"),
    ]
)

#: DRAIN record (format.md §3.6), 40 bytes: one FIFO drain.
DRAIN_DTYPE = np.dtype(
    [
        *_REC_HEAD,
        ("seq_first", "<u4"),
        ("n_samples", "<u2"),
        ("fifo_count", "u1"),
        ("flags", "u1"),
        ("reserved", "<u4"),
        ("t_read_start_ns", "<i8"),
        ("t_read_end_ns", "<i8"),
        ("t_edge_ns", "<i8"),
    ]
)

#: Known record types: code → (name, dtype). ``dtype.itemsize`` is the known record length.
RECORD_TYPES: dict[int, tuple[str, np.dtype]] = {
    REC_SAMPLE: ("SAMPLE", SAMPLE_DTYPE),
    REC_GAP: ("GAP", GAP_DTYPE),
    REC_TEMP: ("TEMP", TEMP_DTYPE),
    REC_END: ("END", END_DTYPE),
    REC_EVENT: ("EVENT", EVENT_DTYPE),
    REC_DRAIN: ("DRAIN", DRAIN_DTYPE),
}

assert HEADER_DTYPE.itemsize == HEADER_FIXED_LEN
assert SENSOR_DESC_DTYPE.itemsize == SENSOR_DESC_MIN_LEN
assert BLOCK_HEADER_DTYPE.itemsize == BLOCK_HEADER_LEN
assert HEADER_EXT_DTYPE.itemsize == HEADER_EXT_LEN
assert [RECORD_TYPES[k][1].itemsize for k in sorted(RECORD_TYPES)] == [24, 32, 16, 32, 64, 40]


def decode_str(raw: bytes | np.void) -> str:
    """Decode a NUL-padded ``char[n]`` field (UTF-8, invalid bytes replaced)."""
    return bytes(raw).split(b"\x00", 1)[0].decode("utf-8", errors="replace")


# ------------------------------------------------------------------------- CRC-32 arithmetic
# The reader checks block CRCs without re-reading overlapping payloads (format.md §2, reader
# rule 1), using two facts about the reflected CRC-32 register (zlib's, polynomial 0xEDB88320):
# the register after ``data`` started from state ``c`` is ``M_n(c) ^ raw0(data)`` with n =
# len(data), where ``M_n`` multiplies by x^(8n) modulo the polynomial and ``raw0`` is the register
# started from 0; hence raw0(buf[a:b]) = r(b) ^ M_(b-a)(r(a)) for the prefix registers r. This is
# the identity behind zlib's ``crc32_combine`` (M. Adler, zlib ``crc32.c``); see also
# T. V. Ramabadran and S. S. Gaitonde, "A tutorial on CRC computations", IEEE Micro 8(4), 1988.

#: Reflected CRC-32 polynomial (IEEE 802.3).
CRC_POLY = 0xEDB88320
_X0 = np.uint32(0x80000000)  # the polynomial 1 (x^0) in the reflected representation


def _crc_byte_table() -> np.ndarray:
    t = np.arange(256, dtype=np.uint32)
    for _ in range(8):
        t = (t >> np.uint32(1)) ^ (np.uint32(CRC_POLY) * (t & np.uint32(1)))
    return t


#: Byte-at-a-time table of the reflected CRC-32 register, uint32 (256,).
CRC_TABLE = _crc_byte_table()


def gf2_mul(a: np.ndarray | int, b: np.ndarray | int) -> np.ndarray:
    """Product of CRC-32 register values modulo the CRC polynomial (reflected bit order).

    Parameters
    ----------
    a, b : array_like of uint32
        Broadcastable operands (bit 31 is the coefficient of x^0).

    Returns
    -------
    ndarray of uint32
        ``a · b mod P`` elementwise; 32 vectorised shift-and-add steps.
    """
    a = np.asarray(a, dtype=np.uint32)
    b = np.array(b, dtype=np.uint32)
    a, b = np.broadcast_arrays(a, b)
    b = b.copy()
    p = np.zeros(a.shape, dtype=np.uint32)
    one, ones, poly = np.uint32(1), np.uint32(0xFFFFFFFF), np.uint32(CRC_POLY)
    for k in range(31, -1, -1):
        p ^= b & (ones * ((a >> np.uint32(k)) & one))
        b = (b >> one) ^ (poly * (b & one))
    return p


def _x_pow2_table() -> np.ndarray:
    """x^(2^k) mod P for k = 0..63, uint32."""
    out = np.empty(64, dtype=np.uint32)
    out[0] = 0x40000000  # x^1
    for k in range(1, 64):
        out[k] = gf2_mul(out[k - 1], out[k - 1])
    return out


_X_POW2 = _x_pow2_table()


def x8n(n: np.ndarray | int) -> np.ndarray:
    """x^(8n) mod P (the operator that appends n zero bytes), for non-negative byte counts n.

    Parameters
    ----------
    n : array_like of int
        Byte counts, 0 ≤ n < 2^56.

    Returns
    -------
    ndarray of uint32
        One register value per count.
    """
    n = np.asarray(n, dtype=np.int64)
    out = np.full(n.shape, _X0, dtype=np.uint32)
    for k in range(56):
        bit = ((n >> k) & 1).astype(bool)
        if not bit.any():
            if not (n >> k).any():
                break
            continue
        out = np.where(bit, gf2_mul(out, _X_POW2[k + 3]), out)
    return out


def mul_tables(a: np.ndarray) -> np.ndarray:
    """Byte tables for multiplying by each constant of ``a``: shape (len(a), 4, 256), uint32.

    ``a[i] · v = T[i,0,v&255] ^ T[i,1,(v>>8)&255] ^ T[i,2,(v>>16)&255] ^ T[i,3,v>>24]``.
    """
    a = np.asarray(a, dtype=np.uint32).reshape(-1, 1, 1)
    shifts = (np.uint32(8) * np.arange(4, dtype=np.uint32))[:, None]
    v = np.arange(256, dtype=np.uint32)[None, :] << shifts
    return gf2_mul(a, v[None, :, :])


def mul_by_table(tables: np.ndarray, idx: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a[idx] · v`` with tables from :func:`mul_tables`, vectorised (uint32 arrays)."""
    m = np.uint32(0xFF)
    return (
        tables[idx, 0, v & m]
        ^ tables[idx, 1, (v >> np.uint32(8)) & m]
        ^ tables[idx, 2, (v >> np.uint32(16)) & m]
        ^ tables[idx, 3, v >> np.uint32(24)]
    )


_SHIFT_TABLES: dict[int, np.ndarray] = {}


def shift_tables(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tables that append ``counts[i]`` zero bytes to a CRC register, for :func:`mul_by_table`.

    Parameters
    ----------
    counts : ndarray of int
        Non-negative byte counts below 2^21 (the reader uses at most 1024 + 257 distinct
        values: payload lengths split into ``n mod 4096`` and ``n - n mod 4096``); tables are
        cached per count.

    Returns
    -------
    tables : ndarray of uint32, shape (k, 4, 256)
        One table per distinct count.
    index : ndarray of intp, shape counts.shape
        Row of ``tables`` for each count.
    """
    counts = np.asarray(counts, dtype=np.int64)
    if counts.size == 0:
        return np.zeros((0, 4, 256), np.uint32), np.zeros(0, np.intp)
    present = np.bincount(counts)  # counts are small (< 2^21): a dense table, no hashing
    vals = np.flatnonzero(present)
    lut = np.zeros(present.size, dtype=np.intp)
    lut[vals] = np.arange(vals.size)
    inv = lut[counts]
    missing = [int(v) for v in vals if int(v) not in _SHIFT_TABLES]
    if missing:
        for v, t in zip(missing, mul_tables(x8n(np.array(missing, dtype=np.int64))),
                        strict=True):
            _SHIFT_TABLES[v] = t
    return np.stack([_SHIFT_TABLES[int(v)] for v in vals]), inv.reshape(counts.shape)
