"""Regime: a moving base (10 minutes at 100 Hz, the chip's counts). The z axis rocks at
0.05 Hz (±0.3 °/s, 12× the white noise of a 1-s mean) through the second half of the record;
a knock of 2 s, 1 °/s, hits the y axis at 200 s. Rotation is signal, not noise: the ADEV of
those axes is the motion's, and their fitted terms would be wrong. The motion check must name
both axes (the bias-step check may too) and the export must carry the warnings; the x axis is
still and must be right.
"""

from __future__ import annotations

import math

import numpy as np

from . import judge as J

RATE = 100.0
N_SAMPLES = int(600 * RATE)
SEEDS = range(6)
TRUTH = J.chip_truth(RATE)


def test_motion_is_named_and_the_still_axis_is_right(tmp_path):
    t = np.arange(N_SAMPLES) / RATE

    def move(x, seed):
        x[:, 2] += 0.3 * J.DEG * np.sin(2 * math.pi * 0.05 * t + seed) * (t >= 300.0)
        x[:, 1] += 1.0 * J.DEG * ((t >= 200.0) & (t < 202.0))

    make = J.gyro_maker(tmp_path, N_SAMPLES, RATE, "m", add=move)
    tally, docs = J.judge_seeds(make, SEEDS, TRUTH)
    tally.check()
    still = J.Tally()
    for d in docs:
        moving = {c["axis"] for c in d["checks"] if c["check"] == "motion"}
        assert moving == {"y", "z"}, d["checks"]
        y = next(c for c in d["checks"] if c["check"] == "motion" and c["axis"] == "y")
        assert 199.0 <= y["t_start_s"] <= 200.5 and 201.5 <= y["t_end_s"] <= 203.0
        z = next(c for c in d["checks"] if c["check"] == "motion" and c["axis"] == "z")
        assert z["t_start_s"] >= 299.0
        assert [a["valid"] for a in d["axes"]][1:] == [False, False]
        still.add({**d, "axes": d["axes"][:1]}, TRUTH, J.adev_truth(RATE, **J.GYRO_NOISE))
        J.export_judgement(d, fallback_k="bound")  # carries every warning
    still.check()
    assert still.excused == 0
