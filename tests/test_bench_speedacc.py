"""The speed–accuracy benchmark (bench/bench_speedacc.py): its reference estimators give the
numbers their definitions say, and its ``--quick`` run writes a section, JSON and two PNGs that
parse. Nothing here is timed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from imulog import allan
from imulog.simnoise import fft_len

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import baselines as bl


@pytest.fixture(scope="module")
def rate_noise():
    rng = np.random.default_rng(7)
    return 100.0, rng.standard_normal((3000, 2)) + 5.0


def test_allan_m_loop_equals_the_overlapping_estimator_of_its_phase(rate_noise):
    rate, x = rate_noise
    m = bl.allan_m_grid(x.shape[0])
    assert m[0] == 1 and m[-1] == 1024 and np.all(np.diff(m) > 0)
    loop = bl.allan_m_loop(x[:, :], rate, m[:12])
    for k in range(2):
        ref = allan.oadev_phase(np.cumsum(x[:, k]) / rate, rate, m[:12]).adev
        np.testing.assert_allclose(loop[:, k], ref, rtol=1e-10)
    assert bl.allan_m_terms(3000, [1, 10]) == 2998 + 2980


def test_nonoverlapping_adev_is_the_cluster_mean_definition(rate_noise):
    rate, x = rate_noise
    th = allan.phase(x[:, 0], rate)
    for mi in (1, 7, 50):
        means = x[: (x.shape[0] // mi) * mi, 0].reshape(-1, mi).mean(axis=1)
        want = np.sqrt(0.5 * np.mean(np.diff(means) ** 2))
        got, cnt = bl.nonoverlapping_adev(th, rate, [mi])
        assert cnt[0] == means.size - 1
        np.testing.assert_allclose(got[0], want, rtol=1e-9)


def test_pyramid_is_exact_below_2j_and_strided_above(rate_noise):
    rate, x = rate_noise
    th = allan.phase(x[:, 0], rate)
    m = np.array([1, 2, 5, 15, 40, 100])
    mu, ad, levels = bl.pyramid_adev(th, rate, m, j=8)
    np.testing.assert_array_equal(mu, [1, 2, 5, 15, 40, 96])  # 100: 12.5 strides of 8 → 12
    exact = allan.oadev_phase(th, rate, m).adev
    np.testing.assert_allclose(ad[:4], exact[:4], rtol=1e-12)  # m < 16: stride 1
    # m = 40: stride 4, the overlapping estimator of θ[::4] at m = 10
    ref = allan.oadev_phase(np.ascontiguousarray(th[::4]), rate / 4, [10]).adev[0]
    np.testing.assert_allclose(ad[4], ref, rtol=1e-12)
    assert [lv[0] for lv in levels] == [1, 4, 8]
    s, used = bl.pyramid_levels(np.array([31, 33, 1000]), 8)
    np.testing.assert_array_equal(s, [2, 4, 64])
    np.testing.assert_array_equal(used, [32, 32, 1024])


def test_lsq5_recovers_an_exact_five_term_curve_and_can_go_negative():
    tau = np.logspace(-2, 3, 40)
    true = {"Q": 1e-4, "N": 5e-3, "B": 2e-3, "K": 2e-4, "R": 1e-6}
    from imulog.noise import basis

    av = sum(v * v * basis(t, tau) for t, v in true.items())
    c = bl.lsq5(tau, np.sqrt(av))
    for t, v in true.items():
        assert c[t] == pytest.approx(v * v, rel=1e-6)
    # white noise alone with a little scatter: some coefficient comes out negative
    rng = np.random.default_rng(3)
    noisy = np.sqrt((5e-3) ** 2 / tau * (1 + 0.05 * rng.standard_normal(tau.size)))
    assert min(bl.lsq5(tau, noisy).values()) < 0


def test_quick_run_writes_a_section_json_and_figures(tmp_path):
    out = tmp_path / "speedacc.md"
    figs = tmp_path / "figures"
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_speedacc.py"), "--quick",
                        "--out", str(out), "--figures", str(figs)],
                       capture_output=True, text=True, check=False)
    assert p.returncode == 0, p.stderr
    text = out.read_text(encoding="utf-8")
    assert text.startswith("## Analysis: speed against accuracy")
    assert "Command: `make bench" in text and "Machine: " in text
    assert "**(default)**" in text
    doc = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
    assert doc["seeds"] == 3 and doc["n"] == 720000
    assert set(doc["stats"]) >= {"full", "noK", "worst", "anymiss"}
    import matplotlib.image as mpimg

    for name in doc["figures"]:
        assert f"](figures/{name})" in text
        img = mpimg.imread(figs / name)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300


def test_fft_oadev_equals_the_exact_sums_and_loses_precision_with_the_wander(rate_noise):
    rate, x = rate_noise
    th = allan.phase(x[:, 0], rate)
    m = allan.log_grid(th.size - 1, 10)
    np.testing.assert_allclose(bl.fft_oadev(th, rate, m), allan.oadev_phase(th, rate, m).adev,
                               rtol=1e-9)
    # a phase that wanders (a large quadratic drift left in θ) costs the FFT route its digits
    drift = th + 1e3 * (np.arange(th.size) / th.size) ** 2
    err = np.abs(bl.fft_oadev(drift, rate, m[:3]) / allan.oadev_phase(drift, rate, m[:3]).adev - 1)
    assert err[0] > 1e-9


@pytest.mark.parametrize("n", [1, 2, 7, 1000, 1025, 17280001])
def test_fft_len_is_the_smallest_5_smooth_length(n):
    f = fft_len(n)  # (bench/baselines.fft_oadev pads with it, as imulog.simnoise does)
    assert f >= n
    r = f
    for p in (2, 3, 5):
        while r % p == 0:
            r //= p
    assert r == 1
    assert all(not _smooth(k) for k in range(n, f)) if f - n < 2000 else True


def _smooth(k: int) -> bool:
    for p in (2, 3, 5):
        while k % p == 0:
            k //= p
    return k == 1
