"""Regime: a 10-minute record (100 Hz, FXAS21002C-sized N + B + K, the chip's counts).

Ten minutes reach τ = 150 s: N is well measured, B barely, and K (which needs hours) not at all.
The product must give N and B with intervals that cover the truth, and for K either an
interval that covers it or "not identified" (here: "the record is too short for K: needs ≈ X")
with a 95 % upper limit above the truth; the export then refuses K, or writes that upper limit
with ``fallback_k="bound"``.
"""

from __future__ import annotations

import pytest

from . import judge as J

RATE = 100.0
N_SAMPLES = int(600 * RATE)
SEEDS = range(8)
TRUTH = J.chip_truth(RATE)


@pytest.fixture(scope="module")
def judged(tmp_path_factory):
    make = J.gyro_maker(tmp_path_factory.mktemp("short"), N_SAMPLES, RATE, "r")
    return J.judge_seeds(make, SEEDS, TRUTH, J.adev_truth(RATE, **J.GYRO_NOISE))


def test_every_method_within_its_stated_error(judged):
    tally, _ = judged
    tally.check()
    assert tally.identified["N"] == 3 * len(SEEDS)  # N is always there in 10 min
    assert tally.term_trials >= 3 * len(SEEDS)


def test_k_is_not_identified_with_a_reason_and_an_upper_limit(judged):
    tally, docs = judged
    # K is mostly out of reach (where it is identified, its interval is judged above)
    assert tally.not_identified["K"] >= 0.8 * 3 * len(SEEDS)
    for d in docs:
        for a in d["axes"]:
            k = a["terms"]["K"]
            if k["identified"]:
                continue
            assert k["value"] is None and k["upper95"] > 0
            assert k["reason"].startswith(("the record is too short for K",
                                           "not supported by the data"))
    # where the record is "too short", the record_length check says how long it must be
    short = [(d, a) for d in docs for a in d["axes"]
             if a["terms"]["K"]["reason"].startswith("the record is too short")]
    assert short
    for d, a in short:
        (c,) = [c for c in J.checks_on(d, a) if c["check"] == "record_length"
                and "identify K" in c["message"]]
        assert c["threshold"] > c["value"] == pytest.approx(600.0)


def test_export_refuses_k_or_writes_its_bound(judged):
    _, docs = judged
    for d in docs:
        k_everywhere = all(a["terms"]["K"]["identified"] for a in d["axes"])
        assert J.export_judgement(d) == ("written" if k_everywhere else "refused")
        assert J.export_judgement(d, fallback_k="bound") == "written"
