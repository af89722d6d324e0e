"""The spec of ``imulog accept``: a TOML file of one board type's acceptance limits.

The keys, their types, ranges and units are one table (:data:`FIELDS`, built per sensor from
:data:`PARTS`); :func:`parse_spec` checks a document against it and returns a :class:`Spec`. Every
error is one line naming the file, the line and the key, ``board.toml:12: gyro.bias_range_dps:
expected [lo, hi] or three [lo, hi] pairs (x, y, z)``. ``tomllib`` gives a line only for syntax
errors, so the line of a key is found in the text (:class:`KeyLines`). The format is documented
in docs/accept.md.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["FIELDS", "PARTS", "RATES_HZ", "AxisRange", "CaptureSpec", "KeyLines", "Part",
           "SensorSpec", "Spec", "SpecError", "load_spec", "parse_spec"]

#: Output data rates imulogd accepts (``--rate``), Hz.
RATES_HZ: tuple[float, ...] = (800.0, 400.0, 200.0, 100.0, 50.0, 12.5)
#: Acquisition modes imulogd knows (``--mode``).
MODES: tuple[str, ...] = ("timer", "drdy", "fifo")
#: What a validity warning of the capture does: fail the board, or only go into the report.
VALIDITY: tuple[str, ...] = ("fail", "ignore")
GRAVITY_AXES: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")
MAX_DURATION_S = 3600.0


class SpecError(ValueError):
    """A spec that cannot be used: ``FILE:LINE: KEY: problem`` (the line when known)."""


@dataclass(frozen=True)
class Part:
    """A sensor the spec can name, as imulogd drives it."""

    chip: str                      #: part number
    suffix: str                    #: unit suffix of its spec keys: ``dps`` or ``g``
    unit: str                      #: unit the capture is analysed in (``deg/s``, ``g``)
    addresses: tuple[int, ...]     #: 7-bit addresses the part can have (SA0 low, high)
    address: int                   #: imulogd's default address
    who_am_i: int                  #: the part's WHO_AM_I value
    ranges: tuple[int, ...] = ()   #: full scales imulogd offers (``--gyro-range`` ...), unit
    default_range: int = 0         #: imulogd's default full scale, unit


#: The sensors, keyed by their spec section (= imulogd's ``--sensors`` names).
PARTS: dict[str, Part] = {
    "gyro": Part("FXAS21002C", "dps", "deg/s", (0x20, 0x21), 0x21, 0xD7, (250, 500, 1000, 2000),
                 250),
    "accel": Part("MMA8451Q", "g", "g", (0x1C, 0x1D), 0x1D, 0x1A, (2, 4, 8), 2),
}


@dataclass(frozen=True)
class AxisRange:
    """An inclusive range ``lo..hi`` per axis x, y, z."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


@dataclass(frozen=True)
class CaptureSpec:
    """The ``[capture]`` section: the static capture the noise checks run on."""

    duration_s: float
    rate_hz: float
    mode: str | None            #: None: imulogd's default
    lost_samples_max: int
    validity: str               #: "fail" or "ignore"


@dataclass(frozen=True)
class SensorSpec:
    """A ``[gyro]`` or ``[accel]`` section. Limits that are None are not checked."""

    name: str
    part: Part
    address: int
    who_am_i: int
    self_test_range: AxisRange | None       #: None: the daemon's own pass bands
    bias_range: AxisRange | None            #: unit of the part (deg/s, g)
    gravity_axis: str | None                #: accel: the axis pointing up during the capture
    noise_density_max: float | None         #: unit/√Hz
    noise_density_min: float | None         #: unit/√Hz: a floor, for a dead or stuck axis
    bias_instability_max: float | None      #: unit
    rate_error_max_ppm: float | None
    capture_range: int = 0                  #: full scale of the capture (not the self-test)


@dataclass(frozen=True)
class Spec:
    """A parsed, checked spec."""

    path: str
    board: str | None
    capture: CaptureSpec
    sensors: tuple[SensorSpec, ...]


