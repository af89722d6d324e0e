"""Regime: a quantisation-dominated signal (100 Hz, 10 minutes, the chip's counts).

Three ways quantisation dominates:

- **white phase noise** (the IEEE 952 Q term, slope −1: an angle quantised with enough noise
  or dither to make its error white; :func:`imulog.simnoise.simulate` ``Q``): Q dominates up to
  τ ≈ 0.1 s. Q and N must be covered.
- **rate noise below one count**: the chip's noise is 0.3 counts, so most samples repeat and
  the white level of the rounded output depends on where each axis' bias falls between two
  counts (by up to 2× here). The output's N is not the sensor's: the product must say so
  (:data:`imulog.analysis.MIN_NOISE_COUNTS`). At 0.8 counts the rounding is white noise of
  1/12 count² and N (with it) must be covered.
- **a coarse angle quantiser without dither** (delta-angle output, step 4× the noise of one
  sample's increment): the rounding error follows the angle and is not white, and the five-term
  model does not hold (the fit's goodness-of-fit test flags most axes, not all). The values only
  move in steps of 20 counts: the product finds that quantum
  (:func:`imulog.analysis.output_quantum`) and says that the short-τ terms are the quantiser's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import judge as J

RATE = 100.0
N_SAMPLES = int(600 * RATE)
SEEDS = range(6)
N_WHITE = J.GYRO_NOISE["N"]


def _maker(d, tag, make_x):
    def make(seed):
        return J.write_recording(d / f"{tag}{seed}.imlog", J.to_counts(make_x(seed)), RATE)
    return make


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("quant")


def test_white_phase_quantisation_noise_is_identified_within_its_interval(folder):
    noise = {"Q": N_WHITE * math.sqrt(0.1 / 3.0), "N": N_WHITE}  # Q = N at τ = 0.1 s
    truth = {"Q": noise["Q"], "N": J.n_out(N_WHITE, RATE)}
    tally, _ = J.judge_seeds(
        _maker(folder, "q", lambda s: J.gyro_axes(N_SAMPLES, RATE, s, noise)), SEEDS, truth,
        J.adev_truth(RATE, **noise))
    tally.check()
    assert tally.identified["Q"] >= 0.9 * 3 * len(SEEDS)


def _sub_count(sigma_counts: float):
    n = sigma_counts * J.LSB / math.sqrt(RATE)
    return n, lambda s: J.gyro_axes(N_SAMPLES, RATE, s, {"N": n})


def test_noise_below_a_count_is_flagged_as_the_quantisers(folder):
    n, make_x = _sub_count(0.3)
    tally, docs = J.judge_seeds(_maker(folder, "s", make_x), SEEDS, {"N": n})
    tally.check()
    for d in docs:
        for a in d["axes"]:
            (w,) = [w for w in a["warnings"] if "counts, below 0.6" in w]
            assert "not the sensor" in w
    # what the warning is about: the rounded output's white level is off by up to 2x
    ratio = [a["terms"]["N"]["value"] / n for d in docs for a in d["axes"]]
    assert max(ratio) > 1.5 and min(ratio) < 1.3


def test_noise_of_a_few_tenths_above_a_count_is_rounding_plus_noise(folder):
    n, make_x = _sub_count(0.8)
    tally, docs = J.judge_seeds(_maker(folder, "w", make_x), SEEDS, {"N": J.n_out(n, RATE)},
                                J.adev_truth(RATE, N=n))
    tally.check()
    assert tally.excused == 0 and tally.identified["N"] == 3 * len(SEEDS)
    assert not any(a["warnings"] for d in docs for a in d["axes"])


def _angle_quantised(seed: int) -> np.ndarray:
    """Delta-angle output: the angle rounded to a step of 20 counts·τ0, differenced."""
    x = J.gyro_axes(N_SAMPLES, RATE, seed, {"N": 0.004 * J.DEG})
    step = 20 * J.LSB / RATE  # rad; the increment noise of one sample is 0.26 steps
    theta = np.vstack([np.zeros(3), np.cumsum(x, axis=0) / RATE])
    return np.diff(np.rint(theta / step), axis=0) * step * RATE


def test_coarse_angle_quantisation_is_covered_or_flagged(folder):
    truth = {"Q": 20 * J.LSB / RATE / math.sqrt(12.0), "N": 0.004 * J.DEG}
    tally, docs = J.judge_seeds(_maker(folder, "a", _angle_quantised), SEEDS, truth)
    tally.check()
    # what covers them: the output's 20-count step is found and named on every axis
    for d in docs:
        for a in d["axes"]:
            assert any("steps of 20 counts" in w for w in a["warnings"]), a["warnings"]
