"""``imulog jitter``: sample rate and timing of each sensor's samples.

The statistics are :func:`imulog.jitter.jitter` (the rate fit and its bound: docs/analysis.md §1);
this module builds the JSON-ready document and prints it. Fields: docs/cli.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import textio
from .cliutil import UsageError, fmt, is_recording, open_recording
from .jitter import jitter
from .progress import Progress
from .series import measure_rate, timestamp_error_ns

__all__ = ["jitter_report", "print_jitter"]


def jitter_report(path: str | list[str], time_column: int | None = None,
                  rate_hz: float | None = None, progress: bool = False) -> dict[str, Any]:
    """What ``imulog jitter`` prints, as a JSON-ready dict (fields in docs/cli.md).

    For a recording every sensor is analysed; for .npy/text input, ``time_column`` (seconds) is
    required and ``rate_hz`` is the nominal rate (optional). ``progress``: a progress line on a
    terminal (:mod:`imulog.progress`).
    """
    out: dict[str, Any] = {"file": path, "sensors": []}
    if is_recording(path):
        # One sensor at a time: its times and seqs, then its fit. The reader lets the file's
        # pages leave the resident set as it copies them, so the fit's temporaries, not the
        # memory map, set the peak memory.
        with open_recording(path) as rec, \
                Progress("timing", len(rec.sensors), quiet=not progress) as bar:
            for s in rec.sensors:
                bar.set(len(out["sensors"]), label=f"timing {s.name}")
                c = rec.columns(s, ("t_ns", "seq", "flags"))
                g = rec.gaps(s).copy()
                flags = c.pop("flags")
                ts_err = timestamp_error_ns(s, flags)
                fit = measure_rate(rec, s, c["t_ns"], c["seq"], flags, g)
                del flags
                res = jitter(c["t_ns"], c["seq"], rate_hz or s.odr_hz, gaps=g,
                             timestamp_error_ns=ts_err, rate_fit=fit).to_dict()
                del c
                res["timestamp_error_s"] = ts_err * 1e-9
                res["gap_records"] = {"count": len(g),
                                      "samples": int(g["count"].astype(np.int64).sum())}
                out["sensors"].append({"sensor_id": s.sensor_id, "name": s.name,
                                       "chip": s.chip, **res})
        return out
    if time_column is None:
        raise UsageError("--time-column K is required for .npy/text input")
    data = textio.load(path, time_column=time_column)
    t = data.t_s
    assert t is not None
    t_ns = (t - t[0]) * 1e9
    res = jitter(t_ns, None, rate_hz, first_seq=None).to_dict()
    res["gap_records"] = None
    out["sensors"].append({"sensor_id": None, "name": "text", "chip": None, **res})
    return out


def print_jitter(r: dict[str, Any]) -> None:
    for s in r["sensors"]:
        head = f"{s['chip']} ({s['name']})" if s["chip"] else r["file"]
        print(f"{head}: {s['samples']} samples")
        ppm, unc = s["rate_error_ppm"], s["rate_uncertainty_ppm"]
        spec = ".1f" if unc is None or unc >= 10 else ".3f"
        line = (f"  rate nominal {fmt(s['rate_nominal_hz'], '.6f')} Hz  measured "
                f"{fmt(s['rate_measured_hz'], '.6f')} Hz  error {fmt(ppm, '+' + spec)} ppm")
        if unc is not None:
            line += f" ± {unc:{spec}} ppm"
            if s["rate_error_resolved"] is False:
                line += " (not resolved: the record cannot tell this clock error from 0)"
        print(line)
        if s["rate_method"] == "envelope":
            print(f"  rate fit: lower envelope of the polled stamps, {s['rate_segments']} "
                  f"segment(s); {s['rate_bridged_gaps']} seq gap(s) bridged, their GAP "
                  f"counts off by {s['rate_recounted_samples']} sample(s) in total")
        elif s["rate_method"] == "drain":
            print(f"  rate fit: FIFO drain reads (each a one-period bracket on the sample "
                  f"clock), {s['rate_segments']} segment(s)")
        elif s["rate_method"] == "edge":
            print(f"  rate fit: FIFO watermark edges (least squares, inside the drain reads' "
                  f"brackets), {s['rate_segments']} segment(s)")
        elif s["rate_method"] == "lsq":
            print(f"  rate fit: least squares, one offset per run of consecutive seq "
                  f"({s['rate_segments']} runs)")
        iv = s["interval_s"]
        if iv["n"]:
            print(f"  interval [s] over {iv['n']}: mean {iv['mean']:.9f}  std {iv['std']:.3e}  "
                  f"min {iv['min']:.9f}  max {iv['max']:.9f}  p99 {iv['p99']:.9f}  "
                  f"p99.9 {iv['p999']:.9f}")
        else:
            print("  interval: no consecutive samples")
        gr = s["gap_records"]
        gtxt = f"  (GAP records: {gr['count']}, {gr['samples']} samples)" if gr else ""
        print(f"  dropped {s['dropped']}{gtxt}  duplicates {s['duplicates']}  "
              f"out_of_order {s['out_of_order']}")
        if s["time_gaps"] is not None:  # no seq numbers: the time is the only evidence
            print(f"  time gaps {s['time_gaps']} (~{s['time_gap_samples']} samples missing, "
                  f"judged by the time alone: the input has no sequence numbers)")
            continue
        print(f"  seq gaps {s['seq_gaps']}, unexplained by GAP records "
              f"{s['unexplained_seq_gaps']} ({s['unexplained_seq_gap_samples']} samples)")
        late = "" if s["late_stamps"] is None else f"{s['late_stamps']} stamps read late; "
        print(f"  late stamps: {late}{s['late_stamp_episodes']} interval(s) > 1.5 periods "
              f"with no seq gap (reads delayed, no sample missing)")
