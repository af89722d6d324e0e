"""Several segment files of one recording read as one recording (format.md §4.1).

:func:`open_set` opens the files (or the ``.imlog`` files of a directory), orders them by
``segment_index`` and checks that they belong together: one ``recording_id``, the same sensor
descriptors, no index twice. Those are refused with :class:`~imulog.reader.RecordingError` (a set
that mixes recordings is a mistake of whoever assembled it, not damage). What a set can lack is
reported in :attr:`RecordingSet.problems`: missing segment indices (``segment_missing``), a
segment other than the last that did not end ``ROTATED`` (``segment_end``), and a per-sensor
sample ``seq`` that does not continue from one segment to the next (``segment_seq_gap``; the
analyses see it as a seq gap). :class:`RecordingSet` offers the accessors of
:class:`~imulog.reader.Recording` that the commands use, each the concatenation over the segments
in order.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from . import format as F
from .reader import (
    Event,
    Header,
    Problem,
    Recording,
    RecordingError,
    Samples,
    SensorInfo,
    SensorSummary,
    _unwrap_inplace,
    field_caps,
)

__all__ = ["RecordingSet", "open_set", "segment_paths"]


def segment_paths(path: str | os.PathLike) -> list[str]:
    """The ``.imlog`` files of a directory (sorted by name; :func:`open_set` orders them by
    segment index), or ``[path]`` for a file.

    Raises
    ------
    RecordingError
        A directory without ``.imlog`` files.
    """
    p = os.fspath(path)
    if not os.path.isdir(p):
        return [p]
    names = sorted(n for n in os.listdir(p) if n.endswith(F.SUFFIX))
    if not names:
        raise RecordingError(f"{p}: directory holds no {F.SUFFIX} files")
    return [os.path.join(p, n) for n in names]


def open_set(paths: Sequence[str | os.PathLike] | str | os.PathLike) -> Recording | RecordingSet:
    """Open one recording from a file, a directory of segments, or several segment files.

    Parameters
    ----------
    paths : path or sequence of paths
        Files or directories (each directory stands for its ``.imlog`` files).

    Returns
    -------
    Recording or RecordingSet
        A :class:`Recording` if there is one file, else a :class:`RecordingSet`.

    Raises
    ------
    RecordingError
        A file that is not a recording, a 1.0 file in a set (it has no segment ids), files of
        different recordings or sensors, or one segment index twice. The message is one line
        and names the file.
    """
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    files = [f for p in paths for f in segment_paths(p)]
    if len(files) == 1:
        return Recording(files[0])
    return RecordingSet(files)


class RecordingSet:
    """The segments of one recording, read as one (see the module docstring).

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        Two or more segment files, in any order.

    Attributes
    ----------
    segments : list of Recording
        The files, ordered by ``segment_index``.
    problems : list of Problem
        Each segment's problems (the reason prefixed with its file name), then the set's own.
    """

    def __init__(self, paths: Sequence[str | os.PathLike]):
        recs: list[Recording] = []
        try:
            for p in paths:
                recs.append(Recording(p))
            self.segments = self._ordered(recs)
        except BaseException:
            for r in recs:
                r.close()
            raise
        first = self.segments[0]
        self.name = f"{first.name} (+{len(self.segments) - 1} segment(s))"
        self.header: Header = first.header
        self.size = sum(r.size for r in self.segments)
        self.problems: list[Problem] = [
            replace(p, reason=f"{r.name}: {p.reason}") for r in self.segments for p in r.problems]
        self._set_problems()
        self.problems_total = len(self.problems)

    @staticmethod
    def _ordered(recs: list[Recording]) -> list[Recording]:
        ref = recs[0]
        for r in recs:
            if r.header.recording_id is None:
                raise RecordingError(f"{r.name}: format {r.header.version_major}."
                                     f"{r.header.version_minor} has no segment ids; give it "
                                     "alone, not in a set of segments")
        for r in recs[1:]:
            if r.header.recording_id != ref.header.recording_id:
                raise RecordingError(
                    f"{r.name}: recording_id {r.header.recording_id:016x} is not "
                    f"{ref.header.recording_id:016x} of {ref.name} (not the same recording)")
            if r.sensors != ref.sensors:
                raise RecordingError(f"{r.name}: sensor descriptors differ from {ref.name}'s "
                                     "(not segments of one recording)")
        recs = sorted(recs, key=lambda r: r.header.segment_index)
        for a, b in itertools.pairwise(recs):
            if a.header.segment_index == b.header.segment_index:
                raise RecordingError(f"{b.name}: segment_index {b.header.segment_index} "
                                     f"again (also {a.name})")
        return recs

    def _set_problems(self) -> None:
        idx = [int(r.header.segment_index) for r in self.segments]  # type: ignore[arg-type]
        missing = sorted(set(range(idx[-1] + 1)) - set(idx))
        if missing:
            self.problems.append(Problem(0, "segment_missing",
                                         f"segment(s) {missing} of recording "
                                         f"{self.header.recording_id:016x} not given"))
        for r in self.segments[:-1]:
            stops = {e["stop_reason"] for e in r.ends().values()}
            if stops != {F.STOP_ROTATED}:
                self.problems.append(Problem(
                    0, "segment_end", f"{r.name}: segment {r.header.segment_index} did not end "
                    "ROTATED (cut short: samples at its end may be missing)"))
        for s in self.sensors:
            prev: tuple[str, int] | None = None
            for r in self.segments:
                seq = r.columns(s.sensor_id, ("seq",))["seq"]
                g = r.gaps(s.sensor_id)
                firsts, lasts = [], []
                if seq.size:
                    firsts.append(int(seq[0]))
                    lasts.append(int(seq[-1]))
                if len(g):
                    firsts.append(int(g["seq_first"][0]))
                    lasts.append(int((g["seq_first"].astype(np.int64) + g["count"] - 1).max()))
                if not firsts:
                    continue
                first, last = min(firsts), max(lasts)
                if prev is not None and first != (prev[1] + 1) & 0xFFFFFFFF:
                    self.problems.append(Problem(
                        0, "segment_seq_gap",
                        f"sensor {s.sensor_id}: seq {prev[1]} at the end of {prev[0]}, then "
                        f"{first} at the start of {r.name}"))
                prev = (r.name, last & 0xFFFFFFFF)

    # -------------------------------------------------------------- the Recording API
    @property
    def sensors(self) -> tuple[SensorInfo, ...]:
        """Sensor descriptors (the same in every segment)."""
        return self.header.sensors

    def sensor(self, key: int | str | SensorInfo) -> SensorInfo:
        """Look a sensor up as :meth:`Recording.sensor` does."""
        return self.segments[0].sensor(key)

    def _sum(self, name: str) -> int:
        return sum(int(getattr(r, name)) for r in self.segments)

    damaged_blocks = property(lambda self: self._sum("damaged_blocks"))
    torn_tail_bytes = property(lambda self: self._sum("torn_tail_bytes"))
    unknown_blocks = property(lambda self: self._sum("unknown_blocks"))
    foreign_blocks = property(lambda self: self._sum("foreign_blocks"))
    n_blocks = property(lambda self: self._sum("n_blocks"))
    n_events = property(lambda self: self._sum("n_events"))

    def columns(self, sensor: int | str | SensorInfo,
                fields: Sequence[str] | Mapping[str, int | None] = ("seq", "raw"),
                limit: int | None = None) -> dict[str, np.ndarray]:
        """:meth:`Recording.columns` over every segment, concatenated in segment order (seq
        unwrapped over the whole set)."""
        sid = self.sensor(sensor).sensor_id
        return self.sensor_columns((sid,), fields, limit)[sid]

    def sensor_columns(self, sensors: Sequence[int | str | SensorInfo],
                       fields: Sequence[str] | Mapping[str, int | None] = ("seq", "raw"),
                       limit: int | None = None) -> dict[int, dict[str, np.ndarray]]:
        """:meth:`Recording.sensor_columns` over every segment (a segment is not read once
        the ones before it hold every sample asked for)."""
        sids = list(dict.fromkeys(self.sensor(s).sensor_id for s in sensors))
        if not sids:
            return {}
        caps = field_caps(fields, limit)
        left = {sid: dict(caps) for sid in sids}  # samples still wanted (None: all)
        parts: dict[int, list[dict[str, np.ndarray]]] = {sid: [] for sid in sids}
        for r in self.segments:
            need = {f: None if any(left[sid][f] is None for sid in sids) else
                    max(left[sid][f] for sid in sids) for f in caps}  # type: ignore[type-var]
            if parts[sids[0]] and all(v == 0 for v in need.values()):
                break
            got = r.sensor_columns(sids, need)
            for sid in sids:
                p = {}
                for f, a in got[sid].items():
                    k = left[sid][f]
                    if k is not None:
                        a = a[:k]
                        left[sid][f] = k - a.shape[0]
                    p[f] = a
                parts[sid].append(p)
        out = {}
        for sid in sids:
            out[sid] = {f: np.concatenate([p[f] for p in parts[sid]]) for f in caps}
            for f in caps:
                if f == "seq":
                    _unwrap_inplace(out[sid][f])
        return out

    def samples(self, sensor: int | str | SensorInfo) -> Samples:
        """:meth:`Recording.samples` over every segment."""
        c = self.columns(sensor, ("raw", "t_ns", "seq", "flags"))
        return Samples(raw=c["raw"], t_ns=c["t_ns"], seq=c["seq"], flags=c["flags"])

    def summary(self, sensor: int | str | SensorInfo) -> SensorSummary:
        """:meth:`Recording.summary` combined over the segments."""
        parts = [r.summary(sensor) for r in self.segments]
        have = [p for p in parts if p.samples]
        flags = {k: sum(p.flags[k] for p in parts) for k in parts[0].flags}
        if not have:
            return SensorSummary(0, None, None, None, flags)
        return SensorSummary(sum(p.samples for p in have), min(p.t_min_ns for p in have),
                             max(p.t_max_ns for p in have), have[-1].seq_last, flags)

    def _cat(self, method: str, sensor: int | str | SensorInfo | None) -> np.ndarray:
        return np.concatenate([getattr(r, method)(sensor) for r in self.segments])

    def gaps(self, sensor: int | str | SensorInfo | None = None) -> np.ndarray:
        """GAP records of every segment, in order."""
        return self._cat("gaps", sensor)

    def temps(self, sensor: int | str | SensorInfo | None = None) -> np.ndarray:
        """TEMP records of every segment, in order."""
        return self._cat("temps", sensor)

    def drains(self, sensor: int | str | SensorInfo | None = None,
               limit: int | None = None) -> np.ndarray:
        """DRAIN records of every segment, in order (the first ``limit``)."""
        out = self._cat("drains", sensor)
        return out if limit is None else out[: max(0, int(limit))]

    def temps_c(self, sensor: int | str | SensorInfo) -> tuple[np.ndarray, np.ndarray]:
        """Temperatures of one sensor over every segment: (t_ns int64, °C float64)."""
        parts = [r.temps_c(sensor) for r in self.segments]
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def ends(self) -> dict[int, dict[str, int]]:
        """The last segment's END records: the recording's totals (a ROTATED END holds the
        totals so far, so the last one holds them all)."""
        return self.segments[-1].ends()

    def events(self, limit: int | None = None) -> list[Event]:
        """EVENT records of every segment, in order (the first ``limit`` if given)."""
        out: list[Event] = []
        for r in self.segments:
            if limit is not None and len(out) >= limit:
                break
            out.extend(r.events(None if limit is None else limit - len(out)))
        return out

    @property
    def closed_cleanly(self) -> bool:
        """Every segment is there, each but the last ended ROTATED and the last closed cleanly.
        """
        kinds = {p.kind for p in self.problems}
        return (self.segments[-1].closed_cleanly
                and not kinds & {"segment_missing", "segment_end"})

    def close(self) -> None:
        """Release every segment's memory map."""
        for r in self.segments:
            r.close()

    def __enter__(self) -> RecordingSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"RecordingSet({[r.name for r in self.segments]!r})"
