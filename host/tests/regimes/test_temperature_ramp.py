"""Regime: a temperature ramp (10 minutes at 100 Hz, the chip's counts; the board warms by
10 °C at a constant rate, TEMP records once a second in whole °C; each axis' bias follows the
temperature with its own coefficient).

A bias that follows a linear temperature ramp is a rate ramp, R = tempco · dT/dt, and its AVAR
R²τ²/2 is exact: the OADEV must cover noise + ramp. The fit then sees a rise at long τ that
ten minutes cannot tell from a rate random walk. What the product must do: the temperature
check names the axes whose bias follows the temperature, and the terms of the other axes must
be covered; where the tempco is too small for that check and the fit reads the ramp as K (or
R), the ``temperature_trend`` check names the term as possibly thermal.
"""

from __future__ import annotations

import numpy as np

from . import judge as J

RATE = 100.0
DUR_S = 600.0
N_SAMPLES = int(DUR_S * RATE)
DELTA_C = 10.0
SEEDS = range(6)
TEMPS = [(t, round(25.0 + DELTA_C * t / DUR_S)) for t in np.arange(0.0, DUR_S, 1.0)]


def _run(folder, tempco_dps_per_c: tuple[float, float, float]):
    """Judged records with the given tempco per axis (°/s per °C): the tally of the axes
    without a tempco, and the documents."""
    t = np.arange(N_SAMPLES) / RATE
    tc = np.asarray(tempco_dps_per_c) * J.DEG
    ramp = np.outer(DELTA_C * t / DUR_S, tc)  # rad/s

    def warm(x, seed):
        x += ramp

    make = J.gyro_maker(folder, N_SAMPLES, RATE, "t", add=warm, temps=TEMPS)
    docs = [J.report(make(s)) for s in SEEDS]
    truth_n = J.n_out(J.GYRO_NOISE["N"], RATE)
    tally = J.Tally()
    for seed, d in zip(SEEDS, docs, strict=True):
        for k, a in enumerate(d["axes"]):
            r = abs(float(tc[k])) * DELTA_C / DUR_S  # rad/s²
            tally.add({**d, "axes": [a]}, {**J.GYRO_NOISE, "N": truth_n, "R": r},
                      J.adev_truth(RATE, R=r, **J.GYRO_NOISE), label=f"seed {seed}")
    return tally, docs


def test_a_bias_that_follows_the_temperature_is_named_and_the_rest_is_right(tmp_path):
    tally, docs = _run(tmp_path, (0.05, 0.0, -0.05))
    tally.check()
    for d in docs:
        named = {c["axis"] for c in d["checks"] if c["check"] == "temperature"}
        assert named == {"x", "z"}, d["checks"]
        c = next(c for c in d["checks"] if c["check"] == "temperature")
        assert "10 °C" in c["message"]


def test_a_ramp_below_the_temperature_checks_power_is_not_read_as_k(tmp_path):
    tally, docs = _run(tmp_path, (0.02, 0.02, 0.02))
    tally.check()
    # what covers the axes read as K (or R): the steady drift is named on each of them
    trend = 0
    for d in docs:
        for a in d["axes"]:
            rising = [t for t in ("K", "R") if a["terms"][t]["identified"]]
            named = [c for c in d["checks"] if c["axis"] == a["name"]
                     and c["check"] in ("temperature", "temperature_trend")]
            if rising:
                assert named, (a["name"], a["terms"], d["checks"])
            trend += sum(c["check"] == "temperature_trend" for c in named)
    assert trend > 0
