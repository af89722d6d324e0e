"""tests/truthmatch.py on synthetic cases whose answers are known by construction.

A chip with a known sample clock (one or two runs), a "recording" built from it with chosen
losses, gaps and timestamp errors: the matcher must find the true instants, the accounting and
the error statistics, and must fail where the recording is wrong.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import truthmatch as tm
from simrun import ROOT

sys.path.insert(0, str(ROOT / "host" / "tests"))
import recwriter as rw

ODR = 800.0
PERIOD = 1e9 / ODR / (1 + 2000e-6)  # a +2000 ppm chip, ns
T_VALID = 1_000_000_000_000
START = T_VALID + 20_000_000  # acquisition starts 20 ms into the run
BOUND = 900_000.0  # ns


def chip(n: int = 4000, second_run_after: int | None = None, pause_ns: int = 0) -> tm.ChipTruth:
    """True instants of ``n`` samples; optionally a second run (after a reset) that starts
    ``pause_ns`` after sample ``second_run_after``."""
    k = np.arange(n)
    t = T_VALID + np.ceil(k * PERIOD).astype(np.int64)
    first = [0]
    if second_run_after is not None:
        j = second_run_after + 1
        t[j:] = t[second_run_after] + pause_ns + np.ceil((k[j:] - j) * PERIOD).astype(np.int64)
        first.append(j)
    f = np.array(first, np.int64)
    return tm.ChipTruth(t, f, t[f], np.append(t[f[1:] - 1], t[-1]))


def first_after_start(c: tm.ChipTruth) -> int:
    return int(np.searchsorted(c.instants_ns, START))


def timer_like_errors(n: int, rng: np.random.Generator) -> np.ndarray:
    """Errors as a 2 × ODR poller makes them: 116 µs … 0.55 period late (nearest-instant matching
    would pick the next sample for the later ones)."""
    return rng.integers(116_000, int(0.55 * PERIOD), n)


def gaps_of(*rows: tuple[int, int, int, bool, int]) -> tm.Gaps:
    """Gaps from (seq_first, count, reason, estimated, t_end_ns) rows."""
    a = np.array([r[:3] for r in rows], np.int64).reshape(-1, 3)
    return tm.Gaps(a[:, 0], a[:, 1], a[:, 2], np.array([r[3] for r in rows], bool),
                   np.array([r[4] for r in rows], np.int64))


def match(seq, t, gaps, c, bound=BOUND):
    return tm.match_sensor("gyro", np.asarray(seq), np.asarray(t), gaps, c, odr_hz=ODR,
                           t_start_ns=START, bound_ns=bound)


def test_clean_record_matches_every_sample_to_its_instant() -> None:
    c, rng = chip(), np.random.default_rng(1)
    k0 = first_after_start(c)
    seq = np.arange(3000)
    err = timer_like_errors(seq.size, rng)
    m = match(seq, c.instants_ns[k0 + seq] + err, tm.Gaps.empty(), c)
    assert m.identity_exact and m.identity_ok and m.produced == 3000
    assert np.array_equal(m.true_index, k0 + seq) and np.array_equal(m.err_ns, err)
    assert m.mismatched == 0 and m.duplicates == 0 and m.segments == 1
    e = err.astype(float)
    assert m.stats.mean_us == pytest.approx(e.mean() / 1e3)
    assert m.stats.rms_us == pytest.approx(np.sqrt(np.mean(e**2)) / 1e3)
    assert m.stats.p999_abs_us == pytest.approx(np.quantile(e, 0.999) / 1e3)
    assert m.stats.max_abs_us == pytest.approx(e.max() / 1e3)
    assert m.stats.frac_beyond_bound == 0.0
    # a tighter bound: the fraction beyond it, exactly
    m2 = match(seq, c.instants_ns[k0 + seq] + err, tm.Gaps.empty(), c, bound=400_000.0)
    assert m2.stats.frac_beyond_bound == pytest.approx(np.mean(err > 400_000))


def test_file_order_is_kept_and_early_timestamps_are_matched() -> None:
    """Reconstructed timestamps may precede the true instant; samples may be out of order in
    the file (two sensors' blocks interleave, a writer may reorder)."""
    c, rng = chip(), np.random.default_rng(2)
    k0 = first_after_start(c)
    seq = rng.permutation(2000)
    err = rng.integers(-200_000, 200_000, seq.size)
    m = match(seq, c.instants_ns[k0 + seq] + err, tm.Gaps.empty(), c)
    assert np.array_equal(m.err_ns, err) and m.identity_exact and m.mismatched == 0


def test_seq_zero_before_start_counts_as_produced() -> None:
    """The daemon primes each chip just before START: a sample produced in between is seq 0."""
    c = chip()
    k0 = first_after_start(c) - 1  # seq 0 was produced before START
    seq = np.arange(1000)
    m = match(seq, c.instants_ns[k0 + seq] + 300_000, tm.Gaps.empty(), c)
    assert m.identity_exact and m.produced == 1000 and m.mismatched == 0


def test_exact_gap_must_be_exact() -> None:
    c, rng = chip(), np.random.default_rng(3)
    k0 = first_after_start(c)
    seq = np.r_[0:1000, 1024:3000]  # 24 samples lost at seq 1000
    t = c.instants_ns[k0 + seq] + timer_like_errors(seq.size, rng)
    good = match(seq, t, gaps_of((1000, 24, 3, False, int(t[1000]))), c)
    assert good.identity_exact and good.identity_ok and good.segments == 2
    assert good.lost_by_reason == {"FIFO_OVERFLOW": 24} and good.tolerance == 0
    # the daemon says 23 and numbers the samples after the gap one too early: the true count
    # is found from the samples' own timing, so the file's books balance but the truth's do not
    seq_bad = np.r_[0:1000, 1023:2999]
    bad = match(seq_bad, t, gaps_of((1000, 23, 3, False, int(t[1000]))), c)
    assert bad.seq_identity_diff == 0
    assert bad.identity_diff == -1 and not bad.holes_ok and not bad.identity_ok
    assert bad.mismatched == 0  # the samples themselves are matched right


def test_estimated_gap_within_its_tolerance() -> None:
    c, rng = chip(), np.random.default_rng(4)
    k0 = first_after_start(c)
    seq = np.r_[0:1000, 1160:3000]  # 160 lost (a 200 ms stall at 800 Hz)
    t = c.instants_ns[k0 + seq] + timer_like_errors(seq.size, rng)
    tol = int(tm.estimate_tolerance(np.array([159]), ODR, BOUND)[0])
    assert tol == 1 + int(np.ceil(159 * tm.ODR_TOLERANCE + 2 * BOUND * 1e-9 * ODR))
    seq_est = np.r_[0:1000, 1159:2999]  # the daemon estimated 159
    ok = match(seq_est, t, gaps_of((1000, 159, 1, True, int(t[1000]))), c)
    assert ok.identity_diff == -1 and ok.identity_ok and ok.tolerance == tol
    far = tol + 1  # an estimate off by more than its tolerance
    seq_far = np.r_[0:1000, 1160 - far:3000 - far]
    bad = match(seq_far, t, gaps_of((1000, 160 - far, 1, True, int(t[1000]))), c)
    assert not bad.identity_ok and bad.identity_diff == -far


def test_unaccounted_loss_shows_as_mismatch() -> None:
    """A sample dropped without a GAP or a seq jump: the rest of the segment is off by one."""
    c, rng = chip(), np.random.default_rng(5)
    k0 = first_after_start(c)
    true_k = np.r_[0:2500, 2501:3001]  # sample 2500 silently dropped
    seq = np.arange(true_k.size)
    m = match(seq, c.instants_ns[k0 + true_k] + rng.integers(200_000, 500_000, seq.size),
              tm.Gaps.empty(), c)
    assert m.mismatched == 500  # the minority after the drop
    assert m.stats.frac_beyond_bound > 0.1
    # repeated samples (one true sample recorded twice) are duplicates
    true_k2 = np.r_[0:2000, 1999:2999]
    m2 = match(seq, c.instants_ns[k0 + true_k2] + 300_000, tm.Gaps.empty(), c)
    assert m2.mismatched == 1000


def test_loss_without_a_gap_record_breaks_the_files_identity() -> None:
    c = chip()
    k0 = first_after_start(c)
    seq = np.r_[0:1000, 1010:2000]  # a seq jump of 10 and no GAP
    m = match(seq, c.instants_ns[k0 + seq] + 300_000, tm.Gaps.empty(), c)
    assert m.seq_identity_diff == -10 and m.identity_diff == -10 and not m.identity_ok


def test_chip_reset_starts_a_new_run() -> None:
    """After a reset the chip is re-initialised (a new run ~100 ms later); the daemon's exact
    CHIP_RESET gap covers the old run's unread samples and the new run's before its first read."""
    c = chip(n=5000, second_run_after=2000, pause_ns=100_000_000)
    k0 = first_after_start(c)
    first_new = int(c.run_first[1])
    # recorded: the old run up to index 1991, then lost its last 9 and the new run's first 5
    n_old = 1992 - k0
    true_k = np.r_[k0:1992, first_new + 5:first_new + 2500]
    seq = np.r_[0:n_old, n_old + 14:n_old + 14 + 2495]
    t = c.instants_ns[true_k] + 250_000
    m = match(seq, t, gaps_of((n_old, 14, 4, False, int(t[n_old]))), c)
    assert np.array_equal(m.true_index, true_k)
    assert m.identity_exact and m.identity_ok and m.mismatched == 0
    assert m.produced == (first_new - k0) + 2500
    # an estimate from elapsed time would count the 100 ms the chip was in standby (~80
    # samples) as lost: not within an estimated gap's tolerance of the truth
    seq_t = np.r_[0:n_old, n_old + 94:n_old + 94 + 2495]
    m2 = match(seq_t, t, gaps_of((n_old, 94, 4, True, int(t[n_old]))), c)
    assert not m2.identity_ok and m2.identity_diff == 80


def test_leading_and_trailing_gaps() -> None:
    c = chip()
    k0 = first_after_start(c)
    seq = np.arange(8, 2000)
    t = c.instants_ns[k0 + seq] + 300_000
    t_tail = int(c.instants_ns[k0 + 2011] + 300_000)  # 12 more produced, then the run ends
    gaps = gaps_of((0, 8, 2, False, int(t[0])), (2000, 12, 2, False, t_tail))
    m = match(seq, t, gaps, c)
    assert m.identity_exact and m.identity_ok and m.produced == 2012
    assert list(m.hole_true_missing) == [8, 12] and list(m.hole_gap_count) == [8, 12]


def test_nothing_recorded() -> None:
    c = chip()
    m = match([], [], tm.Gaps.empty(), c)
    assert m.recorded == 0 and m.produced == 0 and m.identity_ok and m.stats.n == 0


def _write_truth(tmp: Path, c: tm.ChipTruth) -> Path:
    truth = tmp / "truth.json"
    with open(tmp / "truth.json.gyro.instants", "wb") as f:  # a name without .npy, as imusim's
        np.save(f, c.instants_ns)
    runs = [{"index": 0, "t_valid_ns": int(c.run_t_valid_ns[0]), "t_end_ns":
             int(c.run_t_end_ns[0]), "samples": int(c.instants_ns.size), "first_sample": 0}]
    truth.write_text(json.dumps({
        "format": "imusim-truth", "version": 1,
        "chips": {"gyro": {"chip": "FXAS21002C", "runs": runs, "samples": int(c.instants_ns.size),
                           "instants_file": "truth.json.gyro.instants"}},
        "faults": []}))
    return truth


def test_match_recording_reads_a_file_and_its_truth(tmp_path: Path) -> None:
    c = chip()
    k0 = first_after_start(c)
    seq = np.r_[0:1000, 1050:2000]
    t = c.instants_ns[k0 + seq] + 400_000
    w = rw.Writer([rw.Sensor(odr_hz=ODR)])
    w.add(5, [rw.event(0xFF, 1, START, "timer mode")])
    w.add(2, [rw.gap(0, 50, int(t[999]), int(t[1000]), 1000, 1)])
    w.add(1, [rw.sample(0, int(q), int(x), (0, 0, 0)) for q, x in zip(seq, t, strict=True)])
    rec = tmp_path / "rec.imlog"
    rec.write_bytes(w.bytes())
    truth = _write_truth(tmp_path, c)
    m = tm.match_recording(rec, truth, bound_ns=BOUND)["gyro"]
    # a 1.0 file: every gap is an estimate
    assert m.lost_estimated == 50 and m.identity_exact and m.identity_ok
    assert np.all(m.err_ns == 400_000) and m.stats.bound_us == BOUND / 1e3
    with pytest.raises(ValueError, match="states no timestamp error bound"):
        tm.match_recording(rec, truth)
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="not an imusim truth file"):
        tm.match_recording(rec, bad, bound_ns=BOUND)
    w2 = rw.Writer([rw.Sensor(odr_hz=ODR)])
    w2.add(1, [rw.sample(0, 0, START, (0, 0, 0))])
    rec2 = tmp_path / "nostart.imlog"
    rec2.write_bytes(w2.bytes())
    with pytest.raises(ValueError, match="no START event"):
        tm.match_recording(rec2, truth, bound_ns=BOUND)


