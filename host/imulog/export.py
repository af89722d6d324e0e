"""IMU noise parameters for estimators and calibration tools, from an ``imulog analyze`` document.

Pure functions: :func:`imu_model` takes the JSON document of
:func:`imulog.cmd_analyze.analyze_report` (or ``imulog analyze --json``) and picks, per sensor,
the white-noise density and the bias random walk the formats want, per axis and the worst axis;
:func:`render` writes one format as text (YAML written directly: the package does not depend on
a YAML library). Formats and their conventions (docs/cli.md, ``imulog export``):

- ``kalibr`` (Kalibr ``imu.yaml``), ``openvins`` (``kalibr_imu_chain.yaml``) and ``orbslam3``
  (``IMU.*`` settings): continuous-time values, noise density = analyze N (U·√s = U/√Hz),
  random walk = analyze K (U/√s = U/s/√Hz); the tools discretise with the rate themselves.
- ``vins`` (VINS-Mono/Fusion ``acc_n``, ``gyr_n``, ``acc_w``, ``gyr_w``): VINS enters these as
  the standard deviation of one sample (its pre-integration adds ``n²·dt²`` per step), so by
  default they are the discrete values N·√f and K·√f at the update rate f; ``density`` writes
  the continuous-time values instead.
- ``json``: everything, per axis, with the intervals and the Gauss–Markov bias model.

A term that was not identified is never written as a number: :class:`TermNotIdentified` (exit 3)
names it, unless the caller chose ``fallback_k="bound"`` for K, which uses the term's one-sided
95 % upper limit (``upper95``) and says so in the file.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from . import __version__
from .safe import escape, json_safe

__all__ = [
    "FORMATS",
    "AxisValue",
    "ExportError",
    "GaussMarkov",
    "ImuModel",
    "Param",
    "SensorModel",
    "TermNotIdentified",
    "gauss_markov_discrete",
    "imu_model",
    "render",
    "valid_topic",
]

FORMATS: tuple[str, ...] = ("kalibr", "openvins", "vins", "orbslam3", "json")
G0 = 9.80665  # m/s² per g (standard gravity)
#: Axis unit → (sensor kind, factor to its SI unit rad/s or m/s²).
_SI: dict[str, tuple[str, float]] = {
    "rad/s": ("gyroscope", 1.0),
    "deg/s": ("gyroscope", math.pi / 180.0),
    "m/s^2": ("accelerometer", 1.0),
    "g": ("accelerometer", G0),
}
#: (kind, term) → SI unit of the exported value.
UNITS: dict[tuple[str, str], str] = {
    ("gyroscope", "N"): "rad/s/sqrt(Hz)",
    ("gyroscope", "K"): "rad/s^2/sqrt(Hz)",
    ("accelerometer", "N"): "m/s^2/sqrt(Hz)",
    ("accelerometer", "K"): "m/s^3/sqrt(Hz)",
}
_TERM_NAMES = {"N": "white noise", "K": "rate random walk"}
_TOPIC = re.compile(r"[~/]?[A-Za-z_][A-Za-z0-9_/]*")


def valid_topic(topic: str) -> bool:
    """Whether ``topic`` is a ROS name (``/imu0``, ``~imu``, ``ns/imu``): safe to write bare."""
    return _TOPIC.fullmatch(topic) is not None


class ExportError(ValueError):
    """The document cannot be exported (no gyroscope, a unit that is not a rate, ...): exit 1."""


class TermNotIdentified(ExportError):
    """A term a format needs was not identified and no fallback was chosen: exit 3."""


@dataclass(frozen=True)
class AxisValue:
    """One axis' value of a term, in SI units, not inflated.

    ``value`` is None when the term was not identified and no fallback applies; ``source`` is
    ``"identified"`` or ``"upper95"`` (the ``--fallback-k bound`` choice) or None.
    """

    axis: str
    value: float | None
    ci68: tuple[float | None, float | None] | None
    ci95: tuple[float | None, float | None] | None
    identified: bool
    source: str | None
    reason: str
    upper95: float | None


@dataclass(frozen=True)
class Param:
    """A format value: the worst (largest) axis of one term of one sensor, times ``inflate``."""

    term: str
    unit: str
    axes: tuple[AxisValue, ...]
    worst: AxisValue
    inflate: float

    @property
    def value(self) -> float:
        """The exported value (SI unit ``unit``): the worst axis times the inflation factor."""
        assert self.worst.value is not None
        return self.worst.value * self.inflate


@dataclass(frozen=True)
class GaussMarkov:
    """First-order Gauss–Markov bias of one axis, as ``analyze --gauss-markov`` identified it.

    ``sigma`` (SI rate unit) is the stationary standard deviation, ``tau_c_s`` the correlation
    time; at the rate f, with Δt = 1/f, the bias follows b[k+1] = φ·b[k] + w[k] with
    φ = exp(−Δt/T_c) and Var w = σ²(1 − φ²) (``driving_variance``, SI unit squared).
    """

    axis: str
    identified: bool
    reason: str
    sigma: float | None = None
    sigma_ci95: tuple[float | None, float | None] | None = None
    tau_c_s: float | None = None
    tau_c_ci95: tuple[float | None, float | None] | None = None
    phi: float | None = None
    driving_variance: float | None = None


@dataclass(frozen=True)
class SensorModel:
    """What the export uses of one sensor: N and K per axis and the worst axis, the bias model."""

    kind: str
    name: str | None
    chip: str | None
    sensor_id: int | None
    rate_hz: float
    record_s: float
    samples: int
    N: Param
    K: Param
    gauss_markov: tuple[GaussMarkov, ...] | None
    warnings: tuple[str, ...]

    @property
    def label(self) -> str:
        """``chip (name)`` for messages and comments."""
        return _label(self.chip, self.name)


def _label(chip: str | None, name: str | None) -> str:
    who = " ".join(p for p in (chip, f"({name})" if name else None) if p)
    return escape(who) if who else "(unnamed)"


@dataclass(frozen=True)
class ImuModel:
    """The whole export: the recording, when and by what, the options, both sensors, warnings."""

    recording: str
    created_utc: str
    tool: str
    inflate: float
    fallback_k: str | None
    gyroscope: SensorModel | None
    accelerometer: SensorModel | None
    warnings: tuple[str, ...]

    @property
    def update_rate_hz(self) -> float:
        """The IMU rate the formats want: the gyroscope's analysed rate (else the
        accelerometer's)."""
        s = self.gyroscope or self.accelerometer
        assert s is not None
        return s.rate_hz


