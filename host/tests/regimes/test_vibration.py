"""Regime: a sinusoidal vibration (10 minutes at 100 Hz, the chip's counts; a sinusoid at
7.3 Hz on the x axis, FXAS21002C-sized noise on all three).

The ADEV of a sinusoid of amplitude A and frequency f, sampled at τ0 and averaged over m
samples, is A·|sin(π f m τ0) / (m sin(π f τ0))|·|sin(π f τ)| (τ = m τ0): a bump near τ = 1/(2f)
and lobes falling as 1/τ. The OADEV estimator must follow it (its intervals, made for noise,
are conservative for a deterministic part). A vibration above the 1-s windows of the motion
check averages out there; it is the fit that must not turn it into a noise term: either its
terms cover the truth or the fit says the model does not describe the curve. The y and z
axes carry no vibration and must be unaffected.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import judge as J

RATE = 100.0
N_SAMPLES = int(600 * RATE)
F_HZ = 7.3
SEEDS = range(6)
TRUTH = J.chip_truth(RATE)


def sine_avar(amplitude: float):
    """τ → AVAR of the sampled sinusoid (U²)."""
    def f(tau: np.ndarray) -> np.ndarray:
        m = np.rint(tau * RATE)
        h = np.sin(math.pi * F_HZ * m / RATE) / (m * math.sin(math.pi * F_HZ / RATE))
        return (amplitude * h * np.sin(math.pi * F_HZ * tau)) ** 2
    return f


@pytest.mark.parametrize("amplitude_dps", [1.0, 0.1])
def test_every_method_within_its_stated_error_or_the_fit_flags_the_curve(tmp_path,
                                                                        amplitude_dps):
    a = amplitude_dps * J.DEG
    t = np.arange(N_SAMPLES) / RATE

    def shake(x, seed):
        x[:, 0] += a * np.sin(2 * math.pi * F_HZ * t + seed)

    truth_x = J.adev_truth(RATE, extra=sine_avar(a), **J.GYRO_NOISE)
    tally, docs = J.judge_seeds(J.gyro_maker(tmp_path, N_SAMPLES, RATE, "v", add=shake), SEEDS,
                                TRUTH)
    tally.check()
    # the ADEV of the vibrating axis against its own truth (noise + sinusoid)
    adev = J.Tally()
    clean = J.Tally()
    for d in docs:
        adev.add({**d, "axes": d["axes"][:1]}, TRUTH, truth_x)
        clean.add({**d, "axes": d["axes"][1:]}, TRUTH, J.adev_truth(RATE, **J.GYRO_NOISE))
    adev.check()
    clean.check()
    if amplitude_dps >= 1.0:  # 3x the white noise of one sample: never taken for noise
        assert all(J.excused(d, d["axes"][0]) for d in docs)
