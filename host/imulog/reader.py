"""Reader for imulog recordings (format v1.1 and v1.0, ``docs/format.md``).

The file is memory-mapped and untrusted. The constructor finds the blocks (format.md §2, reader
rules 1-9) with vectorised numpy work over arrays of block offsets: a fast path follows block
lengths; after damage every sync marker is screened at once (header consistency before any
CRC), and all candidate CRCs are checked together from one zlib pass over the file with the
CRC-combine identity, so overlapping claims never re-read a payload (an undamaged file's
blocks tile it: their CRCs are checked one by one). Records stay in the map;
:meth:`Recording.columns` copies out the requested fields of one sensor's samples (the known
prefix of longer records of a later minor version), :meth:`Recording.sensor_columns` those of
several sensors from one pass, each field optionally only for the first samples;
:meth:`Recording.summary` streams the counts ``imulog info`` shows. The few records of the
sparse types (TEMP, GAP, EVENT, END) are copied out during the parse. The parse reads in every
page of the map; the SAMPLE reads let each chunk's pages go once copied. Damage is reported in
:attr:`Recording.problems`, never raised; only a file that is not a recording, or whose header
cannot be trusted or names impossible values, raises :class:`RecordingError`.
"""

from __future__ import annotations

import datetime as _dt
import math
import mmap
import os
import struct
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from . import format as F
from .safe import escape

__all__ = [
    "Event",
    "Header",
    "Problem",
    "Recording",
    "RecordingError",
    "Samples",
    "SensorInfo",
    "SensorSummary",
]

_BLOCK_HEAD = struct.Struct("<8sIHHIIII")
_PAYLOAD_LEN = struct.Struct("<I")
_POPULATE = getattr(mmap, "MAP_POPULATE", 0)
#: Where the platform has it: tells the kernel that mapped pages already read are not needed
#: for now, so they leave this process's resident set (they stay in the page cache, and a later
#: access simply faults them in again).
_DONTNEED = getattr(mmap, "MADV_DONTNEED", None)


class RecordingError(ValueError):
    """The file is not a readable imulog recording (bad magic, version, flags or header)."""


@dataclass(frozen=True)
class SensorInfo:
    """One sensor descriptor (format.md §1.1).

    Attributes
    ----------
    sensor_id : int
        Id used by records.
    kind : int
        1 gyroscope, 2 accelerometer.
    name : str
        ``"gyro"``, ``"accel"`` or ``"kindN"`` for an unknown kind.
    n_axes, who_am_i, i2c_bus, i2c_addr, raw_bits : int
        As in the descriptor.
    chip, unit, range_label, oversampling, axis_order : str
        Decoded NUL-padded strings.
    odr_hz : float
        Nominal output data rate, Hz.
    full_scale : float
        Full-scale range, in ``unit``.
    scale : float
        SI value of one raw count, ``unit`` per count.
    axis_sign : tuple of int
        Sign applied per axis after scaling.
    has_temp : bool
        Whether TEMP records are written for this sensor.
    temp_scale : float
        °C per temperature count.
    config_regs : tuple of (int, int)
        (register, value) pairs as written at start-up, unused pairs removed.
    acq_mode : int
        1.1: 0 unknown (and every 1.0 file), 1 timer, 2 drdy, 3 fifo; name in
        :attr:`acq_mode_name`.
    fifo_watermark : int
        1.1: FIFO watermark, samples (0: no FIFO).
    int_wired : bool
        1.1: an interrupt line timestamps this sensor.
    poll_period_ns : int
        1.1: timer mode: the poll period; FIFO without an INT line: the drain period; event
        driven: 0. ns.
    ts_error_bound_ns : int
        1.1: the writer's bound of ``|t_mono_ns - true sample instant|`` under normal
        scheduling, ns; 0 = not stated (every 1.0 file).
    """

    sensor_id: int
    kind: int
    name: str
    n_axes: int
    who_am_i: int
    chip: str
    i2c_bus: int
    i2c_addr: int
    raw_bits: int
    odr_hz: float
    full_scale: float
    scale: float
    unit: str
    range_label: str
    oversampling: str
    axis_order: str
    axis_sign: tuple[int, int, int]
    has_temp: bool
    temp_scale: float
    config_regs: tuple[tuple[int, int], ...]
    acq_mode: int = 0
    fifo_watermark: int = 0
    int_wired: bool = False
    poll_period_ns: int = 0
    ts_error_bound_ns: int = 0

    @property
    def acq_mode_name(self) -> str:
        """``unknown``, ``timer``, ``drdy``, ``fifo``, or the number as text."""
        return F.code_name(F.ACQ_MODES, self.acq_mode)


