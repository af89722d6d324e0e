"""``imulog analyze``: noise terms with intervals, classic readings and warnings, per axis.

The numbers come from :func:`imulog.analysis.analyze` in the axis unit U (SI by default); this
module builds the JSON-ready document (values in U-based units, docs/cli.md) and prints it with
engineering units (:mod:`imulog.units`). The validity checks (:mod:`imulog.validity`) run on
every analysis: their warnings are the document's ``checks`` and mark the axes they concern.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import units as U
from .analysis import GridError, analyze
from .cliutil import InputError, load_series, series_dict
from .noise import basis
from .plot import Curve, Panel, plot_adev
from .progress import Progress
from .safe import finite_or_none as _num
from .simnoise import gm_avar
from .validity import STATIC_CHECKS, BlockMeans, check_recording, severity

__all__ = ["analyze_report", "plot_analyze", "print_analyze"]

NAMES = {"Q": "quantisation", "N": "white noise (ARW/VRW)", "B": "bias instability",
         "K": "rate random walk", "R": "rate ramp"}


def _pair(p: tuple[float, float] | None) -> list[float | None] | None:
    return None if p is None else [_num(p[0]), _num(p[1])]


def _estimate(t: Any | None, unit: str, reason: str) -> dict[str, Any]:
    """``value``, ``ci68``, ``ci95``, ``identified``, ``reason``, ``unit`` of a fitted term
    (:class:`imulog.noise.Term`), or of no fit at all (``t`` None, with ``reason``)."""
    ok = t is not None and bool(t.identified)
    return {"value": _num(t.value) if ok else None, "ci68": _pair(t.ci68) if ok else None,
            "ci95": _pair(t.ci95) if ok else None, "identified": ok,
            "reason": reason if t is None else t.reason, "unit": unit}


def _term_dict(name: str, t: Any | None, unit: str, b_tau: float | None,
               reason: str = "") -> dict[str, Any]:
    """One of the five terms: :func:`_estimate`, its one-sided upper limit if not identified,
    and for B the τ of the floor."""
    d = _estimate(t, U.term_unit(name, unit), reason)
    d["upper95"] = None if t is None or t.identified else _num(t.upper95)
    if name == "B":
        d["tau_s"] = b_tau if d["identified"] else None
    return d


def _b_tau(fit: Any, tau: np.ndarray) -> float | None:
    """τ of the fitted model's minimum over the analysed τ range (where B is read)."""
    if "B" not in fit.selected:
        return None
    grid = np.geomspace(tau[0], tau[-1], 400)
    return float(grid[int(np.argmin(fit.model_avar(grid)))])


