"""The expectation file of an acceptance scenario (``NAME.expect.toml``, docs/acceptance-suite.md).

A scenario is two files in ``tests/acceptance/scenarios/``: ``NAME.ini``, the imusim scenario
(docs/simulator.md "Scenario file": the chips, noise, clocks and faults the run needs), and
``NAME.expect.toml``, read here: how to run the daemon on it and which assertions, with which
tolerances, the run must pass. Every key is checked: an unknown key, a wrong type or a value out
of range is a :class:`ExpectError` naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "CHECKS",
    "GAP_REASONS",
    "SENSORS",
    "TERMS",
    "Analyze",
    "CountRange",
    "Expect",
    "ExpectError",
    "Jitter",
    "load_expect",
]

#: The sensors a recording can hold, by the names the recording and the truth file use.
SENSORS = ("gyro", "accel")
#: GAP reasons by name (format.md §3.2).
GAP_REASONS = ("OVERWRITE", "READ_ERROR", "FIFO_OVERFLOW", "CHIP_RESET", "WRITER_BACKLOG",
               "HOST_STALL", "UNPLUG")
#: The noise terms of ``imulog analyze``.
TERMS = ("Q", "N", "B", "K", "R")
#: The assertion groups, in the order the runner applies them (the names ``[known]`` takes).
CHECKS = ("exit", "faults", "accounting", "timestamps", "gaps", "events", "jitter", "analyze")
#: Acquisition modes of imulogd.
MODES = ("timer", "drdy", "fifo")


class ExpectError(ValueError):
    """A bad expectation file: the message names the file and the key."""


@dataclass(frozen=True)
class CountRange:
    """An inclusive range of counts, ``[lo, hi]`` in the file (``N`` alone means ``[N, N]``)."""

    lo: int
    hi: int

    def __contains__(self, n: object) -> bool:
        return isinstance(n, int) and self.lo <= n <= self.hi

    def __str__(self) -> str:
        return str(self.lo) if self.lo == self.hi else f"{self.lo}..{self.hi}"


@dataclass(frozen=True)
class Jitter:
    """``[jitter]``: ``imulog jitter --json`` against the truth's clocks and the recording."""

    covers_truth: bool = True
    max_uncertainty_ppm: float | None = None
    resolved: bool | None = None
    method: dict[str, str] = field(default_factory=dict)
    recount: bool = False


@dataclass(frozen=True)
class Analyze:
    """``[analyze]``: ``imulog analyze --json --sensor S`` against the injected noise terms."""

    sensor: str
    injected: tuple[str, ...]
    absent: tuple[str, ...]
    min_axes: int = 3
    args: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class Expect:
    """One scenario's run and assertions (docs/acceptance-suite.md "Expect keys").

    Attributes
    ----------
    name : str
        The scenario name (the file names without their suffixes).
    scenario : Path
        The imusim scenario file.
    description : str
        What the scenario is for, one line.
    seed : int
        ``imusim --seed``.
    mode : str
        ``imulogd --mode``.
    rate_hz : float
        ``imulogd --rate``, Hz.
    duration_s : float
        ``imulogd --duration``, s of virtual time.
    args : tuple of str
        More imulogd arguments.
    timeout_s : float
        Wall time the run may take, s.
    exit_code : int
        The daemon's expected exit status.
    stderr : tuple of str
        Texts the daemon's stderr must contain.
    checks : frozenset of str
        The assertion groups the file asks for (:data:`CHECKS`; ``accounting`` always).
    known : dict of str to str
        Assertion groups that fail because of a reported product bug, with the reason: the
        scenario is then a strict expected failure (it fails the day they pass).
    """

    name: str
    scenario: Path
    description: str
    seed: int
    mode: str
    rate_hz: float
    duration_s: float
    args: tuple[str, ...]
    timeout_s: float
    exit_code: int
    stderr: tuple[str, ...]
    checks: frozenset[str]
    known: dict[str, str]
    fault_types: tuple[str, ...] = ()
    fault_count: int | None = None
    exact: bool = False
    min_produced_fraction: float = 0.5
    max_mismatched: int = 0
    max_duplicates: int = 0
    p999_within_bound: bool = False
    max_beyond_bound: float | None = None
    gaps: dict[str, dict[str, tuple[CountRange, CountRange | None]]] = field(default_factory=dict)
    events: dict[str, dict[str, CountRange]] = field(default_factory=dict)
    jitter: Jitter | None = None
    analyze: Analyze | None = None

    def daemon_args(self) -> list[str]:
        """The imulogd arguments before ``--out``."""
        return ["--mode", self.mode, "--rate", f"{self.rate_hz:g}", "--duration",
                f"{self.duration_s:g}", *self.args]


