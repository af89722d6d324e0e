"""Constants and little-endian record layouts of the imulog recording format v1.0.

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
VERSION_MINOR = 0
#: Incompatible-feature bits this reader understands (none in 1.0).
KNOWN_INCOMPAT_FLAGS = 0

#: Length of the fixed part of the file header, bytes.
HEADER_FIXED_LEN = 144
#: Maximum ``header_len``, bytes.
HEADER_MAX_LEN = 65536
#: Minimum sensor descriptor length in version 1, bytes.
SENSOR_DESC_MIN_LEN = 128
#: Maximum number of sensors.
MAX_SENSORS = 16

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
}

#: END stop reasons (format.md §3.4).
STOP_REASONS = {
    0: "duration",
    1: "SIGINT",
    2: "SIGTERM",
    3: "io_error",
    4: "chip_error",
}

#: EVENT codes (format.md §3.5).
EVENT_CODES = {
    1: "START",
    2: "STOP",
    3: "READ_ERROR",
    4: "CHIP_REINIT",
    5: "WRITE_ERROR",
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

#: Block header (format.md §2), 32 bytes.
BLOCK_HEADER_DTYPE = np.dtype(
    [
        ("sync", "S8"),
        ("block_seq", "<u4"),
        ("record_type", "<u2"),
        ("record_len", "<u2"),
        ("n_records", "<u4"),
        ("payload_len", "<u4"),
        ("reserved", "<u4"),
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
        ("reserved", "<u2"),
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

#: Known record types: code → (name, dtype). ``dtype.itemsize`` is the known record length.
RECORD_TYPES: dict[int, tuple[str, np.dtype]] = {
    REC_SAMPLE: ("SAMPLE", SAMPLE_DTYPE),
    REC_GAP: ("GAP", GAP_DTYPE),
    REC_TEMP: ("TEMP", TEMP_DTYPE),
    REC_END: ("END", END_DTYPE),
    REC_EVENT: ("EVENT", EVENT_DTYPE),
}

assert HEADER_DTYPE.itemsize == HEADER_FIXED_LEN
assert SENSOR_DESC_DTYPE.itemsize == SENSOR_DESC_MIN_LEN
assert BLOCK_HEADER_DTYPE.itemsize == BLOCK_HEADER_LEN
assert [RECORD_TYPES[k][1].itemsize for k in sorted(RECORD_TYPES)] == [24, 32, 16, 32, 64]


def decode_str(raw: bytes | np.void) -> str:
    """Decode a NUL-padded ``char[n]`` field (UTF-8, invalid bytes replaced)."""
    return bytes(raw).split(b"\x00", 1)[0].decode("utf-8", errors="replace")
