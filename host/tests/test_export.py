"""imulog.export and ``imulog export``: every format parsed back with a YAML (or JSON) parser and
its values compared with the analyze document it came from; refusal, fallback, inflation, the
worst-axis choice, the Gauss–Markov discrete form, unit conversion, safe headers."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any

import pytest
import yaml

from imulog import cli
from imulog import export as E
from imulog.cmd_export import EXIT_REFUSED, export_text

RATE_G, RATE_A = 200.4, 199.8
GYRO_N = (1.7e-4, 1.9e-4, 1.8e-4)  # rad/s/√Hz: y is the worst
GYRO_K = (2.0e-5, 1.5e-5, 2.5e-5)  # rad/s²/√Hz: z is the worst
ACCEL_N = (2.1e-3, 2.0e-3, 2.2e-3)  # m/s²/√Hz: z
ACCEL_K = (3.1e-3, 3.3e-3, 3.0e-3)  # m/s³/√Hz: y
AXES = ("x", "y", "z")


def _term(v: float | None, upper95: float | None = None, reason: str = "") -> dict[str, Any]:
    if v is None:
        return {"value": None, "ci68": None, "ci95": None, "identified": False,
                "reason": reason or "the record is too short for K: needs ≈ 9 h",
                "unit": "U", "upper95": upper95}
    return {"value": v, "ci68": [0.98 * v, 1.02 * v], "ci95": [0.96 * v, 1.04 * v],
            "identified": True, "reason": "selected", "unit": "U", "upper95": None}


def _gm(sigma: float | None, tau: float | None) -> dict[str, Any]:
    return {"sigma": _term(sigma, reason="not supported by the data"),
            "tau_c": _term(tau, reason="no Gauss–Markov term")}


def _sensor_axes(name: str, sid: int, chip: str, unit: str, rate: float, ns: tuple, ks: tuple,
                 gm: tuple | None = None, warnings: dict | None = None) -> list[dict[str, Any]]:
    return [{"name": ax, "sensor": name, "sensor_id": sid, "chip": chip, "unit": unit,
             "rate_hz": rate, "samples_used": 720_000, "record_s": 3600.0,
             "terms": {"Q": _term(None), "N": _term(n), "B": _term(1e-5), "K": k,
                       "R": _term(None)},
             "gauss_markov": None if gm is None else gm[i],
             "warnings": list((warnings or {}).get(ax, []))}
            for i, (ax, n, k) in enumerate(zip(AXES, ns, ks, strict=True))]


def _doc(*, gyro_k: tuple | None = None, accel_k: tuple | None = None, gm: tuple | None = None,
         unit_g: str = "rad/s", unit_a: str = "m/s^2", f_g: float = 1.0, f_a: float = 1.0,
         accel: bool = True, checks: list | None = None, warnings: dict | None = None
         ) -> dict[str, Any]:
    """An analyze document: gyro + accel, three axes each, values in SI divided by f_*."""
    gk = gyro_k if gyro_k is not None else tuple(_term(k) for k in GYRO_K)
    ak = accel_k if accel_k is not None else tuple(_term(k) for k in ACCEL_K)
    axes = _sensor_axes("gyro", 0, "FXAS21002C", unit_g, RATE_G,
                        tuple(n / f_g for n in GYRO_N),
                        tuple(_scaled(k, 1.0 / f_g) for k in gk), gm, warnings)
    sensors = [{"sensor_id": 0, "name": "gyro", "chip": "FXAS21002C", "n_samples": 721_440}]
    if accel:
        axes += _sensor_axes("accel", 1, "MMA8451Q", unit_a, RATE_A,
                             tuple(n / f_a for n in ACCEL_N),
                             tuple(_scaled(k, 1.0 / f_a) for k in ak))
        sensors.append({"sensor_id": 1, "name": "accel", "chip": "MMA8451Q",
                        "n_samples": 719_280})
    d: dict[str, Any] = {"file": "bench.imlog", "sensors": sensors, "axes": axes}
    if checks is not None:
        d["checks"] = checks
    return d


def _scaled(t: dict[str, Any], f: float) -> dict[str, Any]:
    out = dict(t)
    for k in ("value", "upper95"):
        if out.get(k) is not None:
            out[k] = out[k] * f
    for k in ("ci68", "ci95"):
        if out.get(k) is not None:
            out[k] = [v * f for v in out[k]]
    return out


def _text(doc: dict[str, Any], fmt: str, **kw: Any) -> str:
    return E.render(E.imu_model(doc, created_utc="2026-01-02T03:04:05Z",
                                **{k: v for k, v in kw.items() if k in ("inflate",
                                                                         "fallback_k")}),
                    fmt, **{k: v for k, v in kw.items() if k in ("topic", "vins_units")})


def _opencv(text: str) -> dict[str, Any]:
    """Parse an OpenCV FileStorage YAML file: its first line is the ``%YAML:1.0`` directive,
    which OpenCV's parser reads and skips (PyYAML spells directives ``%YAML 1.1``)."""
    first, rest = text.split("\n", 1)
    assert first == "%YAML:1.0"
    return yaml.safe_load(rest)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=2e-6)


