"""Regime: a saturated axis (10 minutes at 100 Hz, the chip's counts, ±250 °/s range). The y
axis turns at 260 °/s for 20 s (beyond the 16-bit raw range, ±256 °/s: its counts sit at
+32767); at 255.5 °/s for the rest of the record the noise crosses the range end now and
then. Clipped samples are not the sensor's noise. The saturation check must name the axis; the
other axes must be right.
"""

from __future__ import annotations

import numpy as np

from . import judge as J

RATE = 100.0
N_SAMPLES = int(600 * RATE)
SEEDS = range(6)
TRUTH = J.chip_truth(RATE)


def test_the_saturated_axis_is_named_and_the_others_are_right(tmp_path):
    t = np.arange(N_SAMPLES) / RATE
    turn = np.where((t >= 100.0) & (t < 120.0), 260.0, 255.5) * J.DEG

    def spin(x, seed):
        x[:, 1] += turn

    tally, docs = J.judge_seeds(J.gyro_maker(tmp_path, N_SAMPLES, RATE, "s", add=spin), SEEDS,
                                TRUTH)
    tally.check()
    others = J.Tally()
    for d in docs:
        (c,) = [c for c in d["checks"] if c["check"] == "saturation"]
        assert c["axis"] == "y" and c["value"] >= 20.0 * RATE
        assert c["t_start_s"] <= 100.0 and "range" in c["message"]
        assert not d["axes"][1]["valid"]
        others.add({**d, "axes": [d["axes"][0], d["axes"][2]]}, TRUTH,
                   J.adev_truth(RATE, **J.GYRO_NOISE))
    others.check()
    assert others.excused == 0