def analyze_report(path: str | list[str], sensor: str | None = None, per_decade: int = 10,
                   taus: Sequence[float] | None = None, rate_hz: float | None = None,
                   unit: str | None = None, gaps: str = "aware", time_column: int | None = None,
                   columns: Sequence[int | str] | None = None,
                   psd: bool = False, gauss_markov: bool = False,
                   progress: bool = False) -> dict[str, Any]:
    """What ``imulog analyze`` prints, as a JSON-ready dict (fields in docs/cli.md).

    ``progress``: show a progress line on a terminal (:mod:`imulog.progress`) while reading
    and analysing."""
    out: dict[str, Any] = {"file": path, "sensors": [], "axes": [], "checks": []}
    with Progress("reading", quiet=not progress) as pr:
        series = load_series(path, sensor=sensor, rate_hz=rate_hz, unit=unit, gaps=gaps,
                             time_column=time_column, columns=columns)
        pr.advance()
    analysed, blocks = [], []
    bar = Progress("analysing", len(series), quiet=not progress)
    for s in series:
        bar.set(len(analysed), label=f"analysing {s.sensor.name if s.sensor else s.label}")
        bm = BlockMeans(s) if s.input_type == "rate" else None
        try:
            axes, notes = analyze(s, per_decade, taus, psd=psd, gauss_markov=gauss_markov,
                                  phase_hook=bm)
        except GridError as e:
            raise InputError(str(e)) from None
        analysed.append(axes)
        blocks.append(bm)
        d = series_dict(s)
        d["notes"].extend(notes)
        out["sensors"].append(d)
        for a in axes:
            ad = a.adev
            fit, why = a.fit, a.no_fit or "no fit"
            bt = None if fit is None else _b_tau(fit, ad.tau_s)
            terms = {k: _term_dict(k, None if fit is None else fit.terms[k], s.unit, bt, why)
                     for k in U.TERMS}
            gm = None
            if gauss_markov and (fit is None or fit.gm is not None):
                sg, tc = (None, None) if fit is None else fit.gm
                gm = {"sigma": _estimate(sg, s.unit, why), "tau_c": _estimate(tc, "s", why)}
            model = None if fit is None else {
                "selected": list(fit.selected),
                "avar": [_num(v) for v in fit.model_avar(ad.tau_s)],
                "deviance": _num(fit.deviance), "n_eff": _num(fit.n_eff)}
            out["axes"].append({
                "name": ad.name, "sensor": d["name"], "sensor_id": d["sensor_id"],
                "chip": d["chip"], "unit": s.unit, "rate_hz": s.rate_hz,
                "samples_used": s.n, "record_s": s.record_s,
                "terms": terms, "gauss_markov": gm, "model": model,
                "readings": a.readings,
                "bias": {"value": _num(ad.bias), "unit": s.unit},
                "adev": {"tau_s": ad.tau_s.tolist(), "adev": ad.adev.tolist(),
                         "ci68": {"lo": ad.ci68[0].tolist(), "hi": ad.ci68[1].tolist()},
                         "ci95": {"lo": ad.ci95[0].tolist(), "hi": ad.ci95[1].tolist()},
                         "edf": ad.edf.tolist(), "alpha": ad.alpha.tolist(),
                         "n_terms": ad.n_terms.tolist()},
                "warnings": list(a.warnings),
            })
    bar.set(len(analysed), label="validity checks")
    checks = check_recording(series, analysed, blocks=blocks)
    bar.close()
    out["checks"] = [c.as_dict() for c in checks]
    for ax in out["axes"]:
        ax["valid"] = not any(c.is_warning and c.concerns(ax["sensor"], ax["name"])
                              for c in checks)
    return out


def _concern(c: dict[str, Any], sensor: str | None, axis: str) -> bool:
    return c["sensor"] == sensor and c["axis"] in (None, axis)


def _mark(r: dict[str, Any], a: dict[str, Any]) -> str:
    """What follows each term of an axis a validity check warned about."""
    if a.get("valid", True):
        return ""
    static = any(c["check"] in STATIC_CHECKS and _concern(c, a["sensor"], a["name"])
                 for c in r.get("checks", []) if severity(c) == "warning")
    return "  (run not static: see warnings)" if static else "  (see warnings)"