def test_kalibr_values_are_the_worst_axis_of_the_analyze_document():
    d = yaml.safe_load(_text(_doc(), "kalibr"))  # Kalibr reads it with yaml.safe_load
    assert set(d) == {"accelerometer_noise_density", "accelerometer_random_walk",
                      "gyroscope_noise_density", "gyroscope_random_walk", "rostopic",
                      "update_rate"}
    assert _close(d["gyroscope_noise_density"], max(GYRO_N))
    assert _close(d["gyroscope_random_walk"], max(GYRO_K))
    assert _close(d["accelerometer_noise_density"], max(ACCEL_N))
    assert _close(d["accelerometer_random_walk"], max(ACCEL_K))
    assert d["rostopic"] == "/imu0" and isinstance(d["update_rate"], float)
    assert _close(d["update_rate"], RATE_G)
    assert all(isinstance(d[k], float) and d[k] > 0 for k in d if k != "rostopic")


def test_worst_axis_is_named_next_to_each_value_and_in_the_header():
    text = _text(_doc(), "kalibr")
    line = {ln.split(":")[0]: ln for ln in text.splitlines() if not ln.startswith("#")}
    assert "worst axis y" in line["gyroscope_noise_density"]
    assert "worst axis z" in line["gyroscope_random_walk"]
    assert "worst axis z" in line["accelerometer_noise_density"]
    assert "worst axis y" in line["accelerometer_random_walk"]
    # the header lists every axis with its intervals and marks the worst
    head = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert any("y: 0.00019" in ln and "<- worst" in ln for ln in head)
    assert any("x: 0.00017" in ln and "[0.0001666, 0.0001734] / [0.0001632, 0.0001768]" in ln
               for ln in head)


def test_openvins_file_is_an_opencv_yaml_imu_chain():
    text = _text(_doc(), "openvins", topic="/sensors/imu")
    d = _opencv(text)
    imu = d["imu0"]
    assert _close(imu["gyroscope_noise_density"], max(GYRO_N))
    assert _close(imu["gyroscope_random_walk"], max(GYRO_K))
    assert _close(imu["accelerometer_noise_density"], max(ACCEL_N))
    assert _close(imu["accelerometer_random_walk"], max(ACCEL_K))
    assert imu["rostopic"] == "/sensors/imu" and imu["model"] == "kalibr"
    assert _close(imu["update_rate"], RATE_G) and imu["time_offset"] == 0.0
    assert imu["T_i_b"] == [[float(i == j) for j in range(4)] for i in range(4)]
    for k in ("Tw", "R_IMUtoGYRO", "Ta", "R_IMUtoACC"):
        assert imu[k] == [[float(i == j) for j in range(3)] for i in range(3)]
    assert imu["Tg"] == [[0.0] * 3] * 3


def test_orbslam3_keys_units_and_integer_frequency():
    d = _opencv(_text(_doc(), "orbslam3"))
    assert set(d) == {"IMU.NoiseGyro", "IMU.NoiseAcc", "IMU.GyroWalk", "IMU.AccWalk",
                      "IMU.Frequency"}
    assert _close(d["IMU.NoiseGyro"], max(GYRO_N)) and _close(d["IMU.NoiseAcc"], max(ACCEL_N))
    assert _close(d["IMU.GyroWalk"], max(GYRO_K)) and _close(d["IMU.AccWalk"], max(ACCEL_K))
    # ORB-SLAM3's loader wants an integer rate and real noise values
    assert d["IMU.Frequency"] == 200 and isinstance(d["IMU.Frequency"], int)
    assert all(isinstance(d[k], float) for k in d if k != "IMU.Frequency")


