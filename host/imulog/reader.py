"""Reader for imulog recordings (format v1.0, ``docs/format.md``).

The file is memory-mapped; each block's records are a zero-copy ``np.frombuffer`` view with
the record's little-endian structured dtype (a dtype whose ``itemsize`` is the block's
``record_len``, so longer records of a later minor version are read by their known prefix).
Per-sensor arrays are the concatenation of those views. Damage is reported in
:attr:`Recording.problems`, never raised; only a file that is not a recording, or whose
header cannot be trusted, raises :class:`RecordingError`.
"""

from __future__ import annotations

import datetime as _dt
import mmap
import os
import struct
import zlib
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from . import format as F

__all__ = [
    "Event",
    "Header",
    "Problem",
    "Recording",
    "RecordingError",
    "Samples",
    "SensorInfo",
]

_BLOCK_HEAD = struct.Struct("<8sIHHIIII")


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
        between two good blocks) or ``"unknown_sensor"`` (records for a sensor id with no
        descriptor, ignored).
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


def _unwrap_seq(seq: np.ndarray) -> np.ndarray:
    """Unwrap u32 sequence numbers to int64 (a step below −2³¹ is taken as a wrap)."""
    s = seq.astype(np.int64)
    if len(s) < 2:
        return s
    d = np.diff(s)
    wraps = np.concatenate(([0], np.cumsum((d < -(1 << 31)).astype(np.int64) - (d > (1 << 31)))))
    return s + wraps * (1 << 32)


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


