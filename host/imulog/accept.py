"""Board acceptance: probe and self-test, a static capture, its analysis, each limit checked.

Every step goes through the unmodified ``imulogd`` (one chip driver: the one that records):
``imulogd --self-test --json`` probes the chips (WHO_AM_I) and runs their self-test, then
``imulogd --duration D`` makes the capture. The capture is analysed with the host's own code,
:func:`imulog.cmd_jitter.jitter_report` (the fitted sample rate, losses: :mod:`imulog.jitter`) and
:func:`imulog.cmd_analyze.analyze_report` (bias, noise terms and validity warnings:
:mod:`imulog.analysis`, :mod:`imulog.validity`). The limits of the spec (:mod:`imulog.acceptspec`)
are checked by the functions of :data:`CHECKS`, one table entry per kind of check.

Outcomes: each check is PASS, FAIL or SKIP (not made because an earlier step failed, which has
itself failed the board). The verdict is PASS when every check passed (exit 0), FAIL otherwise
(exit 1), and COULD NOT TEST (exit 2, :class:`CouldNotTest`) when the fixture, not the board, is
at fault: no bus, no chip answering at all, no imulogd, a capture that could not be made. The
rules are in docs/accept.md.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import re
import shutil
import subprocess
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from . import __version__
from .acceptspec import SensorSpec, Spec
from .safe import json_safe

__all__ = ["CHECKS", "EXIT_COULD_NOT_TEST", "EXIT_FAIL", "EXIT_PASS", "AcceptRun", "CheckResult",
           "CouldNotTest", "Evidence", "check_all", "find_imulogd", "junit_xml", "report_doc",
           "reserve_stem", "run_accept", "serial_or_time"]

EXIT_PASS, EXIT_FAIL, EXIT_COULD_NOT_TEST = 0, 1, 2
REPORT_FORMAT = "imulog-accept"
REPORT_VERSION = 1
#: imulogd exit codes of --self-test that come with a report (ok, bus/chip failure, failed axis).
SELFTEST_EXITS = (0, 3, 6)
AXES = ("x", "y", "z")
_SERIAL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


class CouldNotTest(Exception):
    """The board could not be tested for a fixture reason (exit 2); the message says which."""


@dataclass(frozen=True)
class CheckResult:
    """One checked limit.

    ``value`` is the measured value in ``unit`` (None when there is none), ``limit`` the limit
    as text (``0.035``, ``-3.125..3.125``, ``0xD7``), ``op`` the comparison that holds (``<=``,
    ``>``, ``in``, ``outside``, ``==``, ``!=``), ``message`` the reason of a FAIL or SKIP, or a
    detail (an interval, an upper bound).
    """

    name: str
    status: str            #: PASS, FAIL, SKIP
    value: float | int | None = None
    text: str = ""         #: the value as printed
    op: str = ""
    limit: str = ""
    unit: str = ""
    message: str = ""

    def line(self) -> str:
        """``PASS gyro.noise_density.x 0.0250 <= 0.035 deg/s/√Hz``, plus ``(message)``."""
        words = [self.status, self.name, self.text, self.op, self.limit, self.unit]
        out = " ".join(w for w in words if w)
        return f"{out} ({self.message})" if self.message else out


@dataclass
class Evidence:
    """What the steps produced, for the checks. A missing part comes with its reason."""

    spec: Spec
    selftest: dict[str, Any]                       #: imulogd --self-test --json document
    capture_skipped: str | None = None             #: why no capture was made
    jitter: dict[str, dict[str, Any]] = field(default_factory=dict)   #: per sensor name
    analysis: dict[str, dict[str, Any]] = field(default_factory=dict)  #: per sensor name
    analysis_error: dict[str, str] = field(default_factory=dict)      #: per sensor name

    def chip(self, s: SensorSpec) -> dict[str, Any]:
        return next(c for c in self.selftest["chips"] if c["sensor"] == s.name)

    def capture_missing(self, s: SensorSpec) -> CheckResult | None:
        """None when the capture's analysis of ``s`` is there, else the check's outcome
        without it: SKIP when no capture was made, FAIL when its analysis failed."""
        if self.capture_skipped:
            return CheckResult("", "SKIP", message=self.capture_skipped)
        if s.name in self.analysis_error:
            return CheckResult("", "FAIL", message=self.analysis_error[s.name])
        return None


# ---- the checks: each takes a sensor's spec and the evidence, returns its results ----

CheckFn = Callable[[SensorSpec, Evidence], list[CheckResult]]


def _num(v: float, digits: int = 4) -> str:
    """``digits`` significant digits; whole numbers from 1000 up without an exponent."""
    return f"{v:.0f}" if 1e3 <= abs(v) < 1e9 else f"{v:.{digits}g}"


def _hex(v: int | None) -> str:
    return "none" if v is None else f"0x{v:02X}"


def _ceiling(name: str, value: float, limit: float, unit: str, message: str = ""
             ) -> CheckResult:
    ok = value <= limit
    return CheckResult(name, "PASS" if ok else "FAIL", value, _num(value), "<=" if ok else ">",
                       _num(limit), unit, message)


def _floor(name: str, value: float, limit: float, unit: str, message: str = "") -> CheckResult:
    ok = value >= limit
    return CheckResult(name, "PASS" if ok else "FAIL", value, _num(value), ">=" if ok else "<",
                       _num(limit), unit, message)


def _in_range(name: str, value: float, lo: float, hi: float, unit: str, message: str = ""
              ) -> CheckResult:
    ok = lo <= value <= hi
    return CheckResult(name, "PASS" if ok else "FAIL", value, f"{value:+.4g}",
                       "in" if ok else "outside", f"{_num(lo)}..{_num(hi)}", unit, message)


def _renamed(r: CheckResult, name: str) -> CheckResult:
    return CheckResult(name, r.status, r.value, r.text, r.op, r.limit, r.unit, r.message)


def check_who_am_i(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
    """The chip answers and its WHO_AM_I is the spec's."""
    c = ev.chip(s)
    read = c["who_am_i"]["read"]
    name = f"{s.name}.who_am_i"
    if read is None:
        return [CheckResult(name, "FAIL", None, "none", "!=", _hex(s.who_am_i),
                            message=c["error"] or f"{c['part']}: WHO_AM_I not read")]
    ok = read == s.who_am_i
    return [CheckResult(name, "PASS" if ok else "FAIL", read, _hex(read), "==" if ok else "!=",
                        _hex(s.who_am_i), message="" if ok or not c["error"] else c["error"])]


