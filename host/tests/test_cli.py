"""CLI: text and JSON output, plot, exit codes and one-line errors."""

import json

import numpy as np
import pytest
import recwriter as W

from imulog.cli import main


@pytest.fixture
def recfile(tmp_path):
    b, _ = W.simple_recording(n=3000, gyro_gap_at=2000, gap_count=4)
    p = tmp_path / "r.imlog"
    p.write_bytes(b)
    return str(p)


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_info(capsys, recfile):
    rc, out, err = run(capsys, "info", recfile)
    assert rc == 0 and err == ""
    assert "FXAS21002C" in out and "WHO_AM_I 0xD7" in out and "2023-11-14T22:13:20" in out
    rc, out, _ = run(capsys, "info", recfile, "--json")
    d = json.loads(out)
    g, a = d["sensors"]
    assert g["chip"] == "FXAS21002C" and g["samples"] == 3000 and g["lost"] == 4
    assert g["gaps"]["by_reason"] == {"OVERWRITE": {"count": 1, "samples": 4}}
    assert abs(a["duration_s"] - 2999 / 200) < 1e-12
    assert g["temperature"] == {"n": 15, "min_c": 25.0, "max_c": 27.0}
    assert g["end"]["matches_counted"] is True
    assert d["damage"]["closed_cleanly"] is True and d["damage"]["damaged_blocks"] == 0
    assert d["closed_cleanly"] is True and d["torn_tail_bytes"] == 0


def test_info_damaged(capsys, tmp_path, recfile):
    b = bytearray(open(recfile, "rb").read())
    first = b.find(W.SYNC)
    second = b.find(W.SYNC, first + 1)
    b[second + 50] ^= 0xFF
    p = tmp_path / "bad.imlog"
    p.write_bytes(bytes(b[:-10]))
    rc, out, _ = run(capsys, "info", str(p), "--json")
    d = json.loads(out)["damage"]
    assert rc == 0 and d["damaged_blocks"] == 1 and d["problems"][0]["offset"] == second
    assert d["torn_tail_bytes"] > 0 and d["closed_cleanly"] is False


def test_jitter(capsys, recfile, tmp_path):
    rc, out, _ = run(capsys, "jitter", recfile)
    assert rc == 0 and "measured 200.000000 Hz" in out
    rc, out, _ = run(capsys, "jitter", recfile, "--json")
    s = json.loads(out)["sensors"][0]
    assert s["dropped"] == 4 and s["gap_records"] == {"count": 1, "samples": 4}
    assert s["unexplained_seq_gaps"] == 0 and s["interval_s"]["mean"] == 0.005
    t = np.arange(100) / 50.0
    np.savetxt(tmp_path / "t.csv", np.column_stack([t, np.ones(100)]), delimiter=",")
    rc, out, _ = run(capsys, "jitter", str(tmp_path / "t.csv"), "--time-column", "0",
                     "--rate", "49.9", "--json")
    s = json.loads(out)["sensors"][0]
    assert rc == 0 and abs(s["rate_measured_hz"] - 50.0) < 1e-9 and s["chip"] is None


def test_allan(capsys, recfile, tmp_path):
    rc, out, _ = run(capsys, "allan", recfile)
    assert rc == 0 and "deg/s" in out and "gap-aware estimator uses all 3000" in out
    assert "nan" not in out.lower()
    rc, out, _ = run(capsys, "allan", recfile, "--json", "--sensor", "accel", "--taus",
                     "0.005,0.1,1.001")
    d = json.loads(out)
    ax = d["axes"]
    assert [a["name"] for a in ax] == ["x", "y", "z"] and ax[0]["unit"] == "m/s^2"
    assert ax[0]["m"] == [1, 20, 200] and ax[0]["n_terms"] == [2999, 2961, 2601]
    # intervals per τ: the estimate inside its 68 % inside its 95 % interval, alpha and EDF
    for a in ax:
        for k in range(3):
            assert (a["ci95"]["lo"][k] < a["ci68"]["lo"][k] < a["adev"][k] < a["ci68"]["hi"][k]
                    < a["ci95"]["hi"][k])
        assert a["alpha"] == [0, 0, 0] and a["edf"][0] > a["edf"][1] > a["edf"][2] > 1
    (s,) = d["sensors"]
    assert s["chip"] == "MMA8451Q" and all(a["chip"] == "MMA8451Q" for a in ax)
    assert s["unit"] == "m/s^2" and s["descriptor_unit"] == "m/s^2"
    # Timestamps exactly at the nominal ODR: nothing to resolve, so τ0 is the nominal one.
    assert s["rate_source"] == "nominal" and "rounded" in " ".join(s["notes"])
    assert "does not resolve the chip's clock error" in " ".join(s["notes"])
    rc, out, _ = run(capsys, "allan", recfile, "--json", "--allow-gaps")
    d = json.loads(out)
    g, a = d["sensors"]  # default: every sensor
    assert g["n_samples"] == 3004 and g["stretch"]["policy"] == "interpolate"
    assert g["stretch"]["filled"] == 4
    assert a["stretch"]["policy"] == "whole" and len(d["axes"]) == 6
    assert [x["unit"] for x in d["axes"]] == ["deg/s"] * 3 + ["m/s^2"] * 3
    assert g["unit"] == "deg/s" and g["descriptor_unit"] == "rad/s"  # one unit per axis
    rc, out, _ = run(capsys, "allan", recfile, "--json", "--sensor", "gyro", "--gaps",
                     "longest")
    g = json.loads(out)["sensors"][0]
    assert g["stretch"]["policy"] == "longest" and g["n_samples"] == 2000
    assert g["stretch"]["seq_first"] == 0 and g["stretch"]["seq_last"] == 1999
    # default: gap-aware, every recorded sample, terms only inside the two runs
    rc, out, _ = run(capsys, "allan", recfile, "--json", "--sensor", "gyro", "--taus", "0.5",
                     "--unit", "rad/s")
    d = json.loads(out)
    g = d["sensors"][0]
    assert g["stretch"]["policy"] == "aware" and g["n_samples"] == 3000
    assert g["stretch"]["samples_missing"] == 4 and d["axes"][0]["unit"] == "rad/s"
    assert d["axes"][0]["n_terms"] == [(2001 - 200) + (1001 - 200)]