@dataclass(frozen=True)
class Header:
    """The file header (format.md §1).

    Attributes
    ----------
    version_major, version_minor : int
        Format version of the file.
    header_len : int
        Header length, bytes (offset of the first block).
    compat_flags, incompat_flags : int
        Feature flags.
    t0_real_ns, t0_mono_ns : int
        CLOCK_REALTIME and CLOCK_MONOTONIC at start, ns.
    hostname, daemon_version : str
        Recording host and writer version.
    sensors : tuple of SensorInfo
        Sensor descriptors, indexed by sensor id.
    file_id, recording_id, segment_index : int or None
        1.1 (format.md §1.2): random id of this file, id shared by every segment of the
        recording (the file_id of segment 0), index of this segment (0, 1, ...). None in 1.0.
    """

    version_major: int
    version_minor: int
    header_len: int
    compat_flags: int
    incompat_flags: int
    t0_real_ns: int
    t0_mono_ns: int
    hostname: str
    daemon_version: str
    sensors: tuple[SensorInfo, ...]
    file_id: int | None = None
    recording_id: int | None = None
    segment_index: int | None = None

    @property
    def file_tag(self) -> int:
        """The ``file_tag`` every block of this file carries: low 32 bits of ``file_id``, 0
        in 1.0 (not checked)."""
        return (self.file_id or 0) & 0xFFFFFFFF

    @property
    def start_time_utc(self) -> str:
        """Start time (``t0_real_ns``) as ISO-8601 UTC with microseconds and a ``Z`` suffix."""
        sec, ns = divmod(self.t0_real_ns, 1_000_000_000)
        t = _dt.datetime.fromtimestamp(sec, tz=_dt.UTC).replace(microsecond=ns // 1000)
        return t.isoformat(timespec="microseconds").replace("+00:00", "Z")

    def real_time_ns(self, t_mono_ns: np.ndarray | int) -> np.ndarray | int:
        """Map CLOCK_MONOTONIC times (ns) to CLOCK_REALTIME (ns) with the header's t0 pair."""
        return self.t0_real_ns + (t_mono_ns - self.t0_mono_ns)


@dataclass(frozen=True)
class Problem:
    """Something wrong found in the file; reading carried on.

    Attributes
    ----------
    offset : int
        File offset of the damaged block (or of the first skipped byte), bytes.
    kind : str
        ``"damaged_block"`` (counted in ``damaged_blocks``), ``"block_seq_jump"`` (blocks missing
        between two good blocks), ``"first_blocks_missing"`` (1.1: the first good block's
        block_seq is not 0), ``"foreign_block"`` (1.1: a run of good blocks whose file_tag is
        not this file's, skipped; counted in ``foreign_blocks``), ``"unknown_sensor"`` (records
        for a sensor id with no descriptor, ignored), or, for a segment set,
        ``"segment_missing"`` / ``"segment_mismatch"`` (see :func:`open_set`).
    reason : str
        One-line description.
    skipped_bytes : int
        Bytes not interpreted because of this problem (0 if none).
    """

    offset: int
    kind: str
    reason: str
    skipped_bytes: int = 0


@dataclass(frozen=True)
class Event:
    """An EVENT record (format.md §3.5): ``code`` and its name, sensor id, time (ns), text."""

    code: int
    name: str
    sensor_id: int
    t_mono_ns: int
    text: str


@dataclass(frozen=True)
class Samples:
    """Samples of one sensor, in file order.

    Attributes
    ----------
    raw : ndarray of int16, shape (N, 3)
        Raw counts in the descriptor's ``axis_order``.
    t_ns : ndarray of int64, shape (N,)
        CLOCK_MONOTONIC sample times, ns.
    seq : ndarray of int64, shape (N,)
        Sequence numbers, unwrapped across the 2³² wrap.
    flags : ndarray of uint16, shape (N,)
        SAMPLE flags.
    """

    raw: np.ndarray
    t_ns: np.ndarray
    seq: np.ndarray
    flags: np.ndarray

    def __len__(self) -> int:
        return len(self.t_ns)

    def __getitem__(self, key: str) -> np.ndarray:
        """Field access by name, as for a structured array: ``raw``, ``t_ns`` (alias
        ``t_mono_ns``), ``seq``, ``flags``."""
        if key == "t_mono_ns":
            key = "t_ns"
        if key not in ("raw", "t_ns", "seq", "flags"):
            raise KeyError(key)
        return getattr(self, key)


def _prefix_dtype(known: np.dtype, record_len: int) -> np.dtype:
    """``known``'s fields at their offsets, in a record of ``record_len`` bytes."""
    if record_len == known.itemsize:
        return known
    names = list(known.names)
    return np.dtype(
        {
            "names": names,
            "formats": [known.fields[n][0] for n in names],
            "offsets": [known.fields[n][1] for n in names],
            "itemsize": record_len,
        }
    )


@dataclass(frozen=True)
class SensorSummary:
    """What ``imulog info`` needs about one sensor's samples, without materialising them.

    Attributes
    ----------
    samples : int
        Number of SAMPLE records of the sensor.
    t_min_ns, t_max_ns : int or None
        Smallest and largest ``t_mono_ns``, ns (None without samples).
    seq_last : int or None
        Largest sequence number, unwrapped across the 2³² wrap (None without samples).
    flags : dict of str to int
        Number of samples with each named SAMPLE flag bit set.
    """

    samples: int
    t_min_ns: int | None
    t_max_ns: int | None
    seq_last: int | None
    flags: dict[str, int]


#: At most this many problems are kept in :attr:`Recording.problems` (then one ``truncated``).
MAX_PROBLEMS = 1000
#: Records gathered per step when building columns (bounds temporary memory; a step's arrays,
#: a few MB, stay in the CPU cache between the copy out of the file and the split by sensor:
#: 2-3x faster than steps of 2^20 records).
_CHUNK_RECORDS = 1 << 17
#: Blocks averaging at least this many records are copied as slices, not gathered.
_SLICE_MIN_RECORDS = 16
#: Offsets of prefix CRC registers closer than this on average use the vectorised path.
_DENSE_GAP = 128
#: Segment length of the vectorised prefix-register path, bytes, and segments per batch.
_SEGMENT = 1024
_DENSE_BATCH = 16384
#: Sync markers are counted per bucket of this many bytes.
_BUCKET = 64
#: Bytes per step of the sync-marker search.
_SCAN_CHUNK = 1 << 22
_SYNC_ARR = np.frombuffer(F.SYNC, dtype=np.uint8)
_SYNC_U64 = np.frombuffer(F.SYNC, dtype="<u8")[0]
_U32 = np.uint32(0xFFFFFFFF)

# Block header fields: (name, byte offset in the header, dtype).
_HEAD_FIELDS = (("block_seq", 8, "<u4"), ("record_type", 12, "<u2"), ("record_len", 14, "<u2"),
                ("n_records", 16, "<u4"), ("payload_len", 20, "<u4"), ("crc", 28, "<u4"))
# SAMPLE fields: name → (byte offset in the record, gathered dtype).
_SAMPLE_FIELDS = {"seq": (4, "<u4"), "t_ns": (8, "<i8"), "raw": (16, "(3,)<i2"),
                  "flags": (22, "<u2")}
# What :meth:`Recording.sensor_columns` reads of a SAMPLE record: (byte offset, dtype, the
# fields it holds); raw and flags are one little-endian 8-byte word (3 × i16, u16).
_SAMPLE_READS = ((4, "<u4", {"seq"}), (8, "<i8", {"t_ns"}), (16, "<u8", {"raw", "flags"}))
_READ_AT = {name: at for at, _, used in _SAMPLE_READS for name in used}


def _descriptor_v11_problem(i: int, d: np.void) -> str | None:
    """Why the 1.1 fields of descriptor ``i`` are impossible, or None (reader rule 8)."""
    if int(d["int_wired"]) not in (0, 1):
        return f"sensor {i}: int_wired = {int(d['int_wired'])} (must be 0 or 1)"
    for name in ("poll_period_ns", "ts_error_bound_ns"):
        if int(d[name]) < 0:
            return f"sensor {i}: {name} = {int(d[name])} (must be >= 0)"
    return None


def _descriptor_problem(i: int, d: np.void) -> str | None:
    """Why descriptor ``i`` cannot be used, or None (format.md §1.1; docs/format.md reader rules).
    """
    def num(name: str) -> float:
        return float(d[name])

    if int(d["sensor_id"]) != i:
        return f"descriptor {i} has sensor_id {int(d['sensor_id'])}"
    if int(d["n_axes"]) != 3:
        return f"sensor {i}: n_axes = {int(d['n_axes'])} (must be 3)"
    if not 1 <= int(d["raw_bits"]) <= 16:
        return f"sensor {i}: raw_bits = {int(d['raw_bits'])} (must be 1..16)"
    odr = num("odr_hz")
    if not (math.isfinite(odr) and 0.0 < odr <= F.MAX_ODR_HZ):
        return f"sensor {i}: odr_hz = {odr!r} (must be finite, > 0 and <= {F.MAX_ODR_HZ:g} Hz)"
    for name in ("scale", "full_scale"):
        v = num(name)
        if not (math.isfinite(v) and v > 0.0):
            return f"sensor {i}: {name} = {v!r} (must be finite and > 0)"
    ts = num("temp_scale")
    if not math.isfinite(ts):
        return f"sensor {i}: temp_scale = {ts!r} (must be finite)"
    if int(d["has_temp"]) not in (0, 1):
        return f"sensor {i}: has_temp = {int(d['has_temp'])} (must be 0 or 1)"
    signs = [int(v) for v in d["axis_sign"]]
    if any(v not in (-1, 1) for v in signs):
        return f"sensor {i}: axis_sign = {signs} (each must be +1 or -1)"
    order = F.decode_str(d["axis_order"])
    if len(order) != 3 or sorted(order) != ["X", "Y", "Z"]:
        return (f"sensor {i}: axis_order = '{escape(order)}' (must name the axes X, Y, Z once "
                "each)")
    return None


class Recording:
    """An imulog recording; the block structure is parsed in the constructor.

    Reading is bounded by the file, never by a value read from it: the time of the constructor
    and of every accessor is linear in the file size, the memory it allocates is at most a small
    multiple of the bytes it covers, and every header field is validated before use
    (``docs/format.md``, reader rules). Sample data stay in the file's memory map until a
    column is asked for (:meth:`columns`), which copies only the requested fields, once.

    Parameters
    ----------
    path_or_file : str, os.PathLike or binary file object
        A path (memory-mapped) or an open binary file (read into memory).
    header_only : bool, optional
        Parse the header only; no blocks are read.

    Attributes
    ----------
    crc_bytes : int
        Work counter: bytes fed to the CRC so far: at most ``header_len + 2·(size + 20·
        sync_markers)`` however the blocks overlap (the header, then one pass for the fast path
        and one more if it finds damage).
    sync_markers : int
        Block sync markers found where the reader looked for them.

    Raises
    ------
    RecordingError
        Not an imulog recording, unknown major version, unknown incompat flag, or a damaged or
        invalid header. The message is one line and names the file.
    OSError
        The file cannot be opened.
    """

    def __init__(self, path_or_file: str | os.PathLike | BinaryIO, header_only: bool = False):
        if hasattr(path_or_file, "read"):
            self.name = str(getattr(path_or_file, "name", "<file>"))
            self._raw: bytes | mmap.mmap = path_or_file.read()  # type: ignore[union-attr]
        else:
            self.name = os.fspath(path_or_file)
            with open(self.name, "rb") as f:
                size = os.fstat(f.fileno()).st_size
                if size == 0:
                    self._raw = b""
                else:
                    # MAP_POPULATE: the whole file is read anyway; faulting it in at once is
                    # cheaper than page by page.
                    if _POPULATE:
                        self._raw = mmap.mmap(f.fileno(), 0, flags=mmap.MAP_SHARED | _POPULATE,
                                              prot=mmap.PROT_READ)
                    else:  # not Linux
                        self._raw = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        self._buf = np.frombuffer(self._raw, dtype=np.uint8)
        self.size = len(self._buf)
        self._views: dict[str, np.ndarray] = {}
        self._sviews: dict[tuple, np.ndarray] = {}
        self.crc_bytes = 0
        self.sync_markers = 0
        self.header = self._parse_header()
        self.problems: list[Problem] = []
        self.problems_total = 0
        self.damaged_blocks = 0
        self.torn_tail_bytes = 0
        self.unknown_blocks = 0
        self.foreign_blocks = 0
        self.n_blocks = 0
        self.blocks_by_type: dict[int, int] = {}
        self._last_block_type: int | None = None
        # Good blocks of each known type: payload offset, n_records, record_len (int64 arrays).
        self._blocks: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {
            t: (np.empty(0, np.int64),) * 3 for t in F.RECORD_TYPES}  # type: ignore[misc]
        self._sid: dict[int, np.ndarray] = {}
        self._cache: dict[int, np.ndarray] = {}
        self._summaries: dict[int, SensorSummary] | None = None
        self._computed = (np.empty(0, np.int64), np.empty(0, np.uint32))
        self._sync_cum: np.ndarray | None = None
        self._last_sync = -1
        if not header_only:
            # The parse reads every page. They stay resident for the reads that follow: the
            # bulk of them (SAMPLE columns, summary) lets each chunk's pages go once copied, so
            # a page is not released here only to be faulted in again by the next read.
            self._parse_blocks()
            self._keep_sparse()

    # ------------------------------------------------------------------ header
    def _fail(self, what: str) -> RecordingError:
        return RecordingError(f"{self.name}: {what}")

    def _parse_header(self) -> Header:
        buf, size = self._buf, self.size
        if size < len(F.MAGIC) or bytes(buf[: len(F.MAGIC)]) != F.MAGIC:
            raise self._fail("not an imulog recording (bad magic)")
        if size < F.HEADER_FIXED_LEN:
            raise self._fail(
                f"damaged header: file is {size} bytes, shorter than the fixed header"
            )
        h = np.frombuffer(self._raw, dtype=F.HEADER_DTYPE, count=1)[0]
        major, minor = int(h["version_major"]), int(h["version_minor"])
        if major != F.VERSION_MAJOR:
            raise self._fail(
                f"unknown format version {major}.{minor} (this reader knows "
                f"{F.VERSION_MAJOR}.x, up to {F.VERSION_MAJOR}.{F.VERSION_MINOR})"
            )
        hlen, n_s, dlen = int(h["header_len"]), int(h["n_sensors"]), int(h["sensor_desc_len"])
        if not 1 <= n_s <= F.MAX_SENSORS:
            raise self._fail(f"damaged header: n_sensors = {n_s} (must be 1..{F.MAX_SENSORS})")
        if dlen < F.SENSOR_DESC_MIN_LEN:
            raise self._fail(f"damaged header: sensor_desc_len = {dlen} (< 128)")
        need = F.HEADER_FIXED_LEN + n_s * dlen + 4
        if hlen % 8 or hlen < need or hlen > F.HEADER_MAX_LEN:
            raise self._fail(
                f"damaged header: impossible header_len {hlen} (multiple of 8, {need}..65536)"
            )
        if hlen > size:
            raise self._fail(f"damaged header: header_len {hlen} but file is {size} bytes")
        (stored,) = struct.unpack_from("<I", self._raw, hlen - 4)
        crc = zlib.crc32(self._buf[: hlen - 4])
        self.crc_bytes += hlen - 4
        if crc != stored:
            raise self._fail(
                f"damaged header: header CRC mismatch (stored 0x{stored:08x}, "
                f"computed 0x{crc:08x})"
            )
        unknown = int(h["incompat_flags"]) & ~F.KNOWN_INCOMPAT_FLAGS
        if unknown:
            raise self._fail(f"unknown incompat flags 0x{unknown:08x}; this reader cannot read it")
        descs = np.frombuffer(
            self._raw,
            dtype=_prefix_dtype(F.SENSOR_DESC_DTYPE, dlen),
            count=n_s,
            offset=F.HEADER_FIXED_LEN,
        )
        v11 = (np.frombuffer(self._raw, dtype=_prefix_dtype(F.SENSOR_DESC_V11_DTYPE, dlen),
                             count=n_s, offset=F.HEADER_FIXED_LEN)
               if minor >= 1 and dlen >= F.SENSOR_DESC_V11_LEN else None)
        ext: dict[str, int | None] = {"file_id": None, "recording_id": None,
                                      "segment_index": None}
        if minor >= 1:
            at = F.HEADER_FIXED_LEN + n_s * dlen
            if at + F.HEADER_EXT_LEN > hlen - 4:
                raise self._fail(
                    f"invalid header: version {major}.{minor} but header_len {hlen} leaves no "
                    f"room for the 1.1 header extension at offset {at}")
            x = np.frombuffer(self._raw, dtype=F.HEADER_EXT_DTYPE, count=1, offset=at)[0]
            ext = {k: int(x[k]) for k in ext}
        sensors = []
        for i, d in enumerate(descs):
            why = _descriptor_problem(i, d)
            if why is None and v11 is not None:
                why = _descriptor_v11_problem(i, v11[i])
            if why is not None:
                raise self._fail(f"invalid header: {why}")
            more = ({} if v11 is None else
                    {"acq_mode": int(v11[i]["acq_mode"]),
                     "fifo_watermark": int(v11[i]["fifo_watermark"]),
                     "int_wired": bool(v11[i]["int_wired"]),
                     "poll_period_ns": int(v11[i]["poll_period_ns"]),
                     "ts_error_bound_ns": int(v11[i]["ts_error_bound_ns"])})
            regs = d["config_regs"].reshape(8, 2)
            kind = int(d["kind"])
            sensors.append(
                SensorInfo(
                    sensor_id=i,
                    kind=kind,
                    name=F.KIND_NAMES.get(kind, f"kind{kind}"),
                    n_axes=int(d["n_axes"]),
                    who_am_i=int(d["who_am_i"]),
                    chip=F.decode_str(d["chip"]),
                    i2c_bus=int(d["i2c_bus"]),
                    i2c_addr=int(d["i2c_addr"]),
                    raw_bits=int(d["raw_bits"]),
                    odr_hz=float(d["odr_hz"]),
                    full_scale=float(d["full_scale"]),
                    scale=float(d["scale"]),
                    unit=F.decode_str(d["unit"]),
                    range_label=F.decode_str(d["range_label"]),
                    oversampling=F.decode_str(d["oversampling"]),
                    axis_order=F.decode_str(d["axis_order"]),
                    axis_sign=tuple(int(v) for v in d["axis_sign"]),  # type: ignore[arg-type]
                    has_temp=bool(d["has_temp"]),
                    temp_scale=float(d["temp_scale"]),
                    config_regs=tuple(
                        (int(a), int(v)) for a, v in regs if not (a == 0 and v == 0)
                    ),
                    **more,
                )
            )
        return Header(
            version_major=major,
            version_minor=minor,
            header_len=hlen,
            compat_flags=int(h["compat_flags"]),
            incompat_flags=int(h["incompat_flags"]),
            t0_real_ns=int(h["t0_real_ns"]),
            t0_mono_ns=int(h["t0_mono_ns"]),
            hostname=F.decode_str(h["hostname"]),
            daemon_version=F.decode_str(h["daemon_version"]),
            sensors=tuple(sensors),
            **ext,
        )

    # ------------------------------------------------------------ byte access
    def _view(self, dtype: str) -> np.ndarray:
        """A zero-copy view of the file with one element of ``dtype`` starting at every byte."""
        v = self._views.get(dtype)
        if v is None:
            dt = np.dtype(dtype)
            n = max(self.size - dt.itemsize + 1, 0)
            v = np.ndarray(shape=(n,), dtype=dt, buffer=self._raw if n else None,
                           strides=(1,) if n else None)
            self._views[dtype] = v
        return v

    def _at(self, dtype: str, offsets: np.ndarray) -> np.ndarray:
        """Values of ``dtype`` at byte ``offsets`` (one gather, a new array)."""
        return self._view(dtype)[offsets]

    # ------------------------------------------------------------------ blocks
    def _find_syncs(self, start: int) -> np.ndarray:
        """The sync markers at or after ``start`` whose block header is consistent (format.md §2
        reader rule 1) and whose payload ends inside the file (int64 offsets).

        Vectorised in chunks: time linear in the bytes searched. All markers are only counted
        (per 64-byte bucket, for :meth:`_count_syncs`), so memory is 1/8 of the file size at
        most even for a file made of markers; ``sync_markers`` and ``_last_sync`` are set.
        """
        buf, size = self._buf, self.size
        last = size - len(F.SYNC)
        counts = np.zeros(size // _BUCKET + 2, dtype=np.int64)
        good = []
        total, last_sync = 0, -1
        a = start
        while a <= last:
            b = min(a + _SCAN_CHUNK, last + 1)
            seg = buf[a : b + len(F.SYNC) - 1]
            idx = np.flatnonzero(seg[: b - a] == _SYNC_ARR[0])
            for j in range(1, len(F.SYNC)):
                if idx.size == 0:
                    break
                idx = idx[seg[idx + j] == _SYNC_ARR[j]]
            if idx.size:
                pos = idx.astype(np.int64) + a
                base = a // _BUCKET
                c = np.bincount(pos // _BUCKET - base)
                counts[base : base + c.size] += c
                total += pos.size
                last_sync = int(pos[-1])
                # A marker 8 bytes after another makes that one's record_len odd (0x0D4B): cheap
                # to drop before reading headers (a file of markers has nothing else).
                keep = np.ones(pos.size, dtype=bool)
                keep[:-1] = np.diff(pos) != len(F.SYNC)
                full = pos[keep & (pos + F.BLOCK_HEADER_LEN <= size)]
                del pos, keep
                ok, end = self._consistent(full)
                good.append(full[ok & (end <= size)])
            a = b
        self.sync_markers = total
        self._last_sync = last_sync
        self._sync_cum = np.concatenate(([0], np.cumsum(counts)))
        return _cat(good)

    def _syncs_before(self, x: np.ndarray) -> np.ndarray:
        """Number of sync markers starting at offsets < x (after the header), for each x."""
        x = np.asarray(x, dtype=np.int64)
        k = x // _BUCKET
        out = self._sync_cum[k].copy()
        sync = np.frombuffer(F.SYNC, dtype="<u8")[0]
        for d in range(_BUCKET - 1):  # markers in the bucket of x, before x
            p = k * _BUCKET + d
            m = p < x
            if not m.any():
                break
            m &= (p + len(F.SYNC) <= self.size) & (p >= self.header.header_len)
            out[m] += self._at("<u8", p[m]) == sync
        return out

    def _count_syncs(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Sync markers strictly inside each region (lo, hi)."""
        if lo.size == 0:
            return np.zeros(0, np.int64)
        if self._sync_cum is None:
            self._find_syncs(self.header.header_len)
        return np.maximum(self._syncs_before(hi) - self._syncs_before(lo + 1), 0)

    def _consistent(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Header consistency of the blocks at ``starts`` (each with a full 32-byte header):
        (bool mask, int64 end offsets)."""
        rlen = self._at("<u2", starts + 14).astype(np.int64)
        nrec = self._at("<u4", starts + 16).astype(np.int64)
        plen = self._at("<u4", starts + 20).astype(np.int64)
        ok = ((rlen >= 4) & (rlen % 4 == 0) & (nrec >= 1) & (plen == nrec * rlen)
              & (plen <= F.MAX_PAYLOAD))
        return ok, starts + F.BLOCK_HEADER_LEN + plen

    def _why_bad(self, pos: int) -> str:
        """The reason the block expected at ``pos`` is damaged (one line; the checks of reader
        rule 1 in order)."""
        raw, size = self._raw, self.size
        if raw[pos : pos + 8] != F.SYNC:
            return "no block sync marker"
        if size - pos < F.BLOCK_HEADER_LEN:
            return "block header runs past end of file"
        _, _, _, rlen, nrec, plen, _, crc = _BLOCK_HEAD.unpack_from(raw, pos)
        if rlen < 4 or rlen % 4:
            return f"bad record_len {rlen}"
        if nrec < 1:
            return "n_records is 0"
        if plen != nrec * rlen:
            return f"payload_len {plen} != n_records {nrec} x record_len {rlen}"
        if plen > F.MAX_PAYLOAD:
            return f"payload_len {plen} > 1 MiB"
        if pos + F.BLOCK_HEADER_LEN + plen > size:
            return "block payload runs past end of file"
        cand, calc = self._computed
        k = int(np.searchsorted(cand, pos))
        got = f"0x{int(calc[k]):08x}" if k < cand.size and cand[k] == pos else "?"
        return f"CRC mismatch (stored 0x{crc:08x}, computed {got})"

    def _prefix_registers(self, pos: np.ndarray) -> np.ndarray:
        """CRC-32 registers r(p) after bytes [0, p) for sorted unique offsets ``pos`` (uint32).

        One pass of zlib over the file up to the last offset, whatever the number of offsets.
        """
        if pos.size > self.size // _DENSE_GAP + 1024:
            return self._prefix_registers_dense(pos)
        mv = memoryview(self._raw)
        out = []
        z, prev = 0, 0
        crc32 = zlib.crc32
        for p in pos.tolist():
            z = crc32(mv[prev:p], z)
            out.append(z)
            prev = p
        mv.release()
        self.crc_bytes += prev
        return np.array(out, dtype=np.uint32) ^ _U32

    def _prefix_registers_dense(self, pos: np.ndarray) -> np.ndarray:
        """:meth:`_prefix_registers` for offsets closer than ``_DENSE_GAP`` bytes on average
        (crafted files of tiny blocks): zlib gives the register at every ``_SEGMENT`` bytes,
        then a batch of segments advances together byte by byte (vectorised across segments),
        and each offset's register is picked up when its segment reaches it. Work: one pass
        over the file; memory: one batch (``_DENSE_BATCH`` segments) beyond the output.
        """
        seg = _SEGMENT
        last = int(pos[-1])
        n_seg = last // seg + 1
        mv = memoryview(self._raw)
        starts = np.empty(n_seg, dtype=np.uint32)
        z = 0
        for k in range(n_seg):  # registers at the segment starts
            starts[k] = z
            z = zlib.crc32(mv[k * seg : min((k + 1) * seg, last)], z)
        mv.release()
        self.crc_bytes += last
        out = np.empty(pos.size, dtype=np.uint32)
        seg_of, off = np.divmod(pos, seg)
        eight, m = np.uint32(8), np.uint32(0xFF)
        for r0 in range(0, n_seg, _DENSE_BATCH):
            r1 = min(r0 + _DENSE_BATCH, n_seg)
            p0, p1 = np.searchsorted(seg_of, [r0, r1])
            if p0 == p1:
                continue
            rows = np.zeros((r1 - r0) * seg, dtype=np.uint8)
            chunk = self._buf[r0 * seg : min(r1 * seg, last)]
            rows[: chunk.size] = chunk
            cols = np.ascontiguousarray(rows.reshape(r1 - r0, seg).T)  # byte j of each segment
            del rows, chunk
            state = starts[r0:r1] ^ _U32
            so, of = seg_of[p0:p1] - r0, off[p0:p1]
            order = np.argsort(of, kind="stable")
            bounds = np.searchsorted(of[order], np.arange(seg + 1))
            for j in range(seg):
                a, b = bounds[j], bounds[j + 1]
                if a < b:
                    pick = order[a:b]
                    out[p0 + pick] = state[so[pick]]
                if b == p1 - p0:
                    break
                state = F.CRC_TABLE[(state ^ cols[j]) & m] ^ (state >> eight)
        return out

    def _crc_check(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Block CRCs of consistent, in-file blocks at ``starts``, all at once.

        The CRC of bytes [8, 28) of each header followed by its payload is combined from prefix
        registers (see the CRC-32 arithmetic in :mod:`imulog.format`), so overlapping payloads
        are never read twice: total CRC work is the file size plus 20 bytes per block.

        Returns
        -------
        ok : ndarray of bool
            CRC matches the stored one.
        computed : ndarray of uint32
            The computed CRCs.
        """
        n = starts.size
        if n == 0:
            return np.zeros(0, bool), np.zeros(0, np.uint32)
        c = self._header_registers(starts)
        plen = self._at("<u4", starts + 20).astype(np.int64)
        s = starts + F.BLOCK_HEADER_LEN
        e = s + plen
        pos = np.sort(np.concatenate((s, e)))
        pos = pos[np.concatenate(([True], pos[1:] != pos[:-1]))]
        r = self._prefix_registers(pos)
        v = c ^ r[np.searchsorted(pos, s)]
        for part in (plen % 4096, plen - plen % 4096):
            v = F.mul_by_table(*F.shift_tables(part), v)
        crc = v ^ r[np.searchsorted(pos, e)] ^ _U32
        return crc == self._at("<u4", starts + 28), crc

    def _header_registers(self, starts: np.ndarray) -> np.ndarray:
        """CRC-32 registers (before the final XOR) after bytes [8, 28) of the block headers at
        ``starts`` (uint32)."""
        n = starts.size
        self.crc_bytes += 20 * n
        if n <= 64:  # few blocks: zlib per header is cheaper than 20 vectorised steps
            raw = self._raw
            return np.array([zlib.crc32(raw[p + 8 : p + 28]) for p in starts.tolist()],
                            dtype=np.uint32) ^ _U32
        c = np.full(n, _U32, dtype=np.uint32)
        for j in range(8, 28):
            c = F.CRC_TABLE[(c ^ self._buf[starts + j]) & np.uint32(0xFF)] ^ (c >> np.uint32(8))
        return c

    def _crc_tiled(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_crc_check` of blocks that tile the file (the fast path's chain: no byte in
        two blocks), one zlib call per payload continuing from its header's CRC."""
        if starts.size == 0:
            return np.zeros(0, bool), np.zeros(0, np.uint32)
        head = (self._header_registers(starts) ^ _U32).tolist()
        s = starts + F.BLOCK_HEADER_LEN
        e = s + self._at("<u4", starts + 20).astype(np.int64)
        mv = memoryview(self._raw)
        crc32 = zlib.crc32
        crc = np.array([crc32(mv[a:b], h) for a, b, h in zip(s.tolist(), e.tolist(), head,
                                                              strict=True)], dtype=np.uint32)
        mv.release()
        self.crc_bytes += int((e - s).sum())
        return crc == self._at("<u4", starts + 28), crc

    def _chain(self, start: int) -> tuple[np.ndarray, int] | None:
        """Fast path for an undamaged file: follow block lengths from ``start``.

        Returns the block starts and the torn-tail start (-1 if none) if every block header is
        consistent, the blocks tile the file up to EOF or a torn tail, and no sync marker follows
        the tail; otherwise None. At most ``size/4096 + 1024`` steps.
        """
        raw, size = self._raw, self.size
        pos, starts = start, []
        budget = size // 4096 + 1024
        unpack = _PAYLOAD_LEN.unpack_from
        # Follow payload_len alone; every header passed (and the one that runs past the end)
        # is checked afterwards, all at once: the same headers a step-by-step check would see.
        while size - pos >= F.BLOCK_HEADER_LEN:
            end = pos + F.BLOCK_HEADER_LEN + unpack(raw, pos + 20)[0]
            if end > size:
                break
            starts.append(pos)
            pos = end
            if len(starts) > budget:
                return None
        heads = np.array(starts + ([pos] if size - pos >= F.BLOCK_HEADER_LEN else []),
                         dtype=np.int64)
        if heads.size and not (self._consistent(heads)[0].all()
                               and (self._at("<u8", heads) == _SYNC_U64).all()):
            return None
        tail = -1
        if pos < size:
            if not F.SYNC.startswith(raw[pos : min(pos + 8, size)]):
                return None
            if raw.find(F.SYNC, pos + 1) >= 0:
                return None
            tail = pos
        return heads[: len(starts)], tail

    def _parse_blocks(self) -> None:
        size, hl = self.size, self.header.header_len
        chain = self._chain(hl)
        valid = None
        if chain is not None:
            cand, tail = chain
            ok, calc = self._crc_tiled(cand)
            if ok.all():
                valid = cand
                self._computed = (cand, calc)
                self.sync_markers = cand.size + int(tail >= 0 and size - tail >= 8)
        if valid is None:
            cand = self._find_syncs(hl)
            ok, calc = self._crc_check(cand)
            self._computed = (cand, calc)
            valid = cand[ok]
            tail = -1
            t = self._last_sync
            if t >= 0:
                if t + F.BLOCK_HEADER_LEN > size:
                    tail = t
                else:
                    cons, end = self._consistent(np.array([t], np.int64))
                    if cons[0] and end[0] > size:
                        tail = t
        self._walk(valid, tail)

    def _walk(self, vstart: np.ndarray, tail: int) -> None:
        """Reader rule 1 over the CRC-valid blocks: from the header, take the block at the
        current offset, else record damage up to the next valid block; vectorised except at
        blocks that overlap a later valid block."""
        size, hl = self.size, self.header.header_len
        n = vstart.size
        plen = self._at("<u4", vstart + 20).astype(np.int64)
        vend = vstart + F.BLOCK_HEADER_LEN + plen
        succ = np.searchsorted(vstart, vend)
        irregular = np.flatnonzero(succ != np.arange(1, n + 1))
        take = np.zeros(n, dtype=bool)
        i = int(np.searchsorted(vstart, hl))
        while i < n:
            k = int(np.searchsorted(irregular, i))
            j = int(irregular[k]) if k < irregular.size else n - 1
            take[i : j + 1] = True
            i = int(succ[j])
        acc = np.flatnonzero(take)
        a_start, a_end = vstart[acc], vend[acc]
        del plen, vend, succ, irregular, take, acc
        # Damaged regions: before the first taken block, between taken blocks, at the end.
        reg_lo = np.concatenate(([hl], a_end))
        reg_hi = np.concatenate((a_start, [size]))
        last_lo = int(reg_lo[-1])
        if last_lo < size:
            if size - last_lo < 8 and F.SYNC.startswith(self._raw[last_lo:size]):
                tail = last_lo
            if tail >= last_lo:
                self.torn_tail_bytes = size - tail
                reg_hi[-1] = tail
        gap = reg_hi > reg_lo
        reg_lo, reg_hi = reg_lo[gap], reg_hi[gap]
        inner = self._count_syncs(reg_lo, reg_hi)
        self.damaged_blocks = int(reg_lo.size + inner.sum())
        # Block header fields of the taken blocks.
        f = {name: self._at(dt, a_start + off).astype(np.int64) for name, off, dt in _HEAD_FIELDS
             if name not in ("crc", "payload_len")}
        rtype, rlen, nrec = f["record_type"], f["record_len"], f["n_records"]
        bseq = f["block_seq"]
        del f
        # 1.1: good blocks of another file (file_tag not this file's) are skipped (format.md §2
        # rule 10); 1.0 files carry 0 there and are not checked.
        foreign = np.zeros(a_start.size, dtype=bool)
        if self.header.version_minor >= 1:
            foreign = self._at("<u4", a_start + 24) != np.uint32(self.header.file_tag)
        runs = self._foreign_runs(foreign)
        self.foreign_blocks = int(np.count_nonzero(foreign))
        own = ~foreign
        f_start = a_start
        a_start, a_end, bseq = a_start[own], a_end[own], bseq[own]
        rtype, rlen, nrec = rtype[own], rlen[own], nrec[own]
        self.n_blocks = int(a_start.size)
        types, counts = np.unique(rtype, return_counts=True)
        self.blocks_by_type = {int(t): int(c) for t, c in zip(types, counts, strict=True)}
        known = np.isin(rtype, list(F.RECORD_TYPES))
        self.unknown_blocks = int(np.count_nonzero(~known))
        # Content checks of known types (rules 4, 5): short records, record headers.
        itemsize = np.zeros_like(rlen)
        for t, (_, dt) in F.RECORD_TYPES.items():
            itemsize[rtype == t] = dt.itemsize
        short = known & (rlen < itemsize)
        mismatch = np.zeros(a_start.size, dtype=bool)
        for t in F.RECORD_TYPES:
            idx = np.flatnonzero(known & ~short & (rtype == t))
            bad, sid = self._check_records(
                (a_start[idx] + F.BLOCK_HEADER_LEN, nrec[idx], rlen[idx]), t)
            mismatch[idx] = bad
            self._sid[t] = sid[np.repeat(~bad, nrec[idx])] if bad.any() else sid
        content_bad = short | mismatch
        self.damaged_blocks += int(np.count_nonzero(content_bad))
        good = ~content_bad
        if good.any():
            self._last_block_type = int(rtype[np.flatnonzero(good)[-1]])
        for t in F.RECORD_TYPES:
            sel = good & (rtype == t)
            self._blocks[t] = (a_start[sel] + F.BLOCK_HEADER_LEN, nrec[sel], rlen[sel])
        jumps = np.flatnonzero(bseq[1:] != (bseq[:-1] + 1) & 0xFFFFFFFF) + 1
        # 1.1: the first block of a file has block_seq 0 (rule 11): a jump from "before 0".
        first_missing = (self.header.version_minor >= 1 and bseq.size > 0 and int(bseq[0]) != 0)
        if first_missing:
            jumps = np.concatenate(([0], jumps))
        self._collect_problems(reg_lo, reg_hi, inner, a_start, a_end, bseq, rtype, rlen, jumps,
                               np.flatnonzero(short), np.flatnonzero(mismatch),
                               (f_start, runs))
        self._check_sensor_ids()

    @staticmethod
    def _foreign_runs(foreign: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Runs of consecutive foreign blocks: (index of the first, number of blocks)."""
        if not foreign.any():
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        d = np.diff(np.concatenate(([0], foreign.astype(np.int8), [0])))
        first, stop = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        return first, stop - first

    def _check_records(self, blocks: tuple[np.ndarray, np.ndarray, np.ndarray],
                       rtype: int) -> tuple[np.ndarray, np.ndarray]:
        """Rule 5 for blocks of one type: (per block, does any record header differ from
        (record_type, record_len)?; every record's sensor_id, uint8)."""
        payload, nrec, rlen = blocks
        out = np.zeros(payload.size, dtype=bool)
        sids = np.empty(int(nrec.sum()), np.uint8)
        mask = np.uint32(0xFFFF00FF)
        a = 0
        for b0, b1, word in self._field_chunks(blocks, 0, "<u4", release=False):
            n, rl = nrec[b0:b1], rlen[b0:b1]
            if np.all(rl == rl[0]):
                bad = (word & mask) != np.uint32(rtype | (int(rl[0]) << 16))
            else:
                bad = (word & mask) != np.repeat(rtype | (rl << 16), n).astype(np.uint32)
            if bad.any():  # (a good file has none: no per-block reduction)
                first = np.concatenate(([0], np.cumsum(n)[:-1]))
                out[b0:b1] = np.add.reduceat(bad, first) > 0
            sids[a : a + word.size] = word.view(np.uint8)[1::4]  # byte 1: sensor_id
            a += word.size
        return out, sids

    def _field_chunks(self, blocks: tuple[np.ndarray, np.ndarray, np.ndarray], at: int,
                      dtype: str, release: bool = True
                      ) -> Iterator[tuple[int, int, np.ndarray]]:
        """One field of :meth:`_fields_chunks`: yield (b0, b1, values)."""
        for b0, b1, (v,) in self._fields_chunks(blocks, ((at, dtype),), release):
            yield b0, b1, v

    def _fields_chunks(self, blocks: tuple[np.ndarray, np.ndarray, np.ndarray],
                       fields: Sequence[tuple[int, str]], release: bool = True
                       ) -> Iterator[tuple[int, int, list[np.ndarray]]]:
        """Yield (b0, b1, values): for each (byte offset, dtype) of ``fields``, that field of
        every record of blocks b0..b1-1, in file order, about ``_CHUNK_RECORDS`` records at a
        time (:meth:`_chunk_fields`); with ``release``, each chunk's pages leave the resident
        set once it is read (also when the caller stops early)."""
        for b0, b1, cum in self._block_chunks(blocks[1]):
            try:
                yield b0, b1, self._chunk_fields(blocks, b0, b1, cum, fields)
            finally:
                if release:
                    self._release_blocks(blocks, b0, b1)

    def _chunk_fields(self, blocks: tuple[np.ndarray, np.ndarray, np.ndarray], b0: int,
                      b1: int, cum: np.ndarray, fields: Sequence[tuple[int, str]]
                      ) -> list[np.ndarray]:
        """For each (byte offset, dtype) of ``fields``, that field of every record of blocks
        b0..b1-1 (``cum``: their cumulative record counts from 0), in file order.

        Blocks of many records of one length are copied as slices of a zero-copy strided view
        of the file (a memcpy per block); blocks of few records (crafted files) are gathered by
        offset (no per-block Python work). Either way the work is linear in the records.
        """
        payload, nrec, rlen = blocks
        n = nrec[b0:b1]
        rl = rlen[b0:b1]
        r = int(rl[0])
        if n.sum() >= _SLICE_MIN_RECORDS * (b1 - b0) and np.all(rl == r):
            start = payload[b0:b1]
            base = start % r
            first = ((start - base) // r).tolist()
            bases, counts = base.tolist(), n.tolist()
            out = []
            for at, dt in fields:
                view = {bs: self._strided(dt, bs + at, r) for bs in set(bases)}
                out.append(np.concatenate([view[bs][i : i + k] for i, bs, k in
                                           zip(first, bases, counts, strict=True)]))
            return out
        off = self._offsets(payload[b0:b1], n, rl, cum)
        return [self._at(dt, off + at) for at, dt in fields]

    def _release_blocks(self, blocks: tuple[np.ndarray, np.ndarray, np.ndarray], b0: int,
                        b1: int) -> None:
        """:meth:`_release` the bytes from block b0's payload to the end of block b1-1's (the
        blocks' records are copied: peak memory is then the arrays being built, not the
        file)."""
        payload, nrec, rlen = blocks
        self._release(int(payload[b0]), int(payload[b1 - 1]) + int(nrec[b1 - 1]) *
                      int(rlen[b1 - 1]))

    def _release(self, start: int, stop: int) -> None:
        """Let the pages of bytes [start, stop) leave the resident set (memory-mapped files on
        platforms with MADV_DONTNEED; otherwise nothing). Reading them again stays correct: a
        read-only file mapping refaults them from the page cache."""
        if _DONTNEED is None or not isinstance(self._raw, mmap.mmap) or stop <= start:
            return
        a = start - start % mmap.PAGESIZE
        try:
            self._raw.madvise(_DONTNEED, a, min(stop, self.size) - a)
        except (OSError, ValueError):
            pass  # advice only

    def _strided(self, dtype: str, base: int, stride: int) -> np.ndarray:
        """Zero-copy view: element i is the ``dtype`` value at byte ``base + i*stride``."""
        key = (dtype, base, stride)
        v = self._sviews.get(key)
        if v is None:
            dt = np.dtype(dtype)
            n = max((self.size - base - dt.itemsize) // stride + 1, 0)
            v = np.ndarray(shape=(n,), dtype=dt, buffer=self._raw, offset=base,
                           strides=(stride,))
            self._sviews[key] = v
        return v

    @staticmethod
    def _block_chunks(nrec: np.ndarray) -> Iterator[tuple[int, int, np.ndarray]]:
        """Yield (b0, b1, cum): runs of blocks holding about ``_CHUNK_RECORDS`` records."""
        if nrec.size == 0:
            return
        cum = np.concatenate(([0], np.cumsum(nrec)))
        b0 = 0
        while b0 < nrec.size:
            b1 = int(np.searchsorted(cum, cum[b0] + _CHUNK_RECORDS, side="right")) - 1
            b1 = min(max(b1, b0 + 1), nrec.size)
            yield b0, b1, cum[b0 : b1 + 1] - cum[b0]
            b0 = b1

    def _offsets(self, payload: np.ndarray, n: np.ndarray, rl: np.ndarray,
                 cum: np.ndarray) -> np.ndarray:
        """Byte offsets of every record of some blocks (int32 when the file allows)."""
        it = np.int32 if self.size < (1 << 31) - (1 << 21) else np.int64
        idx = np.arange(int(cum[-1]), dtype=it)
        first = cum[:-1]
        if np.all(rl == rl[0]):
            return np.repeat((payload - first * rl[0]).astype(it), n) + idx * it(rl[0])
        return np.repeat((payload - first * rl).astype(it), n) + idx * np.repeat(rl.astype(it), n)

    def _collect_problems(self, reg_lo, reg_hi, inner, a_start, a_end, bseq, rtype, rlen,
                          jumps, short, mismatch, foreign) -> None:
        """Problems in file order, at most :data:`MAX_PROBLEMS` of them built (the rest counted).
        """
        f_start, (f_first, f_count) = foreign
        # (offset, order at equal offsets, kind code, index)
        parts = [
            (reg_lo, 1, 0, np.arange(reg_lo.size)),
            (a_start[jumps], 0, 1, jumps),
            (a_start[short], 1, 2, short),
            (a_start[mismatch], 1, 3, mismatch),
            (f_start[f_first], 1, 4, np.arange(f_first.size)),
        ]
        off = np.concatenate([p[0] for p in parts]).astype(np.int64)
        order = np.concatenate([np.full(p[0].size, p[1]) for p in parts])
        kind = np.concatenate([np.full(p[0].size, p[2]) for p in parts])
        index = np.concatenate([p[3] for p in parts]).astype(np.int64)
        self.problems_total = int(off.size)
        keep = np.lexsort((order, off))[:MAX_PROBLEMS]
        for k in keep.tolist():
            o, c, i = int(off[k]), int(kind[k]), int(index[k])
            if c == 0:
                why = self._why_bad(o)
                if inner[i]:
                    why += (f"; {int(inner[i])} more damaged block header(s) before the next "
                            "good block")
                self.problems.append(Problem(o, "damaged_block", why, int(reg_hi[i] - o)))
            elif c == 1 and i == 0:
                self.problems.append(Problem(
                    o, "first_blocks_missing",
                    f"first block(s) missing: the first good block has block_seq {int(bseq[0])}, "
                    "expected 0"))
            elif c == 1:
                self.problems.append(Problem(
                    o, "block_seq_jump",
                    f"block_seq {int(bseq[i])}, expected {int(bseq[i - 1] + 1) & 0xFFFFFFFF}"))
            elif c == 4:
                j, k = int(f_first[i]), int(f_count[i])
                last = int(f_start[j + k - 1])
                end = last + F.BLOCK_HEADER_LEN + int(self._at("<u4", np.array([last + 20]))[0])
                tag = int(self._at("<u4", np.array([o + 24]))[0])
                self.problems.append(Problem(
                    o, "foreign_block",
                    f"{k} block(s) with file_tag 0x{tag:08x}, not this file's "
                    f"0x{self.header.file_tag:08x} (another recording's blocks), skipped",
                    end - o))
            else:
                tname, known = F.RECORD_TYPES[int(rtype[i])]
                why = (f"{tname} record_len {int(rlen[i])} < {known.itemsize}" if c == 2
                       else "record header does not match block header")
                self.problems.append(Problem(o, "damaged_block", why, int(a_end[i] - o)))
        self._note_truncation()

    def _note_truncation(self) -> None:
        if self.problems_total > MAX_PROBLEMS and (
                not self.problems or self.problems[-1].kind != "truncated"):
            self.problems.append(Problem(
                self.problems[-1].offset, "truncated",
                f"{self.problems_total - MAX_PROBLEMS} more problem(s) not listed"))

    def _check_sensor_ids(self) -> None:
        """Records for sensor ids without a descriptor are ignored (one problem per type)."""
        for rtype, sid in self._sid.items():
            outside = sid[sid >= len(self.sensors)]  # usually empty: no counting of all ids
            present = np.flatnonzero(np.bincount(outside, minlength=256))
            bad = [int(i) for i in present if i != F.SENSOR_NONE]
            if bad:
                self.problems_total += 1
                if len(self.problems) < MAX_PROBLEMS:
                    self.problems.append(Problem(
                        0, "unknown_sensor",
                        f"{F.RECORD_TYPES[rtype][0]} records for sensor id(s) {bad} ignored"))
                else:
                    self._note_truncation()

    def _keep_sparse(self) -> None:
        """Copy out, while the parse has the file's pages resident, the records of the types
        that are few and spread over the whole file (TEMP, GAP, EVENT, END: all but SAMPLE
        and DRAIN, when they total at most 1/64 of the file). Read later from released pages
        they would fault in the file around every record (the kernel maps 64 KiB around a
        fault), as much memory as the file for an instant."""
        for t in F.RECORD_TYPES:
            if t in (F.REC_SAMPLE, F.REC_DRAIN):
                continue
            n = int(self._sid.get(t, np.empty(0)).size)
            if n and n * F.RECORD_TYPES[t][1].itemsize <= self.size // 64:
                self._all(t, release=False)

    # ------------------------------------------------------------------ access
    def _all(self, rtype: int, release: bool = True) -> np.ndarray:
        """All records of a type, packed to the known dtype, in file order (one copy)."""
        if rtype not in self._cache:
            self._cache[rtype] = self._gather_records(rtype, None, release=release)
        return self._cache[rtype]

    def _gather_records(self, rtype: int, sid: int | None, limit: int | None = None,
                        release: bool = True) -> np.ndarray:
        """Records of one type (one sensor's, or all), in file order; the first ``limit`` (the
        blocks after the one that holds the last of them are not read). ``release``: let the
        pages read leave the resident set."""
        known = F.RECORD_TYPES[rtype][1]
        ids = self._sid.get(rtype, np.empty(0, np.uint8))
        where = None if sid is None else np.flatnonzero(ids == sid)
        n = ids.size if where is None else where.size
        if limit is not None:
            n = min(n, max(0, int(limit)))
        out = np.empty(n, dtype=known)
        if n == 0:
            return out
        blocks = self._blocks[rtype]
        last = n - 1 if where is None else int(where[n - 1])  # the last record to read
        nb = int(np.searchsorted(np.cumsum(blocks[1]), last, side="right")) + 1
        blocks = (blocks[0][:nb], blocks[1][:nb], blocks[2][:nb])
        flat = out.view(f"V{known.itemsize}")
        k, a = 0, 0
        for _, _, v in self._field_chunks(blocks, 0, f"V{known.itemsize}", release):
            m = v.size
            if sid is not None:
                v = v[ids[a : a + m] == sid]
            a += m
            v = v[: n - k]
            flat[k : k + v.size] = v
            k += v.size
        return out

    @property
    def sensors(self) -> tuple[SensorInfo, ...]:
        """Sensor descriptors, indexed by sensor id."""
        return self.header.sensors

    def sensor(self, key: int | str | SensorInfo) -> SensorInfo:
        """Look a sensor up by id, name (``gyro``/``accel``) or chip name (case-insensitive).

        Raises
        ------
        KeyError
            No such sensor (message lists the sensors present).
        """
        if isinstance(key, SensorInfo):
            return key
        for s in self.sensors:
            if key == s.sensor_id or (
                isinstance(key, str) and key.lower() in (s.name, s.chip.lower(), str(s.sensor_id))
            ):
                return s
        have = ", ".join(f"{s.sensor_id} {s.name} {escape(s.chip)}" for s in self.sensors)
        raise KeyError(f"no sensor {escape(str(key))!r} in {self.name} (have: {have})")

    def _sample_fields(self, sid: int | None, fields: Sequence[str]
                       ) -> Iterator[list[np.ndarray]]:
        """Yield, chunk by chunk, the given SAMPLE fields of one sensor's records (all sensors'
        if ``sid`` is None), in file order."""
        ids = self._sid.get(F.REC_SAMPLE, np.empty(0, np.uint8))
        a = 0
        for _, _, vals in self._fields_chunks(self._blocks[F.REC_SAMPLE],
                                              [_SAMPLE_FIELDS[f] for f in fields]):
            k = vals[0].shape[0]
            if sid is not None:
                sel = _select(ids[a : a + k], sid)
                vals = [v[sel] for v in vals]
            a += k
            yield vals

    def columns(self, sensor: int | str | SensorInfo,
                fields: Sequence[str] | Mapping[str, int | None] = ("seq", "raw"),
                limit: int | None = None) -> dict[str, np.ndarray]:
        """Only the requested fields of one sensor's samples, in file order, each copied once.

        Parameters
        ----------
        sensor : int, str or SensorInfo
            Which sensor (see :meth:`sensor`).
        fields : sequence of str
            Any of ``seq`` (int64 (N,), unwrapped across the 2³² wrap), ``raw`` (int16 (N, 3),
            counts in ``axis_order``), ``t_ns`` (alias ``t_mono_ns``; int64 (N,), ns) and
            ``flags`` (uint16 (N,)); or a mapping of these names to the number of samples
            wanted of each from the start (None: all).
        limit : int, optional
            Only the sensor's first ``limit`` samples (the file is read no further than they
            reach).

        Returns
        -------
        dict of str to ndarray
            One array per requested field, keyed as requested.
        """
        sid = self.sensor(sensor).sensor_id
        return self.sensor_columns((sid,), fields, limit)[sid]

    def sensor_columns(self, sensors: Sequence[int | str | SensorInfo],
                       fields: Sequence[str] | Mapping[str, int | None] = ("seq", "raw"),
                       limit: int | None = None) -> dict[int, dict[str, np.ndarray]]:
        """:meth:`columns` of several sensors from one pass over the SAMPLE records.

        Each chunk of blocks is copied out of the file once per field read (``seq``, ``t_ns``,
        and ``raw`` and ``flags`` together as the record's last 8 bytes), then split by sensor:
        a second sensor costs its selection only, not another pass over the file. A field
        wanted for the first samples only is no longer read once every sensor has them.

        Parameters
        ----------
        sensors : sequence of int, str or SensorInfo
            Which sensors (see :meth:`sensor`).
        fields : sequence of str, or mapping of str to int or None
            Field names as for :meth:`columns`; or each name mapped to the number of samples
            wanted of it from the start (None: all).
        limit : int, optional
            At most this many samples of every field.

        Returns
        -------
        dict of int to dict of str to ndarray
            By sensor id, the arrays of :meth:`columns`, keyed as requested.
        """
        sids = list(dict.fromkeys(self.sensor(s).sensor_id for s in sensors))
        caps = field_caps(fields, limit)
        names = {f: ("t_ns" if f == "t_mono_ns" else f) for f in caps}
        want: dict[str, int | None] = {}  # internal name → samples wanted (None: all)
        for f, name in names.items():
            c, w = caps[f], want.get(name, 0)
            want[name] = None if c is None or w is None else max(c, w)
        ids = self._sid.get(F.REC_SAMPLE, np.empty(0, np.uint8))
        out: dict[int, dict[str, np.ndarray]] = {}
        for sid in sids:
            have = int(np.count_nonzero(ids == sid))
            out[sid] = {name: np.empty((m, 3), np.int16) if name == "raw" else
                        np.empty(m, np.uint16 if name == "flags" else np.int64)
                        for name, c in want.items()
                        for m in (have if c is None else min(have, c),)}
        done = {sid: dict.fromkeys(want, 0) for sid in sids}
        blocks = self._blocks[F.REC_SAMPLE]
        a = 0
        for b0, b1, cum in self._block_chunks(blocks[1]):
            # the record words still needed by some sensor, named by their offset
            left = {name for sid in sids for name, k in done[sid].items()
                    if k < out[sid][name].shape[0]}
            reads = [(at, dt) for at, dt, used in _SAMPLE_READS if used & left]
            if not reads:
                break
            vals = dict(zip((at for at, _ in reads),
                            self._chunk_fields(blocks, b0, b1, cum, reads), strict=True))
            m = int(cum[-1])
            chunk_ids = ids[a : a + m]
            a += m
            for sid in sids:
                self._split_chunk(vals, _select(chunk_ids, sid), out[sid], done[sid])
            self._release_blocks(blocks, b0, b1)
        res = {}
        for sid in sids:
            if "seq" in out[sid]:
                _unwrap_inplace(out[sid]["seq"])
            res[sid] = {f: out[sid][name][: caps[f]] for f, name in names.items()}
        return res

    @staticmethod
    def _split_chunk(vals: dict[int, np.ndarray], sel: slice | np.ndarray,
                     out: dict[str, np.ndarray], done: dict[str, int]) -> None:
        """Copy one sensor's records (``sel``) of a chunk's record words (``vals``, by byte
        offset) into its columns ``out``, each up to its length; ``done`` counts what each
        holds."""
        picked: dict[int, np.ndarray] = {}
        for name, arr in out.items():
            k = done[name]
            if k >= arr.shape[0]:
                continue
            at = _READ_AT[name]
            if at not in picked:
                picked[at] = vals[at][sel]
            v = picked[at][: arr.shape[0] - k]
            j = k + v.shape[0]
            if at == 16:  # raw[3] and flags share the record's last 8 bytes
                tail = np.ascontiguousarray(v).view("<i2").reshape(-1, 4)
                if name == "flags":
                    arr[k:j] = tail[:, 3]
                else:
                    for c in range(3):  # (column by column: 4x faster than one 2-D copy)
                        arr[k:j, c] = tail[:, c]
            else:
                arr[k:j] = v
            done[name] = j

    def summary(self, sensor: int | str | SensorInfo) -> SensorSummary:
        """Counts, time span, last seq and flag counts of one sensor's samples.

        All sensors are summarised in one streamed pass over the SAMPLE records (the first call
        does it; memory beyond one chunk is independent of the number of samples).
        """
        sid = self.sensor(sensor).sensor_id
        if self._summaries is None:
            self._summaries = self._summarise()
        return self._summaries[sid]

    def _summarise(self) -> dict[int, SensorSummary]:
        ids_all = self._sid.get(F.REC_SAMPLE, np.empty(0, np.uint8))
        nsens = len(self.sensors)
        count = np.zeros(nsens, np.int64)
        tmin = np.full(nsens, np.iinfo(np.int64).max, np.int64)
        tmax = np.full(nsens, np.iinfo(np.int64).min, np.int64)
        smin = np.full(nsens, 1 << 32, np.int64)
        smax = np.full(nsens, -1, np.int64)
        combos = np.zeros((256, 8), np.int64)
        a = 0
        for t, fl, sq in self._sample_fields(None, ("t_ns", "flags", "seq")):
            ids = ids_all[a : a + t.size]
            a += t.size
            if (fl & np.uint16(7)).any():
                key = ids.astype(np.int32) * 8 + (fl & np.uint16(7))
                combos += np.bincount(key, minlength=2048).reshape(256, 8)
            for k in range(nsens):
                sel = _select(ids, k)
                tt, ss = t[sel], sq[sel]
                if tt.size == 0:
                    continue
                count[k] += tt.size
                tmin[k] = min(tmin[k], int(tt.min()))
                tmax[k] = max(tmax[k], int(tt.max()))
                smin[k] = min(smin[k], int(ss.min()))
                smax[k] = max(smax[k], int(ss.max()))
        out = {}
        for k in range(nsens):
            flags = {name: int(combos[k, [c for c in range(8) if c & bit]].sum())
                     for bit, name in F.FLAG_NAMES.items()}
            if count[k] == 0:
                out[k] = SensorSummary(0, None, None, None, flags)
                continue
            # Without a step of more than 2^31 there is no wrap: the last seq is the largest.
            last = int(smax[k]) if smax[k] - smin[k] <= (1 << 31) else self._seq_last(k)
            out[k] = SensorSummary(int(count[k]), int(tmin[k]), int(tmax[k]), last, flags)
        return out

    def _seq_last(self, sid: int) -> int:
        """Largest unwrapped seq of one sensor, streamed (wraps carried across chunks)."""
        top, prev, wraps = -1, None, 0
        for (sq,) in self._sample_fields(sid, ("seq",)):
            if sq.size == 0:
                continue
            s = sq.astype(np.int64)
            d = np.diff(s, prepend=s[0] if prev is None else prev)
            w = np.cumsum((d < -(1 << 31)).astype(np.int64) - (d > (1 << 31))) + wraps
            top = max(top, int((s + w * (1 << 32)).max()))
            prev, wraps = int(s[-1]), int(w[-1])
        return top

    def samples(self, sensor: int | str | SensorInfo) -> Samples:
        """Samples of one sensor in file order: raw counts, t (ns), unwrapped seq, flags."""
        c = self.columns(sensor, ("raw", "t_ns", "seq", "flags"))
        return Samples(raw=c["raw"], t_ns=c["t_ns"], seq=c["seq"], flags=c["flags"])

    def si(self, sensor: int | str | SensorInfo) -> np.ndarray:
        """Samples in the descriptor's SI unit, ``raw · scale · axis_sign``, float64 (N, 3)."""
        s = self.sensor(sensor)
        raw = self.columns(s, ("raw",))["raw"]
        return raw.astype(np.float64) * (s.scale * np.asarray(s.axis_sign, dtype=np.float64))

    def gaps(self, sensor: int | str | SensorInfo | None = None) -> np.ndarray:
        """GAP records (structured array, fields of :data:`imulog.format.GAP_DTYPE`)."""
        return self._select(F.REC_GAP, sensor)

    def drains(self, sensor: int | str | SensorInfo | None = None,
               limit: int | None = None) -> np.ndarray:
        """DRAIN records (1.1; structured array, fields of :data:`imulog.format.DRAIN_DTYPE`):
        one per FIFO drain, with the read's start and end times and the edge time (ns); with
        ``limit`` and a sensor, only its first ``limit`` drains (read no further)."""
        if limit is not None and sensor is not None:
            return self._gather_records(F.REC_DRAIN, self.sensor(sensor).sensor_id, limit)
        return self._select(F.REC_DRAIN, sensor)

    def temps(self, sensor: int | str | SensorInfo | None = None) -> np.ndarray:
        """TEMP records (structured array, fields of :data:`imulog.format.TEMP_DTYPE`)."""
        return self._select(F.REC_TEMP, sensor)

    def temps_c(self, sensor: int | str | SensorInfo) -> tuple[np.ndarray, np.ndarray]:
        """Temperatures of one sensor: (t_ns int64, °C float64)."""
        s = self.sensor(sensor)
        t = self.temps(s)
        return t["t_mono_ns"].copy(), t["raw"].astype(np.float64) * s.temp_scale

    def ends(self) -> dict[int, dict[str, int]]:
        """END records by sensor id, in order of first appearance, each the last END record of
        its id: recorded, lost, read_errors, t_mono_ns, retries, stop_reason."""
        a = self._all(F.REC_END)
        if a.size == 0:
            return {}
        ids = a["sensor_id"]
        uniq, first = np.unique(ids, return_index=True)
        _, rev_first = np.unique(ids[::-1], return_index=True)
        last = a.size - 1 - rev_first
        out = {}
        for k in np.argsort(first).tolist():
            r = a[int(last[k])]
            out[int(uniq[k])] = {
                key: int(r[key])
                for key in ("recorded", "lost", "read_errors", "t_mono_ns", "retries",
                            "stop_reason")
            }
        return out

    @property
    def n_events(self) -> int:
        """Number of EVENT records."""
        return int(self._sid.get(F.REC_EVENT, np.empty(0)).size)

    def events(self, limit: int | None = None) -> list[Event]:
        """EVENT records in file order (the first ``limit`` of them if given)."""
        a = self._all(F.REC_EVENT) if limit is None else self._all(F.REC_EVENT)[:limit]
        return [
            Event(int(r["code"]), F.code_name(F.EVENT_CODES, r["code"]), int(r["sensor_id"]),
                  int(r["t_mono_ns"]), F.decode_str(r["text"]))
            for r in a
        ]

    def _select(self, rtype: int, sensor: int | str | SensorInfo | None) -> np.ndarray:
        if sensor is None:
            return self._all(rtype)
        return self._gather_records(rtype, self.sensor(sensor).sensor_id)

    @property
    def closed_cleanly(self) -> bool:
        """True if the file ends with END blocks holding one END record per sensor, no torn
        tail."""
        ends = self.ends()
        return (
            self._last_block_type == F.REC_END
            and self.torn_tail_bytes == 0
            and all(s.sensor_id in ends for s in self.sensors)
        )

    def close(self) -> None:
        """Release the memory map (arrays already returned stay valid: they are copies)."""
        self._views, self._sviews = {}, {}
        self._buf = np.empty(0, np.uint8)
        if isinstance(self._raw, mmap.mmap):
            try:
                self._raw.close()
            except BufferError:  # a view is still alive somewhere; the GC will unmap it
                pass

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Recording({self.name!r}, sensors={[s.chip for s in self.sensors]})"


def _select(ids: np.ndarray, sid: int) -> slice | np.ndarray:
    """Where ``ids == sid``: a slice if the ids repeat with period 1 or 2 (a writer that polls
    its sensors in turn; a zero-copy view then), else an index array (faster than a mask)."""
    n = ids.size
    if n == 0 or (n > 2 and not np.array_equal(ids[2:], ids[:-2])):
        return np.flatnonzero(ids == sid)
    if ids[0] == sid:
        return slice(None) if n == 1 or ids[1] == sid else slice(0, None, 2)
    return slice(1, None, 2) if n > 1 and ids[1] == sid else slice(0, 0)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.empty(0, np.int64)


def field_caps(fields: Sequence[str] | Mapping[str, int | None],
               limit: int | None = None) -> dict[str, int | None]:
    """The sample fields asked of :meth:`Recording.sensor_columns`, each with the number of
    samples wanted from the start (None: all): names (all of them, as ``limit`` allows) or a
    mapping name → count, capped by ``limit``. Raises KeyError for an unknown name."""
    items = fields.items() if isinstance(fields, Mapping) else ((f, None) for f in fields)
    cap = None if limit is None else max(0, int(limit))
    out: dict[str, int | None] = {}
    for f, c in items:
        if ("t_ns" if f == "t_mono_ns" else f) not in _SAMPLE_FIELDS:
            raise KeyError(f"no sample field {f!r} (have seq, raw, t_ns, flags)")
        c = None if c is None else max(0, int(c))
        out[f] = c if cap is None else cap if c is None else min(c, cap)
    return out


def seq_first_unwrapped(records: np.ndarray) -> np.ndarray:
    """The ``seq_first`` field of DRAIN or GAP records (:meth:`Recording.drains`,
    :meth:`Recording.gaps`) as int64, u32 wraps unwrapped."""
    seq = records["seq_first"].astype(np.int64)
    _unwrap_inplace(seq)
    return seq


def _unwrap_inplace(seq: np.ndarray) -> None:
    """Unwrap u32 sequence numbers held in an int64 array, in place: a step below −2³¹ is a
    wrap (+2³² from there on), a step above 2³¹ an unwrap."""
    if seq.size < 2 or int(seq.max()) - int(seq.min()) <= (1 << 31):
        return  # the usual case: no step can exceed 2³¹ (two reductions, no copy)
    d = np.diff(seq)
    wrap, unwrap = d < -(1 << 31), d > (1 << 31)
    del d
    if not (wrap.any() or unwrap.any()):
        return
    w = wrap.astype(np.int64)
    w -= unwrap
    del wrap, unwrap
    np.cumsum(w, out=w)
    w <<= 32
    seq[1:] += w
