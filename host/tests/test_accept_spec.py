"""``imulog accept`` without hardware or simulator: the spec's parsing and its errors (key and
line), the key-line finder, each check function on made-up evidence, the verdict, the report
names, the JUnit document."""

from __future__ import annotations

import datetime as dt
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from imulog import accept as A
from imulog.acceptspec import FIELDS, KeyLines, SpecError, load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "board-spec.toml"

MINIMAL = """\
[capture]
duration_s = 10
rate_hz = 200

[gyro]
noise_density_max_dps_rthz = 0.035
"""


def err(text: str) -> str:
    with pytest.raises(SpecError) as e:
        parse_spec(text, "s.toml")
    return str(e.value)


# ---- the spec ----

def test_the_example_spec_parses() -> None:
    spec = load_spec(str(EXAMPLE))
    assert spec.capture.duration_s == 60 and spec.capture.rate_hz == 200
    assert spec.capture.validity == "ignore" and spec.capture.lost_samples_max == 0
    gyro, accel = spec.sensors
    assert (gyro.name, gyro.address, gyro.who_am_i) == ("gyro", 0x21, 0xD7)
    assert gyro.bias_range is not None and gyro.bias_range.lo == (-3.125,) * 3
    assert gyro.noise_density_max == 0.035 and gyro.noise_density_min == 0.005
    assert gyro.self_test_range is None and gyro.gravity_axis is None
    assert (accel.address, accel.who_am_i, accel.gravity_axis) == (0x1D, 0x1A, "+z")
    assert accel.noise_density_max == pytest.approx(1.4e-4)
    assert spec.board == "FXAS21002C + MMA8451Q IMU board"


def test_defaults_of_a_minimal_spec() -> None:
    spec = parse_spec(MINIMAL)
    (g,) = spec.sensors
    assert (g.address, g.who_am_i, g.bias_range, g.rate_error_max_ppm) == (0x21, 0xD7, None, None)
    assert spec.capture.mode is None and spec.capture.validity == "fail"
    assert spec.board is None and g.capture_range == 250  # imulogd's default full scale
    assert parse_spec(MINIMAL + "range_dps = 2000\n").sensors[0].capture_range == 2000


def test_per_axis_ranges() -> None:
    spec = parse_spec(MINIMAL + "self_test_range_dps = [[50, 80], [40, 90], [60.5, 70]]\n")
    r = spec.sensors[0].self_test_range
    assert r is not None and r.lo == (50, 40, 60.5) and r.hi == (80, 90, 70)


@pytest.mark.parametrize(("extra", "message"), [
    ("bias_range_dps = [1]\n",
     "s.toml:7: gyro.bias_range_dps: expected [lo, hi] or three [lo, hi] pairs (x, y, z)"),
    ("bias_range_dps = [[1, 2], [1, 2]]\n",
     "s.toml:7: gyro.bias_range_dps: expected [lo, hi] or three [lo, hi] pairs (x, y, z)"),
    ("bias_range_dps = [2, 1]\n", "s.toml:7: gyro.bias_range_dps: lo 2 is above hi 1"),
    ("bias_range_dps = 3\n",
     "s.toml:7: gyro.bias_range_dps: expected [lo, hi] or three [lo, hi] pairs (x, y, z), got 3"),
    ("who_am_i = 256\n", "s.toml:7: gyro.who_am_i: 256 is out of range 0..255"),
    ("who_am_i = \"0xD7\"\n", 's.toml:7: gyro.who_am_i: expected an integer, got "0xD7"'),
    ("address = 0x1D\n", "s.toml:7: gyro.address: 0x1D is not one of 0x20, 0x21"),
    ("address = true\n", "s.toml:7: gyro.address: true is not one of 0x20, 0x21"),
    ("rate_error_max_ppm = 0\n",
     "s.toml:7: gyro.rate_error_max_ppm: 0 is out of range (0, 100000]"),
    ("rate_error_max_ppm = true\n",
     "s.toml:7: gyro.rate_error_max_ppm: expected a number, got true"),
    ("rate_error_max_ppm = nan\n",
     "s.toml:7: gyro.rate_error_max_ppm: nan is out of range (0, 100000]"),
    ("gravity_axis = \"+z\"\n",
     "s.toml:7: gyro.gravity_axis: unknown key (keys of [gyro]: address, who_am_i, range_dps, "
     "self_test_range_dps, bias_range_dps, noise_density_max_dps_rthz, "
     "noise_density_min_dps_rthz, bias_instability_max_dps, rate_error_max_ppm)"),
    ("[gyro.x]\nlimit = 1\n", "s.toml:7: gyro.x: unknown key"),
    ("[motor]\nrpm = 3\n", "s.toml:7: motor: unknown section (sections: board, capture, gyro, "
                           "accel)"),
    ("[accel]\ngravity_axis = \"z\"\n",
     's.toml:8: accel.gravity_axis: "z" is not one of +x, -x, +y, -y, +z, -z'),
    ("[accel]\nbias_range_dps = [0, 1]\n", "s.toml:8: accel.bias_range_dps: unknown key"),
    ("range_dps = 300\n", "s.toml:7: gyro.range_dps: 300 is not one of 250, 500, 1000, 2000"),
    ("range_dps = 250.0\n",
     "s.toml:7: gyro.range_dps: 250.0 is not one of 250, 500, 1000, 2000"),
    ("[accel]\nrange_g = 16\n", "s.toml:8: accel.range_g: 16 is not one of 2, 4, 8"),
])
def test_bad_values_name_key_and_line(extra: str, message: str) -> None:
    assert err(MINIMAL + extra).startswith(message)


