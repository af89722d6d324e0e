"""``imulog accept`` end to end: the command under ``imusim --virtual-time``, so each imulogd it
starts (the self-test, then the 60 s capture) gets the scenario's board and runs in virtual
time; boards that pass, boards that fail each limit, fixtures that cannot test, bad specs. Also
``imulogd --self-test --json`` on its own."""

from __future__ import annotations

import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from simrun import IMULOGD, IMUSIM, ROOT, Run, imusim, run

EXAMPLE = ROOT / "docs" / "examples" / "board-spec.toml"
LINE = re.compile(r"^(PASS|FAIL|SKIP) (gyro|accel)\.[a-z_]+(\.[xyz])?( |$)")


def accept(tmp: Path, scenario: str | None = None, *args: str, spec: Path = EXAMPLE,
           seed: int | None = None) -> tuple[Run, Path]:
    """``imusim --virtual-time [--scenario S] -- imulog accept --spec SPEC --out tmp/out``."""
    out = tmp / "out"
    cmd = [*imusim(tmp, scenario, seed=seed, virtual=True), "--", sys.executable, "-m", "imulog.cli", "accept", "--spec", str(spec),
           "--out", str(out), *args]
    return run(cmd, timeout=300), out


def lines(r: Run) -> dict[str, str]:
    """The check lines of an accept run by check name."""
    out = {}
    for ln in r.stdout.splitlines():
        if LINE.match(ln):
            out[ln.split()[1]] = ln
    return out


def spec_with(tmp: Path, *edits: tuple[str, str]) -> Path:
    """The example spec with each (old, new) text replaced."""
    text = EXAMPLE.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    p = tmp / "spec.toml"
    p.write_text(text)
    return p


@pytest.fixture(autouse=True)
def _built(firmware: Path) -> None:
    """Every test here needs the firmware build."""


def test_the_default_board_passes_the_example_spec(tmp_path: Path) -> None:
    r, out = accept(tmp_path, None, "--serial-number", "SN0042")
    assert r.returncode == 0, r.stdout + r.stderr
    checks = lines(r)
    assert len(checks) == 36 and all(v.startswith("PASS ") for v in checks.values())
    assert re.match(r"^PASS gyro\.noise_density\.x 0\.02\d* <= 0\.035 deg/s/√Hz \(95 % ",
                    checks["gyro.noise_density.x"])
    assert checks["gyro.who_am_i"] == "PASS gyro.who_am_i 0xD7 == 0xD7"
    assert "less +z gravity" in checks["accel.bias.z"]
    assert r.stdout.splitlines()[-1] == "verdict: PASS (36 checks)"
    doc = json.loads((out / "SN0042.json").read_text())
    assert doc["format"] == "imulog-accept" and doc["verdict"] == "PASS"
    assert doc["exit_status"] == 0 and doc["serial"] == "SN0042"
    assert doc["recording"] == "SN0042.imlog" and (out / "SN0042.imlog").stat().st_size > 0
    assert len(doc["checks"]) == 36 and doc["self_test"]["pass"] is True
    suite = ET.parse(out / "SN0042.xml").getroot().find("testsuite")
    assert suite is not None
    assert (suite.get("tests"), suite.get("failures"), suite.get("skipped")) == ("36", "0", "0")
    assert {tc.get("name") for tc in suite.iter("testcase")} == set(checks)
    # the recording is an ordinary imulog recording
    info = run([sys.executable, "-m", "imulog.cli", "info", out / "SN0042.imlog", "--json"])
    assert info.returncode == 0 and len(json.loads(info.stdout)["sensors"]) == 2
    # the same serial again: a new name, nothing overwritten
    r2, _ = accept(tmp_path, None, "--serial-number", "SN0042", "--quiet")
    assert r2.returncode == 0 and r2.stderr == ""
    assert sorted(p.name for p in out.iterdir()) == [
        "SN0042-1.imlog", "SN0042-1.json", "SN0042-1.xml",
        "SN0042.imlog", "SN0042.json", "SN0042.xml"]


def test_without_a_serial_the_reports_are_named_by_the_utc_time(tmp_path: Path) -> None:
    spec = spec_with(tmp_path, ("duration_s = 60", "duration_s = 20"))
    r, out = accept(tmp_path, None, "--quiet", spec=spec)
    assert r.returncode == 0, r.stdout + r.stderr
    names = sorted(p.name for p in out.iterdir())
    # the simulator's virtual clock starts at 2026-01-01T00:00:00Z
    assert len(names) == 3 and re.match(r"^20260101T0000\d\dZ\.imlog$", names[0])


