"""Regime: a constant bias 10⁴ times the noise, samples stored as float32.

float32 keeps 24 bits: at a bias of 10⁴ σ one unit in the last place is 2⁻²³·10⁴ σ ≈ 1.2e-3 σ,
so the stored samples themselves carry a rounding noise of ≈ 3.4e-4 σ (uniform, ulp/√12),
which changes the AVAR at τ0 by ≈ 1e-7 relative. What must not happen is a loss in the
estimator: a float32 running sum of the samples (the phase) would lose the noise entirely after
≈ 10⁴ samples. The project's phase removes the mean first (compensated float64 mean; x − mean
is then exact by Sterbenz' lemma) and sums in float64 blocks carried by TwoSum
(:func:`imulog.allan.phase`).

Stated tolerance: the OADEV estimate is a seminorm of the samples (the root mean square of a
linear map), so |σ̂(x₃₂) − σ̂(x₆₄)| ≤ σ̂(x₃₂ − x₆₄), the ADEV of the float32 rounding itself —
white noise of ulp/√12 whose ADEV is ulp(bias)/√12·√(τ0/τ) in expectation (at most 4× that
at the long τ of few degrees of freedom). The float32 record's ADEV must be
within that bound of the float64 record's at every τ, its fit within :data:`FIT_REL_TOL`, and
every method within its stated error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from imulog import allan

from . import judge as J

RATE = 100.0
N_SAMPLES = int(600 * RATE)
NOISE = {"N": 1e-3, "B": 2e-4, "K": 1e-5}  # rad/s-based units
SIGMA = NOISE["N"] * math.sqrt(RATE)  # white noise of one sample, rad/s
BIAS = 1e4 * SIGMA
SEEDS = range(6)
#: Largest relative difference of the fitted values and interval ends of float32 and float64
#: records: far inside the intervals themselves (±10 % and wider at 10 minutes).
FIT_REL_TOL = 1e-3


def _samples(seed: int) -> np.ndarray:
    x = J.gyro_axes(N_SAMPLES, RATE, seed, NOISE, bias=(0.0, 0.0, 0.0))
    return x - x.mean(axis=0) + BIAS


@pytest.fixture(scope="module")
def docs(tmp_path_factory):
    d = tmp_path_factory.mktemp("f32")
    out = {}
    for dtype in (np.float32, np.float64):
        def make(seed, dtype=dtype):
            p = d / f"{np.dtype(dtype).name}-{seed}.npy"
            np.save(p, _samples(seed).astype(dtype))
            return p
        out[np.dtype(dtype).name] = J.judge_seeds(
            make, SEEDS, NOISE, J.adev_truth(RATE, lsb=0.0, **NOISE), rate_hz=RATE,
            unit="rad/s")
    return out


def test_every_method_within_its_stated_error_in_float32(docs):
    tally, _ = docs["float32"]
    tally.check()
    assert tally.identified["N"] == 3 * len(SEEDS)


def test_float32_matches_float64_within_the_rounding_bound(docs):
    _, d32 = docs["float32"]
    _, d64 = docs["float64"]
    ulp = float(np.spacing(np.float32(BIAS)))
    for i, seed in enumerate(SEEDS):
        x64 = _samples(seed)
        r = x64.astype(np.float32).astype(np.float64) - x64  # the float32 rounding, rad/s
        for k, (a, b) in enumerate(zip(d32[i]["axes"], d64[i]["axes"], strict=True)):
            tau = np.asarray(a["adev"]["tau_s"])
            m = np.rint(tau * RATE).astype(np.int64)
            bound = allan.oadev(r[:, k], RATE, m).adev
            assert np.all(bound <= 4.0 * ulp / math.sqrt(12.0) / np.sqrt(m))
            diff = np.abs(np.asarray(a["adev"]["adev"]) - np.asarray(b["adev"]["adev"]))
            assert np.all(diff <= bound * (1 + 1e-6) + 1e-12 * np.asarray(b["adev"]["adev"]))
            assert a["model"]["selected"] == b["model"]["selected"]
            for name in J.TERMS:
                ta, tb = a["terms"][name], b["terms"][name]
                assert ta["identified"] == tb["identified"]
                if ta["identified"]:
                    np.testing.assert_allclose([ta["value"], *ta["ci95"]],
                                               [tb["value"], *tb["ci95"]], rtol=FIT_REL_TOL)
            assert a["bias"]["value"] == pytest.approx(b["bias"]["value"], rel=1e-7)


def test_phase_keeps_float64_precision_where_a_float32_sum_loses_the_noise():
    x64 = _samples(0)[:, 0]
    x32 = x64.astype(np.float32)
    _, theta, mean = next(allan.phases(x32[:, None], RATE))
    assert mean == pytest.approx(float(np.mean(x32.astype(np.longdouble))), rel=1e-15)
    # reference: the same phase (same mean) summed in extended precision
    xl = x32.astype(np.longdouble) - np.longdouble(mean)
    ref = np.concatenate(([0], np.cumsum(xl))) / np.longdouble(RATE)
    scale = float(np.max(np.abs(ref)))
    assert float(np.max(np.abs(theta - ref))) <= 1e-14 * scale
    m = np.array([1, 10, 100, 1000])
    good = allan.oadev_phase(theta, RATE, m).adev
    exact = allan.oadev_phase(np.asarray(ref, dtype=np.float64), RATE, m).adev
    np.testing.assert_allclose(good, exact, rtol=1e-9)
    # the naive estimator, a float32 running sum of the raw samples, is far off: the test of
    # the phase above can fail
    naive = np.concatenate(([0.0], np.cumsum(x32, dtype=np.float32))).astype(np.float64) / RATE
    bad = allan.oadev_phase(naive, RATE, m).adev
    assert np.max(np.abs(bad / exact - 1.0)) > 0.5