def gauss_markov_discrete(sigma: float, tau_c_s: float, rate_hz: float) -> tuple[float, float]:
    """Discrete-time form of a first-order Gauss–Markov process sampled at ``rate_hz``.

    Parameters
    ----------
    sigma : float
        Stationary standard deviation σ (any unit U).
    tau_c_s : float
        Correlation time T_c, s (> 0).
    rate_hz : float
        Sample rate f, Hz (> 0).

    Returns
    -------
    phi, driving_variance : float
        φ = exp(−1/(f·T_c)) and σ²(1 − φ²) (U²), so that b[k+1] = φ·b[k] + w[k] with
        Var w = σ²(1 − φ²) keeps Var b = σ².
    """
    phi = math.exp(-1.0 / (rate_hz * tau_c_s))
    return phi, sigma * sigma * -math.expm1(-2.0 / (rate_hz * tau_c_s))


def _pair(p: Sequence[float | None] | None, f: float) -> tuple[float | None, float | None] | None:
    if p is None:
        return None
    return tuple(None if v is None else v * f for v in p)  # type: ignore[return-value]


def _axis_value(axis: dict[str, Any], term: str, f: float, fallback_k: str | None) -> AxisValue:
    t = axis["terms"][term]
    ok = bool(t["identified"]) and t["value"] is not None
    up = None if t.get("upper95") is None else t["upper95"] * f
    if ok:
        value, source = t["value"] * f, "identified"
    elif term == "K" and fallback_k == "bound" and up is not None:
        value, source = up, "upper95"
    else:
        value, source = None, None
    return AxisValue(str(axis["name"]), value, _pair(t.get("ci68"), f), _pair(t.get("ci95"), f),
                     ok, source, str(t.get("reason") or ""), up)


