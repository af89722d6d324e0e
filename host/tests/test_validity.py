"""Validity checks (:mod:`imulog.validity`) on synthetic records: each check trips on a made-up
fault and stays quiet on clean noise of realistic size (white + flicker + random walk + bias,
quantised like the chips), over several seeds; the ``analyze`` JSON, text and ``--strict``."""

from __future__ import annotations

import io
import json
import math
from dataclasses import replace

import numpy as np
import pytest
import recwriter as W

from imulog import validity as V
from imulog.analysis import AxisAdev, AxisAnalysis, analyze
from imulog.cli import main
from imulog.noise import NoiseFit, Term
from imulog.reader import Recording, SensorInfo
from imulog.series import Series, Temperature, from_array, from_recording
from imulog.simnoise import simulate

RATE = 100.0
DUR = 600.0
N = int(RATE * DUR)
T = np.arange(N) / RATE
DEG = math.pi / 180
G = 9.80665
#: Datasheet-sized noise (FXAS21002C, MMA8451Q) and biases, SI units.
NOISE = {1: dict(N=0.025 * DEG, B=0.006 * DEG, K=1e-4 * DEG, bias=(0.3 * DEG, -0.2 * DEG,
                                                                     0.1 * DEG)),
         2: dict(N=99e-6 * G, B=2e-5 * G, K=1e-6 * G, bias=(0.005 * G, -0.01 * G, 1.008 * G))}
SEEDS = range(5)


def _sensor(kind: int) -> SensorInfo:
    if kind == 1:
        return SensorInfo(0, 1, "gyro", 3, 0xD7, "FXAS21002C", 1, 0x21, 16, RATE,
                          250 * DEG, 0.0078125 * DEG, "rad/s", "250dps", "none", "XYZ",
                          (1, 1, 1), True, 1.0, ())
    return SensorInfo(1, 2, "accel", 3, 0x1A, "MMA8451Q", 1, 0x1D, 14, RATE, 2 * G, G / 4096,
                      "m/s^2", "2g", "high-res", "XYZ", (1, 1, 1), False, 0.0, ())


def _series(kind: int, seed: int, extra: np.ndarray | None = None, *,
            temperature: Temperature | None = None, **noise) -> Series:
    """Three axes of chip-like counts: the noise terms, plus ``extra`` (SI), quantised to the
    chip's LSB and clipped to its raw range."""
    s = _sensor(kind)
    p = {**NOISE[kind], **noise}
    bias = p.pop("bias")
    x = np.column_stack([simulate(N, RATE, **p, bias=bias[k], seed=1000 * kind + 10 * seed + k)
                         for k in range(3)])
    if extra is not None:
        x = x + extra
    top = (1 << (s.raw_bits - 1)) - 1
    counts = np.clip(np.rint(x / s.scale), -top - 1, top).astype(np.int16)
    return Series(label="syn", values=counts, scale=np.full(3, s.scale), unit=s.unit,
                  axes=("x", "y", "z"), rate_hz=RATE, rate_source="option",
                  runs=np.array([[0, N]]), policy="whole", samples_recorded=N, seq_first=0,
                  seq_last=N - 1, sensor=s, seq_runs=np.array([[0, N]]),
                  temperature=temperature)


def _on(axis: int, signal: np.ndarray) -> np.ndarray:
    e = np.zeros((N, 3))
    e[:, axis] = signal
    return e


def _kinds(checks: list[V.Check]) -> set[tuple[str, str | None]]:
    return {(c.check, c.axis) for c in checks}


def _ramp_temperature(delta_c: float = 10.0) -> Temperature:
    """A TEMP record once per second, rising by ``delta_c`` over the record, 1 °C counts."""
    t = np.arange(0.0, DUR, 1.0)
    return Temperature(t, np.round(25.0 + delta_c * t / DUR), "FXAS21002C (gyro) TEMP", 1.0)


# ---------------------------------------------------------------------------------------------
# Clean records: no warning from any statistical check, several seeds, both chips

@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", [1, 2])
def test_clean_static_record_gives_no_warning(kind, seed):
    s = _series(kind, seed, temperature=_ramp_temperature())  # temperature moves, bias does not
    w = V.WindowMeans(s)
    checks = (V.check_motion(s, windows=w) + V.check_bias_step(s, windows=w)
              + V.check_temperature(s, windows=w) + V.check_stuck(s) + V.check_saturation(s)
              + V.check_gaps(s))
    assert checks == []


