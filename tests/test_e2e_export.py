"""`imulog export` end to end: the unmodified daemon under imusim (virtual time), then the host.

- A scene with white noise and a strong rate random walk (K identified on every axis in 20 min
  at 50 Hz): the exported densities match the scene's truth within the analyze intervals, and
  every format's values, parsed back, equal `analyze --json`.
- The demo scene `firmware/sim/scenarios/bench-static.ini` (white noise, flicker to 2000 s, a
  slow K): in 30 min the gyroscope's K is not identified (in virtual time K of the accelerometer
  was identified on all axes after 4 h, the gyroscope's not even after 6 h: the flicker floor
  hides it), so the export refuses with exit 3, and `--fallback-k bound` writes the 95 % upper
  bounds instead, saying so.
CPU time ≈ 8 s (both records take ≈ 1.5 s in virtual time at 50 Hz; the analyses the rest).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml
from simrun import IMULOGD, IMUSIM, ROOT, imulog, imulog_json, run

STRONG_K = """
seed = 11
[gyro]
white_noise = 0.025
rate_random_walk = 0.002
[accel]
white_noise = 99e-6
rate_random_walk = 2e-5
"""
BENCH = ROOT / "firmware" / "sim" / "scenarios" / "bench-static.ini"
KEYS = {("gyroscope", "N"): "gyroscope_noise_density", ("gyroscope", "K"): "gyroscope_random_walk",
        ("accelerometer", "N"): "accelerometer_noise_density",
        ("accelerometer", "K"): "accelerometer_random_walk"}
KIND = {"rad/s": "gyroscope", "m/s^2": "accelerometer"}


def _record(tmp: Path, name: str, scenario: Path, duration: int) -> tuple[Path, dict, Path]:
    out, truth = tmp / f"{name}.imlog", tmp / f"{name}.truth.json"
    r = run([IMUSIM, "--virtual-time", "--scenario", scenario, "--truth", truth, "--",
             IMULOGD, "--rate", "50", "--duration", str(duration), "--quiet", "--out", out],
            timeout=120)
    assert r.returncode == 0, r.stderr
    doc = imulog_json("analyze", out, "--gauss-markov")
    saved = tmp / f"{name}.analyze.json"
    saved.write_text(json.dumps(doc))
    return out, doc, saved


@pytest.fixture(scope="module")
def strong(tmp_path_factory, firmware):
    tmp = tmp_path_factory.mktemp("export")
    scen = tmp / "strong.ini"
    scen.write_text(STRONG_K)
    rec, doc, saved = _record(tmp, "strong", scen, 1200)
    return rec, doc, saved, json.loads((tmp / "strong.truth.json").read_text())


@pytest.fixture(scope="module")
def bench(tmp_path_factory, firmware):
    tmp = tmp_path_factory.mktemp("export-bench")
    rec, doc, saved = _record(tmp, "bench", BENCH, 1800)
    return rec, doc, saved, json.loads((tmp / "bench.truth.json").read_text())


def _opencv(text: str) -> dict:
    first, rest = text.split("\n", 1)
    assert first == "%YAML:1.0"  # OpenCV FileStorage reads and skips its directive
    return yaml.safe_load(rest)


def _worst(doc: dict, kind: str, term: str, key: str = "value") -> float:
    return max(a["terms"][term][key] for a in doc["axes"] if KIND[a["unit"]] == kind
               and a["terms"][term][key] is not None)


def _export(src: Path, *args: str) -> str:
    r = imulog("export", src, *args)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_exported_densities_match_the_scene_truth(strong, tmp_path):
    rec, doc, _, truth = strong
    out = tmp_path / "imu.yaml"
    _export(rec, "--format", "kalibr", "--out", str(out))  # analyses the recording itself
    d = yaml.safe_load(out.read_text())
    sc = {"gyroscope": (truth["scenario"]["gyro"], "rad_s"),
          "accelerometer": (truth["scenario"]["accel"], "m_s2")}
    lsb = {KIND[s["unit"]]: s["scale"] for s in doc["sensors"]}
    for (kind, term), key in KEYS.items():
        assert d[key] == pytest.approx(_worst(doc, kind, term), rel=2e-6), key
        s, u = sc[kind]
        axes = [a for a in doc["axes"] if KIND[a["unit"]] == kind]
        covered = 0
        for i, a in enumerate(axes):
            t = a["terms"][term]
            assert t["identified"], (kind, term, a["name"], t["reason"])
            if term == "N":  # the counts' rounding adds white noise lsb/sqrt(12 f)
                true = math.hypot(s[f"white_noise_{u}_per_sqrt_hz"][i],
                                  lsb[kind] / math.sqrt(12 * a["rate_hz"]))
            else:
                true = s[f"rate_random_walk_{u}_per_sqrt_s"][i]
            lo, hi = t["ci95"]
            covered += lo <= true <= hi
            assert 0.8 * lo <= true <= 1.2 * hi, (kind, term, a["name"], lo, true, hi)
        # N rests on the whole record: every axis covers; K on a few long-τ points: one axis
        # in three may miss its 95 % interval (calibration over seeds is test_noise.py's job)
        assert covered >= (3 if term == "N" else 2), (kind, term)
        worst = max(axes, key=lambda a: a["terms"][term]["value"])
        assert true <= worst["terms"][term]["ci95"][1]  # the worst axis is not optimistic
    assert d["rostopic"] == "/imu0"
    assert d["update_rate"] == pytest.approx(doc["axes"][0]["rate_hz"], rel=1e-8)


def test_every_format_parsed_back_equals_analyze_json(strong):
    _, doc, saved, _ = strong
    rate = next(a["rate_hz"] for a in doc["axes"] if a["unit"] == "rad/s")
    ov = _opencv(_export(saved, "--format", "openvins"))["imu0"]
    orb = _opencv(_export(saved, "--format", "orbslam3", "--inflate", "10"))
    vins = _opencv(_export(saved, "--format", "vins"))
    j = json.loads(_export(saved, "--format", "json"))
    names = {"orb": {("gyroscope", "N"): "IMU.NoiseGyro", ("accelerometer", "N"): "IMU.NoiseAcc",
                     ("gyroscope", "K"): "IMU.GyroWalk", ("accelerometer", "K"): "IMU.AccWalk"},
             "vins": {("gyroscope", "N"): "gyr_n", ("accelerometer", "N"): "acc_n",
                      ("gyroscope", "K"): "gyr_w", ("accelerometer", "K"): "acc_w"}}
    for (kind, term), key in KEYS.items():
        v = _worst(doc, kind, term)
        assert ov[key] == pytest.approx(v, rel=2e-6)
        assert orb[names["orb"][(kind, term)]] == pytest.approx(10 * v, rel=2e-6)
        assert vins[names["vins"][(kind, term)]] == pytest.approx(v * math.sqrt(rate), rel=2e-6)
        jp = j[kind]["noise_density" if term == "N" else "random_walk"]
        assert jp["value"] == pytest.approx(v, rel=1e-12)
        for a in (a for a in doc["axes"] if KIND[a["unit"]] == kind):
            assert jp["axes"][a["name"]]["ci95"] == a["terms"][term]["ci95"]
    assert orb["IMU.Frequency"] == round(rate)
    assert j["gyroscope"]["gauss_markov"] is not None  # analyze ran with --gauss-markov
    assert j["recording"] == doc["file"]


def test_bench_static_refuses_an_unidentified_k_and_the_bound_fallback_says_so(bench):
    _, doc, saved, truth = bench
    gyro = [a for a in doc["axes"] if a["unit"] == "rad/s"]
    missing = [a for a in gyro if not a["terms"]["K"]["identified"]]
    assert missing, "bench-static identified the gyro K in 30 min: the refusal is untested"
    r = imulog("export", saved, "--format", "kalibr")
    assert r.returncode == 3 and r.stdout == ""
    assert r.stderr.count("\n") == 1
    first = missing[0]
    assert r.stderr.startswith(f"imulog: K (rate random walk) of the gyroscope FXAS21002C (gyro) "
                               f"axis {first['name']}")
    assert first["terms"]["K"]["reason"] in r.stderr and "--fallback-k bound" in r.stderr
    text = _export(saved, "--format", "kalibr", "--fallback-k", "bound")
    d = yaml.safe_load(text)
    bound = max(a["terms"]["K"]["value"] if a["terms"]["K"]["identified"]
                else a["terms"]["K"]["upper95"] for a in gyro)
    assert d["gyroscope_random_walk"] == pytest.approx(bound, rel=2e-6)
    assert d["gyroscope_random_walk"] >= truth["scenario"]["gyro"][
        "rate_random_walk_rad_s_per_sqrt_s"][0]  # the bound is not optimistic
    line = next(ln for ln in text.splitlines() if ln.startswith("gyroscope_random_walk"))
    assert "95 % UPPER BOUND, K not identified (--fallback-k bound)" in line
    assert "# fallback: a K that was not identified is replaced" in text
    assert d["gyroscope_noise_density"] == pytest.approx(_worst(doc, "gyroscope", "N"),
                                                         rel=2e-6)