def _param(kind: str, term: str, axes: list[dict[str, Any]], f: float, inflate: float,
           fallback_k: str | None, label: str) -> Param:
    vals = tuple(_axis_value(a, term, f, fallback_k) for a in axes)
    missing = [v for v in vals if v.value is None]
    if missing:
        v = missing[0]
        also = (f" (also axis {', '.join(m.axis for m in missing[1:])})"
                if len(missing) > 1 else "")
        if term == "K" and fallback_k == "bound":
            hint = "no 95 % upper bound could be computed either"
        elif term == "K":
            hint = ("record longer, or export its 95 % upper bound instead with "
                    "--fallback-k bound")
        else:
            hint = "this term has no fallback: check the recording"
        raise TermNotIdentified(
            f"{term} ({_TERM_NAMES[term]}) of the {kind} {label} axis {v.axis}{also} was not "
            f"identified: {escape(v.reason) or 'no reason given'}; {hint}")
    worst = max(vals, key=lambda v: v.value)  # type: ignore[arg-type, return-value]
    return Param(term, UNITS[(kind, term)], vals, worst, inflate)


def _gauss_markov(axes: list[dict[str, Any]], f: float, rate_hz: float
                  ) -> tuple[GaussMarkov, ...] | None:
    if all(a.get("gauss_markov") is None for a in axes):
        return None
    out = []
    for a in axes:
        gm = a.get("gauss_markov")
        name = str(a["name"])
        if gm is None:
            out.append(GaussMarkov(name, False, "no Gauss–Markov fit for this axis"))
            continue
        sg, tc = gm["sigma"], gm["tau_c"]
        if not (sg["identified"] and tc["identified"] and sg["value"] and tc["value"]):
            why = sg.get("reason") or tc.get("reason") or "not identified"
            out.append(GaussMarkov(name, False, str(why)))
            continue
        sigma, tau = sg["value"] * f, float(tc["value"])
        phi, q = gauss_markov_discrete(sigma, tau, rate_hz)
        out.append(GaussMarkov(name, True, "", sigma, _pair(sg.get("ci95"), f), tau,
                               _pair(tc.get("ci95"), 1.0), phi, q))
    return tuple(out)


def _sensor(kind: str, f: float, axes: list[dict[str, Any]], doc: dict[str, Any],
            inflate: float, fallback_k: str | None) -> SensorModel:
    a0 = axes[0]
    info = next((s for s in doc.get("sensors", []) if s.get("sensor_id") == a0["sensor_id"]
                 and s.get("name") == a0.get("sensor")), {})
    name, chip = a0.get("sensor"), a0.get("chip")
    label = _label(chip, name)
    rate = float(a0["rate_hz"])
    warnings = tuple(f"axis {a['name']}: {w}" for a in axes for w in a.get("warnings", []))
    return SensorModel(
        kind, name, chip, a0.get("sensor_id"), rate, float(a0["record_s"]),
        int(info.get("n_samples", a0.get("samples_used", 0))),
        _param(kind, "N", axes, f, inflate, fallback_k, label),
        _param(kind, "K", axes, f, inflate, fallback_k, label),
        _gauss_markov(axes, f, rate), warnings)


