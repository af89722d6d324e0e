"""Regime: a first-order Gauss–Markov bias (a hump) instead of flicker (1 hour at 100 Hz, the
chip's counts; σ_GM = 0.01 °/s, T_c = 20 s, with FXAS21002C-sized white noise; no flicker, no
random walk).

The ADEV rises to a peak of 0.62 σ_GM near τ = 1.9 T_c and falls again as white noise. Without
the Gauss–Markov candidates the top of the hump reads as a flicker floor: B must then be "not
identified" with the reason (the hump fits better), never a bias instability with a tight
interval. With ``gauss_markov=True`` σ_GM and T_c must be covered. The export refuses K (there
is none) and, with the Gauss–Markov fit, writes the bias model.
"""

from __future__ import annotations

import pytest

from . import judge as J

RATE = 100.0
N_SAMPLES = int(3600 * RATE)
SEEDS = range(4)
GM = (0.01 * J.DEG, 20.0)
NOISE = {"N": J.GYRO_NOISE["N"], "gm": GM}
TRUTH = {"N": J.n_out(J.GYRO_NOISE["N"], RATE), "GM": GM[0], "Tc": GM[1]}


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    d = tmp_path_factory.mktemp("hump")
    paths = {}
    for s in SEEDS:
        x = J.gyro_axes(N_SAMPLES, RATE, 70 + s, NOISE)
        paths[s] = J.write_recording(d / f"h{s}.imlog", J.to_counts(x), RATE)
    return paths


@pytest.mark.parametrize("gauss_markov", [False, True])
def test_a_hump_is_not_reported_as_bias_instability(records, gauss_markov):
    tally, docs = J.judge_seeds(records.__getitem__, SEEDS, TRUTH,
                                J.adev_truth(RATE, **NOISE), gauss_markov=gauss_markov)
    tally.check()
    n_axes = 3 * len(SEEDS)
    assert tally.identified.get("B", 0) <= J.allowed_misses(n_axes)
    if gauss_markov:
        assert tally.identified["sigma"] >= n_axes - J.allowed_misses(n_axes)
    else:
        hump = [a["terms"]["B"]["reason"] for d in docs for a in d["axes"]
                if "Gauss–Markov bias" in a["terms"]["B"]["reason"]]
        assert hump and all("--gauss-markov" in r for r in hump)
    for d in docs:
        assert J.export_judgement(d) == "refused"