def test_wrong_who_am_i_fails_the_board(tmp_path: Path) -> None:
    r, out = accept(tmp_path, "[accel]\nwho_am_i = 0x2A\n", "--serial-number", "B1")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    assert c["accel.who_am_i"].startswith("FAIL accel.who_am_i 0x2A != 0x1A (MMA8451Q at 0x1D "
                                          "on /dev/i2c-1: WHO_AM_I (reg 0x0D) reads 0x2A")
    assert c["accel.self_test.x"].startswith("SKIP accel.self_test.x (not made: ")
    assert c["gyro.who_am_i"].startswith("PASS") and c["gyro.self_test.z"].startswith("PASS")
    assert c["gyro.noise_density.x"].startswith("SKIP gyro.noise_density.x (not made: no "
                                                "capture without every chip (MMA8451Q "
                                                "wrong_who_am_i))")
    assert r.stdout.splitlines()[-1].startswith("verdict: FAIL (1 of ")
    suite = ET.parse(out / "B1.xml").getroot().find("testsuite")
    assert suite is not None and suite.get("failures") == "1"
    failed = [tc for tc in suite.iter("testcase") if tc.find("failure") is not None]
    assert [tc.get("name") for tc in failed] == ["accel.who_am_i"]
    assert "reads 0x2A" in (failed[0].find("failure").get("message") or "")  # type: ignore[union-attr]
    assert not (out / "B1.imlog").exists()


def test_a_nacking_chip_fails_the_board(tmp_path: Path) -> None:
    r, _ = accept(tmp_path, "[fault]\ntype = nack\nchip = gyro\n", "--quiet")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    assert c["gyro.who_am_i"] == ("FAIL gyro.who_am_i none != 0xD7 (no FXAS21002C at 0x21 on "
                                  "/dev/i2c-1: Remote I/O error)")
    assert c["accel.self_test.z"].startswith("PASS")


def test_a_failed_self_test_fails_the_board(tmp_path: Path) -> None:
    r, _ = accept(tmp_path, "[gyro]\nself_test_scale = 0.5\n", "--quiet")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    for a in "xyz":
        assert re.match(rf"^FAIL gyro\.self_test\.{a} \+3\d\.\d+ outside 50\.\.80 deg/s$",
                        c[f"gyro.self_test.{a}"])
    # the capture was still made and checked
    assert c["gyro.noise_density.x"].startswith("PASS")
    assert sum(v.startswith("FAIL") for v in c.values()) == 3


def test_a_noisy_gyro_fails_its_noise_density(tmp_path: Path) -> None:
    r, _ = accept(tmp_path, "[gyro]\nwhite_noise = 0.06\n", "--quiet")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    for a in "xyz":
        assert re.match(rf"^FAIL gyro\.noise_density\.{a} 0\.0[56]\d* > 0\.035 deg/s/√Hz",
                        c[f"gyro.noise_density.{a}"])
    assert c["accel.noise_density.x"].startswith("PASS")


def test_a_stuck_gyro_fails_its_self_test_and_noise_floor(tmp_path: Path) -> None:
    r, _ = accept(tmp_path, "[fault]\ntype = stuck\nchip = gyro\n", "--quiet")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    assert all(c[f"gyro.self_test.{a}"].startswith("FAIL") for a in "xyz")
    assert all(c[f"gyro.noise_floor.{a}"].startswith("FAIL") for a in "xyz")
    assert c["accel.noise_floor.x"].startswith("PASS")


def test_a_gyro_stuck_during_the_capture_fails_validity(tmp_path: Path) -> None:
    spec = spec_with(tmp_path, ('validity = "ignore"', 'validity = "fail"'))
    r, _ = accept(tmp_path, "[fault]\ntype = stuck\nchip = gyro\nat = 20\nduration = 5\n",
                  "--quiet", spec=spec, seed=2)
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    assert c["gyro.self_test.x"].startswith("PASS")  # its own imulogd run ends before 20 s
    assert c["gyro.validity"].startswith("FAIL gyro.validity ")
    assert "stuck_axis" in c["gyro.validity"]
    assert c["accel.validity"] == "PASS accel.validity 0 == 0 warnings"


def test_a_clock_out_of_spec_fails_the_rate_error(tmp_path: Path) -> None:
    r, _ = accept(tmp_path, "[accel]\nodr_error_ppm = -20000\n", "--quiet")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    assert re.match(r"^FAIL accel\.rate_error (1999\d|2000\d) > 5000 ppm \(\|-(19999|20000)\.\d\| \+ ",
                    c["accel.rate_error"])
    assert c["gyro.rate_error"].startswith("PASS gyro.rate_error 2000")


