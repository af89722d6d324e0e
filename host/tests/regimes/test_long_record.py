"""Regime: a 24-hour record. Kept fast by a low rate: 10 Hz (864 000 samples per axis, the
chip's counts, FXAS21002C-sized N + B + K), three seeds.

A day reaches τ = 6 h, where K (1e-4 °/s/√s) dominates: N must be resolved to 0.2 %, and its
truth then includes the rounding of the counts (1/12 count² per sample at 10 Hz: +0.04 % on
N², :func:`regimes.judge.n_out`); B and K must be covered or not identified with a reason.
Long τ is where the flicker generator is checked (±2 % to τ = T/4) and where each ADEV point
rests on few degrees of freedom.
"""

from __future__ import annotations

import pytest

from . import judge as J

RATE = 10.0
N_SAMPLES = int(86400 * RATE)
SEEDS = range(3)
TRUTH = J.chip_truth(RATE)


@pytest.fixture(scope="module")
def judged(tmp_path_factory):
    make = J.gyro_maker(tmp_path_factory.mktemp("long"), N_SAMPLES, RATE, "r", seed0=100)
    return J.judge_seeds(make, SEEDS, TRUTH, J.adev_truth(RATE, **J.GYRO_NOISE))


def test_every_method_within_its_stated_error(judged):
    tally, docs = judged
    tally.check()
    assert tally.identified["N"] == tally.identified["B"] == 3 * len(SEEDS)
    assert max(a["adev"]["tau_s"][-1] for d in docs for a in d["axes"]) >= 86400 / 4 * 0.9


def test_the_export_writes_only_what_was_identified(judged):
    _, docs = judged
    for d in docs:
        k_everywhere = all(a["terms"]["K"]["identified"] for a in d["axes"])
        assert J.export_judgement(d) == ("written" if k_everywhere else "refused")