def imu_model(doc: dict[str, Any], *, inflate: float = 1.0, fallback_k: str | None = None,
              created_utc: str = "", require: Sequence[str] = ("gyroscope", "accelerometer")
              ) -> ImuModel:
    """The export's content, from an ``analyze`` document.

    Parameters
    ----------
    doc : dict
        What :func:`imulog.cmd_analyze.analyze_report` returns (or ``analyze --json`` parsed),
        ideally with ``gauss_markov=True``. Its optional top-level ``checks`` list (each with a
        ``message``) becomes the export's validity warnings.
    inflate : float
        Factor ≥ 1 applied to every exported noise value (N and K), stated in the file.
    fallback_k : {None, "bound"}
        For a K that was not identified: refuse (None) or use its 95 % upper bound.
    created_utc : str
        Creation time written in the header (ISO 8601 UTC).
    require : sequence of str
        Sensor kinds that must be present (``gyroscope``, ``accelerometer``).

    Returns
    -------
    ImuModel
        Values in SI units: rad/s/√Hz, rad/s²/√Hz, m/s²/√Hz, m/s³/√Hz.

    Raises
    ------
    TermNotIdentified
        N or K of an axis was not identified (and, for K, no fallback applies).
    ExportError
        A required sensor is missing or appears twice, an axis unit is not a rate unit, or
        ``inflate`` < 1.
    """
    if not (math.isfinite(inflate) and inflate >= 1.0):
        raise ExportError(f"inflation factor must be a number >= 1, not {inflate!r}")
    if fallback_k not in (None, "bound"):
        raise ExportError(f"unknown K fallback {fallback_k!r} (the only one is 'bound')")
    groups: dict[tuple[Any, Any], list[dict[str, Any]]] = {}
    for a in doc.get("axes", []):
        groups.setdefault((a.get("sensor_id"), a.get("sensor")), []).append(a)
    found: dict[str, list[tuple[float, list[dict[str, Any]]]]] = {}
    for axes in groups.values():
        unit = axes[0].get("unit")
        if unit not in _SI:
            raise ExportError(f"axis unit {escape(str(unit))!r} is not a gyroscope's (rad/s, "
                              "deg/s) or an accelerometer's (m/s^2, g): export needs a "
                              "recording (or its analyze document)")
        kind, f = _SI[unit]
        found.setdefault(kind, []).append((f, axes))
    sensors: dict[str, SensorModel | None] = {}
    for kind in ("gyroscope", "accelerometer"):
        got = found.get(kind, [])
        if len(got) > 1:
            names = ", ".join(escape(str(ax[0].get("sensor"))) for _, ax in got)
            raise ExportError(f"{len(got)} {kind}s ({names}): export one of each with "
                              "analyze --sensor and merge, or record one of each")
        if not got and kind in require:
            raise ExportError(f"no {kind} in the document: the format needs both a gyroscope "
                              "and an accelerometer")
        sensors[kind] = (_sensor(kind, got[0][0], got[0][1], doc, inflate, fallback_k)
                         if got else None)
    checks = tuple((f"note: {c.get('message', c)}" if c.get("severity") == "note"
                    else str(c.get("message", c))) if isinstance(c, dict) else str(c)
                   for c in doc.get("checks", []) or [])
    per_axis = tuple(w for s in sensors.values() if s is not None
                     for w in (f"{s.kind} {s.label} {w}" for w in s.warnings))
    file = doc.get("file", "")
    rec = ", ".join(map(str, file)) if isinstance(file, list) else str(file)
    return ImuModel(rec, created_utc, f"imulog {__version__}", float(inflate), fallback_k,
                    sensors["gyroscope"], sensors["accelerometer"], checks + per_axis)


# ---------------------------------------------------------------------------------- rendering


def _num(v: float) -> str:
    """A real number both YAML 1.1 (PyYAML, Kalibr) and OpenCV FileStorage read as a float:
    mantissa with a decimal point, signed exponent (``1.234567e-04``)."""
    return f"{v:.6e}"


def _rate(v: float) -> str:
    """A rate in Hz with a decimal point (a float to every YAML reader)."""
    s = f"{v:.9g}"
    return s if ("." in s or "e" in s) else s + ".0"


def _g(v: float | None) -> str:
    return "unbounded" if v is None else f"{v:.4g}"


def _interval(p: tuple[float | None, float | None] | None) -> str:
    return "-" if p is None else f"[{_g(p[0])}, {_g(p[1])}]"