@pytest.mark.parametrize("seed", SEEDS)
def test_random_walk_under_a_temperature_ramp_is_not_taken_for_a_temperature_effect(seed):
    # a rate random walk 10x the datasheet-sized one wanders far over 10 min, in a record whose
    # temperature rises monotonically: a regression of levels would call that a tempco
    s = _series(1, seed, temperature=_ramp_temperature(), K=1e-3 * DEG)
    assert V.check_temperature(s) == []


def test_slow_drift_is_neither_motion_nor_a_step():
    # a linear bias drift of 0.2 deg/s over the record (8x the white noise of a 1-s mean)
    s = _series(1, 0, _on(0, 0.2 * DEG * T / DUR))
    w = V.WindowMeans(s)
    assert V.check_motion(s, windows=w) == [] and V.check_bias_step(s, windows=w) == []


# ---------------------------------------------------------------------------------------------
# Each check trips on its fault

def test_motion_trips_on_a_bump_and_gives_its_span():
    bump = np.where((T >= 200.0) & (T < 205.0), 0.5 * DEG, 0.0)
    (c,) = [c for c in V.check_motion(_series(1, 0, _on(1, bump))) if c.axis == "y"]
    assert c.check == "motion" and c.sensor == "gyro" and c.unit == "rad/s"
    assert 199.0 <= c.t_start_s <= 200.5 and 204.5 <= c.t_end_s <= 206.0
    assert c.value == pytest.approx(0.5 * DEG, rel=0.2) and c.value > c.threshold
    assert "gyro y" in c.message and "deg/s" in c.message and "\n" not in c.message


def test_motion_trips_on_the_accelerometer_magnitude_under_rocking():
    rock = 2e-3 * G * np.sin(2 * np.pi * T / 10.0)  # ±2 mg along gravity, 10-s period
    checks = V.check_motion(_series(2, 0, _on(2, rock)))
    assert {("motion", None), ("motion", "z")} <= _kinds(checks)
    mag = next(c for c in checks if c.axis is None)
    assert "magnitude" in mag.message and mag.value == pytest.approx(2e-3 * G, rel=0.3)
    assert mag.t_start_s < 20.0 and mag.t_end_s > DUR - 20.0


def test_bias_step_trips_where_the_bias_jumps():
    step = np.where(T >= 300.0, 0.1 * DEG, 0.0)  # 0.1 deg/s: 11σ of the 15-s means' noise
    s = _series(1, 0, _on(0, step))
    checks = V.check_bias_step(s)
    assert _kinds(checks) == {("bias_step", "x")}
    (c,) = checks
    assert c.t_start_s <= 300.0 <= c.t_end_s and c.t_end_s - c.t_start_s < 5.0
    assert c.value == pytest.approx(0.1 * DEG, rel=0.3)
    assert V.check_motion(s) == []  # a step is not a transient


def test_stuck_axis_trips_on_repeated_samples():
    s = _series(1, 0)
    v = s.values.copy()
    v[20000:20300] = v[20000]  # 3 s of one repeated sample, all axes (the simulator's fault)
    checks = V.check_stuck(replace(s, values=v))
    assert _kinds(checks) == {("stuck_axis", a) for a in "xyz"}
    for c in checks:
        assert c.value >= 300 and c.threshold < 20 and c.unit == "samples"
        assert c.t_start_s == pytest.approx(200.0) and c.t_end_s == pytest.approx(203.0)


def test_repeat_runs_needs_longer_runs_on_a_coarse_axis_and_stops_at_breaks():
    rng = np.random.default_rng(5)
    coarse = np.rint(rng.normal(0.0, 0.3, 200_000))  # below one count: repeats are normal
    starts, _, limit = V.repeat_runs(coarse)
    assert starts.size == 0 and limit > 15
    fine = np.rint(rng.normal(0.0, 50.0, 100_000))
    fine[5000:5040] = fine[5000]
    starts, lengths, limit = V.repeat_runs(fine)
    assert starts.tolist() == [5000] and lengths.tolist() == [40] and limit < 10
    starts, lengths, _ = V.repeat_runs(fine, breaks=np.array([5020]))  # a gap inside the run
    assert sorted(lengths.tolist()) == [20, 20]


