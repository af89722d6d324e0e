"""``imulog probe --bus N [--json] [--no-self-test]``: the bench probe (:mod:`imulog.probe`).

Opens ``/dev/i2c-N`` with smbus2 (the ``bench`` extra), finds the FXAS21002C and the MMA8451Q at
their possible addresses, prints WHO_AM_I, the configuration registers (raw and decoded) and
each chip's self-test deflections against their pass bands, then a verdict. Exit status
(:func:`run`): 0 every chip found and passed, 1 a chip failed, 2 could not test (bus absent,
no permission, smbus2 missing, no device answers). Output fields: docs/cli.md.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import sys
from typing import Any

from .cliutil import nonneg_int
from .probe import EXIT_UNTESTED, SELFTEST_ODR_HZ, probe_bus
from .safe import json_safe

__all__ = ["add_parser", "open_bus", "print_probe", "run"]

EXAMPLE = ("examples:\n  imulog probe --bus 1            # both chips: identity, registers, "
           "self-test\n  imulog probe --bus 1 --json > board.json\n"
           "  imulog probe --bus 1 --no-self-test   # read only: nothing is written")


class BusOpenError(Exception):
    """The bus could not be opened (exit 2); the message says why."""


def add_parser(sub: Any) -> None:
    """Register ``probe`` on the subparsers ``sub`` of the ``imulog`` parser."""
    p = sub.add_parser("probe", help="find the chips on an I2C bus, read their configuration, "
                                     "run their self-test (needs smbus2)",
                       description="Find the FXAS21002C (0x20/0x21) and the MMA8451Q "
                                   "(0x1C/0x1D) on /dev/i2c-N,\nread WHO_AM_I and the "
                                   "configuration registers, run each chip's self-test\n"
                                   "(as imulogd --self-test) and print the deflections against "
                                   "their pass bands.\nExit 0 pass, 1 a chip failed, 2 could "
                                   "not test.",
                       epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bus", type=nonneg_int, required=True, metavar="N",
                   help="the I2C bus number: /dev/i2c-N")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")
    p.add_argument("--no-self-test", dest="self_test", action="store_false",
                   help="identify and read the registers only; write nothing")
    p.add_argument("--rate", type=_rate, default=SELFTEST_ODR_HZ, metavar="HZ",
                   help="ODR of the self-test: 800, 400, 200, 100, 50 or 12.5 (default 200, "
                        "as imulogd --self-test with its default --rate)")


#: The ODRs both chips and imulogd offer, Hz.
RATES_HZ = (800.0, 400.0, 200.0, 100.0, 50.0, 12.5)


def _rate(text: str) -> float:
    """``--rate``: one of :data:`RATES_HZ`."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if v not in RATES_HZ:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a rate of both chips (800, 400, 200, 100, 50, 12.5 Hz)")
    return v


def open_bus(n: int) -> Any:
    """``smbus2.SMBus(n)``; :class:`BusOpenError` with a one-line reason if it cannot be."""
    path = f"/dev/i2c-{n}"
    try:
        from smbus2 import SMBus
    except ImportError:
        raise BusOpenError("smbus2 is not installed (pip install 'imulog[bench]' or "
                           "pip install smbus2)") from None
    try:
        return SMBus(n)
    except OSError as e:
        if e.errno == errno.ENOENT:
            msg = f"no such I2C bus {path} (is i2c-dev loaded?)"
        elif e.errno in (errno.EACCES, errno.EPERM):
            msg = (f"cannot open {path}: {os.strerror(e.errno)} (add your user to the 'i2c' "
                   "group, or run as root)")
        elif e.errno == errno.ENOTTY:
            msg = f"{path} is not an I2C adapter (I2C_FUNCS failed: {os.strerror(e.errno)})"
        else:
            msg = f"cannot open {path}: {e.strerror or e}"
        raise BusOpenError(msg) from None


def _fmt(v: float, decimals: int) -> str:
    return f"{v:+.{decimals}f}"