def test_vins_discrete_is_density_times_root_rate_and_density_mode_is_plain():
    disc = _opencv(_text(_doc(), "vins"))
    dens = _opencv(_text(_doc(), "vins", vins_units="density"))
    s = math.sqrt(RATE_G)
    assert disc["imu"] == 1 and disc["imu_topic"] == "/imu0"
    for key, val in (("gyr_n", max(GYRO_N)), ("gyr_w", max(GYRO_K)), ("acc_n", max(ACCEL_N)),
                     ("acc_w", max(ACCEL_K))):
        assert _close(disc[key], val * s), key
        assert _close(dens[key], val), key
    text = _text(_doc(), "vins")
    assert "acc_n, gyr_n = N*sqrt(f)" in text and "[rad/s^2]" in text


def test_json_has_every_axis_with_intervals_and_matches_the_document():
    doc = _doc()
    j = json.loads(_text(doc, "json"))
    g = j["gyroscope"]
    assert j["update_rate_hz"] == RATE_G and j["created_utc"] == "2026-01-02T03:04:05Z"
    assert g["noise_density"]["axis"] == "y" and g["noise_density"]["unit"] == "rad/s/sqrt(Hz)"
    for a in doc["axes"][:3]:
        ax = g["noise_density"]["axes"][a["name"]]
        assert _close(ax["value"], a["terms"]["N"]["value"])
        assert ax["ci95"] == pytest.approx(a["terms"]["N"]["ci95"], rel=1e-12)
        assert ax["identified"] and ax["source"] == "identified"
    assert j["accelerometer"]["random_walk"]["axis"] == "y"
    assert j["accelerometer"]["random_walk"]["unit"] == "m/s^3/sqrt(Hz)"


def test_inflation_multiplies_every_value_and_is_stated():
    base = yaml.safe_load(_text(_doc(), "kalibr"))
    text = _text(_doc(), "kalibr", inflate=10.0)
    infl = yaml.safe_load(text)
    for k in ("accelerometer_noise_density", "accelerometer_random_walk",
              "gyroscope_noise_density", "gyroscope_random_walk"):
        assert _close(infl[k], 10 * base[k]), k
    assert infl["update_rate"] == base["update_rate"]
    assert "# inflation: x10 applied to every noise value below (--inflate 10)" in text
    assert text.count("x10 inflated (--inflate)") == 4
    j = json.loads(_text(_doc(), "json", inflate=10.0))
    nd = j["gyroscope"]["noise_density"]
    assert j["inflate"] == 10.0 and _close(nd["value"], 10 * nd["measured"])
    assert _close(nd["axes"]["y"]["value"], max(GYRO_N))  # per axis: as measured
    assert "inflation: none" in _text(_doc(), "kalibr")


@pytest.mark.parametrize("bad", [0.5, 0.0, -2.0, math.nan, math.inf])
def test_inflation_below_one_or_not_finite_is_refused(bad):
    with pytest.raises(E.ExportError, match="inflation factor must be a number >= 1"):
        E.imu_model(_doc(), inflate=bad)


def _k_missing() -> tuple:
    return (_term(2.0e-5), _term(None, upper95=4.0e-5,
                                 reason="the record is too short for K: needs ≈ 9.5 h"),
            _term(None, upper95=3.0e-5))


def test_a_k_not_identified_is_refused_with_term_sensor_axis_and_reason():
    with pytest.raises(E.TermNotIdentified) as e:
        E.imu_model(_doc(gyro_k=_k_missing()))
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith("K (rate random walk) of the gyroscope FXAS21002C (gyro) axis y "
                          "(also axis z) was not identified: the record is too short for K: "
                          "needs ≈ 9.5 h")
    assert "--fallback-k bound" in msg


