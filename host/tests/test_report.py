"""imulog report: the page parsed back (figures, numbers, escaping), the units, the refusals."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import recwriter as W
from reportpage import Page, check_figures, check_offline, check_terms

from imulog import cli
from imulog.cliutil import UsageError
from imulog.cmd_analyze import analyze_report
from imulog.cmd_info import info_report
from imulog.cmd_jitter import jitter_report
from imulog.cmd_report import REPORT_NAME, interval_view, make_report
from imulog.report import build_html, eng_forms

HOSTILE = '<script>alert("x")</script>&amp;\x1b[2J'
@pytest.fixture(scope="module")
def made(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    rec = tmp / "hostile.imlog"
    data, _ = W.simple_recording(n=6000, rate=200.0, gyro_gap_at=3000, hostname=HOSTILE)
    rec.write_bytes(data)
    out = tmp / "out" / "nested"  # created if absent, parents too
    r = make_report(str(rec), str(out))
    page = Page(Path(r["report"]).read_text(encoding="utf-8"))
    return rec, out, r, page


def test_every_figure_is_embedded_and_beside_the_page(made):
    _, out, r, page = made
    keys = {"fig-jitter-0", "fig-jitter-1", "fig-adev-0", "fig-adev-1", "fig-temperature"}
    assert set(page.figures) == keys
    check_figures(page, out)
    assert sorted(Path(f).name for f in r["figures"]) == sorted(p.name for p in out.glob("*.png"))
    assert not list(out.glob(".*"))  # no partial file left


def test_page_needs_no_network(made):
    check_offline(made[3])


def test_terms_table_is_analyze_to_the_printed_precision(made):
    rec, _, _, page = made
    an = analyze_report(str(rec))
    assert check_terms(page, an) >= len(an["axes"])  # white noise on every axis at least


def test_summary_and_jitter_numbers_are_info_and_jitter(made):
    rec, _, _, page = made
    info, jit = info_report(str(rec)), jitter_report(str(rec))
    rows = page.labelled()
    si, sj = info["sensors"], jit["sensors"]
    assert rows["chip"] == [s["chip"] for s in si]
    assert rows["samples"] == [str(s["samples"]) for s in si]
    assert rows["samples lost (GAP records)"] == [str(s["lost"]) for s in si] == ["5", "0"]
    assert rows["dropped samples"] == [str(s["dropped"]) for s in sj]
    assert rows["intervals"] == [str(s["interval_s"]["n"]) for s in sj]
    for shown, s in zip(rows["clock error [ppm]"], sj, strict=True):
        assert shown.startswith(f"{s['rate_error_ppm']:+.4f} ± {s['rate_uncertainty_ppm']:.4f}")
    for shown, s in zip(rows["mean interval [ms]"], sj, strict=True):
        assert math.isclose(float(shown), s["interval_s"]["mean"] * 1e3, rel_tol=1e-6)


def test_strings_from_the_file_are_escaped(made):
    _, out, _, page = made
    raw = (out / REPORT_NAME).read_text(encoding="utf-8")
    assert "<script" not in raw and "\x1b" not in raw
    text = "".join(page.text)
    assert '<script>alert("x")</script>&amp;\\x1b[2J' in text  # shown, inert, unambiguous


def test_checks_and_warnings_are_shown_escaped(made):
    rec, _, _, _ = made
    info, jit, an = info_report(str(rec)), jitter_report(str(rec)), analyze_report(str(rec))
    an["checks"] = [{"check": "motion", "sensor": "gyro", "axis": "x", "t_start_s": 1.5,
                     "t_end_s": 2.25, "message": "<b>moved</b> by 3 deg"}]
    an["axes"][0]["warnings"] = ["a <i>warning</i>"]
    page = Page(build_html(info, jit, an, [], tool="imulog test", generated_utc="now"))
    assert not {t for t, _ in page.tags} & {"b", "i"}
    text = "".join(page.text)
    assert "<b>moved</b> by 3 deg" in text and "a <i>warning</i>" in text
    assert "1.5" in text and "2.25" in text
    an["checks"] = []
    assert "No validity check tripped" in build_html(info, jit, an, [], tool="t",
                                                     generated_utc="now")


def test_an_existing_report_is_not_overwritten(made, capsys):
    rec, out, _, _ = made
    page = out / REPORT_NAME
    before = page.read_bytes()
    with pytest.raises(UsageError, match=r"report\.html exists"):
        make_report(str(rec), str(out))
    assert cli.main(["report", str(rec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--force" in err
    assert page.read_bytes() == before


def test_force_replaces_the_report(tmp_path, capsys):
    rec = tmp_path / "g.imlog"
    n = 3000
    raw = np.random.default_rng(2).integers(-200, 200, (n, 3)).astype(np.int16)
    rec.write_bytes(W.array_recording({0: raw}, {0: np.arange(n)}, 200.0, sensors=[W.GYRO]))
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / REPORT_NAME).write_text("old")
    assert cli.main(["report", str(rec), "--out", str(tmp_path / "out"), "--force"]) == 0
    assert "report.html" in capsys.readouterr().out
    page = Page((tmp_path / "out" / REPORT_NAME).read_text(encoding="utf-8"))
    assert set(page.figures) == {"fig-jitter-0", "fig-adev-0"}  # no TEMP records, no figure
    assert "No TEMP records in this recording." in "".join(page.text)


def test_out_must_be_a_folder(made, tmp_path, capsys):
    rec = made[0]
    f = tmp_path / "file"
    f.write_text("x")
    assert cli.main(["report", str(rec), "--out", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_missing_matplotlib_is_one_line_naming_the_plot_extra(made, tmp_path, monkeypatch,
                                                              capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib → ImportError
    out = tmp_path / "r"
    assert cli.main(["report", str(made[0]), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "needs matplotlib" in err and "pip install './host[plot]'" in err
    assert not out.exists()  # checked before any work


@pytest.mark.parametrize(("term", "value", "unit", "expect", "shown"), [
    # FXAS21002C headline 0.025 deg/s/√Hz = 0.025 · 60 deg/√h = 1.5 deg/√h
    ("N", 0.025 * math.pi / 180, "rad/s", 1.5, "deg/√h"),
    # 10 deg/h = 10 / 3600 deg/s = 10 · π / 180 / 3600 rad/s
    ("B", 10 * math.pi / 180 / 3600, "rad/s", 10.0, "deg/h"),
    ("B", 10 / 3600, "deg/s", 10.0, "deg/h"),
    # 1 deg/h/√h = (π/180) rad / 3600 s / (60 √s)
    ("K", math.pi / 180 / 3600 / 60, "rad/s", 1.0, "deg/h/√h"),
    # MMA8451Q 99 µg/√Hz = 99e-6 · 9.80665 m/s²/√Hz = 9.7086e-4 · 60 m/s/√h = 0.0582516 m/s/√h
    ("N", 99e-6 * 9.80665, "m/s^2", 0.05825150, "m/s/√h"),
    # 20 µg = 20e-6 · 9.80665 m/s² (1 g = 9.80665 m/s²)
    ("B", 1.961330e-4, "m/s^2", 20.0, "µg"),
    ("B", 20e-6, "g", 20.0, "µg"),
    # 1 m/s/h^1.5 = 1 m/s / (3600 s)^1.5 = 1/216000 m/s^2.5
    ("K", 1 / 216000, "m/s^2", 1.0, "m/s/h^1.5"),
    # bench-static accel K 1e-6 g/√s = 9.80665e-6 m/s^2.5 · 216000 = 2.1182364 m/s/h^1.5
    ("K", 1e-6, "g", 2.1182364, "m/s/h^1.5"),
])
def test_engineering_units_by_hand(term, value, unit, expect, shown):
    v, u = eng_forms(term, value, unit)[0]
    assert u == shown and math.isclose(v, expect, rel_tol=1e-6)


def test_accelerometer_k_keeps_its_other_forms():
    forms = {u: v for v, u in eng_forms("K", 9.80665e-6, "m/s^2")}
    assert math.isclose(forms["µg/√h"], 60.0, rel_tol=1e-12)  # 1 µg/√s = 60 µg/√h
    assert math.isclose(forms["m/s³/√Hz"], 9.80665e-6, rel_tol=1e-12)
    assert eng_forms("K", 2.0, "arb") == [(2.0, "arb/s^0.5")]  # no display: the value itself


def test_interval_view_counts_marks_drops_and_bins():
    period = 5_000_000
    seq = np.concatenate([np.arange(0, 1000), np.arange(1003, 2000)])  # 3 dropped after 999
    t = 1_000_000_000 + seq * period + np.random.default_rng(1).integers(-1000, 1000, seq.size)
    t[500:] += 40 * period  # one stall: the interval after seq 499 is 41 periods
    iv = interval_view("t", t, seq, t0_ns=1_000_000_000, period_s=period * 1e-9, time_bins=4,
                       hist_bins=10)
    dt = np.diff(t)[np.diff(seq) == 1] * 1e-9
    assert int(iv.counts.sum()) == dt.size == 1995  # as jitter counts them: seq step 1 only
    assert iv.over == 1  # the stall, beyond the histogram's range, in its last bin
    assert iv.edges_s[0] == dt.min() and iv.edges_s[-1] < 1.01 * period * 1e-9
    assert iv.drop_t_s.tolist() == pytest.approx([(t[999] - 1_000_000_000) * 1e-9])
    assert iv.drop_n.tolist() == [3]
    assert np.nanmax(iv.hi_s) == dt.max() and np.nanmin(iv.lo_s) == dt.min()
    assert iv.t_s.size == 4 and np.all(np.isfinite(iv.mean_s))
    assert iv.t_s[0] > 0 and iv.t_s[-1] < (t[-1] - 1_000_000_000) * 1e-9


def test_interval_view_of_a_single_sample_is_empty():
    iv = interval_view("t", np.array([5]), np.array([0]), 0, None)
    assert iv.counts.size == 0 and iv.drop_t_s.size == 0 and iv.over == 0