def test_allan_unit_and_columns(capsys, recfile, tmp_path):
    rc, _, err = run(capsys, "allan", recfile, "--sensor", "accel", "--unit", "deg/s")
    assert rc == 1 and "does not fit a sensor in m/s^2" in err
    rc, out, _ = run(capsys, "allan", recfile, "--json", "--unit", "g")
    d = json.loads(out)
    assert [x["unit"] for x in d["axes"]] == ["deg/s"] * 3 + ["g"] * 3
    t = np.arange(2000) / 100.0
    x = np.random.default_rng(1).normal(size=2000)
    np.savetxt(tmp_path / "t.csv", np.column_stack([t, x, 2 * x]), delimiter=",",
               header="time,gx,gy", comments="")
    rc, out, err = run(capsys, "allan", str(tmp_path / "t.csv"), "--time-column", "0",
                       "--json")
    d = json.loads(out)
    assert rc == 0, err
    assert [a["name"] for a in d["axes"]] == ["gx", "gy"]  # the time column is no axis
    assert abs(d["sensors"][0]["rate_hz"] - 100.0) < 1e-6
    rc, out, _ = run(capsys, "allan", str(tmp_path / "t.csv"), "--time-column", "0",
                     "--columns", "gy", "--json")
    assert [a["name"] for a in json.loads(out)["axes"]] == ["gy"]
    rc, _, err = run(capsys, "allan", str(tmp_path / "t.csv"), "--rate", "100", "--columns",
                     "0,time")
    assert rc == 1 and "selected twice" in err
    # a time column left among the data is analysed as asked, but not without a word
    rc, out, _ = run(capsys, "allan", str(tmp_path / "t.csv"), "--rate", "100", "--json")
    notes = " ".join(json.loads(out)["sensors"][0]["notes"])
    assert rc == 0 and "column time increases at every row" in notes and "gx" not in notes


def test_taus_beyond_a_quarter_say_so(capsys, recfile):
    rc, out, _ = run(capsys, "allan", recfile, "--json", "--sensor", "accel", "--taus", "7")
    d = json.loads(out)
    assert rc == 0 and d["axes"][0]["n_terms"] == [201]
    assert "rest on fewer terms than the T/4 rule" in " ".join(d["sensors"][0]["notes"])
    assert d["axes"][0]["edf"][0] < 5


def test_broken_pipe_is_quiet():
    import subprocess
    import sys

    b, _ = W.simple_recording(n=3000)
    p = subprocess.run(
        f"{sys.executable} -c \"import sys; open('/tmp/_bp.imlog','wb').write(sys.stdin.buffer"
        f".read())\" && {sys.executable} -m imulog.cli info /tmp/_bp.imlog | head -1",
        shell=True, input=b, capture_output=True, check=False)
    assert p.returncode == 0 and p.stderr == b"" and p.stdout.count(b"\n") == 1