@pytest.mark.parametrize(("text", "message"), [
    ("[capture]\nrate_hz = 300\nduration_s = 1\n[gyro]\n",
     "s.toml:2: capture.rate_hz: 300 is not an imulogd rate (800, 400, 200, 100, 50, 12.5 Hz)"),
    ("[capture]\nrate_hz = 200\nduration_s = 0\n[gyro]\n",
     "s.toml:3: capture.duration_s: 0 is out of range (0, 3600]"),
    ("[capture]\nrate_hz = 200\nduration_s = 1\nmode = \"dma\"\n[gyro]\n",
     's.toml:4: capture.mode: "dma" is not one of timer, drdy, fifo'),
    ("[capture]\nrate_hz = 200\nduration_s = 1\nvalidity = false\n[gyro]\n",
     "s.toml:4: capture.validity: false is not one of fail, ignore"),
    ("[capture]\nrate_hz = 200\n[gyro]\n",
     "s.toml:1: capture: missing required key capture.duration_s"),
    ("[gyro]\n", "s.toml: capture: missing required key capture.duration_s"),
    ("[capture]\nrate_hz = 200\nduration_s = 1\n",
     "s.toml: no sensor to test: give a [gyro] or [accel] section (or both)"),
    ("capture = 3\n", "s.toml:1: capture: expected a [capture] table, got 3"),
    ("[board]\nname = \"\"\n", "s.toml:2: board.name: expected a non-empty string"),
    ("[capture]\nrate_hz = 200\nduration_s = \n",
     "s.toml:3: invalid TOML: Invalid value (column 14)"),
    ("[capture]\nrate_hz = 200\nrate_hz = 100\n", "s.toml:3: invalid TOML: "),
])
def test_section_errors(text: str, message: str) -> None:
    assert err(text).startswith(message)


def test_a_key_in_dotted_form_is_found_on_its_line() -> None:
    text = MINIMAL + "\n[accel]\n'who_am_i' = 0x1A\n\"gyro\".x = 1\n"
    assert err(text).startswith("s.toml:10: accel.gyro: unknown key")
    assert err('gyro.who_am_i = "x"\n' + MINIMAL.replace("[gyro]\n", "")).startswith(
        's.toml:1: gyro.who_am_i: expected an integer, got "x"')


def test_key_lines() -> None:
    kl = KeyLines("a = 1\n[t]\n  b.c = 2  # x\n[ 'q r' ]\n\"k\" = 3\n[[arr]]\nz=1\n")
    assert kl.line("a") == 1 and kl.line("t") == 2 and kl.line("t.b.c") == 3
    assert kl.line("t.b") == 3  # the table a dotted key makes
    assert kl.line("q r.k") == 5 and kl.line("arr.z") == 7
    assert kl.line("t.missing") == 2 and kl.line("nothing") is None


def test_load_spec_file_errors(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match=r"nope\.toml: cannot read the spec: No such file"):
        load_spec(str(tmp_path / "nope.toml"))
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"[board]\nname = \"\xe9\"\n")
    with pytest.raises(SpecError, match=r"latin1\.toml: the spec is not UTF-8 text"):
        load_spec(str(bad))


