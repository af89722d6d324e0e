"""Command-line interface: ``imulog info|jitter|allan|analyze|export|report|probe|capture|accept``.

Each subcommand is a thin wrapper around an importable function returning a JSON-ready dict
(:func:`info_report`, :func:`jitter_report`, :func:`imulog.cmd_allan.allan_report`,
:func:`imulog.cmd_analyze.analyze_report`); the analysis itself lives in the library modules
(:mod:`imulog.series`, :mod:`imulog.analysis`, :mod:`imulog.noise`, :mod:`imulog.ci`). Errors are
one line on stderr, ``imulog: <message>``; exit status 0 success, 1 bad input file (or data unfit
for the request), 2 usage error, 4 ``analyze --strict`` and a validity check warned; ``probe``
has its own (:mod:`imulog.cmd_probe`: 0 pass, 1 a chip failed, 2 could not test), so has
``capture`` (:mod:`imulog.cmd_capture`, the serial stream of ``imulogd --serial``; 3: the link
went away), and ``accept`` (:mod:`imulog.cmd_accept`: 0 pass, 1 fail, 2 could not test).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import __version__, textio
from .analysis import GridError
from .cliutil import InputError, Parser, UsageError, check_output_path, column_list
from .cliutil import nonneg_int as _nonneg_int
from .cliutil import positive_float as _positive_float
from .cliutil import positive_int as _positive_int
from .cliutil import tau_list as _tau_list
from .cmd_allan import allan_report, plot_allan, print_allan
from .cmd_analyze import analyze_report, plot_analyze, print_analyze
from .cmd_capture import add_capture_parser, capture_command
from .cmd_export import EXIT_REFUSED, add_export_parser, export_command
from .cmd_info import info_report, print_info
from .cmd_jitter import jitter_report, print_jitter
from .export import TermNotIdentified
from .plot import PlotError, check_plot_path
from .reader import RecordingError
from .series import SeriesError
from .validity import STRICT_EXIT, ValidityError, severity

__all__ = ["InputError", "UsageError", "allan_report", "analyze_report", "info_report",
           "jitter_report", "main"]


def _add_series_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``allan`` and ``analyze``: what to analyse and how."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--per-decade", type=_positive_int, default=10, metavar="K",
                   help="log-spaced tau grid, K points per decade (default 10)")
    g.add_argument("--taus", type=_tau_list, metavar="T1,T2,...",
                   help="explicit tau values, s (rounded to the nearest multiple of tau0)")
    p.add_argument("--sensor", help="gyro, accel, a sensor id or a chip name (default: all)")
    p.add_argument("--rate", type=_positive_float, metavar="HZ",
                   help="sample rate (default for recordings: measured when resolved, else "
                        "nominal; for .npy/text: required unless --time-column)")
    p.add_argument("--unit", help="recordings: rad/s or deg/s (gyro), m/s^2 or g (accel); "
                                  ".npy/text: the unit label of the data")
    p.add_argument("--time-column", type=_nonneg_int, metavar="K",
                   help=".npy/text: 0-based column of timestamps in s (never analysed as an "
                        "axis; gives the rate when --rate is not set)")
    p.add_argument("--columns", type=column_list, metavar="C1,C2,...",
                   help=".npy/text: data columns to analyse, by 0-based index or header name")
    gg = p.add_mutually_exclusive_group()
    gg.add_argument("--gaps", choices=("aware", "longest", "interpolate"), default="aware",
                    help="recordings with gaps: every window inside recorded data (aware, "
                         "default), the longest gap-free stretch, or linear interpolation")
    gg.add_argument("--allow-gaps", dest="gaps", action="store_const", const="interpolate",
                    help="same as --gaps interpolate")
    p.add_argument("--plot", metavar="OUT.png", help="write a log-log figure (needs matplotlib)")


_FILES_HELP = ("a recording (or .npy/text table); several segment files of one recording, or "
               "a directory of them, are read as one recording")


def _source(files: list[str]) -> str | list[str]:
    """One path as itself; several (segments of one recording) as the list."""
    return files[0] if len(files) == 1 else files


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (used by :func:`main` and the docs)."""
    p = Parser(prog="imulog", description="Read and analyse imulog IMU recordings.",
               epilog=_TOP_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"imulog {__version__}")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress line (it is shown only on a terminal, for work that takes "
                        "more than 2 s; IMULOG_PROGRESS=0 also turns it off)")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    pi = sub.add_parser("info", help="header, sensors, samples, gaps, damage")
    pi.add_argument("file", nargs="+", help=_FILES_HELP)
    pi.add_argument("--json", action="store_true", help="one JSON document on stdout")

    pj = sub.add_parser("jitter", help="sample rate and timing statistics")
    pj.add_argument("file", nargs="+", help=_FILES_HELP)
    pj.add_argument("--json", action="store_true", help="one JSON document on stdout")
    pj.add_argument("--time-column", type=_nonneg_int, metavar="K",
                    help="0-based column of timestamps in seconds (.npy/text input)")
    pj.add_argument("--rate", type=_positive_float, metavar="HZ",
                    help="nominal rate (default: the descriptor's ODR)")

    pa = sub.add_parser("allan", help="overlapping Allan deviation per axis, with intervals")
    pa.add_argument("file", nargs="+", help=_FILES_HELP)
    pa.add_argument("--json", action="store_true", help="one JSON document on stdout")
    _add_series_options(pa)
    pa.add_argument("--input-type", choices=("rate", "phase"), default="rate",
                    help=".npy/text data are rate samples (default) or phase (integrated)")

    pz = sub.add_parser("analyze", help="noise terms (Q, N, B, K, R) with intervals, readings")
    pz.add_argument("file", nargs="+", help=_FILES_HELP)
    pz.add_argument("--json", action="store_true", help="one JSON document on stdout")
    _add_series_options(pz)
    pz.add_argument("--psd", action="store_true",
                    help="also estimate N from a Welch PSD (an independent cross-check)")
    pz.add_argument("--gauss-markov", action="store_true",
                    help="also consider a first-order Gauss-Markov bias (sigma, correlation "
                         "time) besides the five IEEE 952 terms")
    pz.add_argument("--strict", action="store_true",
                    help="exit with status 4 when a validity check warns (the run was not a "
                         "static, stable, complete record); the report is still written")
    add_export_parser(sub)
    add_capture_parser(sub)
    from . import cmd_report  # the report command keeps its options with it

    cmd_report.add_parser(sub)
    from . import cmd_probe  # the bench probe (smbus2) keeps its options with it

    cmd_probe.add_parser(sub)
    from . import cmd_accept

    cmd_accept.add_parser(sub)
    for name, sp in sub.choices.items():
        if name in _EXAMPLES and not sp.epilog:
            sp.epilog = _EXAMPLES[name]
            sp.formatter_class = argparse.RawDescriptionHelpFormatter
    return p


