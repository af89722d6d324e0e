"""The suite's own parts: the expect-file reader (good files read as written, each kind of
mistake refused with one line naming the file and the key) and the truth's mean clock rate that
the jitter check compares with."""

from __future__ import annotations

from pathlib import Path

import pytest
from acceptance_expect import CountRange, ExpectError, load_expect

BASE = 'description = "d"\nseed = 3\nmode = "timer"\nrate_hz = 200\nduration_s = 8\n'


def _write(tmp_path: Path, text: str, ini: bool = True) -> Path:
    if ini:
        (tmp_path / "s.ini").write_text("")
    p = tmp_path / "s.expect.toml"
    p.write_text(text)
    return p


def test_a_full_file_reads_as_written(tmp_path: Path) -> None:
    e = load_expect(_write(tmp_path, BASE + """args = ["--quiet"]
[faults]
types = ["nack"]
count = 1
[accounting]
exact = true
max_duplicates = 2
[timestamps]
max_beyond_bound = 0.01
[gaps.gyro.READ_ERROR]
records = 1
samples = [17, 19]
[gaps.accel]
[events.gyro]
READ_ERROR = [1, 10]
[jitter]
recount = true
method = { gyro = "envelope" }
[analyze]
sensor = "gyro"
injected = ["N"]
absent = ["K"]
min_axes = 2
[known]
jitter = "reported"
"""))
    assert e.name == "s" and e.scenario == tmp_path / "s.ini" and e.seed == 3
    assert e.daemon_args() == ["--mode", "timer", "--rate", "200", "--duration", "8", "--quiet"]
    assert e.checks == {"faults", "accounting", "timestamps", "gaps", "events", "jitter",
                        "analyze"}
    assert e.gaps == {"gyro": {"READ_ERROR": (CountRange(1, 1), CountRange(17, 19))},
                      "accel": {}}
    assert e.events["gyro"]["READ_ERROR"] == CountRange(1, 10)
    assert e.jitter is not None and e.jitter.method == {"gyro": "envelope"} and e.jitter.recount
    assert e.analyze is not None and e.analyze.min_axes == 2 and e.analyze.absent == ("K",)
    assert e.exact and e.max_duplicates == 2 and e.known == {"jitter": "reported"}


@pytest.mark.parametrize(("text", "ini", "message"), [
    (BASE + "bogus = 1\n", True, "bogus: unknown key"),
    (BASE + "[jitter]\nrecount = 1\n", True, "jitter.recount: must be bool, not int 1"),
    (BASE.replace('mode = "timer"', 'mode = "poll"'), True, "mode: 'poll' is not one of"),
    (BASE.replace("seed = 3\n", ""), True, "seed: missing (required)"),
    (BASE + "[gaps.magnetometer]\n", True, "gaps.magnetometer: not a sensor"),
    (BASE + "[gaps.gyro.LOST]\nrecords = 1\n", True, "gaps.gyro.LOST: not a GAP reason"),
    (BASE + "[gaps.gyro.OVERWRITE]\nrecords = [3, 1]\n", True,
     "gaps.gyro.OVERWRITE.records: must be a count N or a range [lo, hi]"),
    (BASE + "[timestamps]\nmax_beyond_bound = 2\n", True,
     "timestamps.max_beyond_bound: 2 is outside 0..1"),
    (BASE + '[analyze]\nsensor = "gyro"\ninjected = ["N"]\nabsent = ["N"]\n', True,
     "analyze.absent: a term cannot be both injected and absent"),
    (BASE + '[analyze]\nsensor = "gyro"\ninjected = ["X"]\n', True,
     "analyze.injected: 'X' is not one of Q, N, B, K, R"),
    (BASE + '[known]\njitter = "x"\n', True,
     "known.jitter: names an assertion group the file does not ask for"),
    (BASE + "exit_code = 3\n[timestamps]\n", True,
     "exit_code: a run expected to fail has no recording to check"),
    (BASE + "[jitter\n", True, "not TOML"),
    (BASE, False, "its scenario s.ini is missing"),
])
def test_mistakes_are_refused_naming_file_and_key(tmp_path: Path, text: str, ini: bool,
                                                  message: str) -> None:
    p = _write(tmp_path, text, ini)
    with pytest.raises(ExpectError) as err:
        load_expect(p)
    assert str(err.value).startswith(f"{p}: ") and message in str(err.value)
    assert "\n" not in str(err.value)


def test_true_rate_is_the_clock_of_every_run_whatever_their_phases() -> None:
    """The truth's mean rate: a +150 ppm clock in two runs of unrelated phase (a reset between
    them) comes out at 150 ppm; a linear drift at its mean over the samples used."""
    import numpy as np
    import truthmatch as tm
    from acceptance_checks import true_rate_error_ppm

    period = 1e9 / (800 * (1 + 150e-6))
    a = np.ceil(1e9 + period * np.arange(3000)).astype(np.int64)
    b = np.ceil(4.37e9 + 0.3 * period + period * np.arange(5000)).astype(np.int64)
    chip = tm.ChipTruth(np.concatenate((a, b)), np.array([0, 3000]), np.array([0, 0]),
                        np.array([0, 0]))
    used = np.concatenate((np.arange(10, 2990), [-1], np.arange(3005, 8000)))
    assert true_rate_error_ppm(used, 800.0, chip) == pytest.approx(150.0, abs=1e-3)
    # drift: the rate rises linearly by 2 ppm over the run; the mean is 1 ppm
    k = np.arange(100_000, dtype=np.float64)
    drifting = np.cumsum(1e9 / (800 * (1 + 2e-6 * k / k[-1]))).astype(np.int64)
    one = tm.ChipTruth(drifting, np.array([0]), np.array([0]), np.array([0]))
    assert true_rate_error_ppm(np.arange(k.size), 800.0, one) == pytest.approx(1.0, abs=0.01)
