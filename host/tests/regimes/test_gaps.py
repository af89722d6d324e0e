"""Regime: gaps. Twelve gaps of 1–3000 samples in a 10-minute 100 Hz recording (the chip's
counts, FXAS21002C-sized noise), under the three gap policies.

- ``aware`` (default): only windows inside one run; no bias, fewer terms: the intervals must
  still cover the truth, and the ``gaps`` check must say how many terms were left out.
- ``longest``: the longest run only; a shorter record, same statement.
- ``interpolate``: a few one-sample gaps are harmless (the made-up share biases the short-τ
  ADEV low by about that share, far inside the intervals); long filled stretches are not white
  noise: the product must warn (the ``gaps`` check names the share; the straight filled lines
  trip the motion/step checks).
"""

from __future__ import annotations

import numpy as np
import pytest

from . import judge as J

RATE = 100.0
SPAN = int(600 * RATE)
SEEDS = range(6)
TRUTH = J.chip_truth(RATE)
ADEV = J.adev_truth(RATE, **J.GYRO_NOISE)


def _seq(seed: int, count: int, longest: int) -> np.ndarray:
    """Sequence numbers of a record with ``count`` gaps of 1..``longest`` samples."""
    rng = np.random.default_rng(seed)
    seq = np.arange(SPAN)
    cuts = np.sort(rng.choice(np.arange(1000, SPAN - 1000), count, replace=False))
    for c, n in zip(cuts, rng.integers(1, longest + 1, count), strict=True):
        seq[c:] += n
    return seq


def _maker(d, count: int, longest: int):
    def make(seed):
        seq = _seq(seed, count, longest)
        x = J.gyro_axes(int(seq[-1]) + 1, RATE, seed)[seq]
        return J.write_recording(d / f"g{count}-{longest}-{seed}.imlog", J.to_counts(x), RATE,
                                 seq=seq)
    return make


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("gaps")


@pytest.mark.parametrize("policy", ["aware", "longest"])
def test_gap_aware_and_longest_stay_within_their_stated_error(folder, policy):
    tally, docs = J.judge_seeds(_maker(folder, 12, 3000), SEEDS, TRUTH, ADEV, gaps=policy)
    tally.check()
    assert tally.identified["N"] == 3 * len(SEEDS)
    for d in docs:
        (c,) = [c for c in d["checks"] if c["check"] == "gaps"]
        assert "12 gap(s)" in c["message"]
        if policy == "aware":
            assert c["value"] == d["sensors"][0]["stretch"]["samples_missing"] > 0
            assert "% of the ADEV terms" in c["message"]
        else:
            assert "longest gap-free stretch" in c["message"]


def test_interpolating_single_samples_stays_within_the_stated_error(folder):
    tally, docs = J.judge_seeds(_maker(folder, 12, 1), SEEDS, TRUTH, ADEV, gaps="interpolate")
    tally.check()
    for d in docs:
        assert d["sensors"][0]["stretch"]["filled"] == 12
        assert any(c["check"] == "gaps" and "interpolation" in c["message"]
                   for c in d["checks"])


def test_interpolating_long_stretches_is_flagged(folder):
    tally, docs = J.judge_seeds(_maker(folder, 12, 3000), SEEDS, TRUTH, gaps="interpolate")
    tally.check()  # what is not flagged is right
    for d in docs:
        (c,) = [c for c in d["checks"] if c["check"] == "gaps"]
        assert "made up by linear interpolation" in c["message"]
        assert all(J.excused(d, a) for a in d["axes"])
