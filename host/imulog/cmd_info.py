"""``imulog info``: header, sensors, counts, gaps, temperature and damage of a recording.

The numbers come from :class:`imulog.reader.Recording` (``summary()`` streams the samples
without materialising them); this module builds the JSON-ready document and prints it, every
string from the file escaped (:func:`imulog.safe.escape`). Fields: docs/cli.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import format as F
from .cliutil import fmt, open_recording, sensor_dict
from .safe import escape as e_

__all__ = ["info_report", "print_info"]


def info_report(path: str | list[str], max_events: int = 1000) -> dict[str, Any]:
    """Everything ``imulog info`` prints, as a JSON-ready dict (fields in docs/cli.md).

    Strings from the file are returned as they are (JSON escapes them; :func:`_print_info`
    shows them escaped). Sample data are summarised without materialising them
    (:meth:`Recording.summary`); at most ``max_events`` events are listed (``events_total``
    counts them all).
    """
    rec = open_recording(path)
    h = rec.header
    sensors = []
    firsts, lasts = [], []
    ends = rec.ends()
    for s in rec.sensors:
        sm = rec.summary(s)
        g = rec.gaps(s)
        n = sm.samples
        if n:
            firsts.append(sm.t_min_ns)
            lasts.append(sm.t_max_ns)
        by_reason: dict[str, dict[str, int]] = {}
        if len(g):
            reasons, inv = np.unique(g["reason"], return_inverse=True)
            totals = np.bincount(inv.reshape(-1), weights=g["count"].astype(np.float64))
            counts = np.bincount(inv.reshape(-1))
            for r, c, t in zip(reasons, counts, totals, strict=True):
                by_reason[F.code_name(F.GAP_REASONS, int(r))] = {
                    "count": int(c), "samples": int(t)}
        lost = int(g["count"].astype(np.int64).sum()) if len(g) else 0
        temp = None
        if s.has_temp:
            _, tc = rec.temps_c(s)
            if tc.size:
                temp = {"n": int(tc.size), "min_c": float(tc.min()), "max_c": float(tc.max())}
        end = ends.get(s.sensor_id)
        end_d = None
        if end is not None:
            end_d = dict(end)
            end_d["stop_reason_name"] = F.code_name(F.STOP_REASONS, end["stop_reason"])
            end_d["matches_counted"] = end["recorded"] == n and end["lost"] == lost
        d = sensor_dict(s)
        if h.version_minor >= 1:  # the 1.1 descriptor facts (1.0 outputs stay as they were)
            dr = rec.drains(s)
            d.update({
                "acq_mode": s.acq_mode_name,
                "fifo_watermark": s.fifo_watermark,
                "int_wired": s.int_wired,
                "poll_period_ns": s.poll_period_ns,
                "ts_error_bound_ns": s.ts_error_bound_ns,
                "drains": {"count": len(dr),
                           "overflows": int(np.count_nonzero(dr["flags"]
                                                             & F.DRAIN_FLAG_OVERFLOW))},
                "gaps_estimated": int(np.count_nonzero(g["flags"] & F.GAP_FLAG_ESTIMATED)),
            })
        d.update({
            "samples": n,
            "lost": lost,
            "duration_s": (float(sm.t_max_ns - sm.t_min_ns) * 1e-9) if n >= 2 else None,
            "first_t_mono_ns": sm.t_min_ns,
            "last_t_mono_ns": sm.t_max_ns,
            "last_seq": sm.seq_last,
            "gaps": {"count": len(g), "samples_lost": lost, "by_reason": by_reason},
            "flags": sm.flags,
            "temperature": temp,
            "end": end_d,
        })
        sensors.append(d)
    ids = ({} if h.file_id is None else
           {"file_id": f"{h.file_id:016x}", "recording_id": f"{h.recording_id:016x}",
            "segment_index": h.segment_index, "foreign_blocks": rec.foreign_blocks})
    return {
        "file": path,
        "format_version": f"{h.version_major}.{h.version_minor}",
        **ids,
        "header_len": h.header_len,
        "compat_flags": h.compat_flags,
        "hostname": h.hostname,
        "daemon_version": h.daemon_version,
        "start_time_utc": h.start_time_utc,
        "t0_real_ns": h.t0_real_ns,
        "t0_mono_ns": h.t0_mono_ns,
        "file_bytes": rec.size,
        "duration_s": (max(lasts) - min(firsts)) * 1e-9 if firsts else None,
        "sensors": sensors,
        "events": [
            {"code": e.code, "name": e.name, "sensor_id": e.sensor_id,
             "t_mono_ns": e.t_mono_ns, "text": e.text}
            for e in rec.events(limit=max_events)
        ],
        "events_total": rec.n_events,
        "closed_cleanly": rec.closed_cleanly,
        "damaged_blocks": rec.damaged_blocks,
        "torn_tail_bytes": rec.torn_tail_bytes,
        "unknown_blocks": rec.unknown_blocks,
        "damage": {
            "blocks": rec.n_blocks,
            "damaged_blocks": rec.damaged_blocks,
            "torn_tail_bytes": rec.torn_tail_bytes,
            "unknown_blocks": rec.unknown_blocks,
            "closed_cleanly": rec.closed_cleanly,
            "problems": [
                {"offset": p.offset, "kind": p.kind, "reason": p.reason,
                 "skipped_bytes": p.skipped_bytes}
                for p in rec.problems
            ],
        },
    }


def print_info(r: dict[str, Any]) -> None:
    """Print an :func:`info_report` as text; every string from the file is shown escaped."""
    p = print
    p(f"file:            {e_(r['file'])} ({r['file_bytes']} bytes)")
    p(f"format:          {r['format_version']}  (header {r['header_len']} bytes)")
    p(f"host:            {e_(r['hostname'])}")
    p(f"daemon:          {e_(r['daemon_version'])}")
    p(f"start (UTC):     {r['start_time_utc']}")
    if "file_id" in r:
        p(f"recording:       {r['recording_id']}  segment {r['segment_index']}  "
          f"file {r['file_id']}")
    p(f"duration:        {fmt(r['duration_s'], '.3f')} s")
    for s in r["sensors"]:
        unit = e_(s["unit"])
        p(f"sensor {s['sensor_id']}: {e_(s['chip'])} ({s['name']})  WHO_AM_I "
          f"{s['who_am_i_hex']}  i2c-{s['i2c_bus']} addr {s['i2c_addr_hex']}")
        p(f"  ODR {s['odr_hz']:g} Hz  range {e_(s['range_label'])} (±{s['full_scale']:.6g} "
          f"{unit})  oversampling {e_(s['oversampling'])}  scale {s['scale']:.9g} "
          f"{unit}/count  axes {e_(s['axis_order'])} {s['axis_sign']}")
        if "acq_mode" in s:
            p(f"  acquisition {s['acq_mode']}  FIFO watermark {s['fifo_watermark']}  INT "
              f"{'wired' if s['int_wired'] else 'none'}  poll period {s['poll_period_ns']} ns  "
              f"timestamp bound {s['ts_error_bound_ns']} ns  drains {s['drains']['count']} "
              f"({s['drains']['overflows']} overflowed)")
        p(f"  samples {s['samples']}  duration {fmt(s['duration_s'], '.3f')} s  "
          f"lost {s['lost']}")
        g = s["gaps"]
        reasons = ", ".join(f"{k} {v['count']}x/{v['samples']} samples"
                            for k, v in g["by_reason"].items())
        p(f"  gaps {g['count']} ({g['samples_lost']} samples lost)"
          + (f": {reasons}" if reasons else ""))
        flags = ", ".join(f"{k} {v}" for k, v in s["flags"].items() if v)
        if flags:
            p(f"  flags: {flags}")
        if s["temperature"]:
            t = s["temperature"]
            p(f"  temperature {t['min_c']:g} .. {t['max_c']:g} °C ({t['n']} readings)")
        e = s["end"]
        if e is None:
            p("  END: none")
        else:
            ok = "matches" if e["matches_counted"] else "DOES NOT MATCH"
            p(f"  END: recorded {e['recorded']} lost {e['lost']} read_errors "
              f"{e['read_errors']} retries {e['retries']} stop {e['stop_reason_name']} "
              f"({ok} counted)")
    d = r["damage"]
    if r.get("foreign_blocks"):
        p(f"foreign blocks {r['foreign_blocks']} (another recording's, skipped)")
    p(f"blocks {d['blocks']}  damaged {d['damaged_blocks']}  unknown {d['unknown_blocks']}  "
      f"torn tail {d['torn_tail_bytes']} bytes  closed cleanly: "
      f"{'yes' if d['closed_cleanly'] else 'no'}")
    for pr in d["problems"]:
        p(f"  @{pr['offset']}: {pr['kind']}: {e_(pr['reason'])}"
          + (f" ({pr['skipped_bytes']} bytes skipped)" if pr["skipped_bytes"] else ""))
    for e in r["events"]:
        p(f"event {e['name']} sensor {e['sensor_id']} t {e['t_mono_ns']} ns: {e_(e['text'])}")
    more = r["events_total"] - len(r["events"])
    if more > 0:
        p(f"... {more} more event(s) not listed (of {r['events_total']})")
