"""Regime: an absent noise term (1 hour at 100 Hz, the chip's counts). Two records: white
noise only, and white noise with a strong rate random walk but no flicker at all.

A term the record does not contain must not be reported: its 95 % interval must include 0
(i.e. it is not identified) except at the rate the selection allows (a 1 % test per term), and
its 95 % upper limit must be a number. The terms that are there must be covered. The export
writes K only where it was identified, and refuses it (naming it) otherwise.
"""

from __future__ import annotations

import pytest

from . import judge as J

RATE = 100.0
N_SAMPLES = int(3600 * RATE)
SEEDS = range(5)
CASES = {
    "white only": {"N": J.GYRO_NOISE["N"]},
    "no flicker": {"N": J.GYRO_NOISE["N"], "K": 3e-3 * J.DEG},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_absent_terms_are_not_reported_and_present_ones_are_right(tmp_path, case):
    noise = CASES[case]
    truth = {**noise, "N": J.n_out(noise["N"], RATE)}

    def make(seed):
        x = J.gyro_axes(N_SAMPLES, RATE, 50 + seed, noise)
        return J.write_recording(tmp_path / f"a{seed}.imlog", J.to_counts(x), RATE)

    tally, docs = J.judge_seeds(make, SEEDS, truth, J.adev_truth(RATE, **noise))
    tally.check()
    n_axes = 3 * len(SEEDS)
    absent = [k for k in J.TERMS if k not in noise]
    spurious = sum(tally.identified.get(k, 0) for k in absent)
    assert spurious <= J.allowed_misses(n_axes * len(absent), p=0.01)
    for d in docs:
        for a in d["axes"]:
            for k in absent:
                t = a["terms"][k]
                if not t["identified"]:
                    assert t["reason"] and t["upper95"] is not None and t["upper95"] > 0
        expect = "written" if all(a["terms"]["K"]["identified"] for a in d["axes"]) \
            else "refused"
        assert J.export_judgement(d) == expect
    if "K" in noise:
        assert tally.identified["K"] == n_axes
