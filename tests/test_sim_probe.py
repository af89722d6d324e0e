"""``imulog probe`` under the simulator: ``imusim --virtual-time -- .venv/bin/imulog probe --bus 1``
(issue #10 §2).

The default board passes; a wrong WHO_AM_I (scenario value or fault hook), an absent chip
(``present = no``), a NACKing chip and a failed self-test (``self_test_scale``) each give exit 1
with the line naming the problem; no bus device, or no chip answering, gives 2. After the probe
both chips are in Standby with the self-test bit clear (read back by smbus2 in the same
process).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from simrun import Run, imusim, run

IMULOG = Path(sys.executable).with_name("imulog")  # the venv's console script

NO_DEVICE = "No such device or address (ENXIO)"


def probe(tmp_path: Path, scenario: str = "", *args: str) -> Run:
    """Run the probe under the simulator with ``scenario`` (text of the file)."""
    return run([*imusim(tmp_path, scenario, virtual=True), "--", IMULOG, "probe", *args],
               timeout=120)


def test_default_board_passes(tmp_path: Path) -> None:
    r = probe(tmp_path, "", "--bus", "1")
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stderr == ""
    lines = r.stdout.splitlines()
    assert "FXAS21002C at 0x21: WHO_AM_I 0xD7" in lines
    assert "MMA8451Q at 0x1D: WHO_AM_I 0x1A" in lines
    for ax in "XYZ":
        assert f"  FXAS21002C {ax}: deflection +64.0 dps (pass 50..80)" in lines
    assert "  MMA8451Q Z: deflection +0.991 g (pass 0.496..1.49)" in lines
    assert lines[-1] == ("probe passed: FXAS21002C at 0x21, MMA8451Q at 0x1D: self-test "
                         "passed")


def test_json_document(tmp_path: Path) -> None:
    r = probe(tmp_path, "[gyro]\naddress = 0x20\n[accel]\naddress = 0x1C\n", "--bus", "1",
              "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert (doc["verdict"], doc["exit_code"], doc["bus"]) == ("pass", 0, "/dev/i2c-1")
    assert [(c["chip"], c["address"], c["who_am_i"]) for c in doc["chips"]] == [
        ("FXAS21002C", 0x20, 0xD7), ("MMA8451Q", 0x1C, 0x1A)]
    g, a = doc["chips"]
    assert g["config"]["mode"] == "standby"  # as found: the power-on state
    assert g["self_test"]["deflection"] == pytest.approx([63.99] * 3, abs=0.5)
    assert a["self_test"]["deflection"] == pytest.approx([0.088, 0.125, 0.992], abs=0.01)
    assert all(g["self_test"]["pass"]) and all(a["self_test"]["pass"])


@pytest.mark.parametrize(("scenario", "line"), [
    ("[gyro]\nwho_am_i = 0x2A\n",
     "FXAS21002C at 0x21 on /dev/i2c-1: WHO_AM_I (reg 0x0C) reads 0x2A, expected 0xD7"),
    ("[fault]\ntype = who_am_i\nchip = accel\nvalue = 0x2A\n",
     "MMA8451Q at 0x1D on /dev/i2c-1: WHO_AM_I (reg 0x0D) reads 0x2A, expected 0x1A"),
    ("[accel]\npresent = no\n",
     f"no MMA8451Q on /dev/i2c-1 (0x1C: {NO_DEVICE}; 0x1D: {NO_DEVICE})"),
    ("[fault]\ntype = nack\nchip = gyro\n",
     f"no FXAS21002C on /dev/i2c-1 (0x20: {NO_DEVICE}; 0x21: Remote I/O error (EREMOTEIO))"),
    ("[gyro]\nself_test_scale = 0.3\n",
     "FXAS21002C at 0x21 on /dev/i2c-1: self-test deflection outside the pass band on X, Y, Z"),
    ("[accel]\nself_test_scale = 2\n",
     "MMA8451Q at 0x1D on /dev/i2c-1: self-test deflection outside the pass band on X, Y, Z"),
], ids=["who_am_i", "who_am_i-fault", "absent", "nack", "self-test-low", "self-test-high"])
def test_failing_board(tmp_path: Path, scenario: str, line: str) -> None:
    r = probe(tmp_path, scenario, "--bus", "1")
    assert r.returncode == 1, r.stdout + r.stderr
    assert line in r.stdout.splitlines()
    assert r.stdout.splitlines()[-1] == "probe FAILED: 1 problem"


def test_failed_axes_marked(tmp_path: Path) -> None:
    r = probe(tmp_path, "[gyro]\nself_test_scale = 0.3\n", "--bus", "1")
    assert "  FXAS21002C Y: deflection +19.2 dps (pass 50..80) FAILED" in r.stdout.splitlines()


def test_could_not_test(tmp_path: Path) -> None:
    r = probe(tmp_path, "", "--bus", "9")
    assert (r.returncode, r.stdout) == (2, "")
    assert r.stderr == "imulog: no such I2C bus /dev/i2c-9 (is i2c-dev loaded?)\n"
    r = probe(tmp_path, "[gyro]\npresent = no\n[accel]\npresent = no\n", "--bus", "1")
    assert r.returncode == 2
    assert r.stderr == ("imulog: no device answers on /dev/i2c-1 at 0x20, 0x21, 0x1C, 0x1D "
                        "(nothing connected, no power, or the wrong bus)\n")


AFTER = r'''
import contextlib, io, json, sys
from smbus2 import SMBus
from imulog.cli import main

with contextlib.redirect_stdout(io.StringIO()):
    code = main(["probe", "--bus", "1"])
with SMBus(1) as bus:
    out = {"code": code, "gyro_ctrl1": bus.read_byte_data(0x21, 0x13),
           "accel_ctrl1": bus.read_byte_data(0x1D, 0x2A),
           "accel_ctrl2": bus.read_byte_data(0x1D, 0x2B)}
json.dump(out, sys.stdout)
'''


@pytest.mark.parametrize("scenario", ["", "[gyro]\nself_test_scale = 0.3\n"],
                         ids=["pass", "fail"])
def test_chips_left_in_standby_bit_clear(tmp_path: Path, scenario: str) -> None:
    script = tmp_path / "after.py"
    script.write_text(AFTER)
    r = run([*imusim(tmp_path, scenario, virtual=True), "--", sys.executable, script])
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["code"] == (1 if scenario else 0)
    assert out["gyro_ctrl1"] & 0x23 == 0   # ST, ACTIVE, READY clear
    assert out["accel_ctrl1"] & 0x01 == 0  # ACTIVE clear
    assert out["accel_ctrl2"] & 0x80 == 0  # ST clear


@pytest.mark.parametrize("rate", ["800", "12.5"])
def test_the_self_test_runs_at_the_given_rate(tmp_path: Path, rate: str) -> None:
    r = probe(tmp_path, "", "--bus", "1", "--json", "--rate", rate)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["odr_hz"] == float(rate) and doc["verdict"] == "pass"
    assert all(c["self_test"]["odr_hz"] == float(rate) for c in doc["chips"])


def test_a_rate_the_chips_do_not_have_is_a_usage_error(tmp_path: Path) -> None:
    r = probe(tmp_path, "", "--bus", "1", "--rate", "300")
    assert r.returncode == 2
    assert "'300' is not a rate of both chips (800, 400, 200, 100, 50, 12.5 Hz)" in r.stderr