class _Table:
    """Typed reads from one TOML table, every key accounted for (unknown keys are errors)."""

    def __init__(self, path: Path, where: str, table: object) -> None:
        if not isinstance(table, Mapping):
            raise ExpectError(f"{path}: {where or 'the file'} must be a table")
        self.path, self.where, self.table = path, where, dict(table)
        self.used: set[str] = set()

    def _key(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, problem: str) -> ExpectError:
        return ExpectError(f"{self.path}: {self._key(key)}: {problem}")

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = None,
            required: bool = False) -> Any:
        self.used.add(key)
        if key not in self.table:
            if required:
                raise self.fail(key, "missing (required)")
            return default
        v = self.table[key]
        ok = isinstance(v, kind) and not (isinstance(v, bool) and bool not in (
            kind if isinstance(kind, tuple) else (kind,)))
        if not ok:
            names = "/".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
            raise self.fail(key, f"must be {names}, not {type(v).__name__} {v!r}")
        return v

    def number(self, key: str, default: float | None = None, required: bool = False,
               lo: float = -math.inf, hi: float = math.inf) -> float | None:
        v = self.get(key, (int, float), default, required)
        if v is not None and not lo <= v <= hi:
            raise self.fail(key, f"{v!r} is outside {lo:g}..{hi:g}")
        return None if v is None else float(v)

    def strings(self, key: str, allowed: tuple[str, ...] | None = None) -> tuple[str, ...]:
        v = self.get(key, list, [])
        for s in v:
            if not isinstance(s, str):
                raise self.fail(key, f"must be a list of strings, has {s!r}")
            if allowed is not None and s not in allowed:
                raise self.fail(key, f"{s!r} is not one of {', '.join(allowed)}")
        return tuple(v)

    def sub(self, key: str) -> _Table | None:
        self.used.add(key)
        if key not in self.table:
            return None
        return _Table(self.path, self._key(key), self.table[key])

    def names(self, allowed: tuple[str, ...] | None = None, what: str = "") -> list[str]:
        """The table's keys, each one of ``allowed`` (when given; ``what`` names them)."""
        self.used.update(self.table)
        for k in self.table:
            if allowed is not None and k not in allowed:
                raise self.fail(k, f"not {what} ({', '.join(allowed)})")
        return list(self.table)

    def child(self, key: str) -> _Table:
        """The sub-table of a key :meth:`names` returned."""
        return _Table(self.path, self._key(key), self.table[key])

    def done(self) -> None:
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise self.fail(extra[0], "unknown key")


def _count_range(t: _Table, key: str) -> CountRange:
    v = t.get(key, (int, list), required=True)
    if isinstance(v, int):
        v = [v, v]
    if (len(v) != 2 or not all(isinstance(x, int) and not isinstance(x, bool) for x in v)
            or not 0 <= v[0] <= v[1]):
        raise t.fail(key, f"must be a count N or a range [lo, hi] with 0 <= lo <= hi, not {v!r}")
    return CountRange(v[0], v[1])


def _per_sensor(top: _Table, key: str) -> dict[str, _Table]:
    t = top.sub(key)
    if t is None:
        return {}
    return {s: t.child(s) for s in t.names(SENSORS, "a sensor")}


def _gaps(top: _Table) -> dict[str, dict[str, tuple[CountRange, CountRange | None]]]:
    out: dict[str, dict[str, tuple[CountRange, CountRange | None]]] = {}
    for sensor, t in _per_sensor(top, "gaps").items():
        reasons = {}
        for reason in t.names(GAP_REASONS, "a GAP reason"):
            r = t.child(reason)
            reasons[reason] = (_count_range(r, "records"),
                               _count_range(r, "samples") if "samples" in r.table else None)
            r.done()
        out[sensor] = reasons
    return out


def _events(top: _Table) -> dict[str, dict[str, CountRange]]:
    out = {}
    for sensor, t in _per_sensor(top, "events").items():
        out[sensor] = {name: _count_range(t, name) for name in t.names()}
    return out


def _jitter(t: _Table) -> Jitter:
    method = t.sub("method")
    methods: dict[str, str] = {}
    if method is not None:
        methods = {s: method.get(s, str) for s in method.names(SENSORS, "a sensor")}
    j = Jitter(covers_truth=t.get("covers_truth", bool, True),
               max_uncertainty_ppm=t.number("max_uncertainty_ppm", lo=0.0),
               resolved=t.get("resolved", bool), method=methods,
               recount=t.get("recount", bool, False))
    t.done()
    return j