#: The example each subcommand's --help ends with (export and report carry their own).
_EXAMPLES = {
    "info": "example:\n  imulog info run.imlog     # or a directory of segments: imulog info runs/",
    "jitter": "example:\n  imulog jitter run.imlog --json   # rate, clock error, bound, losses",
    "allan": ("examples:\n  imulog allan run.imlog --sensor gyro --plot gyro-adev.png\n"
              "  imulog allan table.csv --time-column 0 --columns 1,2,3 --unit deg/s"),
    "analyze": ("examples:\n  imulog analyze run.imlog   # the terms with 68/95 % intervals\n"
                "  imulog analyze run.imlog --json > terms.json\n"
                "  imulog export terms.json --format kalibr --out imu.yaml"),
}
_TOP_EXAMPLE = ("typical use:\n  imulog info run.imlog && imulog jitter run.imlog && "
                "imulog analyze run.imlog\n  imulog report run.imlog --out report/\n"
                "'imulog COMMAND --help' shows each command's options and an example.")


def _run(args: argparse.Namespace) -> None:
    if args.command == "probe":  # a bus, not a file: its exit status is its verdict
        from .cmd_probe import run as run_probe

        args.status = run_probe(args)
        return
    if args.command == "accept":  # its exit status is the verdict
        from .cmd_accept import run as run_accept

        args.status = run_accept(args)
        return
    if args.command == "report":  # checks its --out folder and matplotlib before any work
        from .cmd_report import run as run_report

        run_report(args)
        return
    if args.command == "capture":  # its own exit statuses (cmd_capture)
        args.status = capture_command(args)
        return
    if getattr(args, "plot", None):  # output paths and optional packages before any work
        check_output_path(args.plot, "--plot")
        check_plot_path(args.plot)
    args.file = _source(args.file)
    if args.command == "info":
        doc = info_report(args.file)
        _emit_json(doc) if args.json else print_info(doc)
        return
    if args.command == "export":
        export_command(args)
        return
    if args.command == "jitter":
        doc = jitter_report(args.file, args.time_column, args.rate, progress=not args.quiet)
        _emit_json(doc) if args.json else print_jitter(doc)
        return
    common = dict(sensor=args.sensor, per_decade=args.per_decade, taus=args.taus,
                  rate_hz=args.rate, unit=args.unit, gaps=args.gaps,
                  time_column=args.time_column, columns=args.columns)
    if args.command == "allan":
        doc = allan_report(args.file, input_type=args.input_type, **common)
        plot, show = plot_allan, print_allan
    else:
        doc = analyze_report(args.file, psd=args.psd, gauss_markov=args.gauss_markov,
                             progress=not args.quiet, **common)
        plot, show = plot_analyze, print_analyze
    if args.plot:
        plot(doc, args.plot)
        doc["plot"] = args.plot
    # (set before the output: a reader that closes the pipe early does not hide the failure)
    warned = [c for c in doc.get("checks") or [] if severity(c) == "warning"]
    args.strict_failed = bool(getattr(args, "strict", False) and warned)
    _emit_json(doc) if args.json else show(doc)
    if args.strict_failed:
        kinds = sorted({c["check"] for c in warned})
        raise ValidityError(f"{args.file}: {len(warned)} validity warning(s) "
                            f"({', '.join(kinds)}) and --strict; see the warnings above")