def test_saturation_trips_on_the_raw_range_end():
    spin = np.where((T >= 100.0) & (T < 101.0), 300 * DEG, 0.0)  # beyond ±256 deg/s
    checks = V.check_saturation(_series(1, 0, _on(2, spin)))
    (c,) = checks
    assert (c.check, c.axis, c.value, c.threshold) == ("saturation", "z", 100.0, 0.0)
    assert c.t_start_s == pytest.approx(100.0) and c.t_end_s == pytest.approx(101.0)
    assert V.check_saturation(_series(2, 0)) == []  # accel with 1 g on z: far from ±2 g


def test_temperature_trips_on_a_bias_that_follows_it():
    temp = _ramp_temperature()
    tempco = 0.05 * DEG  # rad/s per °C
    s = _series(1, 0, _on(0, tempco * np.interp(T, temp.t_s, temp.temp_c - 25.0)),
                temperature=temp)
    checks = V.check_temperature(s)
    assert _kinds(checks) == {("temperature", "x")}
    (c,) = checks
    assert c.value == pytest.approx(tempco * 10.0, rel=0.25) and c.value > c.threshold
    assert "10 °C" in c.message and "FXAS21002C (gyro) TEMP" in c.message
    assert 0.0 <= c.t_start_s < 60.0 and c.t_end_s > DUR - 60.0


def test_temperature_needs_a_temperature_change():
    const = Temperature(np.arange(0.0, DUR, 1.0), np.full(int(DUR), 25.0), "t", 1.0)
    drift = _on(0, 0.2 * DEG * T / DUR)
    assert V.check_temperature(_series(1, 0, drift, temperature=const)) == []
    assert V.check_temperature(_series(1, 0, drift)) == []  # no TEMP record at all


def _fake_analysis(name: str, needed: dict[str, float | None]) -> AxisAnalysis:
    terms = {k: Term(k, None, None, None, False, "r", 0.0, needed_s=needed.get(k))
             for k in ("Q", "N", "B", "K", "R")}
    fit = NoiseFit(terms=terms, gm=None, coef={}, selected=("N",), deviance=0.0, n_eff=1.0,
                   bic={})
    e = np.empty(0)
    ad = AxisAdev(name, "rad/s", e, e, e, e, e, e, e, (e, e), (e, e), 0.0)
    return AxisAnalysis(adev=ad, fit=fit, readings=None)


def test_record_length_reports_the_needed_length_from_the_fit():
    s = _series(1, 0)
    checks = V.check_record_length(s, [_fake_analysis("x", {"K": 3.6e4}),
                                       _fake_analysis("y", {})])
    (c,) = checks
    assert c.severity == "note" and not c.is_warning
    assert (c.check, c.axis, c.value, c.threshold, c.unit) == ("record_length", "x", DUR,
                                                               3.6e4, "s")
    assert "10 h" in c.message and "K" in c.message
    assert V.check_record_length(s, [_fake_analysis(a, {}) for a in "xyz"]) == []


def _rising(name: str, identified: tuple[str, ...]) -> AxisAnalysis:
    """A fake analysis of axis ``name`` whose fit identified the terms ``identified``."""
    a = _fake_analysis(name, {})
    terms = {k: replace(t, identified=k in identified) for k, t in a.fit.terms.items()}
    return replace(a, fit=replace(a.fit, terms=terms))


def test_temperature_trend_names_a_rising_term_under_a_steady_drift():
    s = _series(1, 0, temperature=_ramp_temperature())
    axes = [_rising("x", ("N", "K")), _rising("y", ("N",)), _rising("z", ("N", "R"))]
    checks = V.check_temperature_trend(s, axes)
    assert _kinds(checks) == {("temperature_trend", "x"), ("temperature_trend", "z")}
    for c in checks:
        assert c.is_warning and c.check in V.STATIC_CHECKS
        assert c.value == pytest.approx(10.0) and c.unit == "°C" and c.threshold == 2.0
        assert "rose steadily by 10 °C" in c.message and "\n" not in c.message
    assert "K identified" in checks[0].message and "R identified" in checks[1].message
    # an axis the temperature check already named is not named twice
    named = [V.Check("temperature", "gyro", "x", 0.0, DUR, 1.0, "rad/s", 0.5, "m")]
    assert _kinds(V.check_temperature_trend(s, axes, named=named)) == {
        ("temperature_trend", "z")}