def _value_note(p: Param) -> str:
    """The trailing comment of a value line: unit, axis, source, inflation."""
    w = p.worst
    src = ("identified" if w.source == "identified" else
           f"95 % UPPER BOUND, {p.term} not identified (--fallback-k bound)")
    infl = f", x{p.inflate:g} inflated (--inflate)" if p.inflate != 1.0 else ""
    return f"[{p.unit}] worst axis {w.axis}, {src}{infl}"


def _header(m: ImuModel, title: str, convention: str) -> list[str]:
    """The comment block every YAML format starts with (after any ``%YAML`` directive)."""
    lines = [f"imulog export: {title}",
             f"recording: {escape(m.recording)}",
             f"created: {m.created_utc} by {m.tool}",
             f"values: {convention}; each the worst (largest) of the sensor's axes",
             (f"inflation: x{m.inflate:g} applied to every noise value below (--inflate "
              f"{m.inflate:g}); per-axis values are as measured") if m.inflate != 1.0
             else "inflation: none (values as measured)"]
    if m.fallback_k == "bound":
        lines.append("fallback: a K that was not identified is replaced by its one-sided 95 % "
                     "upper bound (--fallback-k bound)")
    for s in (m.gyroscope, m.accelerometer):
        if s is None:
            continue
        lines.append(f"{s.kind} {s.label}: {s.samples} samples over {s.record_s:.6g} s at "
                     f"{s.rate_hz:.9g} Hz")
        for p in (s.N, s.K):
            lines.append(f"  {p.term} ({_TERM_NAMES[p.term]}) [{p.unit}], 68 % / 95 % "
                         "intervals:")
            for v in p.axes:
                tag = "  <- worst" if v is p.worst else ""
                if v.identified:
                    lines.append(f"    {v.axis}: {_g(v.value)}  {_interval(v.ci68)} / "
                                 f"{_interval(v.ci95)}{tag}")
                else:
                    lines.append(f"    {v.axis}: not identified ({escape(v.reason)}); "
                                 f"95 % upper bound {_g(v.upper95)}"
                                 + (" used" if v.source == "upper95" else "") + tag)
        lines.extend(_gm_lines(s))
    lines.append("warnings:" if m.warnings else "warnings: none")
    lines.extend(f"  - {escape(w)}" for w in m.warnings)
    return [f"# {ln}" for ln in lines]


def _gm_lines(s: SensorModel) -> list[str]:
    head = (f"  bias model (first-order Gauss-Markov, analyze --gauss-markov), discrete at "
            f"{s.rate_hz:.9g} Hz:")
    if s.gauss_markov is None:
        return [f"{head} not computed (the analyze document has no Gauss-Markov fit)"]
    su = "rad/s" if s.kind == "gyroscope" else "m/s^2"
    out = [head]
    for g in s.gauss_markov:
        if not g.identified:
            out.append(f"    {g.axis}: not identified ({escape(g.reason)})")
            continue
        out.append(f"    {g.axis}: sigma {_g(g.sigma)} {su} 95 % {_interval(g.sigma_ci95)}, "
                   f"T_c {_g(g.tau_c_s)} s 95 % {_interval(g.tau_c_ci95)}; "
                   f"phi = exp(-dt/T_c) = {g.phi:.9g}, driving-noise variance "
                   f"sigma^2(1-phi^2) = {g.driving_variance:.6e} ({su})^2")
    return out


def _need(m: ImuModel) -> tuple[SensorModel, SensorModel]:
    if m.gyroscope is None or m.accelerometer is None:
        raise ExportError("the format needs both a gyroscope and an accelerometer")
    return m.gyroscope, m.accelerometer


def _kalibr_lines(m: ImuModel, topic: str, indent: str) -> list[str]:
    g, a = _need(m)
    rows = [("accelerometer_noise_density", a.N), ("accelerometer_random_walk", a.K),
            ("gyroscope_noise_density", g.N), ("gyroscope_random_walk", g.K)]
    out = [f"{indent}{k}: {_num(p.value)}  # {_value_note(p)}" for k, p in rows]
    out.append(f"{indent}rostopic: {topic}  # the IMU topic of your bag: check it")
    out.append(f"{indent}update_rate: {_rate(m.update_rate_hz)}  # [Hz] measured rate of the "
               "recording (Kalibr discretises with it)")
    return out