def check_self_test(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
    """Each axis's self-test deflection inside the spec's band (default: the daemon's)."""
    c = ev.chip(s)
    unit = s.part.unit
    if c["status"] in ("absent", "wrong_who_am_i", "error"):
        st = "FAIL" if c["status"] == "error" else "SKIP"
        why = c["error"] if st == "FAIL" else f"not made: {c['error']}"
        return [CheckResult(f"{s.name}.self_test.{a}", st, message=why) for a in AXES]
    out = []
    for i, ax in enumerate(c["axes"]):
        rng = s.self_test_range
        lo, hi = (ax["lo"], ax["hi"]) if rng is None else (rng.lo[i], rng.hi[i])
        out.append(_in_range(f"{s.name}.self_test.{AXES[i]}", ax["deflection"], lo, hi, unit))
    return out


_GRAVITY = {"+x": (1.0, 0, 0), "-x": (-1.0, 0, 0), "+y": (0, 1.0, 0), "-y": (0, -1.0, 0),
            "+z": (0, 0, 1.0), "-z": (0, 0, -1.0)}


def check_bias(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
    """The capture's mean per axis inside the bias range; for the accelerometer after taking
    away the 1 g of gravity along the spec's ``gravity_axis``."""
    if s.bias_range is None:
        return []
    if (miss := ev.capture_missing(s)) is not None:
        return [_renamed(miss, f"{s.name}.bias.{a}") for a in AXES]
    g = _GRAVITY[s.gravity_axis] if s.gravity_axis else (0.0, 0.0, 0.0)
    out = []
    for i, ax in enumerate(ev.analysis[s.name]["axes"]):
        mean = ax["bias"]["value"]
        name = f"{s.name}.bias.{AXES[i]}"
        if mean is None:
            out.append(CheckResult(name, "FAIL", message="no mean: the axis has no samples"))
            continue
        note = f"mean {mean:+.4g} {s.part.unit} less {s.gravity_axis} gravity" if g[i] else ""
        out.append(_in_range(name, mean - g[i], s.bias_range.lo[i], s.bias_range.hi[i],
                             s.part.unit, note))
    return out


def _term_check(term: str, what: str, attr: str, floor: bool = False) -> CheckFn:
    """A check of noise term ``term`` (N or B) of each axis against the spec's ``attr``.

    A ceiling passes on an identified value at or below it, or, for a term not identified, on
    its stated 95 % upper bound at or below it; a term with neither is a check that could not
    be made, and fails the board. A floor passes only on an identified value at or above it; a
    95 % upper bound below the floor fails it too.
    """
    def check(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
        limit = getattr(s, attr)
        if limit is None:
            return []
        if (miss := ev.capture_missing(s)) is not None:
            return [_renamed(miss, f"{s.name}.{what}.{a}") for a in AXES]
        out = []
        for i, ax in enumerate(ev.analysis[s.name]["axes"]):
            t = ax["terms"][term]
            unit = f"{s.part.unit}/√Hz" if term == "N" else s.part.unit
            name = f"{s.name}.{what}.{AXES[i]}"
            cmp = _floor if floor else _ceiling
            if t["identified"] and t["value"] is not None:
                ci = t["ci95"]
                note = f"95 % {_num(ci[0])}..{_num(ci[1])}" if ci and None not in ci else ""
                out.append(cmp(name, t["value"], limit, unit, note))
            elif t.get("upper95") is not None and (not floor or t["upper95"] < limit):
                up = t["upper95"]
                why = "" if cmp(name, up, limit, unit).status == "PASS" else f"; {t['reason']}"
                out.append(cmp(name, up, limit, unit,
                               f"not identified: its 95 % upper bound{why}"))
            else:
                out.append(CheckResult(name, "FAIL", None, "not identified", "", "", unit,
                                       f"{term} could not be measured, so the limit "
                                       f"{_num(limit)} cannot pass: {t['reason']}"))
        return out

    return check


def check_rate_error(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
    """|sample-rate error| + its uncertainty (a bound: jitter's fit) at or below the ceiling."""
    if s.rate_error_max_ppm is None:
        return []
    name = f"{s.name}.rate_error"
    if (miss := ev.capture_missing(s)) is not None:
        return [_renamed(miss, name)]
    j = ev.jitter[s.name]
    ppm, unc = j["rate_error_ppm"], j["rate_uncertainty_ppm"]
    if ppm is None or unc is None:
        return [CheckResult(name, "FAIL", None, "not measured", "", _num(s.rate_error_max_ppm),
                            "ppm", "the capture gave no rate fit")]
    r = _ceiling(name, abs(ppm) + unc, s.rate_error_max_ppm, "ppm",
                 f"|{ppm:+.1f}| + {unc:.2g} ppm uncertainty; measured "
                 f"{j['rate_measured_hz']:.6f} Hz for {j['rate_nominal_hz']:g} Hz")
    return [r]


def check_lost_samples(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
    """Samples missing by sequence number (GAP records included: jitter's ``dropped``) at most
    the spec's ``lost_samples_max``."""
    name = f"{s.name}.lost_samples"
    if (miss := ev.capture_missing(s)) is not None:
        return [_renamed(miss, name)]
    j = ev.jitter[s.name]
    lost = int(j["dropped"])
    r = _ceiling(name, lost, ev.spec.capture.lost_samples_max, "samples",
                 f"{j['samples']} recorded, {j['gap_records']['count']} GAP record(s)")
    return [CheckResult(r.name, r.status, lost, str(lost), r.op, r.limit, r.unit, r.message)]


def check_validity(s: SensorSpec, ev: Evidence) -> list[CheckResult]:
    """No validity warning (stuck output, saturation, motion, steps, gaps...) on the sensor,
    unless the spec says ``validity = "ignore"``."""
    if ev.spec.capture.validity == "ignore":
        return []
    name = f"{s.name}.validity"
    if (miss := ev.capture_missing(s)) is not None:
        return [_renamed(miss, name)]
    warned = [c for c in ev.analysis[s.name]["checks"]
              if c.get("severity", "warning") == "warning" and c.get("sensor") == s.name]
    if not warned:
        return [CheckResult(name, "PASS", 0, "0", "==", "0", "warnings")]
    kinds = ", ".join(sorted({f"{c['check']}" + (f" {c['axis']}" if c.get("axis") else "")
                              for c in warned}))
    return [CheckResult(name, "FAIL", len(warned), str(len(warned)), "!=", "0", "warnings",
                        f"{kinds}: {warned[0]['message']}")]


#: Every kind of check, in report order: (name, function).
CHECKS: tuple[tuple[str, CheckFn], ...] = (
    ("who_am_i", check_who_am_i),
    ("self_test", check_self_test),
    ("bias", check_bias),
    ("noise_density", _term_check("N", "noise_density", "noise_density_max")),
    ("noise_floor", _term_check("N", "noise_floor", "noise_density_min", floor=True)),
    ("bias_instability", _term_check("B", "bias_instability", "bias_instability_max")),
    ("rate_error", check_rate_error),
    ("lost_samples", check_lost_samples),
    ("validity", check_validity),
)


def check_all(ev: Evidence) -> list[CheckResult]:
    """Every check of :data:`CHECKS` for every sensor of the spec, sensor by sensor."""
    return [r for s in ev.spec.sensors for _, fn in CHECKS for r in fn(s, ev)]


# ---- the steps ----

def find_imulogd(explicit: str | None) -> str:
    """The imulogd to run: ``explicit`` (``--imulogd PATH``), else the repository build next to
    this package (``firmware/build/imulogd``), else ``imulogd`` on PATH.

    Raises
    ------
    CouldNotTest
        None of them is an executable file.
    """
    if explicit is not None:
        if os.path.isfile(explicit) and os.access(explicit, os.X_OK):
            return explicit
        raise CouldNotTest(f"--imulogd {explicit}: not an executable file")
    build = Path(__file__).resolve().parents[2] / "firmware" / "build" / "imulogd"
    if build.is_file() and os.access(build, os.X_OK):
        return str(build)
    found = shutil.which("imulogd")
    if found:
        return found
    raise CouldNotTest(f"imulogd not found (not at {build}, not on PATH): build it with "
                       f"'make' or give --imulogd PATH")


def _chip_args(spec: Spec, bus: str | None) -> list[str]:
    args = ["--sensors", ",".join(s.name for s in spec.sensors),
            "--rate", f"{spec.capture.rate_hz:g}"]
    for s in spec.sensors:
        args += [f"--{s.name}-addr", f"0x{s.address:02X}"]
    return args + (["--bus", bus] if bus is not None else [])


def _last_line(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[-1] if lines else "no message"


def run_self_test(imulogd: str, spec: Spec, bus: str | None) -> dict[str, Any]:
    """``imulogd --self-test --json``: its report (docs/config.md §6).

    Raises
    ------
    CouldNotTest
        imulogd did not give a report, the bus could not be opened, or no chip answered.
    """
    cmd = [imulogd, "--self-test", "--json", *_chip_args(spec, bus)]
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    try:
        doc = json.loads(p.stdout) if p.returncode in SELFTEST_EXITS else None
    except json.JSONDecodeError:
        doc = None
    if not isinstance(doc, dict) or doc.get("format") != "imulogd-self-test":
        raise CouldNotTest(f"imulogd --self-test gave no report (exit {p.returncode}): "
                           f"{_last_line(p.stderr)}")
    if doc.get("bus_error"):
        raise CouldNotTest(f"bus: {doc['bus_error']}")
    if all(c["status"] == "absent" for c in doc["chips"]):
        raise CouldNotTest(f"no board on {doc['bus']}: "
                           + "; ".join(c["error"] for c in doc["chips"]))
    return doc


def run_capture(imulogd: str, spec: Spec, bus: str | None, out: Path) -> None:
    """The static capture into ``out`` (a new file).

    Raises
    ------
    CouldNotTest
        imulogd failed (its message).
    """
    ranges = [a for s in spec.sensors for a in (f"--{s.name}-range", f"{s.capture_range:g}")]
    cmd = [imulogd, *_chip_args(spec, bus), *ranges, "--duration",
           f"{spec.capture.duration_s:g}", "--quiet", "--out", str(out)]
    if spec.capture.mode:
        cmd += ["--mode", spec.capture.mode]
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise CouldNotTest(f"capture failed (imulogd exit {p.returncode}): "
                           f"{_last_line(p.stderr)}")


def analyse_capture(ev: Evidence, rec: Path) -> None:
    """The capture's jitter report and, per sensor, its analysis in the part's unit; a
    sensor whose analysis fails gets the reason in ``ev.analysis_error``."""
    from .cmd_analyze import analyze_report
    from .cmd_jitter import jitter_report

    try:
        jit = jitter_report(str(rec))
    except (OSError, ValueError) as e:  # RecordingError, SeriesError are ValueErrors
        raise CouldNotTest(f"{rec}: the capture cannot be read: {e}") from None
    ev.jitter = {s["name"]: s for s in jit["sensors"]}
    for s in ev.spec.sensors:
        if s.name not in ev.jitter:
            ev.analysis_error[s.name] = f"the capture has no {s.name} data"
            continue
        try:
            ev.analysis[s.name] = analyze_report(str(rec), sensor=s.name, unit=s.part.unit)
        except (ValueError, ArithmeticError) as e:
            ev.analysis_error[s.name] = f"analysis failed: {e}"


@dataclass
class AcceptRun:
    """One run of ``imulog accept``: its outcome and what the reports need."""

    spec: Spec
    stem: Path                         #: DIR/<serial-or-time>, reserved
    serial: str | None
    started_utc: str
    imulogd: str | None = None
    bus: str | None = None
    results: list[CheckResult] = field(default_factory=list)
    error: str | None = None           #: set: could not test
    evidence: Evidence | None = None
    recording: Path | None = None
    elapsed_s: float = 0.0

    @property
    def exit_status(self) -> int:
        if self.error is not None:
            return EXIT_COULD_NOT_TEST
        return EXIT_PASS if all(r.status == "PASS" for r in self.results) else EXIT_FAIL

    @property
    def verdict(self) -> str:
        return {EXIT_PASS: "PASS", EXIT_FAIL: "FAIL"}.get(self.exit_status, "COULD NOT TEST")


def run_accept(run: AcceptRun, imulogd_path: str | None,
               say: Callable[[str], None] = lambda _: None) -> AcceptRun:
    """Probe and self-test, capture, analyse, check: fills ``run`` (its results, or its
    error when the board could not be tested). ``say`` gets a line per step (progress)."""
    t0 = time.monotonic()
    try:
        run.imulogd = find_imulogd(imulogd_path)
        say(f"self-test ({run.imulogd})")
        ev = Evidence(run.spec, run_self_test(run.imulogd, run.spec, run.bus))
        run.evidence = ev
        down = [c for c in ev.selftest["chips"] if c["status"] in ("absent", "wrong_who_am_i",
                                                                   "error")]
        if down:
            ev.capture_skipped = "not made: no capture without every chip (" + "; ".join(
                f"{c['part']} {c['status']}" for c in down) + ")"
        else:
            rec = run.stem.with_suffix(".imlog")
            say(f"capture {run.spec.capture.duration_s:g} s at {run.spec.capture.rate_hz:g} Hz "
                f"into {rec}")
            run_capture(run.imulogd, run.spec, run.bus, rec)
            run.recording = rec
            say("analysis")
            analyse_capture(ev, rec)
        run.results = check_all(ev)
    except CouldNotTest as e:
        run.error = str(e)
    run.elapsed_s = time.monotonic() - t0
    return run


# ---- the reports ----

def reserve_stem(out_dir: Path, name: str) -> Path:
    """A stem DIR/NAME (or NAME-1, NAME-2, ...) whose .json, .xml and .imlog are all new; the
    .json is created empty (O_EXCL) to hold the name against a concurrent run."""
    for k in range(10000):
        stem = out_dir / (name if k == 0 else f"{name}-{k}")
        if any(os.path.lexists(stem.with_suffix(x)) for x in (".xml", ".imlog")):
            continue
        try:
            fd = os.open(stem.with_suffix(".json"), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        os.close(fd)
        return stem
    raise CouldNotTest(f"{out_dir}: no free report name for {name}")


def serial_or_time(serial: str | None, now: dt.datetime) -> str:
    """The report name: the board's serial (checked: letters, digits, '.', '_', '-'), else
    the UTC time ``YYYYMMDDTHHMMSSZ``.

    Raises
    ------
    ValueError
        The serial cannot be a file name.
    """
    if serial is None:
        return now.strftime("%Y%m%dT%H%M%SZ")
    if not _SERIAL.match(serial):
        raise ValueError(f"--serial-number '{serial}': use 1..64 letters, digits, '.', '_' or "
                         f"'-', starting with a letter or digit (it names the report files)")
    return serial


def _analysis_summary(doc: dict[str, Any]) -> dict[str, Any]:
    """What the report keeps of an analysis: per axis the bias and the N and B terms, and the
    validity checks."""
    return {"axes": [{"name": a["name"], "unit": a["unit"], "samples_used": a["samples_used"],
                      "record_s": a["record_s"], "bias": a["bias"],
                      "terms": {k: a["terms"][k] for k in ("N", "B")}} for a in doc["axes"]],
            "checks": doc["checks"]}


def report_doc(run: AcceptRun) -> dict[str, Any]:
    """The JSON report (fields in docs/accept.md)."""
    ev = run.evidence
    return json_safe({
        "format": REPORT_FORMAT, "version": REPORT_VERSION, "imulog": __version__,
        "verdict": run.verdict, "exit_status": run.exit_status, "error": run.error,
        "serial": run.serial, "started_utc": run.started_utc, "elapsed_s": run.elapsed_s,
        "spec": run.spec.path, "board": run.spec.board, "bus": run.bus, "imulogd": run.imulogd,
        "recording": run.recording.name if run.recording else None,
        "checks": [asdict(r) for r in run.results],
        "self_test": ev.selftest if ev else None,
        "capture_skipped": ev.capture_skipped if ev else None,
        "jitter": ev.jitter if ev else None,
        "analysis": {k: _analysis_summary(v) for k, v in ev.analysis.items()} if ev else None,
        "analysis_errors": ev.analysis_error if ev else None,
    })


def junit_xml(run: AcceptRun, results: Sequence[CheckResult] | None = None) -> str:
    """A JUnit XML document: one testsuite, one testcase per check (FAIL: a ``failure`` with
    the check's line as message; SKIP: ``skipped``); a run that could not test is one testcase
    ``accept`` with an ``error``."""
    results = run.results if results is None else results
    name = f"imulog accept {run.stem.name}"
    suites = ET.Element("testsuites", name=name)
    fails = sum(r.status == "FAIL" for r in results)
    skips = sum(r.status == "SKIP" for r in results)
    suite = ET.SubElement(suites, "testsuite", name=name, timestamp=run.started_utc,
                          time=f"{run.elapsed_s:.3f}")
    props = ET.SubElement(suite, "properties")
    for k, v in (("spec", run.spec.path), ("board", run.spec.board), ("serial", run.serial),
                 ("verdict", run.verdict)):
        if v is not None:
            ET.SubElement(props, "property", name=k, value=str(v))
    if run.error is not None:
        tc = ET.SubElement(suite, "testcase", classname="imulog.accept", name="accept", time="0")
        ET.SubElement(tc, "error", message=run.error, type="CouldNotTest").text = run.error
        counts = {"tests": "1", "failures": "0", "errors": "1", "skipped": "0"}
    else:
        for r in results:
            tc = ET.SubElement(suite, "testcase", classname=f"imulog.accept.{r.name.split('.')[0]}",
                               name=r.name, time="0")
            if r.status == "FAIL":
                ET.SubElement(tc, "failure", message=r.line(), type="limit").text = r.line()
            elif r.status == "SKIP":
                ET.SubElement(tc, "skipped", message=r.message)
            else:
                ET.SubElement(tc, "system-out").text = r.line()
        counts = {"tests": str(len(results)), "failures": str(fails), "errors": "0",
                  "skipped": str(skips)}
    suite.attrib.update(counts)
    suites.attrib.update({k: counts[k] for k in ("tests", "failures", "errors")})
    ET.indent(suites)
    return ET.tostring(suites, encoding="unicode", xml_declaration=True) + "\n"
