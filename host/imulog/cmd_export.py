"""``imulog export``: the noise parameters of a recording in the file a tool reads.

Runs the analysis (:func:`imulog.cmd_analyze.analyze_report` with the Gauss–Markov fit), or
reads a saved ``imulog analyze --json`` document, then writes one format of
:mod:`imulog.export`. A term that was not identified makes the command refuse with exit status
:data:`EXIT_REFUSED` (3), unless ``--fallback-k bound`` chose K's 95 % upper bound.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import UTC, datetime
from typing import Any

from . import export as E
from .cliutil import InputError, UsageError, check_output_path
from .cliutil import positive_float as _positive_float
from .cmd_analyze import analyze_report
from .validity import SEVERITIES

__all__ = ["EXIT_REFUSED", "add_export_parser", "export_command", "export_text",
           "load_document"]

#: Exit status when a term the format needs was not identified (and no fallback was chosen).
EXIT_REFUSED = 3

_EPILOG = """examples:
  imulog export run1.imlog --format kalibr --out imu.yaml
  imulog export run1.imlog --format orbslam3 --fallback-k bound --inflate 10
  imulog analyze run1.imlog --gauss-markov --json > run1.json
  imulog export run1.json --format json   # from the saved analysis (no recomputation)

exit status: 0 written, 1 bad input, 2 usage, 3 a term the format needs was not identified"""


def _inflate(text: str) -> float:
    """argparse type: a finite number >= 1."""
    v = _positive_float(text)
    if v < 1.0:
        raise argparse.ArgumentTypeError(f"must be >= 1 (a factor that only inflates): {text!r}")
    return v


def add_export_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``export`` on the subparsers ``sub`` of the ``imulog`` parser."""
    p = sub.add_parser("export", help="noise parameters for Kalibr, OpenVINS, VINS, ORB-SLAM3, "
                                      "JSON", epilog=_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", nargs="+", help="a recording (segments or a directory of them), "
                                           "or an 'imulog analyze --json' document (*.json)")
    p.add_argument("--format", required=True, choices=E.FORMATS, help="file to write")
    p.add_argument("--out", metavar="F", help="output file (default: stdout)")
    p.add_argument("--inflate", type=_inflate, default=1.0, metavar="F",
                   help="multiply every noise value by F >= 1 (stated in the file)")
    p.add_argument("--fallback-k", choices=("bound",),
                   help="a K that was not identified: use its 95 %% upper bound (said in the "
                        "file) instead of refusing")
    p.add_argument("--topic", default="/imu0", help="IMU topic for rostopic/imu_topic "
                                                    "(default /imu0)")
    p.add_argument("--vins-units", choices=("discrete", "density"), default="discrete",
                   help="vins: per-sample standard deviations at the rate (default) or the "
                        "continuous-time densities")
    p.add_argument("--rate", type=_positive_float, metavar="HZ",
                   help="sample rate for the analysis (default: measured when resolved)")
    p.add_argument("--gaps", choices=("aware", "longest", "interpolate"), default="aware",
                   help="gap policy of the analysis (as for analyze)")
    return p


def _check_checks(path: str, checks: Any) -> None:
    """The ``checks`` list of a saved analyze document: each a check with a message and a known
    severity (a warning the export must carry is not to be guessed)."""
    if checks is None:
        return
    if not isinstance(checks, list):
        raise InputError(f"{path}: 'checks' is not a list")
    for i, c in enumerate(checks):
        if not isinstance(c, dict) or not isinstance(c.get("message"), str):
            raise InputError(f"{path}: checks[{i}] is not a check with a message")
        sev = c.get("severity", "warning")
        if sev not in SEVERITIES:
            raise InputError(f"{path}: checks[{i}] has severity {sev!r}, not one of "
                             f"{', '.join(SEVERITIES)}")


def load_document(path: str | list[str], *, rate_hz: float | None = None,
                  gaps: str = "aware", progress: bool = False) -> dict[str, Any]:
    """The analyze document of ``path``: parsed when it is a ``.json`` file, else computed
    with :func:`imulog.cmd_analyze.analyze_report` (``gauss_markov=True``)."""
    if isinstance(path, str) and path.lower().endswith(".json"):
        if rate_hz is not None or gaps != "aware":
            raise UsageError("--rate and --gaps apply to a recording, not to an analyze "
                             "document")
        with open(path, encoding="utf-8") as f:
            try:
                doc = json.load(f)
            except (json.JSONDecodeError, UnicodeDecodeError) as e:
                raise InputError(f"{path}: not a JSON document ({e})") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("axes"), list):
            raise InputError(f"{path}: not an 'imulog analyze --json' document (no axes)")
        _check_checks(path, doc.get("checks"))
        return doc
    return analyze_report(path, rate_hz=rate_hz, gaps=gaps, gauss_markov=True,
                          progress=progress)


def export_text(path: str | list[str], fmt: str, *, inflate: float = 1.0,
                fallback_k: str | None = None, topic: str = "/imu0",
                vins_units: str = "discrete", rate_hz: float | None = None,
                gaps: str = "aware", created_utc: str | None = None,
                progress: bool = False) -> str:
    """What ``imulog export`` writes, as text (``progress``: a progress line on a terminal
    while a recording is analysed).

    Parameters
    ----------
    path : str or list of str
        A recording (or its segments), or an ``analyze --json`` document.
    fmt : str
        One of :data:`imulog.export.FORMATS`.
    inflate, fallback_k, topic, vins_units
        As :func:`imulog.export.imu_model` and :func:`imulog.export.render`.
    rate_hz, gaps
        Passed to the analysis of a recording.
    created_utc : str, optional
        Header time stamp (default: now, ISO 8601 UTC).

    Raises
    ------
    imulog.export.TermNotIdentified
        A term the format needs was not identified.
    InputError
        The document cannot be exported (sensors, units).
    """
    if not (math.isfinite(inflate) and inflate >= 1.0):
        raise UsageError(f"--inflate must be >= 1, not {inflate!r}")
    doc = load_document(path, rate_hz=rate_hz, gaps=gaps, progress=progress)
    stamp = created_utc or datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    require = () if fmt == "json" else ("gyroscope", "accelerometer")
    try:
        model = E.imu_model(doc, inflate=inflate, fallback_k=fallback_k, created_utc=stamp,
                            require=require)
        return E.render(model, fmt, topic=topic, vins_units=vins_units)
    except E.TermNotIdentified:
        raise
    except E.ExportError as e:
        raise InputError(f"{_name(path)}: {e}") from None


def _name(path: str | list[str]) -> str:
    return path if isinstance(path, str) else ", ".join(path)


def export_command(args: argparse.Namespace) -> None:
    """Run ``imulog export`` for parsed ``args``: the file to ``--out`` or stdout."""
    if args.out:
        check_output_path(args.out, "--out")
    if not E.valid_topic(args.topic):
        raise UsageError(f"--topic {args.topic!r}: not a ROS name (letters, digits, _ and /)")
    text = export_text(args.file, args.format, inflate=args.inflate, fallback_k=args.fallback_k,
                       topic=args.topic, vins_units=args.vins_units, rate_hz=args.rate,
                       gaps=args.gaps, progress=not getattr(args, "quiet", False))
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
