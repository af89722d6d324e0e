"""`imulog analyze`: the JSON contract, "not identified" instead of numbers the data cannot
support, and one-line errors for every bad input."""

import json
import math

import numpy as np
import pytest
import recwriter as W

from imulog.cli import main
from imulog.simnoise import simulate

TERMS = {"Q", "N", "B", "K", "R"}


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _walk(doc):
    """Every number in a JSON document (to check none is NaN or infinite)."""
    if isinstance(doc, dict):
        for v in doc.values():
            yield from _walk(v)
    elif isinstance(doc, list):
        for v in doc:
            yield from _walk(v)
    elif isinstance(doc, float):
        yield doc


@pytest.fixture(scope="module")
def white_npy(tmp_path_factory):
    """Two axes of white noise only (N = 0.01 U·√s), 200 Hz, 20 min, plus a time column."""
    p = tmp_path_factory.mktemp("an") / "w.npy"
    n = 200 * 1200
    x = np.column_stack([np.arange(n) / 200.0, simulate(n, 200.0, N=0.01, seed=1),
                         simulate(n, 200.0, N=0.01, seed=2)])
    np.save(p, x)
    return p


def test_white_only_record_identifies_n_only(capsys, white_npy):
    rc, out, err = run(capsys, "analyze", white_npy, "--time-column", "0", "--unit", "deg/s",
                       "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert all(math.isfinite(v) for v in _walk(d))
    assert [a["name"] for a in d["axes"]] == ["col1", "col2"]
    for a in d["axes"]:
        t = a["terms"]
        assert set(t) == TERMS and a["unit"] == "deg/s"
        assert t["N"]["identified"] and t["N"]["unit"] == "deg/s*s^0.5"
        lo, hi = t["N"]["ci95"]
        assert lo < 0.01 < hi and lo < t["N"]["value"] < hi
        for k in ("Q", "B", "K", "R"):
            assert t[k]["identified"] is False and t[k]["value"] is None
            assert t[k]["ci68"] is None and t[k]["reason"]
        assert t["B"]["tau_s"] is None
        assert a["readings"]["N_slope"]["value"] == pytest.approx(0.01, rel=0.05)
        assert a["samples_used"] == 240000 and a["model"]["selected"] == ["N"]
        adev = a["adev"]
        assert len(adev["tau_s"]) == len(adev["edf"]) == len(adev["ci68"]["lo"])
    rc, out, _ = run(capsys, "analyze", white_npy, "--time-column", "0", "--unit", "deg/s")
    assert rc == 0 and "not identified" in out and "deg/√h" in out
    assert "nan" not in out.lower()


def test_recording_units_and_constant_axis(capsys, tmp_path):
    n = 40000
    rng = np.random.default_rng(3)
    raw = np.zeros((n, 3), dtype=np.int16)
    raw[:, 0] = np.rint(rng.normal(0, 30, n))
    raw[:, 1] = np.rint(rng.normal(0, 30, n))
    raw[:, 2] = 1234  # stuck: constant
    p = tmp_path / "c.imlog"
    p.write_bytes(W.array_recording({0: raw}, {0: np.arange(n)}, 200.0, sensors=[W.GYRO]))
    rc, out, err = run(capsys, "analyze", p, "--json")
    assert rc == 0, err
    d = json.loads(out)
    x, _, z = d["axes"]
    assert x["unit"] == "rad/s" and x["terms"]["N"]["unit"] == "rad/s*s^0.5"
    assert x["terms"]["N"]["identified"]
    assert not any(z["terms"][k]["identified"] for k in TERMS)
    assert "ADEV that is 0" in z["terms"]["N"]["reason"] and z["model"] is None
    assert any("constant" in w for w in z["warnings"])
    assert z["bias"]["value"] == pytest.approx(1234 * W.GYRO.scale)
    rc, out, _ = run(capsys, "analyze", p, "--json", "--unit", "deg/s")
    d2 = json.loads(out)
    assert d2["axes"][0]["unit"] == "deg/s" and d2["sensors"][0]["unit"] == "deg/s"
    ratio = d2["axes"][0]["terms"]["N"]["value"] / x["terms"]["N"]["value"]
    assert ratio == pytest.approx(180 / math.pi, rel=1e-9)


@pytest.mark.parametrize(("content", "argv", "code", "needle"), [
    ("", ["--rate", "10"], 1, "no data rows"),
    ("1\n", ["--rate", "10"], 1, "only 1 row"),
    ("1\n2\nnan\n4\n", ["--rate", "10"], 1, "NaN"),
    ("1\n2\n3\n", ["--rate", "10", "--taus", "5"], 1, "beyond the record"),
    ("1\n2\n", ["--rate", "10"], 1, "too few"),
    ("1\n2\n3\n4\n5\n", [], 2, "--rate HZ"),
    ("1\n2\n3\n4\n5\n", ["--rate", "10", "--sensor", "gyro"], 2, "only for recordings"),
])
def test_bad_input_one_line(capsys, tmp_path, content, argv, code, needle):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    rc, out, err = run(capsys, "analyze", p, *argv)
    assert rc == code and out == "", err
    assert err.startswith("imulog: ") and err.count("\n") == 1 and needle in err
    assert "Traceback" not in err


def test_constant_table_is_not_identified(capsys, tmp_path):
    p = tmp_path / "k.csv"
    p.write_text("5\n" * 100)
    rc, out, err = run(capsys, "analyze", p, "--rate", "10", "--json")
    assert rc == 0, err
    (a,) = json.loads(out)["axes"]
    assert not any(t["identified"] for t in a["terms"].values())
    assert a["bias"]["value"] == 5.0


def test_output_paths_are_checked_before_any_work(capsys, tmp_path, white_npy):
    rc, _, err = run(capsys, "analyze", white_npy, "--rate", "200", "--plot",
                     tmp_path / "no" / "such" / "dir" / "x.png")
    assert rc == 2 and "does not exist" in err
    rc, _, err = run(capsys, "analyze", white_npy, "--rate", "200", "--plot", tmp_path / "x.xyz")
    assert rc == 1 and "unknown image format" in err


def test_plot(capsys, tmp_path, white_npy):
    pytest.importorskip("matplotlib")
    out = tmp_path / "a.png"
    rc, _, err = run(capsys, "analyze", white_npy, "--time-column", "0", "--plot", out)
    assert rc == 0, err
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gauss_markov_option(capsys, tmp_path):
    """A first-order Markov bias (hump) instead of flicker: with --gauss-markov its σ and T_c
    come out with intervals covering the truth; without the option the key is null."""
    n = 200 * 7200
    np.save(tmp_path / "gm.npy", simulate(n, 200.0, N=1e-3, gm=(5e-4, 30.0), seed=3))
    rc, out, err = run(capsys, "analyze", tmp_path / "gm.npy", "--rate", "200",
                       "--gauss-markov", "--json")
    assert rc == 0, err
    (a,) = json.loads(out)["axes"]
    gm = a["gauss_markov"]
    assert gm["sigma"]["identified"] and gm["tau_c"]["identified"]
    assert gm["sigma"]["unit"] == "arb" and gm["tau_c"]["unit"] == "s"
    assert gm["sigma"]["ci95"][0] < 5e-4 < gm["sigma"]["ci95"][1]
    assert gm["tau_c"]["ci95"][0] < 30.0 < gm["tau_c"]["ci95"][1]
    assert "GM" in a["model"]["selected"] and not a["terms"]["B"]["identified"]
    rc, out, _ = run(capsys, "analyze", tmp_path / "gm.npy", "--rate", "200", "--json")
    assert json.loads(out)["axes"][0]["gauss_markov"] is None


def test_output_quantum_finds_a_step_coarser_than_a_count():
    from imulog.analysis import QUANTUM_PROBE, output_quantum

    rng = np.random.default_rng(3)
    raw = np.rint(rng.normal(100.0, 5.0, 3 * QUANTUM_PROBE)).astype(np.int16)
    assert output_quantum(raw) == 1
    assert output_quantum((raw * 20).astype(np.int32)) == 20
    assert output_quantum(np.full(100, 7, np.int16)) == 0
    assert output_quantum(np.empty(0, np.int16)) == 0
    late = (raw * 4).astype(np.int32)
    late[-1] += 1  # on a 4-count grid except one sample beyond the first probe
    assert output_quantum(late) == 1