def test_lost_samples_fail_the_board(tmp_path: Path) -> None:
    r, _ = accept(tmp_path, "[fault]\ntype = stall\nat = 10\nduration = 0.5\n", "--quiet")
    assert r.returncode == 1, r.stdout + r.stderr
    c = lines(r)
    assert re.match(r"^FAIL gyro\.lost_samples (9\d|10\d) > 0 samples", c["gyro.lost_samples"])
    assert c["accel.lost_samples"].startswith("FAIL accel.lost_samples ")


@pytest.mark.parametrize(("scenario", "args", "why"), [
    ("[gyro]\npresent = no\n[accel]\npresent = no\n", (),
     ("no board on /dev/i2c-1: no FXAS21002C at 0x21 on /dev/i2c-1: No such device or "
      "address; no MMA8451Q at 0x1D on /dev/i2c-1: No such device or address")),
    (None, ("--bus", "5"), "bus: "),
    (None, ("--imulogd", "/nonexistent/imulogd"),
     "--imulogd /nonexistent/imulogd: not an executable file"),
])
def test_a_fixture_that_cannot_test_exits_2(tmp_path: Path, scenario: str | None,
                                            args: tuple[str, ...], why: str) -> None:
    r, out = accept(tmp_path, scenario, "--serial-number", "X", "--quiet", *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stdout.splitlines()[-1].startswith(f"verdict: COULD NOT TEST: {why}")
    assert not LINE.search(r.stdout)
    doc = json.loads((out / "X.json").read_text())
    assert doc["verdict"] == "COULD NOT TEST" and doc["exit_status"] == 2
    assert doc["error"].startswith(why) and doc["checks"] == []
    suite = ET.parse(out / "X.xml").getroot().find("testsuite")
    assert suite is not None and suite.get("errors") == "1"
    err = suite.find("testcase/error")
    assert err is not None and (err.get("message") or "").startswith(why)


def test_spec_errors_name_the_key_and_line(tmp_path: Path) -> None:
    bad = spec_with(tmp_path, ("noise_density_max_dps_rthz = 0.035",
                               "noise_density_max_dps_rthz = \"low\""))
    line = next(i for i, ln in enumerate(bad.read_text().splitlines(), 1)
                if ln.startswith("noise_density_max_dps_rthz"))
    r, out = accept(tmp_path, None, spec=bad)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == (f"imulog: {bad}:{line}: gyro.noise_density_max_dps_rthz: "
                                f"expected a number, got \"low\"")
    assert not out.exists()


def test_self_test_json_reports_a_missing_bus() -> None:
    r = run([IMUSIM, "--", IMULOGD, "--self-test", "--json", "--bus", "4"])
    assert r.returncode == 3
    doc = json.loads(r.stdout)
    assert doc["format"] == "imulogd-self-test" and doc["chips"] == [] and doc["pass"] is False
    assert doc["bus"] == "/dev/i2c-4" and "/dev/i2c-4" in doc["bus_error"]
    assert r.stderr.strip() == f"imulogd: {doc['bus_error']}"


def test_self_test_json_tries_every_chip(tmp_path: Path) -> None:
    scen = tmp_path / "s.ini"
    scen.write_text("[gyro]\npresent = no\n[accel]\nself_test_scale = 2\n")
    r = run([IMUSIM, "--virtual-time", "--scenario", scen, "--", IMULOGD, "--self-test",
             "--json"])
    assert r.returncode == 3
    gyro, accel = json.loads(r.stdout)["chips"]
    assert gyro["status"] == "absent" and gyro["who_am_i"]["read"] is None
    assert accel["status"] == "failed" and accel["who_am_i"]["read"] == 0x1A
    assert [a["pass"] for a in accel["axes"]] == [False, False, False]
    assert accel["axes"][2]["deflection"] == pytest.approx(2 * 2031 / 2048, abs=0.01)


def test_the_capture_runs_at_the_specs_full_scales(tmp_path: Path) -> None:
    """range_dps / range_g set the capture's full scales (the self-test keeps its own): the
    recording says ±500 dps and ±4 g, and the board still passes."""
    spec = spec_with(tmp_path, ("duration_s = 60", "duration_s = 20"),
                     ("who_am_i = 0xD7 ", "who_am_i = 0xD7\nrange_dps = 500 "),
                     ("who_am_i = 0x1A ", "who_am_i = 0x1A\nrange_g = 4 "))
    r, out = accept(tmp_path, None, "--serial-number", "R1", spec=spec)
    assert r.returncode == 0, r.stdout + r.stderr
    info = run([sys.executable, "-m", "imulog.cli", "info", out / "R1.imlog", "--json"])
    labels = {s["name"]: s["range_label"] for s in json.loads(info.stdout)["sensors"]}
    assert labels == {"gyro": "500dps", "accel": "4g"}, labels