def test_every_field_has_a_unit_or_is_unitless_by_name() -> None:
    for f in FIELDS:
        if f.key.endswith(("_dps", "_g", "_rthz", "_ppm", "_s", "_hz")):
            assert f.unit, f.key
        assert f.doc, f.key


# ---- the checks on made-up evidence ----

def chip(sensor: str, status: str = "passed", read: int | None = None,
         defl: float = 64.0, error: str | None = None) -> dict[str, Any]:
    """A chip of an imulogd --self-test --json report; bands 50..80 dps or 0.05..1.5 g."""
    part, who = ("FXAS21002C", 0xD7) if sensor == "gyro" else ("MMA8451Q", 0x1A)
    lo, hi = (50.0, 80.0) if sensor == "gyro" else (0.05, 1.5)
    return {"sensor": sensor, "part": part, "status": status, "error": error,
            "who_am_i": {"register": 12, "read": who if read is None and status != "absent"
                         else read, "expected": who},
            "axes": [{"axis": a, "deflection": defl, "lo": lo, "hi": hi} for a in "xyz"]}


def term(value: float | None, upper: float | None = None, ci: tuple[float, float] = (0, 1)
         ) -> dict[str, Any]:
    ok = value is not None
    return {"value": value, "identified": ok, "upper95": None if ok else upper,
            "ci95": list(ci) if ok else None, "reason": "why not"}


def axes(bias: tuple[float, float, float], n: dict[str, Any], b: dict[str, Any]
         ) -> dict[str, Any]:
    return {"axes": [{"name": a, "bias": {"value": bias[i]}, "terms": {"N": n, "B": b}}
                     for i, a in enumerate("xyz")], "checks": []}


def jit(ppm: float | None = 100.0, unc: float | None = 1.0, dropped: int = 0) -> dict[str, Any]:
    return {"rate_error_ppm": ppm, "rate_uncertainty_ppm": unc, "rate_measured_hz": 200.02,
            "rate_nominal_hz": 200.0, "dropped": dropped, "samples": 12000,
            "gap_records": {"count": 0, "samples": 0}}


SPEC = MINIMAL + """\
bias_range_dps = [-1, 1]
noise_density_min_dps_rthz = 0.005
bias_instability_max_dps = 0.05
rate_error_max_ppm = 500

[accel]
bias_range_g = [-0.02, 0.02]
gravity_axis = "-y"
"""


def evidence(**kw: Any) -> A.Evidence:
    spec = parse_spec(SPEC)
    ev = A.Evidence(spec, {"chips": [kw.pop("gyro_chip", chip("gyro")),
                                     kw.pop("accel_chip", chip("accel", defl=0.1))]})
    ev.jitter = {"gyro": kw.pop("gyro_jit", jit()), "accel": jit()}
    ev.analysis = {"gyro": kw.pop("gyro_an", axes((0.1, -0.2, 0.3), term(0.025), term(None, 0.01))),
                   "accel": kw.pop("accel_an", axes((0.0, -0.99, 0.01), term(1e-4), term(3e-5)))}
    for k, v in kw.items():
        setattr(ev, k, v)
    return ev


def by_name(results: list[A.CheckResult]) -> dict[str, A.CheckResult]:
    return {r.name: r for r in results}


def test_a_good_board_passes_every_check() -> None:
    res = A.check_all(evidence())
    assert all(r.status == "PASS" for r in res), [r.line() for r in res if r.status != "PASS"]
    names = [r.name for r in res]
    assert names[:4] == ["gyro.who_am_i", "gyro.self_test.x", "gyro.self_test.y",
                         "gyro.self_test.z"]
    r = by_name(res)
    assert r["gyro.noise_density.x"].line() == ("PASS gyro.noise_density.x 0.025 <= 0.035 "
                                                "deg/s/√Hz (95 % 0..1)")
    assert r["gyro.bias_instability.y"].line() == ("PASS gyro.bias_instability.y 0.01 <= 0.05 "
                                                   "deg/s (not identified: its 95 % upper bound)")
    # accel: gravity -1 g on y taken away; the self-test bands are the daemon's (from its report)
    assert r["accel.bias.y"].value == pytest.approx(0.01)
    assert "less -y gravity" in r["accel.bias.y"].message and r["accel.bias.x"].message == ""
    assert r["gyro.rate_error"].value == pytest.approx(101.0)
    assert r["gyro.lost_samples"].line() == ("PASS gyro.lost_samples 0 <= 0 samples (12000 "
                                             "recorded, 0 GAP record(s))")
    assert r["gyro.validity"].line() == "PASS gyro.validity 0 == 0 warnings"
    # keys the spec leaves out are not checked
    assert "accel.noise_density.x" not in r and "accel.rate_error" not in r
    assert {n.split(".")[1] for n in names} <= {name for name, _ in A.CHECKS}