def test_temperature_trend_needs_a_steady_drift_of_two_counts():
    axes = [_rising(a, ("N", "K")) for a in "xyz"]
    one = _ramp_temperature(1.4)  # 25..26 °C: one count
    assert V.check_temperature_trend(_series(1, 0, temperature=one), axes) == []
    t = np.arange(0.0, DUR, 1.0)  # ±3 °C, two periods: no steady drift
    sine = Temperature(t, np.round(25.0 + 3.0 * np.sin(4 * np.pi * t / DUR)), "t", 1.0)
    assert V.check_temperature_trend(_series(1, 0, temperature=sine), axes) == []
    assert V.check_temperature_trend(_series(1, 0), axes) == []  # no TEMP record


def _gapped(gap_at: int = 30000, missing: int = 500) -> Series:
    s = _series(1, 0)
    runs = np.array([[0, gap_at], [gap_at, N]])
    seq_runs = np.array([[0, gap_at], [gap_at + missing, N + missing]])
    return replace(s, runs=runs, seq_runs=seq_runs, policy="aware", gaps=1,
                   samples_missing=missing, seq_last=N + missing - 1)


def test_gaps_report_the_missing_share_and_the_estimators_loss():
    s = _gapped()
    axes, _ = analyze(s)
    (c,) = V.check_gaps(s, axes)
    assert (c.check, c.sensor, c.axis, c.value) == ("gaps", "gyro", None, 500.0)
    assert c.t_start_s == pytest.approx(300.0) and c.t_end_s == pytest.approx(305.0)
    assert "ADEV terms" in c.message and "0.83 %" in c.message
    assert V.check_gaps(_series(1, 0), axes) == []


def test_spans_after_a_gap_count_the_missing_time():
    s = _gapped()
    v = s.values.copy()
    v[40000:40500, 1] += np.int16(round(0.5 * DEG / s.scale[1]))  # bump at index 40000
    (c,) = [c for c in V.check_motion(replace(s, values=v)) if c.axis == "y"]
    assert c.t_start_s == pytest.approx(405.0, abs=1.0)  # 400 s of samples + the 5-s gap


def test_check_recording_runs_every_check_and_marks_what_it_concerns():
    s = _series(1, 0, _on(1, np.where((T >= 200.0) & (T < 205.0), 0.5 * DEG, 0.0)))
    axes, _ = analyze(s)
    checks = V.check_recording([s], [axes])
    assert ("motion", "y") in _kinds(checks)
    assert {c.check for c in checks} <= set(V.CHECKS)
    c = next(c for c in checks if c.check == "motion")
    assert set(c.as_dict()) == {"check", "sensor", "axis", "t_start_s", "t_end_s", "value",
                                "unit", "threshold", "message", "severity"}
    assert c.severity == "warning" and c.is_warning
    assert c.concerns("gyro", "y") and not c.concerns("gyro", "x")
    assert not c.concerns("accel", "y")


def test_limits():
    assert V.normal_limit(0.05, 1) == pytest.approx(1.959964, rel=1e-6)
    assert V.normal_limit(0.05, 10) == pytest.approx(2.807034, rel=1e-6)
    assert V.t_limit(0.05, 1, 10) == pytest.approx(2.228139, rel=0.01)
    assert V.t_limit(0.001, 1, 30) == pytest.approx(3.645959, rel=0.01)


def test_running_excursions_and_mean_steps_on_arrays():
    rng = np.random.default_rng(1)
    x = rng.normal(0.0, 1.0, 400)
    x[100:103] += 12.0
    exc, scale = V.running_excursions(x, 1.0)
    assert np.flatnonzero(np.abs(exc) / scale > 6).tolist() == [100, 101, 102]
    y = rng.normal(0.0, 1.0, 400)
    y[250:] += 4.0
    at, size, scale = V.mean_steps(y, 1.0, 15, 5.0)
    assert at.tolist() == [250] and size[0] == pytest.approx(4.0, abs=1.0)


# ---------------------------------------------------------------------------------------------
# The series a recording gives: runs in seq, the board temperature on the samples' time axis