def test_fallback_bound_uses_the_upper_limit_and_says_so():
    doc = _doc(gyro_k=_k_missing())
    text = _text(doc, "kalibr", fallback_k="bound")
    d = yaml.safe_load(text)
    assert _close(d["gyroscope_random_walk"], 4.0e-5)  # the largest of 2e-5, 4e-5, 3e-5
    line = next(ln for ln in text.splitlines() if ln.startswith("gyroscope_random_walk"))
    assert "worst axis y, 95 % UPPER BOUND, K not identified (--fallback-k bound)" in line
    assert "# fallback: a K that was not identified is replaced by its one-sided 95 %" in text
    assert "95 % upper bound 4e-05 used  <- worst" in text
    # identified K values keep their own label
    acc = next(ln for ln in text.splitlines() if ln.startswith("accelerometer_random_walk"))
    assert "identified" in acc and "UPPER" not in acc
    j = json.loads(_text(doc, "json", fallback_k="bound"))
    rw = j["gyroscope"]["random_walk"]
    assert rw["source"] == "upper95" and rw["axes"]["y"]["identified"] is False
    assert rw["axes"]["x"]["source"] == "identified" and j["fallback_k"] == "bound"


def test_fallback_without_a_bound_and_an_unidentified_n_are_still_refused():
    no_bound = (_term(None, upper95=None), _term(1e-5), _term(1e-5))
    with pytest.raises(E.TermNotIdentified, match="no 95 % upper bound could be computed"):
        E.imu_model(_doc(accel_k=no_bound), fallback_k="bound")
    doc = _doc()
    doc["axes"][4]["terms"]["N"] = _term(None, reason="no fit: too few samples")
    with pytest.raises(E.TermNotIdentified, match=r"^N \(white noise\) of the accelerometer "
                       r"MMA8451Q \(accel\) axis y was not identified: no fit: too few "
                       r"samples; this term has no fallback"):
        E.imu_model(doc, fallback_k="bound")


def test_non_si_axis_units_are_converted():
    d2r = math.pi / 180.0
    doc = _doc(unit_g="deg/s", unit_a="g", f_g=d2r, f_a=E.G0)  # the same noise, other units
    d = yaml.safe_load(_text(doc, "kalibr"))
    assert _close(d["gyroscope_noise_density"], max(GYRO_N))
    assert _close(d["accelerometer_random_walk"], max(ACCEL_K))


def test_documents_that_cannot_be_exported():
    with pytest.raises(E.ExportError, match="no accelerometer in the document"):
        E.imu_model(_doc(accel=False))
    j = json.loads(E.render(E.imu_model(_doc(accel=False), require=()), "json"))
    assert j["accelerometer"] is None and j["gyroscope"]["noise_density"]["axis"] == "y"
    with pytest.raises(E.ExportError, match="the format needs both"):
        E.render(E.imu_model(_doc(accel=False), require=()), "kalibr")
    doc = _doc()
    for a in doc["axes"]:
        a["unit"] = "arb"
    with pytest.raises(E.ExportError, match="axis unit 'arb' is not a gyroscope's"):
        E.imu_model(doc)
    two = _doc()
    two["axes"] += [dict(a, sensor="gyro2", sensor_id=5) for a in two["axes"][:3]]
    with pytest.raises(E.ExportError, match=r"2 gyroscopes \(gyro, gyro2\)"):
        E.imu_model(two)
    with pytest.raises(E.ExportError, match="not a ROS name"):
        _text(_doc(), "kalibr", topic="/imu0: evil")
    with pytest.raises(E.ExportError, match="unknown format"):
        _text(_doc(), "rovio")


def test_gauss_markov_discrete_form():
    sigma, tau, rate = 2e-4, 150.0, 200.0
    phi, q = E.gauss_markov_discrete(sigma, tau, rate)
    assert phi == pytest.approx(math.exp(-1.0 / (rate * tau)), rel=1e-15)
    assert q == pytest.approx(sigma**2 * (1 - phi**2), rel=1e-12)
    # the AR(1) recursion keeps the stationary variance: Var b = φ² Var b + q
    assert q / (1 - phi**2) == pytest.approx(sigma**2, rel=1e-12)