def _emit_json(doc: dict[str, Any]) -> None:
    """Write ``doc`` as one JSON document: non-finite numbers become ``null`` (never NaN)."""
    from .safe import json_safe

    json.dump(json_safe(doc), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 bad input, 2 usage, 4 a validity check
    warned under ``analyze --strict``)."""
    parser = build_parser()
    try:
        try:
            args = parser.parse_args(argv)
        except SystemExit as e:  # --help / --version
            return int(e.code or 0)
        args.status = 0
        with np.errstate(all="ignore"):  # results are checked; no numpy warning reaches a user
            _run(args)
        sys.stdout.flush()
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): that is its choice, not an error.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return STRICT_EXIT if getattr(args, "strict_failed", False) else args.status
    except UsageError as e:
        print(f"imulog: {e}", file=sys.stderr)
        return 2
    except TermNotIdentified as e:  # export: a term the format needs is not identified
        print(f"imulog: {e}", file=sys.stderr)
        return EXIT_REFUSED
    except ValidityError as e:
        sys.stdout.flush()
        print(f"imulog: {e}", file=sys.stderr)
        return STRICT_EXIT
    except (RecordingError, textio.TextDataError, InputError, PlotError, SeriesError,
            GridError) as e:
        print(f"imulog: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        name = f"{e.filename}: " if e.filename else ""
        print(f"imulog: {name}{e.strerror or e}", file=sys.stderr)
        return 1
    except ValueError as e:
        print(f"imulog: {args.file}: {e}", file=sys.stderr)
        return 1
    return int(args.status)


if __name__ == "__main__":
    sys.exit(main())
