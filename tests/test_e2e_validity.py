"""Validity checks end to end: the unmodified daemon on the simulated chips (virtual time), each
scene the bench-static one plus one fault, then ``imulog analyze --json``.

Each check trips on the scene made for it, at the time the scene puts the fault, and a clean
bench-static run gives no warning. ``record_length`` is the fit's own statement (a rising term
more than 1σ from 0 but not selected, with the record length it would need), a *note*: the
bench scene has a rate random walk on both chips, so a clean but short run may carry it;
wherever it appears it must match a term the fit calls too short, it never fails ``--strict``,
and no other check may fire on a clean run.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from simrun import IMULOGD, IMUSIM, ROOT, imulog, imulog_json, run

BENCH = (ROOT / "firmware" / "sim" / "scenarios" / "bench-static.ini").read_text()
RATE = 200


def _record(tmp_path, name: str, extra: str = "", duration: float = 120.0,
            seed: int | None = None):
    scen = tmp_path / f"{name}.ini"
    scen.write_text(BENCH + "\n" + extra)
    out = tmp_path / f"{name}.imlog"
    seed_opt = [] if seed is None else ["--seed", str(seed)]
    r = run([IMUSIM, "--virtual-time", *seed_opt, "--scenario", scen, "--", IMULOGD, "--rate",
             str(RATE), "--duration", str(duration), "--quiet", "--out", out], timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def _analyze(path) -> dict:
    d = imulog_json("analyze", path)
    _record_length_is_the_fits(d)
    return d


def _record_length_is_the_fits(d: dict) -> None:
    """record_length checks ⇔ terms whose reason is 'the record is too short'."""
    short = {(a["sensor"], a["name"], k) for a in d["axes"] for k, t in a["terms"].items()
             if t["reason"].startswith("the record is too short")}
    warned = {(c["sensor"], c["axis"], c["message"].split("to identify ")[1][0])
              for c in d["checks"] if c["check"] == "record_length"}
    assert warned == short


def _only(d: dict, check: str) -> list[dict]:
    return [c for c in d["checks"] if c["check"] == check]


def _where(cs: list[dict]) -> set[tuple[str, str | None]]:
    return {(c["sensor"], c["axis"]) for c in cs}


def test_clean_bench_static_run_gives_no_warning(tmp_path):
    p = _record(tmp_path, "clean", duration=1800.0)
    d = _analyze(p)
    assert d["checks"] == []
    assert all(a["valid"] for a in d["axes"])
    r = imulog("analyze", p, "--strict")
    assert r.returncode == 0, r.stderr
    assert "warning:" not in r.stdout and "see warnings" not in r.stdout


@pytest.mark.parametrize("seed", [2, 3])
def test_clean_runs_of_other_seeds_trip_no_static_base_check(tmp_path, seed):
    p = _record(tmp_path, f"clean{seed}", duration=600.0, seed=seed)
    d = _analyze(p)
    assert {c["check"] for c in d["checks"]} <= {"record_length"}
    # record_length is a note (what the record cannot answer), never a warning: the axes stay
    # valid and --strict passes a clean short run
    assert all(c["severity"] == "note" for c in d["checks"])
    assert all(a["valid"] for a in d["axes"])
    r = imulog("analyze", p, "--strict")
    assert r.returncode == 0, r.stderr
    assert "warning:" not in r.stdout


def test_rocking_is_motion_over_the_whole_run(tmp_path):
    d = _analyze(_record(tmp_path, "rock", "[gyro]\nmotion = rocking 2 0 0 10\n"))
    (c,) = _only(d, "motion")
    assert (c["sensor"], c["axis"]) == ("gyro", "x")
    assert c["t_start_s"] < 10.0 and c["t_end_s"] > 110.0 and c["value"] > c["threshold"]
    assert {a["name"]: a["valid"] for a in d["axes"] if a["sensor"] == "gyro"}["x"] is False


def test_a_bump_is_motion_of_the_accelerometer_and_its_magnitude(tmp_path):
    d = _analyze(_record(tmp_path, "bump", "[accel]\nmotion = step 0 0 0.05 40 45\n"))
    cs = _only(d, "motion")
    assert _where(cs) == {("accel", "z"), ("accel", None)}
    for c in cs:
        assert 38.0 <= c["t_start_s"] <= 41.0 and 44.0 <= c["t_end_s"] <= 47.0
        assert c["unit"] == "m/s^2" and c["value"] == pytest.approx(0.05 * 9.80665, rel=0.1)


def test_a_persistent_step_is_a_bias_step(tmp_path):
    d = _analyze(_record(tmp_path, "step", "[gyro]\nmotion = step 0 0.3 0 60 1000\n"))
    (c,) = _only(d, "bias_step")
    assert (c["sensor"], c["axis"]) == ("gyro", "y")
    assert c["t_start_s"] <= 60.5 <= c["t_end_s"] and c["t_end_s"] - c["t_start_s"] < 4.0
    assert c["value"] == pytest.approx(0.3 * 3.14159265 / 180, rel=0.15)
    assert _only(d, "motion") == []


def test_temperature_drift_that_moves_the_bias(tmp_path):
    scene = ("[gyro]\ntemperature_ramp_c_per_hour = 60\nbias_tempco = 0.05\n"
             "[accel]\ntemperature_ramp_c_per_hour = 60\n")
    d = _analyze(_record(tmp_path, "temp", scene, duration=600.0))
    cs = _only(d, "temperature")
    assert _where(cs) == {("gyro", a) for a in "xyz"}  # the accel has no tempco
    for c in cs:
        assert c["value"] == pytest.approx(0.05 * 10 * 3.14159265 / 180, rel=0.2)
        assert "10 °C" in c["message"] and "FXAS21002C (gyro) TEMP" in c["message"]


def test_temperature_drift_alone_is_no_warning(tmp_path):
    scene = ("[gyro]\ntemperature_ramp_c_per_hour = 60\n"
             "[accel]\ntemperature_ramp_c_per_hour = 60\n")
    d = _analyze(_record(tmp_path, "tempnoco", scene, duration=600.0))
    assert _only(d, "temperature") == []


def test_a_stuck_chip_is_a_stuck_axis(tmp_path):
    p = _record(tmp_path, "stuck", "[fault]\ntype = stuck\nchip = gyro\nat = 30\nduration = 5\n")
    d = _analyze(p)
    cs = [c for c in _only(d, "stuck_axis") if c["sensor"] == "gyro"]
    assert _where(cs) == {("gyro", a) for a in "xyz"}
    for c in cs:
        assert c["value"] >= 0.95 * 5 * RATE and c["threshold"] < 20
        assert 29.0 <= c["t_start_s"] <= 31.0 and 34.0 <= c["t_end_s"] <= 36.0
    r = imulog("analyze", p, "--strict")
    assert r.returncode == 4
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("imulog: ") and "stuck_axis" in r.stderr
    assert "warning: gyro x:" in r.stdout and "(run not static: see warnings)" in r.stdout
    # a reader that stops early (`| head`) does not turn the failure into success
    proc = subprocess.Popen([sys.executable, "-m", "imulog.cli", "analyze", str(p), "--json",
                             "--strict"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    assert proc.stdout.readline()
    proc.stdout.close()
    assert proc.wait(timeout=120) == 4


def test_a_stall_is_gaps_with_what_was_excluded(tmp_path):
    p = _record(tmp_path, "stall", "[fault]\ntype = stall\nat = 30\nduration = 0.5\n")
    d = _analyze(p)
    info = {s["name"]: s for s in imulog_json("info", p)["sensors"]}
    cs = _only(d, "gaps")
    assert _where(cs) == {("gyro", None), ("accel", None)}
    for c in cs:
        assert c["value"] == info[c["sensor"]]["gaps"]["samples_lost"] > 0
        assert 29.0 <= c["t_start_s"] <= 31.0 and c["t_end_s"] - c["t_start_s"] < 1.0
        assert "ADEV terms" in c["message"]
    assert not any(a["valid"] for a in d["axes"])


def test_saturation(tmp_path):
    d = _analyze(_record(tmp_path, "sat", "[gyro]\nmotion = step 300 0 0 50 52\n"))
    (c,) = _only(d, "saturation")
    assert (c["sensor"], c["axis"]) == ("gyro", "x")
    assert c["value"] == pytest.approx(2 * RATE, abs=3)
    assert 49.0 <= c["t_start_s"] <= 51.0 and 51.0 <= c["t_end_s"] <= 53.0