def test_many_short_segments() -> None:
    """One sample lost every 7 (exact gaps) for a while, then a long clean stretch: short and
    long segments are matched alike."""
    c, rng = chip(n=6000), np.random.default_rng(6)
    k0 = first_after_start(c)
    lossy = np.arange(0, 2100)
    keep = np.r_[lossy[lossy % 7 != 6], 2100:5000]
    t = c.instants_ns[k0 + keep] + timer_like_errors(keep.size, rng)
    lost_seq = np.arange(6, 2100, 7)
    gaps = tm.Gaps(lost_seq, np.ones(lost_seq.size, np.int64), np.full(lost_seq.size, 3),
                   np.zeros(lost_seq.size, bool), np.zeros(lost_seq.size, np.int64))
    m = match(keep, t, gaps, c)
    assert m.segments == lost_seq.size + 1 and m.lost == 300
    assert np.array_equal(m.true_index, k0 + keep)
    assert m.identity_exact and m.identity_ok and m.mismatched == 0


def test_format_1_1_flags_and_stated_bound(tmp_path: Path) -> None:
    """A 1.1 file: the GAP's ESTIMATED flag decides exact vs estimated, and the descriptor's
    ``ts_error_bound_ns`` is the bound (the caller's is only a fallback)."""
    c = chip()
    k0 = first_after_start(c)
    seq = np.r_[0:1000, 1050:1500, 1601:2000]  # an exact gap of 50, an estimated 101 of 100
    true_k = np.r_[0:1000, 1050:1500, 1600:1999]
    t = c.instants_ns[k0 + true_k] + 400_000
    w = rw.Writer([rw.Sensor(odr_hz=ODR, ts_error_bound_ns=350_000)], minor=1)
    w.add(5, [rw.event(0xFF, 1, START, "fifo mode")])
    w.add(2, [rw.gap(0, 50, int(t[999]), int(t[1000]), 1000, 3),
              rw.gap(0, 101, int(t[1449]), int(t[1450]), 1500, 1, tm.GAP_ESTIMATED)])
    w.add(1, [rw.sample(0, int(q), int(x), (0, 0, 0)) for q, x in zip(seq, t, strict=True)])
    rec = tmp_path / "rec.imlog"
    rec.write_bytes(w.bytes())
    m = tm.match_recording(rec, _write_truth(tmp_path, c), bound_ns=BOUND)["gyro"]
    assert m.lost == 151 and m.lost_estimated == 101
    assert list(m.hole_gap_count) == [0, 50, 101, 0]
    assert list(m.hole_true_missing) == [0, 50, 100, 0]
    assert list(m.hole_tolerance[1:3]) == [0, int(tm.estimate_tolerance(np.array([101]), ODR,
                                                                          350_000)[0])]
    assert m.identity_diff == 1 and m.identity_ok
    assert m.stats.bound_us == 350.0 and m.stats.frac_beyond_bound == 1.0