def _eng(term: str, value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    forms = U.display(term, value, unit)
    return f"{forms[0][0]:.4g} {forms[0][1]}"


def print_analyze(r: dict[str, Any]) -> None:
    """Text output of ``imulog analyze``: per sensor and axis, the terms, readings, warnings."""
    for s in r["sensors"]:
        who = f"{s['chip']} ({s['name']})" if s["chip"] else os.path.basename(r["file"])
        print(f"{who}: {s['n_samples']} samples over {s['record_s']:.6g} s, rate "
              f"{s['rate_hz']:.6f} Hz ({s['rate_source']}), unit {s['unit']}")
        for note in s["notes"]:
            print(f"  note: {note}")
        for c in r.get("checks", []):
            if c["sensor"] == s["name"]:
                print(f"  {severity(c)}: {c['message']}")
        for a in (x for x in r["axes"] if x["sensor_id"] == s["sensor_id"]):
            u = a["unit"]
            mark = _mark(r, a)
            bv, bu = U.display_rate(a["bias"]["value"], u)
            print(f"  axis {a['name']}:  bias {bv:.6g} {bu}")
            for k in U.TERMS:
                t = a["terms"][k]
                label = f"    {k} {NAMES[k]:<22}"
                if not t["identified"]:
                    print(f"{label} not identified: {t['reason']}")
                    continue
                forms = U.display(k, t["value"], u)
                lo68, hi68 = t["ci68"]
                lo95, hi95 = t["ci95"]
                f = forms[0][0] / t["value"] if t["value"] else 1.0
                rng = (f"68 % [{lo68 * f:.4g}, {hi68 * f:.4g}]  95 % [{lo95 * f:.4g}, "
                       + (f"{hi95 * f:.4g}]" if hi95 is not None else "unbounded]"))
                alt = "  ".join(f"= {v:.4g} {un}" for v, un in forms[1:2])
                where = f"  at tau {t['tau_s']:.3g} s" if k == "B" and t.get("tau_s") else ""
                print(f"{label} {forms[0][0]:.4g} {forms[0][1]}  {rng}  {alt}{where}{mark}")
            gm = a.get("gauss_markov")
            if gm is not None:
                sg, tc = gm["sigma"], gm["tau_c"]
                if sg["identified"] and tc["identified"]:
                    v, un = U.display("B", sg["value"], u)[0]
                    print(f"    GM Gauss–Markov bias      σ {v:.4g} {un}, correlation time "
                          f"{tc['value']:.4g} s  (σ 68 % [{sg['ci68'][0] * v / sg['value']:.4g}"
                          f", {_hi(sg['ci68'][1], v / sg['value'])}]; T_c 68 % "
                          f"[{tc['ci68'][0]:.4g}, {_hi(tc['ci68'][1], 1.0)}] s){mark}")
                else:
                    print(f"    GM Gauss–Markov bias      not identified: {sg['reason']}")
            rd = a["readings"]
            if rd:
                print(f"    readings: {_readings_line(rd, u)}")
            for w in a["warnings"]:
                print(f"    warning: {w}")


def _hi(v: float | None, f: float) -> str:
    return "unbounded" if v is None else f"{v * f:.4g}"


def _readings_line(rd: dict[str, Any], unit: str) -> str:
    """The classic readings in one line: slope read-offs, 1σ bias stability, Welch N."""
    parts = []
    for key, term, label in (("N_slope", "N", "N (−½ line at 1 s)"),
                             ("B_floor", "B", "B (σ_min/0.664)"),
                             ("K_slope", "K", "K (+½ line at 3 s)")):
        v = rd.get(key) or {}
        parts.append(f"{label} " + (_eng(term, v["value"], unit) if v.get("value") is not None
                                    else "-"))
    for b in rd.get("bias_stability", []):
        if b["sigma"] is not None:
            parts.append(f"1σ of {b['tau_s']:g} s means {_eng('B', b['sigma'], unit)}")
    w = rd.get("welch_N")
    if w and w.get("value") is not None:
        parts.append(f"N (Welch PSD) {_eng('N', w['value'], unit)}")
    return "; ".join(parts)


def plot_analyze(r: dict[str, Any], out: str) -> None:
    """The ``--plot`` figure: per sensor, each axis' ADEV with its 68 % band, the fitted model
    and each identified term's own line."""
    panels = []
    for s in r["sensors"]:
        curves = []
        for g, a in enumerate(x for x in r["axes"] if x["sensor_id"] == s["sensor_id"]):
            ad = a["adev"]
            curves.append(Curve(a["name"], ad["tau_s"], ad["adev"], lo=ad["ci68"]["lo"],
                                hi=ad["ci68"]["hi"], group=g))
            if a["model"] is not None:
                tau = np.asarray(ad["tau_s"])
                curves.append(Curve(f"{a['name']} model {'+'.join(a['model']['selected'])}",
                                    tau, np.sqrt(np.asarray(a["model"]["avar"], dtype=float)),
                                    kind="model", group=g))
                gm = a.get("gauss_markov")
                if gm is not None and gm["sigma"]["identified"] and gm["tau_c"]["identified"]:
                    curves.append(Curve(f"{a['name']} GM", tau, np.sqrt(gm_avar(
                        tau, gm["sigma"]["value"], gm["tau_c"]["value"])), kind="term", group=g))
                for k in a["model"]["selected"]:
                    t = a["terms"].get(k)
                    if t is None or not t["identified"]:
                        continue
                    curves.append(Curve(f"{a['name']} {k}", tau,
                                        t["value"] * np.sqrt(basis(k, tau)), kind="term",
                                        group=g))
        who = s["chip"] or os.path.basename(r["file"])
        panels.append(Panel(f"{who}: {s['n_samples']} samples, {s['record_s']:.6g} s",
                            s["unit"], curves))
    plot_adev(out, panels, title="Allan deviation, 68 % band, fitted noise terms")