_CONT = ("continuous-time densities (noise density = analyze N in U*s^0.5 = U/sqrt(Hz), "
         "random walk = analyze K in U/s^0.5 = U/s/sqrt(Hz)); the tool discretises them")


def _kalibr(m: ImuModel, topic: str) -> str:
    return "\n".join([*_header(m, "Kalibr imu.yaml", _CONT), "",
                      *_kalibr_lines(m, topic, "")]) + "\n"


def _openvins(m: ImuModel, topic: str) -> str:
    eye = ["- [1.0, 0.0, 0.0]", "- [0.0, 1.0, 0.0]", "- [0.0, 0.0, 1.0]"]
    zero = ["- [0.0, 0.0, 0.0]"] * 3
    lines = ["%YAML:1.0", *_header(m, "OpenVINS kalibr_imu_chain.yaml", _CONT), "", "imu0:",
             "  T_i_b:  # IMU to body: identity (the IMU is the body frame)",
             "    - [1.0, 0.0, 0.0, 0.0]", "    - [0.0, 1.0, 0.0, 0.0]",
             "    - [0.0, 0.0, 1.0, 0.0]", "    - [0.0, 0.0, 0.0, 1.0]",
             *_kalibr_lines(m, topic, "  "),
             "  time_offset: 0.0",
             '  model: "kalibr"',
             "  # IMU intrinsics: none estimated here (identity = no correction); replace them",
             "  # with Kalibr's imu0 results (Tw: gyroscopes M, R_IMUtoGYRO: C_gyro_i, Ta:",
             "  # accelerometers M, Tg: gyroscopes A) if you have them",
             "  Tw:", *[f"    {r}" for r in eye], "  R_IMUtoGYRO:", *[f"    {r}" for r in eye],
             "  Ta:", *[f"    {r}" for r in eye], "  R_IMUtoACC:", *[f"    {r}" for r in eye],
             "  Tg:", *[f"    {r}" for r in zero]]
    return "\n".join(lines) + "\n"


def _orbslam3(m: ImuModel) -> str:
    g, a = _need(m)
    f = m.update_rate_hz
    rows = [("IMU.NoiseGyro", g.N), ("IMU.NoiseAcc", a.N), ("IMU.GyroWalk", g.K),
            ("IMU.AccWalk", a.K)]
    lines = ["%YAML:1.0", *_header(m, "ORB-SLAM3 IMU settings (merge into your camera "
                                      "settings file; add IMU.T_b_c1 / Tbc)", _CONT), "",
             *[f"{k}: {_num(p.value)}  # {_value_note(p)}" for k, p in rows],
             f"IMU.Frequency: {round(f)}  # [Hz] ORB-SLAM3 reads an integer; measured "
             f"{f:.9g} Hz"]
    return "\n".join(lines) + "\n"


def _vins(m: ImuModel, topic: str, units: str) -> str:
    g, a = _need(m)
    f = m.update_rate_hz
    if units == "discrete":
        conv = (f"discrete per-sample standard deviations at the update rate f = {f:.9g} Hz "
                "(VINS adds n^2*dt^2 per IMU step): acc_n, gyr_n = N*sqrt(f) [m/s^2, rad/s]; "
                "acc_w, gyr_w = K*sqrt(f) [m/s^3, rad/s^2]")
        s = math.sqrt(f)
        unit = {("gyroscope", "N"): "rad/s", ("accelerometer", "N"): "m/s^2",
                ("gyroscope", "K"): "rad/s^2", ("accelerometer", "K"): "m/s^3"}
    else:
        conv = ("continuous-time densities (--vins-units density): acc_n, gyr_n = N; "
                "acc_w, gyr_w = K, as Kalibr's")
        s = 1.0
        unit = UNITS
    rows = [("acc_n", a, a.N), ("gyr_n", g, g.N), ("acc_w", a, a.K), ("gyr_w", g, g.K)]
    lines = ["%YAML:1.0", *_header(m, "VINS-Mono / VINS-Fusion IMU parameters (merge into "
                                      "your config; keep its g_norm)", conv), "",
             "imu: 1",
             f'imu_topic: "{topic}"']
    for k, sm, p in rows:
        note = _value_note(p).split("] ", 1)[1]
        lines.append(f"{k}: {_num(p.value * s)}  # [{unit[(sm.kind, p.term)]}] {note}")
    return "\n".join(lines) + "\n"


