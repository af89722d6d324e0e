"""Jitter statistics on synthetic timestamps with known answers."""

import numpy as np

from imulog.format import GAP_DTYPE
from imulog.jitter import fit_rate, jitter


def test_exact_intervals_and_rate_error():
    # 100 ppm fast clock: period 5 ms / (1 + 1e-4); nominal 200 Hz. Integer ns times.
    n = 10_001
    period_ns = 5_000_000 / (1 + 100e-6)
    seq = np.arange(n)
    t = np.rint(1e9 + seq * period_ns).astype(np.int64)
    r = jitter(t, seq, 200.0)
    assert abs(r.rate_error_ppm - 100.0) < 1e-3
    assert abs(r.rate_measured_hz - 200.02) < 1e-6
    dt = np.diff(t)
    assert r.interval_s.min == dt.min() * 1e-9 and r.interval_s.max == dt.max() * 1e-9
    assert r.interval_s.mean == (t[-1] - t[0]) / (n - 1) * 1e-9
    assert r.dropped == r.duplicates == r.out_of_order == 0


def test_known_interval_distribution():
    dt = np.array([4, 6] * 500 + [10], dtype=np.int64) * 1_000_000
    t = np.concatenate(([0], np.cumsum(dt)))
    r = jitter(t, np.arange(t.size), 200.0)
    iv = r.interval_s
    assert iv.n == 1001 and iv.min == 0.004 and iv.max == 0.010
    assert abs(iv.mean - dt.mean() * 1e-9) < 1e-15
    assert abs(iv.p99 - 0.006) < 1e-12
    assert r.time_gaps == 1 and r.time_gap_samples == 1


def test_drops_duplicates_out_of_order_and_gap_records():
    seq = np.array([0, 1, 2, 5, 6, 6, 7, 12, 9, 13])  # lost 3,4 and 8,10,11; dup 6; 9 late
    t = seq * 5_000_000
    gaps = np.zeros(1, dtype=GAP_DTYPE)
    gaps["seq_first"], gaps["count"] = 3, 2
    r = jitter(t, seq, 200.0, gaps=gaps)
    assert r.dropped == 5  # 0..13 is 14 seqs, 9 distinct recorded
    assert r.duplicates == 1
    assert r.out_of_order == 1
    assert r.seq_gaps == 3  # file order: 2->5, 7->12, 9->13
    assert r.unexplained_seq_gaps == 2 and r.unexplained_seq_gap_samples == 4 + 3


def test_leading_loss_counts_as_dropped():
    seq = np.arange(10, 20)
    r = jitter(seq * 1000, seq, None)
    assert r.dropped == 10 and r.rate_error_ppm is None
    assert jitter(seq * 1000, seq, None, first_seq=None).dropped == 0


def test_fit_rate_edge_cases():
    assert fit_rate(np.array([5]), np.array([0])) is None
    assert fit_rate(np.array([5, 5]), np.array([3, 3])) is None
    assert jitter(np.array([], dtype=np.int64)).interval_s.n == 0


def _polled(ppm: float, odr: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Timer-polling timestamps: each sample stamped at the first 2 x ODR host tick after it."""
    seq = np.arange(int(seconds * odr * (1 + ppm * 1e-6)))
    true_ns = 3e6 + seq * (1e9 / (odr * (1 + ppm * 1e-6)))
    tick = 1e9 / (2 * odr)
    return (np.ceil(true_ns / tick) * tick).astype(np.int64), seq


def test_short_polled_record_does_not_claim_the_clock_error():
    """2 s at 100 Hz polled at 200 Hz: the beat has not slipped once; the error is unresolved."""
    t, seq = _polled(1500.0, 100.0, 2.0)
    # Without the known timestamp error the residuals are all 0 and the fit claims ±0 ppm.
    naive = jitter(t, seq, 100.0)
    assert naive.rate_uncertainty_ppm == 0.0 and naive.rate_error_ppm == 0.0
    r = jitter(t, seq, 100.0, timestamp_error_ns=1e9 / (4 * 100.0))
    assert r.rate_error_resolved is False
    assert abs(r.rate_error_ppm - 1500.0) <= r.rate_uncertainty_ppm


def test_long_polled_record_resolves_the_clock_error():
    t, seq = _polled(1500.0, 100.0, 600.0)
    r = jitter(t, seq, 100.0, timestamp_error_ns=1e9 / (4 * 100.0))
    assert r.rate_error_resolved is True
    assert abs(r.rate_error_ppm - 1500.0) <= r.rate_uncertainty_ppm < 100.0


def test_misestimated_gap_count_does_not_bias_the_rate():
    """A GAP whose estimated count is one too many shifts later seqs; runs get own offsets."""
    period_ns = 1e9 / 200.0 / (1 + 250e-6)
    seq_true = np.concatenate((np.arange(0, 1000), np.arange(1010, 3000)))
    t = np.rint(seq_true * period_ns).astype(np.int64)
    seq_file = seq_true.copy()
    seq_file[1000:] += 1  # the daemon estimated 11 lost instead of 10
    fit = fit_rate(t, seq_file)
    assert fit is not None and fit.runs == 2
    assert abs((fit.rate_hz / 200.0 - 1) * 1e6 - 250.0) < 1e-3
    # One global line through both runs would be off by about 1 sample in 3000: ~100+ ppm.
    s = seq_file - seq_file.mean()
    global_rate = 1e9 / (np.dot(s, t - t.mean()) / np.dot(s, s))
    assert abs((global_rate / 200.0 - 1) * 1e6 - 250.0) > 50.0


def test_fit_needs_a_degree_of_freedom():
    assert fit_rate(np.array([0, 5]), np.array([0, 1])) is None
    assert fit_rate(np.array([0, 5, 10]), np.array([0, 1, 2])) is not None