def test_gauss_markov_model_per_axis_in_json_and_header():
    gm = (_gm(3e-4, 120.0), _gm(None, None), _gm(2e-4, 80.0))
    doc = _doc(gm=gm)
    j = json.loads(_text(doc, "json"))
    g = j["gyroscope"]["gauss_markov"]
    phi, q = E.gauss_markov_discrete(3e-4, 120.0, RATE_G)
    assert g["x"]["identified"] and _close(g["x"]["phi"], phi)
    assert _close(g["x"]["driving_variance"], q) and g["x"]["unit"] == "rad/s"
    assert g["x"]["sigma_ci95"] == pytest.approx([0.96 * 3e-4, 1.04 * 3e-4])
    assert g["y"] == {"identified": False, "reason": "not supported by the data",
                      "sigma": None, "sigma_ci95": None, "tau_c_s": None, "tau_c_ci95": None,
                      "phi": None, "driving_variance": None, "unit": "rad/s"}
    assert j["accelerometer"]["gauss_markov"] is None  # no GM fit in the document
    text = _text(doc, "kalibr")
    assert f"phi = exp(-dt/T_c) = {phi:.9g}" in text
    assert "y: not identified (not supported by the data)" in text
    assert "not computed (the analyze document has no Gauss-Markov fit)" in text


def test_header_names_recording_date_tool_warnings_and_stays_a_comment():
    checks = [{"message": "motion: gyro excursion 3 deg/s at 120-130 s"},
              {"message": "line one\nrostopic: /evil"}]
    doc = _doc(checks=checks, warnings={"x": ["the model does not describe the curve"]})
    doc["file"] = "run\n1.imlog"
    text = _text(doc, "kalibr")
    head = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert "# recording: run\\x0a1.imlog" in head
    assert "# created: 2026-01-02T03:04:05Z by imulog " + cli.__version__ in head
    assert "#   - motion: gyro excursion 3 deg/s at 120-130 s" in head
    assert "#   - gyroscope FXAS21002C (gyro) axis x: the model does not describe the curve" \
        in head
    d = yaml.safe_load(text)
    assert d["rostopic"] == "/imu0"  # the newline in a message did not make a key
    assert "warnings: none" in _text(_doc(), "kalibr")


def _write(tmp_path, doc: dict[str, Any]) -> str:
    p = tmp_path / "run.json"
    p.write_text(json.dumps(doc))
    return str(p)


def test_cli_from_a_saved_document_writes_out(tmp_path, capsys):
    src = _write(tmp_path, _doc())
    out = tmp_path / "imu.yaml"
    assert cli.main(["export", src, "--format", "kalibr", "--out", str(out)]) == 0
    d = yaml.safe_load(out.read_text())
    assert _close(d["gyroscope_noise_density"], max(GYRO_N))
    assert capsys.readouterr().out == ""
    assert cli.main(["export", src, "--format", "orbslam3", "--inflate", "3"]) == 0
    assert _close(_opencv(capsys.readouterr().out)["IMU.NoiseAcc"], 3 * max(ACCEL_N))
    assert export_text(src, "kalibr", created_utc="X").count("# created: X by imulog") == 1


def test_cli_refusal_exit_status_and_usage_errors(tmp_path, capsys):
    src = _write(tmp_path, _doc(gyro_k=_k_missing()))
    assert cli.main(["export", src, "--format", "vins"]) == EXIT_REFUSED == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("imulog: K (rate random walk) of the "
                                                   "gyroscope")
    assert cli.main(["export", src, "--format", "vins", "--fallback-k", "bound"]) == 0
    capsys.readouterr()
    for bad in (["--inflate", "0.5"], ["--format", "rovio"], ["--topic", "a b"],
                ["--rate", "100"], ["--out", str(tmp_path / "no" / "x.yaml")]):
        argv = ["export", src, *(["--format", "kalibr"] if "--format" not in bad else []), *bad]
        assert cli.main(argv) == 2, bad
        assert capsys.readouterr().err.startswith("imulog: ")
    (tmp_path / "bad.json").write_text("{not json")
    assert cli.main(["export", str(tmp_path / "bad.json"), "--format", "json"]) == 1
    assert "not a JSON document" in capsys.readouterr().err


@pytest.mark.parametrize(("checks", "needle"), [
    ("x", "'checks' is not a list"),
    ([{"check": "motion"}], "checks[0] is not a check with a message"),
    ([{"message": "m", "severity": "fatal"}], "checks[0] has severity 'fatal', not one of "
                                              "warning, note"),
])
def test_a_saved_document_with_damaged_checks_is_refused(tmp_path, capsys, checks, needle):
    src = _write(tmp_path, {**_doc(), "checks": checks})
    assert cli.main(["export", src, "--format", "kalibr"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and src in err


def test_the_package_does_not_need_pyyaml():
    code = ("import sys; import imulog.cli, imulog.export, imulog.cmd_export; "
            "sys.exit('yaml' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