def print_probe(doc: dict[str, Any]) -> None:
    """Print a :func:`imulog.probe.probe_bus` document as text."""
    p = print
    p(f"bus {doc['bus']}")
    for c in doc["chips"]:
        note = f" ({c['note']})" if c["note"] else ""
        p(f"{c['chip']} at {c['address_hex']}: WHO_AM_I {c['who_am_i_hex']}{note}")
        if c["registers"] is not None:
            p("  registers: " + "  ".join(f"{r['name']}[{r['reg_hex']}]={r['value_hex']}"
                                          for r in c["registers"]))
            p(f"  config: {_config_text(c['config'])}")
        st = c["self_test"]
        if st is not None:
            dec = 1 if st["unit"] == "dps" else 3  # as imulogd --self-test prints them
            for ax, d, lo, hi, ok in zip("XYZ", st["deflection"], st["band_lo"],
                                         st["band_hi"], st["pass"], strict=True):
                p(f"  {c['chip']} {ax}: deflection {_fmt(d, dec)} {st['unit']} "
                  f"(pass {lo:.3g}..{hi:.3g})" + ("" if ok else " FAILED"))
            p(f"  self-test at ±{st['range']} {st['unit']}, {st['odr_hz']:g} Hz, {st['samples']} "
              f"frames off/on; band: {st['band_basis']}")
    for line in doc["problems"]:
        p(line)
    if doc["verdict"] == "pass":
        found = ", ".join(f"{c['chip']} at {c['address_hex']}" for c in doc["chips"])
        what = "self-test passed" if doc["self_test"] else "found (self-test not run)"
        p(f"probe passed: {found}: {what}")
    elif doc["verdict"] == "fail":
        n = len(doc["problems"])
        p(f"probe FAILED: {n} {'problem' if n == 1 else 'problems'}")


def _config_text(c: dict[str, Any]) -> str:
    """The decoded configuration on one line."""
    rng = f"±{c['range']:g} {c['unit']}" if c["range"] is not None else "range reserved"
    ints = ", ".join(f"{k}->{v}" for k, v in c["interrupts"].items()) or "none"
    parts = [c["mode"], f"ODR {c['odr_hz']:g} Hz", rng,
             f"self-test bit {'on' if c['self_test'] else 'off'}",
             f"FIFO {c['fifo_mode']} (watermark {c['fifo_watermark']})",
             f"INT {ints} ({c['int_polarity']}, {c['int_output']})"]
    if "hpf" in c:
        parts += [f"BW {c['bandwidth_x_odr']:g}xODR", f"HPF {'on' if c['hpf'] else 'off'}"]
    else:
        parts += [f"SYSMOD {c['sysmod']}", f"oversampling {c['oversampling']}",
                  f"LNOISE {'on' if c['lnoise'] else 'off'}"]
    return ", ".join(parts)


def _emit_json(doc: dict[str, Any]) -> None:
    json.dump(json_safe(doc), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def run(args: argparse.Namespace) -> int:
    """The ``probe`` command; returns its exit status (0 pass, 1 a chip failed, 2 could not
    test). A could-not-test reason is one line on stderr, ``imulog: <reason>``."""
    path = f"/dev/i2c-{args.bus}"
    try:
        bus = open_bus(args.bus)
    except BusOpenError as e:
        if args.json:
            _emit_json({"bus": path, "self_test": args.self_test, "addresses": [], "chips": [],
                        "problems": [], "verdict": "untested", "exit_code": EXIT_UNTESTED,
                        "error": str(e)})
        print(f"imulog: {e}", file=sys.stderr)
        return EXIT_UNTESTED
    try:
        doc = probe_bus(bus, path, self_test=args.self_test, odr_hz=args.rate)
    finally:
        bus.close()
    _emit_json(doc) if args.json else print_probe(doc)
    if doc["exit_code"] == EXIT_UNTESTED:
        sys.stdout.flush()
        print(f"imulog: {doc['error']}", file=sys.stderr)
    return int(doc["exit_code"])
