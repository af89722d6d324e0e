"""``imulog accept --spec SPEC.toml [--bus N] --out DIR``: a board's pass/fail on a fixture.

The steps and checks are :mod:`imulog.accept`, the spec :mod:`imulog.acceptspec`. This module
reads the options, prints one line per check and the verdict, and writes the reports:
``DIR/<serial-or-time>.json``, ``DIR/<same>.xml`` (JUnit) and the capture ``DIR/<same>.imlog``.
Exit status 0 pass, 1 fail, 2 could not test (also a bad spec or option). docs/accept.md.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import sys
from pathlib import Path
from typing import Any

from .accept import (
    EXIT_COULD_NOT_TEST,
    AcceptRun,
    CouldNotTest,
    junit_xml,
    report_doc,
    reserve_stem,
    run_accept,
    serial_or_time,
)
from .acceptspec import SpecError, load_spec
from .cliutil import UsageError

__all__ = ["add_parser", "run"]

EXAMPLE = ("example:\n  imulog accept --spec docs/examples/board-spec.toml --bus 1 --out results/ "
           "--serial-number SN0042\n  # exit 0 pass, 1 fail, 2 could not test")


def add_parser(sub: Any) -> None:
    """Register ``accept`` with the subcommand parsers ``sub``."""
    p = sub.add_parser("accept", help="board acceptance: self-test, capture, limits, verdict",
                       epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--spec", required=True, metavar="SPEC.toml",
                   help="the board's limits (docs/accept.md)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="directory for the reports and the capture (created if absent)")
    p.add_argument("--bus", metavar="N|PATH", help="I2C bus (default: imulogd's, 1)")
    p.add_argument("--serial-number", metavar="SN",
                   help="the board's serial: names the reports (default: the UTC time)")
    p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no step lines on stderr (the check lines and verdict still print)")
    p.add_argument("--imulogd", metavar="PATH",
                   help="the imulogd to run (default: the repository build, else PATH)")


def _out_dir(path: str) -> Path:
    d = Path(path)
    if d.exists() and not d.is_dir():
        raise UsageError(f"--out {path}: not a directory")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {path}: cannot create it: {e.strerror or e}") from None
    if not os.access(d, os.W_OK | os.X_OK):
        raise UsageError(f"--out {path}: not writable")
    return d


def _write(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def run(args: argparse.Namespace) -> int:
    """Run ``imulog accept``; returns the exit status (0 pass, 1 fail, 2 could not test).

    Raises
    ------
    UsageError
        A bad spec, ``--serial-number`` or ``--out`` (also exit 2, with the message).
    """
    try:
        spec = load_spec(args.spec)
    except SpecError as e:
        raise UsageError(str(e)) from None
    now = dt.datetime.now(dt.UTC)
    try:
        name = serial_or_time(args.serial_number, now)
    except ValueError as e:
        raise UsageError(str(e)) from None
    out = _out_dir(args.out)
    try:
        stem = reserve_stem(out, name)
    except (CouldNotTest, OSError) as e:
        raise UsageError(f"--out {args.out}: {e}") from None
    acc = AcceptRun(spec=spec, stem=stem, serial=args.serial_number, bus=args.bus,
                    started_utc=now.strftime("%Y-%m-%dT%H:%M:%SZ"))
    quiet = args.quiet

    def say(msg: str) -> None:
        if not quiet:
            print(f"imulog accept: {msg}", file=sys.stderr, flush=True)

    run_accept(acc, args.imulogd, say)
    for r in acc.results:
        print(r.line())
    json_path, xml_path = stem.with_suffix(".json"), stem.with_suffix(".xml")
    try:
        _write(json_path, json.dumps(report_doc(acc), indent=2, allow_nan=False) + "\n")
        _write(xml_path, junit_xml(acc))
    except OSError as e:
        print(f"imulog: cannot write the report: {e.strerror or e}", file=sys.stderr)
        return EXIT_COULD_NOT_TEST
    rec = f", capture {acc.recording}" if acc.recording else ""
    print(f"report {json_path}, JUnit {xml_path}{rec}")
    failed = [r.name for r in acc.results if r.status == "FAIL"]
    if acc.error is not None:
        print(f"verdict: COULD NOT TEST: {acc.error}")
    elif failed:
        shown = ", ".join(failed[:5]) + (", ..." if len(failed) > 5 else "")
        print(f"verdict: FAIL ({len(failed)} of {len(acc.results)} checks failed: {shown})")
    else:
        print(f"verdict: PASS ({len(acc.results)} checks)")
    return acc.exit_status