def test_each_limit_fails() -> None:
    ev = evidence(gyro_chip=chip("gyro", read=0xD6, defl=30.0),
                  gyro_an=axes((1.5, 0, 0), term(0.04), term(0.07)),
                  gyro_jit=jit(ppm=-600.0, dropped=3))
    r = by_name(A.check_all(ev))
    assert r["gyro.who_am_i"].line() == "FAIL gyro.who_am_i 0xD6 != 0xD7"
    assert r["gyro.self_test.x"].line() == "FAIL gyro.self_test.x +30 outside 50..80 deg/s"
    assert r["gyro.bias.x"].line() == "FAIL gyro.bias.x +1.5 outside -1..1 deg/s"
    assert r["gyro.bias.y"].status == "PASS"
    assert r["gyro.noise_density.z"].line().startswith("FAIL gyro.noise_density.z 0.04 > 0.035")
    assert r["gyro.bias_instability.x"].line().startswith("FAIL gyro.bias_instability.x 0.07 "
                                                          "> 0.05 deg/s")
    assert r["gyro.rate_error"].line().startswith("FAIL gyro.rate_error 601 > 500 ppm "
                                                  "(|-600.0| + 1 ppm uncertainty")
    assert r["gyro.lost_samples"].line().startswith("FAIL gyro.lost_samples 3 > 0 samples")


def test_not_identified_terms() -> None:
    # N unknown with no bound: the ceiling cannot pass, and says why
    ev = evidence(gyro_an=axes((0, 0, 0), term(None), term(None, 0.08)))
    r = by_name(A.check_all(ev))
    assert r["gyro.noise_density.x"].line() == (
        "FAIL gyro.noise_density.x not identified deg/s/√Hz (N could not be measured, so the "
        "limit 0.035 cannot pass: why not)")
    # B's upper bound above the ceiling: fails, with the reason it was not identified
    assert r["gyro.bias_instability.x"].line() == (
        "FAIL gyro.bias_instability.x 0.08 > 0.05 deg/s (not identified: its 95 % upper bound; "
        "why not)")
    # a floor: an upper bound below it fails the axis (dead), above it cannot tell
    ev = evidence(gyro_an=axes((0, 0, 0), term(None, 0.001), term(0.01)))
    assert by_name(A.check_all(ev))["gyro.noise_floor.x"].line().startswith(
        "FAIL gyro.noise_floor.x 0.001 < 0.005 deg/s/√Hz (not identified: its 95 % upper bound")
    ev = evidence(gyro_an=axes((0, 0, 0), term(None, 0.02), term(0.01)))
    assert by_name(A.check_all(ev))["gyro.noise_floor.x"].text == "not identified"


def test_missing_evidence_is_skip_or_fail() -> None:
    ev = evidence(gyro_chip=chip("gyro", status="absent", error="no FXAS21002C at 0x21"),
                  capture_skipped="not made: no capture")
    r = by_name(A.check_all(ev))
    assert r["gyro.who_am_i"].line() == "FAIL gyro.who_am_i none != 0xD7 (no FXAS21002C at 0x21)"
    assert r["gyro.self_test.y"].line() == ("SKIP gyro.self_test.y (not made: no FXAS21002C at "
                                            "0x21)")
    assert r["accel.bias.z"].line() == "SKIP accel.bias.z (not made: no capture)"
    assert r["gyro.rate_error"].status == "SKIP"
    # a chip whose self-test step failed: WHO_AM_I passes, the self-test fails with the reason
    ev = evidence(gyro_chip=chip("gyro", status="error", error="self-test: no new data"))
    r = by_name(A.check_all(ev))
    assert r["gyro.who_am_i"].status == "PASS"
    assert r["gyro.self_test.x"].line() == "FAIL gyro.self_test.x (self-test: no new data)"
    # an analysis that failed: the capture checks of that sensor fail
    ev = evidence(analysis_error={"gyro": "analysis failed: too short"})
    r = by_name(A.check_all(ev))
    assert r["gyro.noise_density.x"].line() == ("FAIL gyro.noise_density.x (analysis failed: "
                                                "too short)")
    assert r["accel.bias.x"].status == "PASS"


