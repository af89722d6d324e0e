"""The simulator's CPU account in the truth file (docs/simulator.md "Truth file": ``sim_cpu_ns``,
``sim_cpu_brackets``, ``sim_cpu_probe_ns`` with ``IMUSIM_CPU=1``; ``process_cpu_ns``), which
bench/bench_acq.py subtracts from the process's CPU time to get the daemon's own.

The runs are in virtual time, so the daemon does exactly the same work in every run of one
configuration (same transfers, same records); only the CPU times vary with the machine, and the
assertions leave them wide margins.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from imulog.reader import Recording
from simrun import IMULOGD, IMUSIM

DRAIN_EDGE = 0x02  # DRAIN record flags bit 1 (docs/format.md)


def _heavy_section(chip: str, k: float) -> str:
    """Every noise and signal term of a chip model, amplitudes scaled by ``k`` (in the chip's
    output unit, dps or g), with a flicker band whose short end puts several flicker knots (each a
    Gauss-Markov update of every component) in every 800 Hz sample."""
    return (f"[{chip}]\nbias_instability = {k}\nflicker_band_s = 0.01 10000\n"
            f"rate_random_walk = {k / 10}\nrate_ramp = {k / 100}\nbias_tempco = {k / 10}\n"
            f"temperature_sine = 2 60\nvibration = {10 * k} {20 * k} {30 * k} 37\n"
            f"motion = rocking {100 * k} {200 * k} {300 * k} 5\n")


#: Far more simulator work per sample than the default white noise alone.
HEAVY = _heavy_section("gyro", 0.01) + _heavy_section("accel", 0.0001)


def _truth(tmp: Path, tag: str, scene: str, *args: str, cpu: str = "1") -> dict:
    """The truth file of 10 virtual seconds of imulogd at 800 Hz in ``scene`` (more daemon
    arguments in ``args``), with ``IMUSIM_CPU`` set to ``cpu``."""
    ini, rec, truth = tmp / f"{tag}.ini", tmp / f"{tag}.imlog", tmp / f"{tag}.truth.json"
    ini.write_text(scene)
    p = subprocess.run([str(IMUSIM), "--virtual-time", "--scenario", str(ini), "--truth",
                        str(truth), "--", str(IMULOGD), *args, "--rate", "800", "--duration",
                        "10", "--quiet", "--out", str(rec)],
                       capture_output=True, text=True, timeout=120, check=False,
                       env={**os.environ, "IMUSIM_CPU": cpu})
    assert p.returncode == 0, p.stderr
    return json.loads(truth.read_text())


def test_sim_cpu_is_a_part_of_the_process(firmware: Path, tmp_path: Path) -> None:
    """Every transfer is a bracket; the simulator's CPU time is a positive part of the
    process's, and each bracket's unseen clock-read cost is a plausible system-call time."""
    t = _truth(tmp_path, "timer", "", "--mode", "timer")
    transfers = t["chips"]["bus"]["transfers"]
    assert transfers > 2 * 800 * 10 * 0.99  # timer mode: each chip read at twice the ODR
    # one bracket per bus call (the transfers, and the ioctls that are none: I2C_SLAVE, ...),
    # the bus open, the setup and this writer
    assert transfers < t["sim_cpu_brackets"] < transfers + 100
    assert 0 < t["sim_cpu_probe_ns"] < 100_000
    assert 0 < t["sim_cpu_ns"] < t["process_cpu_ns"]
    # at least the unseen part of every bracket's clock reads is counted
    assert t["sim_cpu_ns"] >= t["sim_cpu_brackets"] * t["sim_cpu_probe_ns"]


def test_not_counted_unless_asked(firmware: Path, tmp_path: Path) -> None:
    """Without IMUSIM_CPU=1 no bracket is timed (they cost two system calls each): the keys are
    null, the process's CPU time is still stated; a bad value says so and counts nothing."""
    t = _truth(tmp_path, "off", "", "--mode", "timer", cpu="0")
    assert t["sim_cpu_ns"] is None and t["sim_cpu_brackets"] is None
    assert t["sim_cpu_probe_ns"] is None and t["process_cpu_ns"] > 0
    ini, rec, truth = tmp_path / "bad.ini", tmp_path / "bad.imlog", tmp_path / "bad.json"
    ini.write_text("")
    p = subprocess.run([str(IMUSIM), "--virtual-time", "--scenario", str(ini), "--truth",
                        str(truth), "--", str(IMULOGD), "--duration", "0.1", "--quiet", "--out",
                        str(rec)], capture_output=True, text=True, timeout=60, check=False,
                       env={**os.environ, "IMUSIM_CPU": "yes"})
    assert p.returncode == 0, p.stderr
    assert "imusim: IMUSIM_CPU: must be 0 or 1, not yes (CPU not counted)" in p.stderr
    assert json.loads(truth.read_text())["sim_cpu_ns"] is None


def test_gpio_calls_are_counted(firmware: Path, tmp_path: Path) -> None:
    """With the INT lines wired the edge reads run the models too: in fifo mode on the
    watermark edges every drain served by an edge took one event read (a bracket of its own)
    besides the transfers."""
    gpio = "[gpio]\nchip_name = gpiochip0\ngyro_int1 = 17\naccel_int1 = 22\n"
    t = _truth(tmp_path, "edges", gpio, "--mode", "fifo", "--gyro-int", "gpiochip0:17",
               "--accel-int", "gpiochip0:22")
    with Recording(tmp_path / "edges.imlog") as r:
        edge_drains = int(sum((r.drains(s)["flags"] & DRAIN_EDGE != 0).sum()
                              for s in ("gyro", "accel")))
    assert edge_drains > 2 * 800 * 10 / 5 * 0.9  # the watermark is 5 at 800 Hz
    assert t["sim_cpu_brackets"] >= t["chips"]["bus"]["transfers"] + edge_drains
    assert 0 < t["sim_cpu_ns"] < t["process_cpu_ns"]


def test_more_noise_costs_the_sim_not_the_daemon(firmware: Path, tmp_path: Path) -> None:
    """The same acquisition (timer mode: two transfers per sample) in the default scene and in
    one with every noise term: the simulator's CPU time grows by a large part, the daemon's
    (process − simulator) by far less than that growth. Each is the lower of two runs."""
    def cpu(tag: str, scene: str) -> tuple[int, int]:
        runs = [_truth(tmp_path, f"{tag}{i}", scene, "--mode", "timer") for i in range(2)]
        assert len({r["sim_cpu_brackets"] for r in runs}) == 1  # the same work, exactly
        return (min(r["sim_cpu_ns"] for r in runs),
                min(r["process_cpu_ns"] - r["sim_cpu_ns"] for r in runs))

    sim0, daemon0 = cpu("plain", "")
    sim1, daemon1 = cpu("heavy", HEAVY)
    grown = sim1 - sim0
    assert grown > 0.25 * sim0, (sim0, sim1)
    assert abs(daemon1 - daemon0) < 0.25 * grown, (daemon0, daemon1, grown)
