"""`imulog report` end to end: the unmodified daemon under imusim (virtual time), then the page.

The bench-static scene (datasheet white noise, a flicker floor, a slow rate random walk) is
recorded for 3 minutes of virtual time at 800 Hz with two host stalls long enough to overflow
the FIFOs (so the timing figure has drops to mark); `imulog report` makes the page, which is
parsed back: every figure present (embedded and beside it), nothing fetched from a network, the
terms table equal to `imulog analyze --json`, the summary equal to `info --json` and
`jitter --json`.
"""

from __future__ import annotations

import sys

import pytest
from simrun import IMULOGD, IMUSIM, ROOT, imulog, imulog_json, run

sys.path.insert(0, str(ROOT / "host" / "tests"))
from reportpage import Page, check_figures, check_offline, check_terms

SCENE = ROOT / "firmware" / "sim" / "scenarios" / "bench-static.ini"
STALLS = "".join(f"\n[fault]\ntype = stall\nat = {at}\nduration = {d}\n"
                 for at, d in ((60.0, 0.2), (120.5, 0.5)))


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    scen = tmp / "scene.ini"
    scen.write_text(SCENE.read_text() + STALLS)
    rec = tmp / "bench.imlog"
    r = run([IMUSIM, "--virtual-time", "--scenario", scen, "--", IMULOGD, "--rate", "800",
             "--duration", "180", "--quiet", "--out", rec], timeout=120)
    assert r.returncode == 0, r.stderr
    out = tmp / "report"
    r = imulog("report", rec, "--out", out)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("report: ") and r.stderr == ""
    return rec, out, Page((out / "report.html").read_text(encoding="utf-8"))


def test_every_figure_is_there_and_the_page_is_offline(made):
    _, out, page = made
    assert set(page.figures) == {"fig-jitter-0", "fig-jitter-1", "fig-adev-0", "fig-adev-1",
                                 "fig-temperature"}
    check_figures(page, out)
    check_offline(page)


def test_terms_are_analyze_json(made):
    rec, _, page = made
    an = imulog_json("analyze", rec)
    assert check_terms(page, an) >= 6  # N on every axis at least


def test_summary_is_info_and_jitter_json(made):
    rec, _, page = made
    info, jit = imulog_json("info", rec), imulog_json("jitter", rec)
    rows = page.labelled()
    assert rows["chip"] == ["FXAS21002C", "MMA8451Q"]
    assert rows["samples"] == [str(s["samples"]) for s in info["sensors"]]
    lost = [s["lost"] for s in info["sensors"]]
    assert rows["samples lost (GAP records)"] == [str(n) for n in lost] and min(lost) > 0
    assert rows["dropped samples"] == [str(s["dropped"]) for s in jit["sensors"]]
    for shown, s in zip(rows["clock error [ppm]"], jit["sensors"], strict=True):
        assert shown.startswith(f"{s['rate_error_ppm']:+.4f} ± {s['rate_uncertainty_ppm']:.4f}")
    # the timing figures say how many drops they mark: the seq gaps jitter counts
    for s in jit["sensors"]:
        cap = [a["alt"] for t, a in page.tags if t == "img" and a["alt"].startswith(
            f"{s['chip']} ({s['name']}): interval")]
        assert cap and f"{s['seq_gaps']} drop(s) marked" in cap[0]
        assert s["seq_gaps"] == 2