def _json_param(p: Param) -> dict[str, Any]:
    return {"value": p.value, "unit": p.unit, "term": p.term, "axis": p.worst.axis,
            "source": p.worst.source, "measured": p.worst.value,
            "axes": {v.axis: {"value": v.value, "identified": v.identified, "source": v.source,
                              "ci68": v.ci68, "ci95": v.ci95, "upper95": v.upper95,
                              "reason": v.reason} for v in p.axes}}


def _json_sensor(s: SensorModel | None) -> dict[str, Any] | None:
    if s is None:
        return None
    su = "rad/s" if s.kind == "gyroscope" else "m/s^2"
    gm = None if s.gauss_markov is None else {
        g.axis: {"identified": g.identified, "reason": g.reason, "sigma": g.sigma,
                 "sigma_ci95": g.sigma_ci95, "tau_c_s": g.tau_c_s, "tau_c_ci95": g.tau_c_ci95,
                 "phi": g.phi, "driving_variance": g.driving_variance, "unit": su}
        for g in s.gauss_markov}
    return {"sensor": s.name, "chip": s.chip, "sensor_id": s.sensor_id, "rate_hz": s.rate_hz,
            "record_s": s.record_s, "samples": s.samples,
            "noise_density": _json_param(s.N), "random_walk": _json_param(s.K),
            "gauss_markov": gm}


def _json(m: ImuModel) -> str:
    doc = {"imulog_export": 1, "recording": m.recording, "created_utc": m.created_utc,
           "tool": m.tool, "inflate": m.inflate, "fallback_k": m.fallback_k,
           "update_rate_hz": m.update_rate_hz,
           "convention": "continuous-time: noise_density = analyze N (U/sqrt(Hz)), random_walk "
                         "= analyze K (U/s/sqrt(Hz)); value = worst axis x inflate; SI units",
           "gyroscope": _json_sensor(m.gyroscope),
           "accelerometer": _json_sensor(m.accelerometer),
           "warnings": list(m.warnings)}
    return json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n"


def render(m: ImuModel, fmt: str, *, topic: str = "/imu0", vins_units: str = "discrete") -> str:
    """One export format as text.

    Parameters
    ----------
    m : ImuModel
        From :func:`imu_model`.
    fmt : str
        One of :data:`FORMATS`.
    topic : str
        The IMU topic written for ``rostopic`` / ``imu_topic`` (a ROS name).
    vins_units : {"discrete", "density"}
        ``vins`` only: per-sample standard deviations (N·√f, K·√f) or the densities.

    Returns
    -------
    str
        The file's text (UTF-8 safe, ending with a newline).
    """
    if not valid_topic(topic):
        raise ExportError(f"topic {escape(topic)!r} is not a ROS name (letters, digits, _ "
                          "and /)")
    if vins_units not in ("discrete", "density"):
        raise ExportError(f"unknown VINS units {vins_units!r} (discrete or density)")
    if fmt == "kalibr":
        return _kalibr(m, topic)
    if fmt == "openvins":
        return _openvins(m, topic)
    if fmt == "orbslam3":
        return _orbslam3(m)
    if fmt == "vins":
        return _vins(m, topic, vins_units)
    if fmt == "json":
        return _json(m)
    raise ExportError(f"unknown format {fmt!r} (one of {', '.join(FORMATS)})")