class Recording:
    """An imulog recording, parsed in the constructor.

    Parameters
    ----------
    path_or_file : str, os.PathLike or binary file object
        A path (memory-mapped) or an open binary file (read into memory).
    header_only : bool, optional
        Parse the header only; no blocks are read.

    Raises
    ------
    RecordingError
        Not an imulog recording, unknown major version, unknown incompat flag, or damaged header.
        The message is one line and names the file.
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
                    self._raw = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        self._buf = np.frombuffer(self._raw, dtype=np.uint8)
        self.size = len(self._buf)
        self.header = self._parse_header()
        self.problems: list[Problem] = []
        self.damaged_blocks = 0
        self.torn_tail_bytes = 0
        self.unknown_blocks = 0
        self.n_blocks = 0
        self.blocks_by_type: dict[int, int] = {}
        self._views: dict[int, list[np.ndarray]] = {t: [] for t in F.RECORD_TYPES}
        self._last_block_type: int | None = None
        self._cache: dict[int, np.ndarray] = {}
        if not header_only:
            self._parse_blocks()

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
        sensors = []
        for i, d in enumerate(descs):
            if int(d["sensor_id"]) != i:
                raise self._fail(
                    f"damaged header: descriptor {i} has sensor_id {int(d['sensor_id'])}"
                )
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
        )

    # ------------------------------------------------------------------ blocks
    def _damage(self, offset: int, reason: str, skipped: int) -> None:
        self.damaged_blocks += 1
        self.problems.append(Problem(offset, "damaged_block", reason, skipped))

    def _parse_blocks(self) -> None:
        raw, size = self._raw, self.size
        pos = self.header.header_len
        expect_seq: int | None = None
        while pos < size:
            reason = None
            end = pos
            if size - pos < 8 and F.SYNC.startswith(raw[pos:size]):
                reason = "block sync marker runs past end of file"
            elif raw[pos : pos + 8] != F.SYNC:
                reason = "no block sync marker"
            elif size - pos < F.BLOCK_HEADER_LEN:
                reason = "block header runs past end of file"
            else:
                _, bseq, rtype, rlen, nrec, plen, _res, crc = _BLOCK_HEAD.unpack_from(raw, pos)
                end = pos + F.BLOCK_HEADER_LEN + plen
                if rlen < 4 or rlen % 4:
                    reason = f"bad record_len {rlen}"
                elif nrec < 1:
                    reason = "n_records is 0"
                elif plen != nrec * rlen:
                    reason = f"payload_len {plen} != n_records {nrec} x record_len {rlen}"
                elif plen > F.MAX_PAYLOAD:
                    reason = f"payload_len {plen} > 1 MiB"
                elif end > size:
                    reason = "block payload runs past end of file"
                else:
                    calc = zlib.crc32(self._buf[pos + F.BLOCK_HEADER_LEN : end],
                                      zlib.crc32(self._buf[pos + 8 : pos + 28]))
                    if calc != crc:
                        reason = f"CRC mismatch (stored 0x{crc:08x}, computed 0x{calc:08x})"
            if reason is not None:
                nxt = raw.find(F.SYNC, pos + 1)
                if nxt < 0 and "past end of file" in reason:
                    self.torn_tail_bytes = size - pos
                    break
                stop = size if nxt < 0 else nxt
                self._damage(pos, reason, stop - pos)
                pos = stop
                continue
            # A good block.
            if expect_seq is not None and bseq != expect_seq:
                self.problems.append(
                    Problem(pos, "block_seq_jump",
                            f"block_seq {bseq}, expected {expect_seq}")
                )
            expect_seq = (bseq + 1) & 0xFFFFFFFF
            self.n_blocks += 1
            self.blocks_by_type[rtype] = self.blocks_by_type.get(rtype, 0) + 1
            if rtype not in F.RECORD_TYPES:
                self.unknown_blocks += 1
                self._last_block_type = rtype
                pos = end
                continue
            tname, known = F.RECORD_TYPES[rtype]
            if rlen < known.itemsize:
                self._damage(pos, f"{tname} record_len {rlen} < {known.itemsize}", end - pos)
                pos = end
                continue
            recs = np.frombuffer(raw, dtype=_prefix_dtype(known, rlen), count=nrec,
                                 offset=pos + F.BLOCK_HEADER_LEN)
            if not (np.all(recs["type"] == rtype) and np.all(recs["len"] == rlen)):
                self._damage(pos, "record header does not match block header", end - pos)
                pos = end
                continue
            self._views[rtype].append(recs)
            self._last_block_type = rtype
            pos = end
        for rtype in F.RECORD_TYPES:
            self._all(rtype)

    # ------------------------------------------------------------------ access
    def _all(self, rtype: int) -> np.ndarray:
        """All records of a type, packed to the known dtype, in file order."""
        if rtype not in self._cache:
            known = F.RECORD_TYPES[rtype][1]
            views = [v if v.dtype == known else v.astype(known) for v in self._views[rtype]]
            arr = np.concatenate(views) if views else np.empty(0, dtype=known)
            ids = np.unique(arr["sensor_id"])
            bad = [int(i) for i in ids if i >= len(self.sensors) and i != F.SENSOR_NONE]
            if bad:
                self.problems.append(
                    Problem(0, "unknown_sensor",
                            f"{F.RECORD_TYPES[rtype][0]} records for sensor id(s) {bad} ignored")
                )
            self._cache[rtype] = arr
        return self._cache[rtype]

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
        have = ", ".join(f"{s.sensor_id} {s.name} {s.chip}" for s in self.sensors)
        raise KeyError(f"no sensor {key!r} in {self.name} (have: {have})")

    def samples(self, sensor: int | str | SensorInfo) -> Samples:
        """Samples of one sensor in file order: raw counts, t (ns), unwrapped seq, flags."""
        sid = self.sensor(sensor).sensor_id
        a = self._all(F.REC_SAMPLE)
        a = a[a["sensor_id"] == sid]
        return Samples(
            raw=np.ascontiguousarray(a["raw"]),
            t_ns=np.ascontiguousarray(a["t_mono_ns"]),
            seq=_unwrap_seq(a["seq"]),
            flags=np.ascontiguousarray(a["flags"]),
        )

    def si(self, sensor: int | str | SensorInfo) -> np.ndarray:
        """Samples in the descriptor's SI unit, ``raw · scale · axis_sign``, float64 (N, 3)."""
        s = self.sensor(sensor)
        raw = self.samples(s).raw
        return raw.astype(np.float64) * (s.scale * np.asarray(s.axis_sign, dtype=np.float64))

    def gaps(self, sensor: int | str | SensorInfo | None = None) -> np.ndarray:
        """GAP records (structured array, fields of :data:`imulog.format.GAP_DTYPE`)."""
        return self._select(F.REC_GAP, sensor)

    def temps(self, sensor: int | str | SensorInfo | None = None) -> np.ndarray:
        """TEMP records (structured array, fields of :data:`imulog.format.TEMP_DTYPE`)."""
        return self._select(F.REC_TEMP, sensor)

    def temps_c(self, sensor: int | str | SensorInfo) -> tuple[np.ndarray, np.ndarray]:
        """Temperatures of one sensor: (t_ns int64, °C float64)."""
        s = self.sensor(sensor)
        t = self.temps(s)
        return t["t_mono_ns"].copy(), t["raw"].astype(np.float64) * s.temp_scale

    def ends(self) -> dict[int, dict[str, int]]:
        """END records by sensor id: recorded, lost, read_errors, t_mono_ns, retries,
        stop_reason."""
        out = {}
        for r in self._all(F.REC_END):
            out[int(r["sensor_id"])] = {
                k: int(r[k])
                for k in ("recorded", "lost", "read_errors", "t_mono_ns", "retries",
                          "stop_reason")
            }
        return out

    def events(self) -> list[Event]:
        """EVENT records in file order."""
        return [
            Event(int(r["code"]), F.code_name(F.EVENT_CODES, r["code"]), int(r["sensor_id"]),
                  int(r["t_mono_ns"]), F.decode_str(r["text"]))
            for r in self._all(F.REC_EVENT)
        ]

    def _select(self, rtype: int, sensor: int | str | SensorInfo | None) -> np.ndarray:
        a = self._all(rtype)
        if sensor is None:
            return a
        return a[a["sensor_id"] == self.sensor(sensor).sensor_id]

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
        self._views = {t: [] for t in F.RECORD_TYPES}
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