def test_allan_tau0_from_a_resolved_clock_error(capsys, tmp_path):
    """A chip clock 1000 ppm fast over 15 s is resolved (±250 ppm): τ0 = 1 / measured rate."""
    b, _ = W.simple_recording(n=3000, rate=200.2)
    (tmp_path / "fast.imlog").write_bytes(b)
    rc, out, _ = run(capsys, "allan", str(tmp_path / "fast.imlog"), "--json", "--sensor", "gyro")
    (s,) = json.loads(out)["sensors"]
    assert rc == 0 and s["rate_source"] == "measured"
    assert abs(s["rate_hz"] - 200.2) < 1e-6
    rc, out, _ = run(capsys, "jitter", str(tmp_path / "fast.imlog"), "--json")
    g = json.loads(out)["sensors"][0]
    # (the writer rounds the period to whole ns: 999.999 ppm)
    assert g["rate_error_resolved"] is True and abs(g["rate_error_ppm"] - 1000.0) < 1e-2
    assert g["rate_uncertainty_ppm"] < 1000.0 and g["timestamp_error_s"] == 1 / (4 * 200.0)


def test_allan_plot(capsys, recfile, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "a.png"
    rc, _, err = run(capsys, "allan", recfile, "--plot", str(out), "--per-decade", "3")
    assert rc == 0, err
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_allan_text_input(capsys, tmp_path):
    rng = np.random.default_rng(0)
    np.save(tmp_path / "g.npy", rng.normal(size=(4000, 2)))
    rc, out, _ = run(capsys, "allan", str(tmp_path / "g.npy"), "--rate", "100", "--unit",
                     "deg/s", "--json")
    d = json.loads(out)
    assert rc == 0 and d["axes"][0]["unit"] == "deg/s" and d["sensors"][0]["tau0_s"] == 0.01
    rc, _, err = run(capsys, "allan", str(tmp_path / "g.npy"))
    assert rc == 2 and err == ("imulog: --rate HZ (or --time-column K to measure it) is "
                               "required for .npy/text input\n")


@pytest.mark.parametrize(
    ("argv", "code", "needle"),
    [
        (["bogus"], 2, "invalid choice"),
        (["allan"], 2, "required"),
        (["allan", "X", "--per-decade", "0"], 2, "must be >= 1"),
        (["allan", "X", "--taus", "1,abc"], 2, "not a number"),
        (["allan", "X", "--taus", "1", "--per-decade", "3"], 2, "not allowed with"),
        (["info", "/nonexistent/file.imlog"], 1, "No such file"),
    ],
)
def test_errors_one_line(capsys, argv, code, needle):
    rc, out, err = run(capsys, *argv)
    assert rc == code and out == ""
    assert err.startswith("imulog: ") and err.count("\n") == 1 and needle in err
    assert "Traceback" not in err


def test_bad_files(capsys, tmp_path, recfile):
    txt = tmp_path / "x.txt"
    txt.write_text("not a recording\n")
    rc, _, err = run(capsys, "info", str(txt))
    assert rc == 1 and "not an imulog recording" in err and err.count("\n") == 1
    (tmp_path / "junk.imlog").write_bytes(b"\x00garbage that is not a recording" * 10)
    for cmd in ("info", "jitter", "allan"):
        # A .imlog name means a recording: never fall back to the text loader's messages.
        rc, _, err = run(capsys, cmd, str(tmp_path / "junk.imlog"))
        assert rc == 1 and "not an imulog recording (bad magic)" in err, (cmd, err)
    bad = bytearray(open(recfile, "rb").read())
    bad[60] ^= 1
    (tmp_path / "h.imlog").write_bytes(bytes(bad))
    for cmd in ("info", "jitter", "allan"):
        rc, _, err = run(capsys, cmd, str(tmp_path / "h.imlog"))
        assert rc == 1 and "damaged header" in err and err.count("\n") == 1
    rc, _, err = run(capsys, "allan", recfile, "--taus", "1000")
    assert rc == 1 and "beyond the record" in err
    rc, _, err = run(capsys, "allan", recfile, "--sensor", "magnetometer")
    assert rc == 1 and "no sensor" in err
    (tmp_path / "r.csv").write_text("1,2\n3\n")
    rc, _, err = run(capsys, "allan", str(tmp_path / "r.csv"), "--rate", "10")
    assert rc == 1 and "line 2 has 1 columns" in err


def test_every_subcommand_help_ends_with_an_example() -> None:
    """imulog --help and each subcommand's --help show a runnable example."""
    import contextlib
    import io

    from imulog.cli import build_parser, main

    top = io.StringIO()
    with contextlib.redirect_stdout(top):
        assert main(["--help"]) == 0
    assert "typical use:" in top.getvalue() and "imulog analyze run.imlog" in top.getvalue()
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in sub.choices:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main([name, "--help"]) == 0
        text = out.getvalue()
        assert "example" in text and f"imulog {name} " in text, name
