"""``imulog capture``: record the serial stream of ``imulogd --serial`` with pyserial
(docs/cli.md, ``capture``; the bytes: docs/format.md, "Serial stream").

Exit status: 0 the capture stopped cleanly (the recording ended, ``--duration``, Ctrl-C); 1 the
port or the output file could not be opened, or no header arrived (no file written); 3 the link
went away (the port disappeared, EOF, or no data for ``--idle-timeout``) — the file is complete
up to its last good block either way.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from .capture import CaptureError, CaptureResult, capture
from .cliutil import UsageError, check_output_path, positive_float
from .progress import Progress

__all__ = ["EXIT_LINK_LOST", "add_capture_parser", "capture_command"]

#: Exit status when the link went away during the capture.
EXIT_LINK_LOST = 3

_EPILOG = ("examples:\n  imulog capture --port /dev/ttyUSB0 --baud 921600 --out run.imlog\n"
           "  imulog capture --port /dev/ttyUSB0 --baud 921600 --out run.imlog --duration 10m\n"
           "exit status: 0 stopped cleanly (recording ended, --duration, Ctrl-C), 1 cannot "
           "open the port or the file, or no header received, 3 the link went away")


def _seconds(text: str) -> float:
    """Seconds with an optional s/m/h suffix, > 0."""
    factor = {"s": 1.0, "m": 60.0, "h": 3600.0}.get(text[-1:], None)
    value = positive_float(text[:-1] if factor else text)
    return value * (factor or 1.0)


def add_capture_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``capture`` on the subparsers ``sub`` of the ``imulog`` parser."""
    p = sub.add_parser("capture", help="record the serial stream of imulogd --serial",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--port", required=True, help="serial port (/dev/ttyUSB0, a pyserial URL)")
    p.add_argument("--baud", type=int, required=True, help="line rate, as given to imulogd")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="recording to write (never overwritten; later segments beside it)")
    p.add_argument("--duration", type=_seconds, metavar="S",
                   help="stop after S seconds (s/m/h suffix; default: until the recording "
                        "ends or Ctrl-C)")
    p.add_argument("--idle-timeout", type=_seconds, default=10.0, metavar="S",
                   help="stop when no byte arrives for S seconds (default 10)")
    p.add_argument("--json", action="store_true",
                   help="the summary as one JSON document on stdout")
    return p


def _opened(args: argparse.Namespace) -> None:
    """The port is open: say so (a sender may start now), unless quiet."""
    if not args.quiet:
        print(f"imulog: capturing {args.port} at {args.baud} baud into {args.out}",
              file=sys.stderr, flush=True)


def capture_command(args: argparse.Namespace) -> int:
    """Run ``imulog capture``; returns its exit status."""
    if args.baud <= 0:
        raise UsageError(f"--baud {args.baud}: must be a positive line rate")
    check_output_path(args.out, "--out")
    total = args.duration or 0.0
    with Progress("capturing", total, quiet=args.quiet, delay_s=1.0) as prog:
        def show(r: CaptureResult, elapsed_s: float) -> None:
            bad = sum(r.bad_frames.values())
            prog.set(elapsed_s if total else 0.0,
                     label=f"capturing: {r.samples} samples, {r.blocks_written} blocks, "
                           f"{bad} bad frames, {r.missing_frames} missing")
        try:
            result = capture(args.port, args.baud, args.out, duration_s=args.duration,
                             idle_timeout_s=args.idle_timeout, on_progress=show,
                             on_open=lambda: _opened(args))
        except CaptureError as e:
            print(f"imulog: {e}", file=sys.stderr)
            return 1
    print(f"imulog: {result.summary()}", file=sys.stderr)
    if args.json:
        json.dump(result.as_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
    if not result.files:
        return 1
    return EXIT_LINK_LOST if result.link_lost else 0