def _analyze(t: _Table) -> Analyze:
    sensor = t.get("sensor", str, required=True)
    if sensor not in SENSORS:
        raise t.fail("sensor", f"{sensor!r} is not one of {', '.join(SENSORS)}")
    injected = t.strings("injected", TERMS)
    absent = t.strings("absent", TERMS)
    if set(injected) & set(absent):
        raise t.fail("absent", "a term cannot be both injected and absent")
    a = Analyze(sensor=sensor, injected=injected, absent=absent,
                min_axes=int(t.number("min_axes", 3, lo=0, hi=3)),
                args=t.strings("args"), warnings=t.strings("warnings"))
    t.done()
    return a


def load_expect(path: str | Path) -> Expect:
    """Read and check ``NAME.expect.toml``; its scenario is ``NAME.ini`` beside it.

    Raises
    ------
    ExpectError
        Not TOML, a missing scenario file, an unknown key, a wrong type or a value out of range.
    """
    p = Path(path)
    name = p.name.removesuffix(".expect.toml")
    scen = p.with_name(name + ".ini")
    if not scen.is_file():
        raise ExpectError(f"{p}: its scenario {scen.name} is missing")
    try:
        doc = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ExpectError(f"{p}: not TOML: {e}") from None
    top = _Table(p, "", doc)
    mode = top.get("mode", str, required=True)
    if mode not in MODES:
        raise top.fail("mode", f"{mode!r} is not one of {', '.join(MODES)}")
    known = top.sub("known")
    known_map = {}
    if known is not None:
        known_map = {k: known.get(k, str) for k in known.names(CHECKS, "an assertion group")}
    kw: dict[str, Any] = {}
    checks = {"accounting"}
    exit_code = int(top.number("exit_code", 0, lo=0, hi=255))
    faults = top.sub("faults")
    if faults is not None:
        checks.add("faults")
        kw["fault_types"] = faults.strings("types")
        count = faults.number("count", lo=0)
        kw["fault_count"] = None if count is None else int(count)
        faults.done()
    if exit_code != 0:
        checks = {"exit", *checks - {"accounting"}}
    acc = top.sub("accounting")
    if acc is not None:
        kw["exact"] = acc.get("exact", bool, False)
        kw["min_produced_fraction"] = acc.number("min_produced_fraction", 0.5, lo=0.0, hi=1.0)
        kw["max_mismatched"] = int(acc.number("max_mismatched", 0, lo=0))
        kw["max_duplicates"] = int(acc.number("max_duplicates", 0, lo=0))
        acc.done()
    ts = top.sub("timestamps")
    if ts is not None:
        checks.add("timestamps")
        kw["p999_within_bound"] = ts.get("p999_within_bound", bool, False)
        kw["max_beyond_bound"] = ts.number("max_beyond_bound", lo=0.0, hi=1.0)
        ts.done()
    if "gaps" in top.table:  # present, even empty: no sensor it leaves out has a GAP
        checks.add("gaps")
    kw["gaps"] = _gaps(top)
    kw["events"] = _events(top)
    if kw["events"]:
        checks.add("events")
    jt = top.sub("jitter")
    if jt is not None:
        checks.add("jitter")
        kw["jitter"] = _jitter(jt)
    an = top.sub("analyze")
    if an is not None:
        checks.add("analyze")
        kw["analyze"] = _analyze(an)
    if exit_code != 0 and checks - {"exit", "faults"}:
        raise top.fail("exit_code", "a run expected to fail has no recording to check: only "
                       "[faults] and stderr go with it")
    unasked = sorted(set(known_map) - checks)
    if unasked:
        raise ExpectError(f"{p}: known.{unasked[0]}: names an assertion group the file does "
                          "not ask for")
    e = Expect(
        name=name, scenario=scen,
        description=top.get("description", str, required=True),
        seed=int(top.number("seed", required=True, lo=0, hi=2**63)),
        mode=mode,
        rate_hz=float(top.number("rate_hz", required=True, lo=0.0) or 0.0),
        duration_s=float(top.number("duration_s", required=True, lo=0.0) or 0.0),
        args=top.strings("args"),
        timeout_s=float(top.number("timeout_s", 120.0, lo=1.0) or 120.0),
        exit_code=exit_code, stderr=top.strings("stderr"),
        checks=frozenset(checks), known=known_map, **kw)
    top.done()
    return e