def test_from_recording_carries_seq_runs_and_the_temperature():
    n = 4000
    seq = np.concatenate((np.arange(0, 1500), np.arange(1600, 1600 + n - 1500)))
    raws = {0: np.zeros((n, 3), np.int16), 1: np.zeros((n, 3), np.int16)}
    data = W.array_recording(raws, {0: seq, 1: np.arange(n)}, 200.0)
    t0 = 5_000_000_000  # array_recording's first stamp
    temps = [W.temp(0, 25 + k // 10, t0 + 2_000_000_000 + k * 1_000_000_000) for k in range(20)]
    blocks = 2 * math.ceil(n / 4096)
    data += W.block(blocks, 3, temps)
    rec = Recording(io.BytesIO(data))
    s = from_recording(rec, "gyro")
    assert s.seq_runs.tolist() == [[0, 1500], [1600, 1600 + n - 1500]]
    assert s.temperature is not None and s.temperature.source == "FXAS21002C (gyro) TEMP"
    assert s.temperature.t_s[0] == pytest.approx(2.0) and s.temperature.temp_c[-1] == 26.0
    a = from_recording(rec, "accel")  # no TEMP of its own: the board's, from the gyro
    assert a.temperature is not None and a.temperature.t_s[0] == pytest.approx(2.0)


# ---------------------------------------------------------------------------------------------
# analyze: JSON, text, --strict

def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def bumped_npy(tmp_path_factory):
    """Two white-noise columns at 100 Hz for 10 min, a 5-s bump on the second."""
    p = tmp_path_factory.mktemp("val") / "bump.npy"
    a = simulate(N, RATE, N=0.01, seed=11)
    b = simulate(N, RATE, N=0.01, seed=12) + np.where((T >= 200) & (T < 205), 0.2, 0.0)
    np.save(p, np.column_stack([a, b]))
    return p


def test_analyze_json_has_checks_and_marks_the_axis(capsys, bumped_npy):
    rc, out, err = _run(capsys, "analyze", bumped_npy, "--rate", "100", "--json")
    assert rc == 0, err
    d = json.loads(out)
    motion = [c for c in d["checks"] if c["check"] == "motion"]
    assert [c["axis"] for c in motion] == ["col1"] and motion[0]["sensor"] is None
    valid = {a["name"]: a["valid"] for a in d["axes"]}
    assert valid["col1"] is False
    assert valid["col0"] is not any(c["axis"] in ("col0", None) for c in d["checks"])


def test_analyze_text_prints_warnings_and_marks_terms(capsys, bumped_npy):
    rc, out, _ = _run(capsys, "analyze", bumped_npy, "--rate", "100")
    assert rc == 0
    assert "  warning: " in out and "col1: moving" in out
    col1 = out.split("axis col1")[1]
    assert "(run not static: see warnings)" in col1.split("readings")[0]


def test_analyze_strict_exits_4_on_a_warning(capsys, bumped_npy):
    rc, out, err = _run(capsys, "analyze", bumped_npy, "--rate", "100", "--json", "--strict")
    assert rc == 4
    assert json.loads(out)["checks"]  # the report is still written
    assert err.count("\n") == 1 and err.startswith("imulog: ") and "--strict" in err
    assert "motion" in err


def test_analyze_strict_passes_a_clean_record(capsys, tmp_path):
    raws = {0: np.column_stack([np.rint(np.random.default_rng(k).normal(0, 40, 6000))
                                for k in range(3)]).astype(np.int16)}
    p = tmp_path / "clean.imlog"
    p.write_bytes(W.array_recording(raws, {0: np.arange(6000)}, 200.0, sensors=[W.GYRO]))
    rc, out, err = _run(capsys, "analyze", p, "--json", "--strict")
    d = json.loads(out)
    assert rc == 0 and d["checks"] == [], (err, d["checks"])
    assert all(a["valid"] for a in d["axes"])


def test_from_array_series_has_no_recording_extras():
    s = from_array(np.zeros((10, 2)), 10.0, label="t")
    assert s.seq_runs is None and s.temperature is None


def test_block_means_from_the_analysis_phase_equal_those_of_the_samples():
    s = _gapped()
    bm = V.BlockMeans(s)
    analyze(s, phase_hook=bm)
    assert bm.complete
    g = V.window_grid(s)
    for k in range(3):
        np.testing.assert_allclose(bm.means[k], V._block_means(s, k, g), rtol=0, atol=1e-12)
    w0, w1 = V.WindowMeans(s), V.WindowMeans(s, bm)
    assert w0.sigma == pytest.approx(w1.sigma, rel=1e-9)