def test_rate_not_measured_and_validity_warnings() -> None:
    an = axes((0, 0, 0), term(0.025), term(0.01))
    an["checks"] = [{"check": "stuck_axis", "sensor": "gyro", "axis": "x", "severity": "warning",
                     "message": "gyro x: stuck"},
                    {"check": "record_length", "sensor": "gyro", "axis": "z",
                     "severity": "note", "message": "short"},
                    {"check": "stuck_axis", "sensor": "accel", "axis": "y",
                     "severity": "warning", "message": "accel y: stuck"}]
    r = by_name(A.check_all(evidence(gyro_an=an, gyro_jit=jit(ppm=None))))
    assert r["gyro.validity"].line() == ("FAIL gyro.validity 1 != 0 warnings (stuck_axis x: "
                                         "gyro x: stuck)")
    assert r["gyro.rate_error"].line() == ("FAIL gyro.rate_error not measured 500 ppm (the "
                                           "capture gave no rate fit)")


def test_verdict_and_exit_status(tmp_path: Path) -> None:
    run = A.AcceptRun(spec=parse_spec(SPEC), stem=tmp_path / "x", serial=None,
                      started_utc="2026-01-01T00:00:00Z")
    run.results = A.check_all(evidence())
    assert (run.verdict, run.exit_status) == ("PASS", 0)
    run.results.append(A.CheckResult("gyro.bias.x", "FAIL"))
    assert (run.verdict, run.exit_status) == ("FAIL", 1)
    run.error = "bus: gone"
    assert (run.verdict, run.exit_status) == ("COULD NOT TEST", 2)


def test_junit_xml(tmp_path: Path) -> None:
    run = A.AcceptRun(spec=parse_spec(SPEC), stem=tmp_path / "SN7", serial="SN7",
                      started_utc="2026-01-01T00:00:00Z", elapsed_s=1.5)
    ev = evidence(gyro_chip=chip("gyro", read=0x2A), capture_skipped="not made: x")
    run.results = A.check_all(ev)
    root = ET.fromstring(A.junit_xml(run))
    suite = root.find("testsuite")
    assert suite is not None and suite.get("name") == "imulog accept SN7"
    n = len(run.results)
    skipped = sum(r.status == "SKIP" for r in run.results)
    assert (suite.get("tests"), suite.get("failures"), suite.get("skipped")) == (
        str(n), "1", str(skipped))
    assert root.get("tests") == str(n) and root.get("failures") == "1"
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == [r.name for r in run.results]
    fail = cases[0].find("failure")
    assert fail is not None and fail.get("message") == "FAIL gyro.who_am_i 0x2A != 0xD7"
    assert cases[0].get("classname") == "imulog.accept.gyro"
    assert any(c.find("skipped") is not None for c in cases)
    props = {p.get("name"): p.get("value") for p in suite.iter("property")}
    assert props["serial"] == "SN7" and props["verdict"] == "FAIL"
    run.error = "no board on /dev/i2c-1"
    suite = ET.fromstring(A.junit_xml(run)).find("testsuite")
    assert suite is not None and (suite.get("tests"), suite.get("errors")) == ("1", "1")
    e = suite.find("testcase/error")
    assert e is not None and e.get("message") == "no board on /dev/i2c-1"


def test_report_names(tmp_path: Path) -> None:
    now = dt.datetime(2026, 3, 4, 5, 6, 7, tzinfo=dt.UTC)
    assert A.serial_or_time(None, now) == "20260304T050607Z"
    assert A.serial_or_time("SN-0042_a.b", now) == "SN-0042_a.b"
    for bad in ("../x", "", "-x", "a b", "x" * 65):
        with pytest.raises(ValueError, match="--serial-number"):
            A.serial_or_time(bad, now)
    a = A.reserve_stem(tmp_path, "SN")
    assert a == tmp_path / "SN" and (tmp_path / "SN.json").exists()
    b = A.reserve_stem(tmp_path, "SN")
    assert b == tmp_path / "SN-1"
    (tmp_path / "SN-2.imlog").write_bytes(b"")  # a stray recording also holds its name
    assert A.reserve_stem(tmp_path, "SN") == tmp_path / "SN-3"


def test_find_imulogd(tmp_path: Path) -> None:
    with pytest.raises(A.CouldNotTest, match=r"--imulogd .*: not an executable file"):
        A.find_imulogd(str(tmp_path / "none"))
    exe = tmp_path / "imulogd"
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    assert A.find_imulogd(str(exe)) == str(exe)
