"""The one-page run report of ``imulog report``: HTML built from the report dicts.

:func:`build_html` turns the documents of :func:`imulog.cmd_info.info_report`,
:func:`imulog.cmd_jitter.jitter_report` and :func:`imulog.cmd_analyze.analyze_report` (and the
figure files drawn from them) into one self-contained page: every figure is embedded as a
base64 ``data:`` PNG, the style sheet is inline, nothing is fetched from a network. Every text
(also the strings read from the recording: host name, chip names, units, event texts) is shown
escaped (:func:`imulog.safe.escape`, then HTML-escaped). The numbers are the documents' own,
converted to engineering units by :mod:`imulog.units` (:func:`eng_forms`); nothing is
recomputed here.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from . import units as U
from .safe import escape

__all__ = ["Figure", "build_html", "eng_forms", "fmt_interval", "fmt_num"]

#: Seconds per hour: 1/√s = 60/√h, 1/s^1.5 = 3600^1.5/h^1.5.
HOUR_S = 3600.0

NAMES = {"Q": "quantisation", "N": "white noise (ARW / VRW)", "B": "bias instability",
         "K": "rate random walk", "R": "rate ramp"}

_CSS = """
body { font-family: sans-serif; max-width: 72rem; margin: 1.5rem auto; padding: 0 1rem;
       color: #111; line-height: 1.35; }
h1 { font-size: 1.5rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.2rem; border-bottom: 1px solid #999; margin-top: 1.8rem; }
h3 { font-size: 1.05rem; margin-bottom: 0.3rem; }
table { border-collapse: collapse; margin: 0.4rem 0 0.8rem 0; font-size: 0.85rem; }
th, td { border: 1px solid #bbb; padding: 0.15rem 0.45rem; text-align: left;
         vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.unidentified td { color: #666; }
.warn { color: #8a3b00; }
figure { margin: 0.6rem 0 1rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.8rem; color: #333; }
p.meta, p.note { font-size: 0.85rem; color: #333; }
@media print { body { max-width: none; margin: 0; } h2 { break-after: avoid; }
               figure, table { break-inside: avoid; } }
"""


@dataclass(frozen=True)
class Figure:
    """One figure of the report.

    ``key`` is its stable id in the page (``jitter-0``, ``adev-1``, ``temperature``),
    ``section`` the part of the page it belongs to (``jitter``, ``adev``, ``temperature``),
    ``sensor_id`` the sensor it shows (None for all), ``file`` the PNG's name beside the HTML,
    ``png`` its bytes (embedded as they are).
    """

    key: str
    section: str
    sensor_id: int | None
    file: str
    caption: str
    png: bytes


def _e(text: Any) -> str:
    """Any value as inert HTML text: non-printable characters escaped, then HTML-escaped."""
    return html.escape(escape(str(text)), quote=True)


def fmt_num(v: float | None, digits: int = 4) -> str:
    """``v`` with ``digits`` significant digits (``.4g``), or ``–`` for None / non-finite."""
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g}"


def fmt_interval(pair: Sequence[float | None] | None, factor: float, digits: int = 4) -> str:
    """``[lo, hi]`` of an interval in U-based units, scaled by ``factor`` to the shown unit;
    ``hi`` None (no upper bound at that level) is shown as ``unbounded``."""
    if pair is None:
        return "–"
    lo, hi = pair
    los = fmt_num(None if lo is None else lo * factor, digits)
    his = "unbounded" if hi is None else fmt_num(hi * factor, digits)
    return f"[{los}, {his}]"


def eng_forms(term: str, value: float, unit: str) -> list[tuple[float, str]]:
    """The forms a term is shown in, headline first.

    :func:`imulog.units.display` (gyroscope: N deg/√h, B deg/h, K deg/h/√h, ...;
    accelerometer: N m/s/√h, B µg, ...), except that an accelerometer's K is headlined in
    m/s/h^1.5, the velocity-random-walk family of m/s/√h: K in m/s³/√Hz (= m/s^2.5) × 3600^1.5.

    Parameters
    ----------
    term : str
        ``Q``, ``N``, ``B``, ``K`` or ``R``.
    value : float
        The term in ``imulog.units.term_unit(term, unit)``.
    unit : str
        The axis unit U (rad/s, deg/s, m/s^2, g or any label).

    Returns
    -------
    list of (value, unit string)
    """
    forms = U.display(term, value, unit)
    if term == "K" and forms[-1][1] == "m/s³/√Hz":
        forms = [(forms[-1][0] * HOUR_S**1.5, "m/s/h^1.5"), *forms]
    return forms


def _factor(term: str, unit: str) -> tuple[float, str]:
    """(factor from the U-based value to the headline unit, headline unit) of ``term``."""
    v, u = eng_forms(term, 1.0, unit)[0]
    return v, u


def _table(head: Sequence[str] | None, rows: Iterable[str], cls: str = "") -> str:
    """A table of pre-built ``<tr>`` rows under the header ``head`` (None: no header)."""
    c = f' class="{cls}"' if cls else ""
    ths = "" if head is None else \
        "<thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr></thead>"
    return f"<table{c}>{ths}<tbody>\n" + "\n".join(rows) + "\n</tbody></table>\n"


def _td(text: Any, num: bool = False, cls: str = "") -> str:
    classes = " ".join(x for x in ("num" if num else "", cls) if x)
    c = f' class="{classes}"' if classes else ""
    return f"<td{c}>{_e(text)}</td>"


def _kv_rows(pairs: Iterable[tuple[str, Any]]) -> list[str]:
    return [f"<tr><th>{_e(k)}</th>{_td(v)}</tr>" for k, v in pairs]


def _figure(f: Figure) -> str:
    data = base64.b64encode(f.png).decode("ascii")
    return (f'<figure id="fig-{_e(f.key)}" data-file="{_e(f.file)}">'
            f'<img src="data:image/png;base64,{data}" alt="{_e(f.caption)}">'
            f"<figcaption>{_e(f.caption)} (also beside this page: {_e(f.file)})</figcaption>"
            "</figure>\n")


def _figures(figs: Sequence[Figure], section: str, sensor_id: int | None) -> str:
    return "".join(_figure(f) for f in figs if f.section == section and f.sensor_id == sensor_id)


def _who(s: dict[str, Any]) -> str:
    return f"{s.get('chip') or '?'} ({s.get('name') or 'sensor'}, id {s.get('sensor_id')})"


def _summary(info: dict[str, Any], jit: dict[str, Any], an: dict[str, Any]) -> str:
    files = info["file"] if isinstance(info["file"], list) else [info["file"]]
    d = info["damage"]
    rec = [("file(s)", ", ".join(str(f) for f in files)),
           ("recording id", info.get("recording_id", "– (format 1.0)")),
           ("format", info["format_version"]),
           ("host", info["hostname"]), ("daemon", info["daemon_version"]),
           ("start (UTC)", info["start_time_utc"]),
           ("duration [s]", fmt_num(info["duration_s"], 7)),
           ("closed cleanly", "yes" if d["closed_cleanly"] else "no"),
           ("blocks / damaged / unknown / torn tail [bytes]",
            f"{d['blocks']} / {d['damaged_blocks']} / {d['unknown_blocks']} / "
            f"{d['torn_tail_bytes']}"),
           ("events", info["events_total"])]
    out = ["<h2 id=\"summary\">Run summary</h2>\n", _table(None, _kv_rows(rec), "recording")]
    jits = {s["sensor_id"]: s for s in jit["sensors"]}
    ans = {s["sensor_id"]: s for s in an["sensors"]}
    sensors = info["sensors"]
    rows: list[tuple[str, list[str]]] = []

    def row(label: str, values: list[Any], num: bool = False) -> None:
        rows.append((label, [_td(v, num) for v in values]))

    row("chip", [s["chip"] for s in sensors])
    row("name", [s["name"] for s in sensors])
    row("WHO_AM_I", [s["who_am_i_hex"] for s in sensors])
    row("bus / address", [f"i2c-{s['i2c_bus']} {s['i2c_addr_hex']}" for s in sensors])
    row("ODR [Hz]", [fmt_num(s["odr_hz"], 6) for s in sensors], True)
    row("range", [f"{s['range_label']} (±{fmt_num(s['full_scale'], 6)} {s['unit']})"
                  for s in sensors])
    row("oversampling", [s["oversampling"] for s in sensors])
    row("scale [unit/count]", [f"{s['scale']:.9g} {s['unit']}" for s in sensors])
    row("axes", [f"{s['axis_order']} {s['axis_sign']}" for s in sensors])
    row("config registers", [" ".join(f"{r:02X}={v:02X}" for r, v in s["config_regs"])
                             for s in sensors])
    if all("acq_mode" in s for s in sensors):
        row("acquisition", [f"{s['acq_mode']}, FIFO watermark {s['fifo_watermark']}, INT "
                            f"{'wired' if s['int_wired'] else 'none'}" for s in sensors])
        row("poll period / timestamp bound [µs]",
            [f"{s['poll_period_ns'] / 1e3:g} / {s['ts_error_bound_ns'] / 1e3:g}"
             for s in sensors], True)
    row("samples", [s["samples"] for s in sensors], True)
    row("duration [s]", [fmt_num(s["duration_s"], 7) for s in sensors], True)
    row("samples lost (GAP records)", [s["lost"] for s in sensors], True)
    row("gaps", [f"{s['gaps']['count']}" + "".join(
        f"; {k} {v['count']}× / {v['samples']} samples" for k, v in
        s["gaps"]["by_reason"].items()) for s in sensors])
    row("dropped by seq", [jits[s["sensor_id"]]["dropped"] if s["sensor_id"] in jits else "–"
                           for s in sensors], True)
    row("END", [_end_text(s["end"]) for s in sensors])
    row("clock error [ppm]", [_clock(jits.get(s["sensor_id"])) for s in sensors], True)
    row("measured rate [Hz]", [fmt_num((jits.get(s["sensor_id"]) or {}).get(
        "rate_measured_hz"), 10) for s in sensors], True)
    row("temperature [°C]", [_temp_text(s["temperature"]) for s in sensors])
    row("analysed", [_analysed(ans.get(s["sensor_id"])) for s in sensors])
    head = ("", *(_who(s) for s in sensors))
    out.append(_table(head, (f'<tr data-row="{_e(k)}"><th>{_e(k)}</th>{"".join(v)}</tr>'
                             for k, v in rows), "summary"))
    if d["problems"]:
        out.append("<h3>Damage</h3>\n")
        out.append(_table(("offset", "kind", "reason", "skipped [bytes]"), (
            f"<tr>{_td(p['offset'], True)}{_td(p['kind'])}{_td(p['reason'])}"
            f"{_td(p['skipped_bytes'], True)}</tr>" for p in d["problems"])))
    if info["events"]:
        out.append("<h3>Events</h3>\n")
        t0 = info["t0_mono_ns"]
        out.append(_table(("t [s]", "event", "sensor", "text"), (
            f"<tr>{_td(fmt_num((e['t_mono_ns'] - t0) * 1e-9, 7), True)}{_td(e['name'])}"
            f"{_td(e['sensor_id'])}{_td(e['text'])}</tr>" for e in info["events"])))
        more = info["events_total"] - len(info["events"])
        if more > 0:
            out.append(f"<p class=\"note\">{more} more event(s) not listed.</p>\n")
    return "".join(out)


def _end_text(e: dict[str, Any] | None) -> str:
    if e is None:
        return "none (the recording did not end cleanly)"
    ok = "matches the counted samples" if e["matches_counted"] else \
        "DOES NOT MATCH the counted samples"
    return (f"recorded {e['recorded']}, lost {e['lost']}, read errors {e['read_errors']}, "
            f"retries {e['retries']}, stop {e['stop_reason_name']} ({ok})")


def _clock(j: dict[str, Any] | None) -> str:
    if j is None or j["rate_error_ppm"] is None:
        return "–"
    unc = j["rate_uncertainty_ppm"]
    txt = f"{j['rate_error_ppm']:+.4f}" + ("" if unc is None else f" ± {unc:.4f}")
    if j["rate_error_resolved"] is False:
        txt += " (not resolved)"
    return txt + (f" ({j['rate_method']})" if j["rate_method"] else "")


def _temp_text(t: dict[str, Any] | None) -> str:
    if not t:
        return "no TEMP records"
    return f"{t['min_c']:g} .. {t['max_c']:g} ({t['n']} readings)"


def _analysed(s: dict[str, Any] | None) -> str:
    if s is None:
        return "not analysed"
    st = s.get("stretch") or {}
    return (f"{s['n_samples']} samples over {fmt_num(s['record_s'], 7)} s at "
            f"{fmt_num(s['rate_hz'], 10)} Hz ({s['rate_source']}), unit {s['unit']}, gaps "
            f"policy {st.get('policy', '–')}")


def _jitter(jit: dict[str, Any], figs: Sequence[Figure]) -> str:
    out = ["<h2 id=\"jitter\">Timing (jitter)</h2>\n",
           "<p class=\"note\">Intervals between samples whose seq differs by 1; a drop (a seq "
           "jump) is marked in red at its time. Numbers as <code>imulog jitter</code>.</p>\n"]
    ss = jit["sensors"]
    rows: list[tuple[str, list[str]]] = []

    def row(label: str, key: str, scale: float = 1.0, digits: int = 7) -> None:
        """One row: an ``interval_s`` statistic (float, scaled) or a count of the sensor."""
        vals = []
        for s in ss:
            v = s["interval_s"][key] if key in s["interval_s"] else s.get(key)
            shown = fmt_num(v * scale, digits) if isinstance(v, float) else \
                ("–" if v is None else v)
            vals.append(_td(shown, True))
        rows.append((label, vals))

    row("intervals", "n")
    row("mean interval [ms]", "mean", 1e3)
    row("std of the interval [µs]", "std", 1e6, 4)
    row("shortest interval [ms]", "min", 1e3)
    row("longest interval [ms]", "max", 1e3)
    row("99 % below [ms]", "p99", 1e3)
    row("99.9 % below [ms]", "p999", 1e3)
    row("dropped samples", "dropped")
    row("duplicates", "duplicates")
    row("out of order", "out_of_order")
    row("seq gaps", "seq_gaps")
    row("seq gaps unexplained by GAP records", "unexplained_seq_gaps")
    row("late stamp episodes", "late_stamp_episodes")
    rows.append(("clock error [ppm]", [_td(_clock(s), True) for s in ss]))
    head = ("", *(_who(s) for s in ss))
    out.append(_table(head, (f'<tr data-row="{_e(k)}"><th>{_e(k)}</th>{"".join(v)}</tr>'
                             for k, v in rows), "jitter"))
    for s in ss:
        out.append(_figures(figs, "jitter", s["sensor_id"]))
    return "".join(out)


def _term_tr(identified: bool, attrs: str, axis: str, label: str, value: str, unit: str,
             ci68: str, ci95: str, other: str, status: str) -> str:
    """One row of the terms table (a noise term or the Gauss–Markov bias): axis, term, value,
    unit, the 68 % and 95 % intervals, the other units, the status; cell texts escaped here."""
    return (f'<tr class="term {"identified" if identified else "unidentified"}" {attrs}>'
            f'{_td(axis)}{_td(label)}{_td(value, True, "value")}{_td(unit, cls="unit")}'
            f'{_td(ci68, True, "ci68")}{_td(ci95, True, "ci95")}{_td(other, cls="other")}'
            f'{_td(status, cls="status")}</tr>')


def _term_row(a: dict[str, Any], k: str) -> str:
    t = a["terms"][k]
    u = a["unit"]
    f, hu = _factor(k, u)
    attrs = (f'data-sensor-id="{_e(a["sensor_id"])}" data-axis="{_e(a["name"])}" '
             f'data-term="{_e(k)}"')
    label = f"{k} {NAMES[k]}"
    if not t["identified"]:
        up = t.get("upper95")
        status = f"not identified: {t['reason']}"
        if up is not None:
            status += f"; 95 % upper limit {fmt_num(up * f)} {hu}"
        return _term_tr(False, attrs, a["name"], label, "–", hu, "–", "–", "–", status)
    forms = eng_forms(k, t["value"], u)
    other = "; ".join(f"{fmt_num(v)} {un}" for v, un in forms[1:])
    where = f" (floor at τ = {fmt_num(t['tau_s'])} s)" if k == "B" and t.get("tau_s") else ""
    return _term_tr(True, attrs, a["name"], label, fmt_num(t["value"] * f), hu,
                    fmt_interval(t["ci68"], f), fmt_interval(t["ci95"], f), other,
                    "identified" + where)


def _gm_row(a: dict[str, Any]) -> str:
    gm = a.get("gauss_markov")
    if gm is None:
        return ""
    sg, tc = gm["sigma"], gm["tau_c"]
    attrs = f'data-sensor-id="{_e(a["sensor_id"])}" data-axis="{_e(a["name"])}" data-term="GM"'
    if not (sg["identified"] and tc["identified"]):
        return _term_tr(False, attrs, a["name"], "GM Gauss–Markov bias", "–", "", "–", "–", "–",
                        "not identified: " + str(sg["reason"]))
    f, hu = _factor("B", a["unit"])
    tc_text = f"correlation time {fmt_num(tc['value'])} s, 68 % {fmt_interval(tc['ci68'], 1.0)} s"
    return _term_tr(True, attrs, a["name"], "GM Gauss–Markov bias σ", fmt_num(sg["value"] * f),
                    hu, fmt_interval(sg["ci68"], f), fmt_interval(sg["ci95"], f), tc_text,
                    "identified")


def _readings_row(a: dict[str, Any]) -> str:
    rd = a.get("readings") or {}
    u = a["unit"]
    cells = []
    for key, term in (("N_slope", "N"), ("B_floor", "B"), ("K_slope", "K")):
        v = (rd.get(key) or {}).get("value")
        f, hu = _factor(term, u)
        cells.append(_td("–" if v is None else f"{fmt_num(v * f)} {hu}", True, key))
    f, hu = _factor("B", u)
    for b in rd.get("bias_stability", []):
        v = b["sigma"]
        cells.append(_td("–" if v is None else f"{fmt_num(v * f)} {hu}", True,
                         f"bs-{fmt_num(b['tau_s'], 3)}"))
    w = (rd.get("welch_N") or {}).get("value")
    if "welch_N" in rd:
        f, hu = _factor("N", u)
        cells.append(_td("–" if w is None else f"{fmt_num(w * f)} {hu}", True, "welch_N"))
    bv, bu = U.display_rate(a["bias"]["value"], u) if a["bias"]["value"] is not None \
        else (None, "")
    return (f'<tr data-sensor-id="{_e(a["sensor_id"])}" data-axis="{_e(a["name"])}">'
            f'{_td(a["name"])}{_td(f"{fmt_num(bv, 6)} {bu}", True, "bias")}{"".join(cells)}'
            "</tr>")


def _adev(an: dict[str, Any], figs: Sequence[Figure]) -> str:
    out = ["<h2 id=\"adev\">Allan deviation and noise terms</h2>\n",
           "<p class=\"note\">Overlapping Allan deviation of each axis (points) with its 68 % "
           "band, the fitted model (solid) and each identified term's own line (dashed); the "
           "ring on a term's line is where its value is read (N at τ = 1 s, K at 3 s, R at √2 s,"
           " Q at √3 s, B at the model's minimum, where σ = 0.664 B). Values and intervals as "
           "<code>imulog analyze --json</code>, in engineering units (table at the end).</p>\n"]
    for s in an["sensors"]:
        axes = [a for a in an["axes"] if a["sensor_id"] == s["sensor_id"]]
        out.append(f"<h3 id=\"sensor-{_e(s['sensor_id'])}\">{_e(_who(s))}</h3>\n")
        out.append(f"<p class=\"meta\">{_e(_analysed(s))}</p>\n")
        out.append(_figures(figs, "adev", s["sensor_id"]))
        rows = [_term_row(a, k) for a in axes for k in U.TERMS] + \
            [r for r in (_gm_row(a) for a in axes) if r]
        out.append(_table(("axis", "term", "value", "unit", "68 % interval", "95 % interval",
                           "other units", "status"), rows, f"terms sensor-{s['sensor_id']}"))
        if axes:
            bs = [f"1σ of {fmt_num(b['tau_s'], 3)} s means"
                  for b in (axes[0].get("readings") or {}).get("bias_stability", [])]
            welch = ["N (Welch PSD)"] if "welch_N" in (axes[0].get("readings") or {}) else []
            out.append("<p class=\"note\">Classic readings (IEEE Std 952 slope and floor "
                       "read-offs, 1σ bias stability), for comparison with other tools:</p>\n")
            out.append(_table(("axis", "bias", "N (−½ line at 1 s)", "B (σ_min / 0.664)",
                               "K (+½ line at 3 s)", *bs, *welch),
                              (_readings_row(a) for a in axes), "readings"))
    return "".join(out)


def _warnings(an: dict[str, Any]) -> str:
    out = ["<h2 id=\"warnings\">Warnings</h2>\n"]
    names = {s["sensor_id"]: s["name"] for s in an["sensors"]}
    if "checks" in an:
        checks = an.get("checks") or []
        out.append("<h3>Validity checks</h3>\n")
        if checks:
            out.append(_table(("check", "kind", "sensor", "axis", "from [s]", "to [s]",
                               "message"), (
                f'<tr class="check {"note" if c.get("severity") == "note" else "warn"}">'
                f'{_td(c.get("check"))}{_td(c.get("severity", "warning"))}'
                f'{_td(c.get("sensor"))}'
                f'{_td(c.get("axis") or "–")}{_td(fmt_num(c.get("t_start_s"), 7), True)}'
                f'{_td(fmt_num(c.get("t_end_s"), 7), True)}{_td(c.get("message"))}</tr>'
                for c in checks), "checks"))
        else:
            out.append("<p class=\"note\">No validity check tripped.</p>\n")
    rows = [f'<tr class="warning warn">{_td(a["sensor"])}{_td(a["name"])}{_td(w)}</tr>'
            for a in an["axes"] for w in a["warnings"]]
    out.append("<h3>Analysis warnings</h3>\n")
    out.append(_table(("sensor", "axis", "warning"), rows, "warnings") if rows else
               "<p class=\"note\">No axis has a warning.</p>\n")
    notes = [f'<tr class="note">{_td(names.get(s["sensor_id"], s["name"]))}{_td(n)}</tr>'
             for s in an["sensors"] for n in s["notes"]]
    if notes:
        out.append("<h3>Notes</h3>\n")
        out.append(_table(("sensor", "note"), notes, "notes"))
    return "".join(out)


def _temperature(info: dict[str, Any], figs: Sequence[Figure]) -> str:
    out = ["<h2 id=\"temperature\">Temperature</h2>\n"]
    ts = [s for s in info["sensors"] if s["temperature"]]
    if not ts:
        return "".join(out) + "<p class=\"note\">No TEMP records in this recording.</p>\n"
    out.append(_figures(figs, "temperature", None))
    out.append(_table(("sensor", "readings", "min [°C]", "max [°C]", "change [°C]"), (
        f'<tr data-sensor-id="{_e(s["sensor_id"])}">{_td(_who(s))}'
        f'{_td(s["temperature"]["n"], True)}{_td(fmt_num(s["temperature"]["min_c"], 6), True)}'
        f'{_td(fmt_num(s["temperature"]["max_c"], 6), True)}'
        f'{_td(fmt_num(s["temperature"]["max_c"] - s["temperature"]["min_c"], 6), True)}</tr>'
        for s in ts), "temperature"))
    return "".join(out)


def _units() -> str:
    rows = []
    for kind, unit in (("gyroscope", "rad/s"), ("accelerometer", "m/s^2")):
        for k in U.TERMS:
            forms = eng_forms(k, 1.0, unit)
            rows.append(f"<tr>{_td(kind)}{_td(f'{k} {NAMES[k]}')}"
                        f"{_td(U.term_unit(k, unit))}"
                        + _td("; ".join(f"× {v:.6g} → {u}" for v, u in forms)) + "</tr>")
    return ("<h2 id=\"units\">Units</h2>\n<p class=\"note\">Every value of "
            "<code>analyze --json</code> is in the axis unit U (SI: rad/s, m/s²) times a power "
            "of seconds; the page shows it multiplied by these factors. 1 h = 3600 s, so "
            "1/√s = 60/√h; µg uses the standard gravity 1 g = 9.80665 m/s²; 1 rad = 180/π deg."
            "</p>\n" + _table(("sensor", "term", "JSON unit", "factor → shown unit"), rows,
                              "units"))


def build_html(info: dict[str, Any], jit: dict[str, Any], an: dict[str, Any],
               figures: Sequence[Figure], *, tool: str, generated_utc: str) -> str:
    """The report page.

    Parameters
    ----------
    info, jit, an : dict
        The documents of ``info_report``, ``jitter_report`` and ``analyze_report`` of one
        recording (``an`` may carry the validity ``checks`` list).
    figures : sequence of Figure
        The figures, each placed in its section and embedded as a ``data:`` PNG.
    tool : str
        What made the page (e.g. ``imulog 0.1.0``).
    generated_utc : str
        When, ISO 8601 UTC.

    Returns
    -------
    str
        A complete HTML5 document, no external resource.
    """
    files = info["file"] if isinstance(info["file"], list) else [info["file"]]
    name = ", ".join(str(f) for f in files)
    title = f"imulog report: {name}"
    body = "".join((
        f"<h1>{_e(title)}</h1>\n",
        f"<p class=\"meta\">Recorded {_e(info['start_time_utc'])} on {_e(info['hostname'])} "
        f"by {_e(info['daemon_version'])}; report made {_e(generated_utc)} by {_e(tool)}.</p>\n",
        "<p class=\"meta\">Contents: <a href=\"#summary\">run summary</a> · "
        "<a href=\"#jitter\">timing</a> · <a href=\"#adev\">Allan deviation and noise terms</a>"
        " · <a href=\"#warnings\">warnings</a> · <a href=\"#temperature\">temperature</a> · "
        "<a href=\"#units\">units</a></p>\n",
        _summary(info, jit, an), _jitter(jit, figures), _adev(an, figures), _warnings(an),
        _temperature(info, figures), _units()))
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta name=\"generator\" content=\"{_e(tool)}\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{_e(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n{body}"
            "</body>\n</html>\n")
