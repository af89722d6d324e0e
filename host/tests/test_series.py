"""series: a sensor's samples → an evenly spaced series (gap policies, units, rate source)."""

import math

import numpy as np
import pytest
import recwriter as W

from imulog.reader import Recording
from imulog.series import SeriesError, from_array, from_recording, runs_from_seq


def _rec(tmp_path, seq, rate=200.0, raw=None, name="r.imlog", jitter=None):
    seq = np.asarray(seq)
    raw = raw if raw is not None else np.random.default_rng(5).integers(
        -200, 200, (seq.size, 3)).astype(np.int16)
    p = tmp_path / name
    p.write_bytes(W.array_recording({0: raw}, {0: seq}, rate, sensors=[W.GYRO],
                                    t_jitter_ns=None if jitter is None else {0: jitter}))
    return Recording(str(p)), raw


def test_runs_from_seq():
    assert runs_from_seq(np.array([0, 1, 2, 5, 6, 9])).tolist() == [[0, 3], [3, 5], [5, 6]]
    assert runs_from_seq(np.array([], dtype=np.int64)).shape == (0, 2)


def test_gap_aware_keeps_every_sample(tmp_path):
    seq = np.concatenate([np.arange(0, 1000), np.arange(1010, 3000), np.arange(3001, 4000)])
    rec, raw = _rec(tmp_path, seq)
    s = from_recording(rec, "gyro")
    assert s.policy == "aware" and s.n == seq.size and s.samples_missing == 11
    assert s.runs.tolist() == [[0, 1000], [1000, 2990], [2990, 3989]]
    assert s.gaps == 2 and s.values.dtype == np.int16
    np.testing.assert_array_equal(s.values, raw)
    assert math.isclose(s.record_s, 4000 / s.rate_hz)
    assert any("gap-aware" in n for n in s.notes)


def test_longest_and_interpolate(tmp_path):
    seq = np.concatenate([np.arange(0, 1000), np.arange(1010, 3000)])
    rec, raw = _rec(tmp_path, seq)
    s = from_recording(rec, "gyro", policy="longest")
    assert s.n == 1990 and s.seq_first == 1010 and s.seq_last == 2999
    np.testing.assert_array_equal(s.values, raw[1000:])
    s = from_recording(rec, "gyro", policy="interpolate")
    assert s.n == 3000 and s.filled == 10 and s.runs.tolist() == [[0, 3000]]
    np.testing.assert_allclose(s.values[:1000], raw[:1000])
    # the filled samples lie on the line between the neighbours
    np.testing.assert_allclose(s.values[1005], raw[999] + (raw[1000] - raw[999].astype(float))
                               * 6 / 11)


def test_interpolation_is_refused_beyond_the_recorded_count(tmp_path):
    """A crafted seq jump to 0x7FFFFFF0 would make --allow-gaps allocate gigabytes."""
    seq = np.array([0, 1, 2, 0x7FFFFFF0, 0x7FFFFFF1])
    rec, _ = _rec(tmp_path, seq)
    with pytest.raises(SeriesError, match="more than the 5 recorded") as e:
        from_recording(rec, "gyro", policy="interpolate")
    assert "\n" not in str(e.value)


def test_duplicates_and_order(tmp_path):
    seq = np.array([0, 1, 2, 2, 4, 3, 5, 6, 7, 8])
    rec, raw = _rec(tmp_path, seq)
    s = from_recording(rec, "gyro")
    assert s.n == 9 and s.runs.tolist() == [[0, 9]] and s.policy == "whole"
    assert any("1 duplicate" in n for n in s.notes)
    np.testing.assert_array_equal(s.values[3], raw[5])  # seq 3 came after seq 4 in the file


def test_units_and_scale(tmp_path):
    rec, _ = _rec(tmp_path, np.arange(100))
    g = W.GYRO
    s = from_recording(rec, "gyro")
    assert s.unit == "rad/s" and math.isclose(s.scale[0], g.scale)
    s = from_recording(rec, "gyro", unit="deg/s")
    assert s.unit == "deg/s" and math.isclose(s.scale[0], 0.0078125, rel_tol=1e-12)
    with pytest.raises(SeriesError, match="does not fit a sensor in rad/s"):
        from_recording(rec, "gyro", unit="g")


def test_rate_source(tmp_path):
    # 4000 samples (20 s) at 1000 ppm off the nominal 200 Hz: resolved even under the polled
    # timestamps' quarter-period error bound (3·1.25 ms / 20 s ≈ 190 ppm)
    rec, _ = _rec(tmp_path, np.arange(4000), rate=200.2)
    s = from_recording(rec, "gyro")
    assert s.rate_source == "measured" and abs(s.rate_hz / 200.2 - 1) < 1e-6
    assert from_recording(rec, "gyro", rate_hz=199.0).rate_source == "option"
    rec, _ = _rec(tmp_path, np.arange(50), rate=200.0, name="short.imlog",
                  jitter=np.random.default_rng(1).integers(0, 1_250_000, 50))
    s = from_recording(rec, "gyro")
    assert s.rate_source == "nominal" and s.rate_hz == 200.0
    assert any("does not resolve" in n for n in s.notes)


def test_too_few_and_from_array():
    x = np.zeros((2, 3))
    with pytest.raises(SeriesError, match="too few"):
        from_array(x, 100.0, label="x.npy")
    s = from_array(np.ones((10, 2), dtype=np.float32), 100.0, label="x.npy", unit="deg/s")
    assert s.n == 10 and s.axes == ("col0", "col1") and s.values.dtype == np.float32
    with pytest.raises(SeriesError, match="rate"):
        from_array(np.ones(10), float("nan"), label="x")


def test_preread_columns_and_a_first_sample_past_the_stamps_read(tmp_path):
    """from_recording(columns=...) gives what it reads itself; when the smallest seq lies past
    the stamps given (a file out of seq order), its stamp is read from the file."""
    from imulog.series import SERIES_COLUMNS

    seq = np.concatenate([np.arange(10, 500), np.arange(0, 10), np.arange(500, 900)])
    w = W.Writer([W.GYRO])
    w.add(1, [W.sample(0, int(q), 1_000_000_000 + int(q) * 5_000_000, (int(q) % 7, 1, -1))
              for q in seq])
    w.add(3, [W.temp(0, 25 + k, 1_000_000_000 + k * 1_000_000_000) for k in range(4)])
    p = tmp_path / "o.imlog"
    p.write_bytes(w.bytes())
    rec = Recording(str(p))
    own = from_recording(rec, 0, rate_hz=200.0)
    cols = rec.sensor_columns((0,), SERIES_COLUMNS)[0]
    given = from_recording(rec, 0, rate_hz=200.0, columns=cols)
    heads = {**cols, "t_ns": cols["t_ns"][:3], "flags": cols["flags"][:3]}
    short = from_recording(rec, 0, rate_hz=200.0, columns=heads)
    for s in (given, short):
        assert np.array_equal(s.values, own.values) and np.array_equal(s.runs, own.runs)
        assert s.notes == own.notes and s.seq_first == own.seq_first == 0
        assert np.array_equal(s.temperature.t_s, own.temperature.t_s)
    assert own.temperature.t_s[0] == pytest.approx(0.0)  # seq 0's stamp: 1 s, the first TEMP