class _Bad(ValueError):
    """A value's problem (turned into a :class:`SpecError` with its key and line)."""


Convert = Callable[[Any], Any]


def _number(lo: float, hi: float, lo_open: bool = False) -> Convert:
    """A TOML integer or float in [lo, hi] (``(lo, hi]`` when lo_open), as a float."""
    left = "(" if lo_open else "["

    def conv(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise _Bad(f"expected a number, got {_show(v)}")
        x = float(v)
        if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
            raise _Bad(f"{_fmt(x)} is out of range {left}{_fmt(lo)}, {_fmt(hi)}]")
        return x

    return conv


def _integer(lo: int, hi: int) -> Convert:
    def conv(v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise _Bad(f"expected an integer, got {_show(v)}")
        if v < lo or v > hi:
            raise _Bad(f"{v} is out of range {lo}..{hi}")
        return v

    return conv


def _one_of(choices: tuple[Any, ...], show: Callable[[Any], str] = str) -> Convert:
    """One of ``choices`` (compared by value and type: a bool is never a number)."""
    shown = ", ".join(show(c) for c in choices)

    def conv(v: Any) -> Any:
        if isinstance(v, bool) or v not in choices or type(v) is not type(choices[0]):
            got = show(v) if isinstance(v, int) and not isinstance(v, bool) else _show(v)
            raise _Bad(f"{got} is not one of {shown}")
        return v

    return conv


def _rate(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or float(v) not in RATES_HZ:
        raise _Bad(f"{_show(v)} is not an imulogd rate (" + ", ".join(map(_fmt, RATES_HZ))
                   + " Hz)")
    return float(v)


def _text(v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _Bad(f"expected a non-empty string, got {_show(v)}")
    return v


def _axis_range(lo: float, hi: float) -> Convert:
    """``[lo, hi]`` for every axis, or ``[[lo, hi], [lo, hi], [lo, hi]]`` for x, y, z; each
    bound a number in [lo, hi] of the field, lo <= hi."""
    bound = _number(lo, hi)
    shape = "expected [lo, hi] or three [lo, hi] pairs (x, y, z)"

    def pair(p: Any) -> tuple[float, float]:
        if not isinstance(p, list) or len(p) != 2:
            raise _Bad(shape)
        a, b = bound(p[0]), bound(p[1])
        if a > b:
            raise _Bad(f"lo {_fmt(a)} is above hi {_fmt(b)}")
        return a, b

    def conv(v: Any) -> AxisRange:
        if not isinstance(v, list):
            raise _Bad(f"{shape}, got {_show(v)}")
        pairs = [pair(p) for p in v] if v and isinstance(v[0], list) else [pair(v)] * 3
        if len(pairs) != 3:
            raise _Bad(shape)
        return AxisRange(lo=tuple(p[0] for p in pairs), hi=tuple(p[1] for p in pairs))  # type: ignore[arg-type]

    return conv


@dataclass(frozen=True)
class FieldDef:
    """One key of the spec: where it may appear, how its value is checked, what it means."""

    section: str
    key: str
    convert: Convert
    attr: str                  #: the dataclass attribute it fills
    required: bool = False
    unit: str = ""
    doc: str = ""


def _sensor_fields(name: str, p: Part) -> list[FieldDef]:
    u, nd = p.suffix, f"{p.unit}/√Hz"
    big = 1e4 if name == "gyro" else 100.0  # plausibility bound of a value in the unit
    out = [
        FieldDef(name, "address", _one_of(p.addresses, "0x{:02X}".format), "address",
                 doc="7-bit I2C address (imulogd --gyro-addr/--accel-addr)"),
        FieldDef(name, "who_am_i", _integer(0, 0xFF), "who_am_i",
                 doc=f"expected WHO_AM_I (default 0x{p.who_am_i:02X})"),
        FieldDef(name, f"range_{u}", _one_of(p.ranges), "capture_range", unit=p.unit,
                 doc=f"full scale of the static capture, imulogd --{name}-range (default "
                     f"{p.default_range}; the self-test keeps its own range)"),
        FieldDef(name, f"self_test_range_{u}", _axis_range(-big, big), "self_test_range",
                 unit=p.unit, doc="self-test deflection band (default: the daemon's)"),
        FieldDef(name, f"bias_range_{u}", _axis_range(-big, big), "bias_range", unit=p.unit,
                 doc="mean output of the static capture"
                     + (", gravity removed" if name == "accel" else "")),
        FieldDef(name, f"noise_density_max_{u}_rthz", _number(0, big, lo_open=True),
                 "noise_density_max", unit=nd, doc="ceiling of the white-noise density N"),
        FieldDef(name, f"noise_density_min_{u}_rthz", _number(0, big, lo_open=True),
                 "noise_density_min", unit=nd, doc="floor of N (a dead or stuck axis)"),
        FieldDef(name, f"bias_instability_max_{u}", _number(0, big, lo_open=True),
                 "bias_instability_max", unit=p.unit, doc="ceiling of the bias instability B"),
        FieldDef(name, "rate_error_max_ppm", _number(0, 1e5, lo_open=True),
                 "rate_error_max_ppm", unit="ppm", doc="ceiling of |sample-rate error|"),
    ]
    if name == "accel":
        out.append(FieldDef(name, "gravity_axis", _one_of(GRAVITY_AXES), "gravity_axis",
                            doc="axis pointing up in the fixture (default +z)"))
    return out


#: Every key of the spec.
FIELDS: tuple[FieldDef, ...] = (
    FieldDef("board", "name", _text, "board", doc="free text, copied into the reports"),
    FieldDef("capture", "duration_s", _number(0, MAX_DURATION_S, lo_open=True), "duration_s",
             required=True, unit="s", doc="length of the static capture"),
    FieldDef("capture", "rate_hz", _rate, "rate_hz", required=True, unit="Hz",
             doc="output data rate of the capture and the self-test"),
    FieldDef("capture", "mode", _one_of(MODES), "mode", doc="imulogd --mode (default: its own)"),
    FieldDef("capture", "lost_samples_max", _integer(0, 2**31 - 1), "lost_samples_max",
             unit="samples", doc="most samples the capture may lose per sensor (default 0)"),
    FieldDef("capture", "validity", _one_of(VALIDITY), "validity",
             doc="a validity warning of the capture fails the board (fail, default) or is "
                 "only reported (ignore)"),
    *(f for name, p in PARTS.items() for f in _sensor_fields(name, p)),
)
SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(f.section for f in FIELDS))


class KeyLines:
    """Line numbers (1-based) of the table headers and keys of a TOML text, by dotted name.

    Handles ``[table]`` headers, ``key = value`` and dotted or quoted keys on one line (a
    dotted key also gives the line of each of its prefixes, the tables it makes). Keys of
    inline tables and lines inside multi-line strings are not seen (then no line is given).
    """

    _HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
    _KEY = re.compile(r"""^\s*((?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*')"""
                      r"""(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*'))*)\s*=""")

    def __init__(self, text: str) -> None:
        self.lines: dict[str, int] = {}
        table = ""
        for no, line in enumerate(text.splitlines(), start=1):
            if m := self._HEADER.match(line):
                table = self._dotted(m.group(1))
                self.lines.setdefault(table, no)
            elif m := self._KEY.match(line):
                parts = self._dotted(m.group(1)).split(".")
                for k in range(1, len(parts) + 1):  # a.b.c = 1 also defines a and a.b here
                    key = ".".join(parts[:k])
                    self.lines.setdefault(f"{table}.{key}" if table else key, no)

    @staticmethod
    def _dotted(raw: str) -> str:
        parts = re.findall(r""""([^"]*)"|'([^']*)'|([A-Za-z0-9_-]+)""", raw)
        return ".".join(a or b or c for a, b, c in parts)

    def line(self, dotted: str) -> int | None:
        """The line of ``dotted`` (``gyro.who_am_i``), else of its nearest enclosing table."""
        while dotted:
            if dotted in self.lines:
                return self.lines[dotted]
            dotted = dotted.rpartition(".")[0]
        return None


def _show(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, dict):
        return "a table"
    return f"{v!r}"


def _fmt(x: float) -> str:
    return f"{x:g}"


def _syntax_error(path: str, e: tomllib.TOMLDecodeError) -> SpecError:
    msg = str(e)
    m = re.search(r"\s*\(at line (\d+), column (\d+)\)$", msg)
    if m:
        return SpecError(f"{path}:{m.group(1)}: invalid TOML: {msg[:m.start()]} "
                         f"(column {m.group(2)})")
    return SpecError(f"{path}: invalid TOML: {msg}")


def parse_spec(text: str, path: str = "<spec>") -> Spec:
    """Parse and check a spec.

    Parameters
    ----------
    text : str
        The TOML document.
    path : str
        Its name in error messages.

    Returns
    -------
    Spec

    Raises
    ------
    SpecError
        Invalid TOML, an unknown section or key, a missing required key, a value of the wrong
        type or out of range; the message names the key and its line.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _syntax_error(path, e) from None
    where = KeyLines(text)

    def error(dotted: str, problem: str) -> SpecError:
        no = where.line(dotted)
        return SpecError(f"{path}:{no}: {dotted}: {problem}" if no else
                         f"{path}: {dotted}: {problem}")

    values: dict[str, dict[str, Any]] = {}
    for section, body in doc.items():
        if section not in SECTIONS:
            raise error(section, "unknown section (sections: " + ", ".join(SECTIONS) + ")")
        if not isinstance(body, dict):
            raise error(section, f"expected a [{section}] table, got {_show(body)}")
        known = {f.key: f for f in FIELDS if f.section == section}
        out = values.setdefault(section, {})
        for key, v in body.items():
            f = known.get(key)
            if f is None:
                raise error(f"{section}.{key}", "unknown key (keys of [" + section + "]: "
                            + ", ".join(known) + ")")
            try:
                out[f.attr] = f.convert(v)
            except _Bad as e:
                raise error(f"{section}.{key}", str(e)) from None
    for f in FIELDS:
        if f.required and f.attr not in values.get(f.section, {}):
            raise error(f.section, f"missing required key {f.section}.{f.key}")
    sensors = tuple(_sensor(name, p, values[name]) for name, p in PARTS.items()
                    if name in values)
    if not sensors:
        raise SpecError(f"{path}: no sensor to test: give a [gyro] or [accel] section (or both)")
    cap = values["capture"]
    capture = CaptureSpec(duration_s=cap["duration_s"], rate_hz=cap["rate_hz"],
                          mode=cap.get("mode"), lost_samples_max=cap.get("lost_samples_max", 0),
                          validity=cap.get("validity", "fail"))
    return Spec(path=path, board=values.get("board", {}).get("board"), capture=capture,
                sensors=sensors)


def _sensor(name: str, p: Part, v: dict[str, Any]) -> SensorSpec:
    return SensorSpec(
        name=name, part=p, address=v.get("address", p.address),
        who_am_i=v.get("who_am_i", p.who_am_i), self_test_range=v.get("self_test_range"),
        bias_range=v.get("bias_range"),
        gravity_axis=v.get("gravity_axis", "+z") if name == "accel" else None,
        noise_density_max=v.get("noise_density_max"),
        noise_density_min=v.get("noise_density_min"),
        bias_instability_max=v.get("bias_instability_max"),
        rate_error_max_ppm=v.get("rate_error_max_ppm"),
        capture_range=v.get("capture_range", p.default_range))


def load_spec(path: str) -> Spec:
    """Read and check the spec file at ``path`` (:func:`parse_spec`).

    Raises
    ------
    SpecError
        The file cannot be read (or is not UTF-8), or :func:`parse_spec` refuses it.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as e:
        raise SpecError(f"{path}: cannot read the spec: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise SpecError(f"{path}: the spec is not UTF-8 text ({e.reason})") from None
    return parse_spec(text, path)
