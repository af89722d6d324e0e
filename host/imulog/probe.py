"""Bench probe of an FXAS21002C gyroscope and an MMA8451Q accelerometer over I²C.

The chip logic behind ``imulog probe`` (:mod:`imulog.cmd_probe`), independent of the daemon:
every function takes an smbus2 ``SMBus``-like object (:class:`Bus`), so it runs on a real bus,
under the simulator, or on a fake bus in unit tests. For each chip type the probe reads WHO_AM_I
at each of its possible addresses, reads and decodes the configuration registers as found, and
runs the chip's built-in self-test with the same register sequence, range, rate, settling,
averaging and pass bands as ``imulogd --self-test`` (``firmware/src/selftest.c``,
``chip_setup.c``, ``fxas21002c.c``, ``mma8451q.c``; docs/config.md "Self-test" says which bands
are datasheet values and which are unverified working values). Each tested chip is left in
Standby with its self-test bit clear, also after an error.

Register names and addresses come from one table (:data:`REGISTERS`), the bit masks from the
constants below it, both as in the firmware headers ``*_regs.h``. Deflections are in the chip's
output unit: °/s (``dps``) for the gyroscope at ±250 °/s, g for the accelerometer at ±4 g.
Output fields: docs/cli.md, ``imulog probe``.
"""

from __future__ import annotations

import errno
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = [
    "CHIPS",
    "EXIT_FAILED",
    "EXIT_OK",
    "EXIT_UNTESTED",
    "REGISTERS",
    "Bus",
    "ChipError",
    "ChipType",
    "SelfTestSpec",
    "bring_up",
    "decode_config",
    "identify",
    "leave_standby",
    "probe_bus",
    "read_config",
    "run_self_test",
    "self_test_spec",
]

EXIT_OK = 0        #: every chip found, WHO_AM_I right, every self-test axis in its band
EXIT_FAILED = 1    #: a chip failed: wrong WHO_AM_I, self-test out of band, missing, bus error
EXIT_UNTESTED = 2  #: could not test: bus absent, no permission, no device answers at all


class Bus(Protocol):
    """What the probe uses of an ``smbus2.SMBus`` (register reads and writes with repeated
    start; errors are ``OSError`` with the adapter's errno)."""

    def read_byte_data(self, i2c_addr: int, register: int) -> int:
        """One register."""
        ...

    def write_byte_data(self, i2c_addr: int, register: int, value: int) -> None:
        """One register."""
        ...

    def read_i2c_block_data(self, i2c_addr: int, register: int, length: int) -> list[int]:
        """``length`` (≤ 32) registers by auto-increment."""
        ...


#: Register addresses per chip (firmware/src/fxas21002c_regs.h, mma8451q_regs.h).
REGISTERS: dict[str, dict[str, int]] = {
    "FXAS21002C": {
        "STATUS": 0x00, "F_SETUP": 0x09, "WHO_AM_I": 0x0C, "CTRL_REG0": 0x0D, "TEMP": 0x12,
        "CTRL_REG1": 0x13, "CTRL_REG2": 0x14, "CTRL_REG3": 0x15,
    },
    "MMA8451Q": {
        "STATUS": 0x00, "F_SETUP": 0x09, "SYSMOD": 0x0B, "WHO_AM_I": 0x0D, "XYZ_DATA_CFG": 0x0E,
        "CTRL_REG1": 0x2A, "CTRL_REG2": 0x2B, "CTRL_REG3": 0x2C, "CTRL_REG4": 0x2D,
        "CTRL_REG5": 0x2E,
    },
}

# Bit masks, in register position (the firmware headers' names without the chip prefix).
STATUS_ZYXDR = 0x08
F_SETUP_F_MODE_SHIFT, F_SETUP_F_WMRK = 6, 0x3F
FXAS_CTRL_REG0_BW_SHIFT, FXAS_CTRL_REG0_HPF_EN, FXAS_CTRL_REG0_FS = 6, 0x04, 0x03
FXAS_CTRL_REG1_RST, FXAS_CTRL_REG1_ST, FXAS_CTRL_REG1_DR_SHIFT = 0x40, 0x20, 2
FXAS_CTRL_REG1_DR, FXAS_CTRL_REG1_ACTIVE, FXAS_CTRL_REG1_READY = 0x1C, 0x02, 0x01
FXAS_CTRL_REG2_INT_CFG_FIFO, FXAS_CTRL_REG2_INT_EN_FIFO = 0x80, 0x40
FXAS_CTRL_REG2_INT_CFG_RT, FXAS_CTRL_REG2_INT_EN_RT = 0x20, 0x10
FXAS_CTRL_REG2_INT_CFG_DRDY, FXAS_CTRL_REG2_INT_EN_DRDY = 0x08, 0x04
CTRL_IPOL, CTRL_PP_OD = 0x02, 0x01  # FXAS CTRL_REG2 and MMA CTRL_REG3: same positions
FXAS_CTRL_REG3_WRAPTOONE, FXAS_CTRL_REG3_EXTCTRLEN, FXAS_CTRL_REG3_FS_DOUBLE = 0x08, 0x04, 0x01
MMA_XYZ_DATA_CFG_HPF_OUT, MMA_XYZ_DATA_CFG_FS = 0x10, 0x03
MMA_CTRL_REG1_ASLP_RATE_SHIFT, MMA_CTRL_REG1_DR_SHIFT, MMA_CTRL_REG1_DR = 6, 3, 0x38
MMA_CTRL_REG1_LNOISE, MMA_CTRL_REG1_F_READ, MMA_CTRL_REG1_ACTIVE = 0x04, 0x02, 0x01
MMA_CTRL_REG2_ST, MMA_CTRL_REG2_RST, MMA_CTRL_REG2_SLPE, MMA_CTRL_REG2_MODS = 0x80, 0x40, 0x04, 0x03
MMA_CTRL_REG2_SMODS_SHIFT = 3
MMA_MODS_HIRES = 0x2
#: CTRL_REG4 enable bits (CTRL_REG5 routes the same bits, 1 = INT1), by source name.
MMA_INT_SOURCES = {"drdy": 0x01, "ff_mt": 0x04, "pulse": 0x08, "lndprt": 0x10, "trans": 0x20,
                   "fifo": 0x40, "aslp": 0x80}

FXAS_ODR_HZ = (800.0, 400.0, 200.0, 100.0, 50.0, 25.0, 12.5, 12.5)   # CTRL_REG1.DR
FXAS_RANGE_DPS = (2000, 1000, 500, 250)                                # CTRL_REG0.FS
FXAS_SENSITIVITY_MDPS = {250: 7.8125, 500: 15.625, 1000: 31.25, 2000: 62.5}
FXAS_BW_X_ODR = (0.32, 0.16, 0.08, 0.08)                               # CTRL_REG0.BW
MMA_ODR_HZ = (800.0, 400.0, 200.0, 100.0, 50.0, 12.5, 6.25, 1.5625)  # CTRL_REG1.DR
MMA_ASLP_HZ = (50.0, 12.5, 6.25, 1.56)                                 # CTRL_REG1.ASLP_RATE
MMA_RANGE_G = (2, 4, 8, None)                                          # XYZ_DATA_CFG.FS
MMA_MODS = ("normal", "low-noise low-power", "high-resolution", "low-power")
FXAS_FIFO_MODES = ("off", "circular", "stop", "stop")
MMA_FIFO_MODES = ("off", "circular", "stop", "trigger")
MMA_SYSMOD = ("standby", "wake", "sleep", "reserved")

# The daemon's self-test (firmware/src/selftest.c, selftest.h, chip drivers).
SELFTEST_SAMPLES = 64          # frames averaged with the bit off, and again on
SELFTEST_DISCARD = 4           # frames dropped after each activation (filter settling)
SELFTEST_POLLS_PER_PERIOD = 4  # STATUS polled 4 times per sample period
SELFTEST_MAX_PERIODS = 8       # per frame wanted, before giving up (no new data)
SELFTEST_ODR_HZ = 200.0        # imulogd's default --rate, at which --self-test runs
SELFTEST_GYRO_RANGE_DPS = 250
SELFTEST_ACCEL_RANGE_G = 4
FXAS_STANDBY_ACTIVE_US = 62000  # datasheet 60 ms; Linux 62 ms
MMA_MIN_ACTIVE_WAIT_US = 20000  # Linux sleeps at least 20 ms after activating
RESET_POLL_TRIES = 50           # x 1 ms: the boot after a soft reset
# FXAS21002C band, dps, every axis: unverified (brackets +8191 LSB = +64 dps, NXP Community
# thread 391207; the datasheet limits were not available).
FXAS_ST_BAND_DPS = (50.0, 80.0)
# MMA8451Q typical deflection at +-4 g, LSB (2048 LSB/g): X, Y as quoted by NXP support, Z from
# measured off/on pairs (NXP Community); pass band = typical +-50 % (the tolerance is ours).
MMA_ST_TYP_LSB = (181.0, 255.0, 2031.0)
MMA_ST_TOLERANCE = 0.5
MMA_LSB_PER_G_4G = 2048.0

_TRANSFER_ERRNOS = (errno.ENXIO, errno.EREMOTEIO, errno.EIO, errno.ETIMEDOUT)
_ABSENT_ERRNOS = (errno.ENXIO, errno.EREMOTEIO)


@dataclass(frozen=True)
class ChipType:
    """One chip type the probe looks for."""

    name: str                   #: "FXAS21002C"
    kind: str                   #: "gyro" or "accel"
    addresses: tuple[int, ...]  #: the 7-bit addresses it can answer at (SA0 = 0, 1)
    who_am_i: int               #: the production value
    also_accepted: Mapping[int, str]  #: other values accepted, with a note
    config_regs: tuple[str, ...]      #: read as found and decoded, in this order

    @property
    def regs(self) -> dict[str, int]:
        """This chip's register addresses (:data:`REGISTERS`)."""
        return REGISTERS[self.name]


FXAS21002C = ChipType("FXAS21002C", "gyro", (0x20, 0x21), 0xD7, {0xD6: "engineering sample"},
                      ("F_SETUP", "CTRL_REG0", "CTRL_REG1", "CTRL_REG2", "CTRL_REG3"))
MMA8451Q = ChipType("MMA8451Q", "accel", (0x1C, 0x1D), 0x1A, {},
                    ("F_SETUP", "SYSMOD", "XYZ_DATA_CFG", "CTRL_REG1", "CTRL_REG2", "CTRL_REG3",
                     "CTRL_REG4", "CTRL_REG5"))
#: The chip types, in probe order.
CHIPS = (FXAS21002C, MMA8451Q)


class ChipError(Exception):
    """A step of the bring-up or the self-test failed on a chip that answered its WHO_AM_I.

    ``str()`` is the detail (``"no new data (ZYXDR never set)"``); ``step`` names the step
    ("soft reset", "configuration", "self-test"); ``errno`` is the adapter's errno if a transfer
    failed, else None.
    """

    def __init__(self, step: str, detail: str, err: int | None = None) -> None:
        super().__init__(detail)
        self.step = step
        self.errno = err


def _errname(err: int | None) -> str:
    return errno.errorcode.get(err or 0, str(err))


def _oserror_text(e: OSError) -> str:
    return f"{e.strerror or os.strerror(e.errno or 0)} ({_errname(e.errno)})"


def _h(v: int) -> str:
    return f"0x{v:02X}"


# ---- identification and configuration ------------------------------------------------------

def identify(bus: Bus, chip: ChipType, addr: int) -> dict[str, Any]:
    """Read WHO_AM_I of ``chip`` at ``addr``.

    Returns ``{"address", "address_hex", "chip", "result", ...}`` with ``result`` one of
    ``"found"`` (``who_am_i`` right; ``note`` for an accepted non-production value),
    ``"wrong_who_am_i"`` (``who_am_i`` and ``expected`` given), ``"no_device"`` (ENXIO),
    ``"nack"`` (EREMOTEIO) or ``"error"`` (another errno); ``errno`` names the errno.
    """
    d: dict[str, Any] = {"address": addr, "address_hex": _h(addr), "chip": chip.name}
    try:
        v = bus.read_byte_data(addr, chip.regs["WHO_AM_I"])
    except OSError as e:
        d["result"] = {errno.ENXIO: "no_device", errno.EREMOTEIO: "nack"}.get(e.errno or 0,
                                                                              "error")
        d["errno"] = _errname(e.errno)
        d["detail"] = _oserror_text(e)
        return d
    d.update(who_am_i=v, who_am_i_hex=_h(v), expected_hex=_h(chip.who_am_i))
    if v == chip.who_am_i or v in chip.also_accepted:
        d["result"] = "found"
        d["note"] = chip.also_accepted.get(v)
    else:
        d["result"] = "wrong_who_am_i"
    return d


def read_config(bus: Bus, chip: ChipType, addr: int) -> dict[str, int]:
    """The configuration registers of ``chip`` at ``addr`` as found, ``{name: value}``
    (nothing is written)."""
    return {name: bus.read_byte_data(addr, chip.regs[name]) for name in chip.config_regs}


def _pin(enabled: bool, to_int1: bool) -> str | None:
    return ("INT1" if to_int1 else "INT2") if enabled else None


def decode_config(chip: ChipType, regs: Mapping[str, int]) -> dict[str, Any]:
    """Decode the registers of :func:`read_config` (docs/cli.md lists the fields).

    Common fields: ``mode``, ``odr_hz``, ``range`` in ``unit`` (dps or g; None for a reserved
    code), ``self_test`` (the bit), ``fifo_mode``, ``fifo_watermark``, ``interrupts`` (source →
    ``"INT1"``/``"INT2"`` for the enabled ones), ``int_polarity``, ``int_output``; then the
    chip's own fields.
    """
    f = regs["F_SETUP"]
    if chip is FXAS21002C:
        c0, c1, c2, c3 = (regs[k] for k in ("CTRL_REG0", "CTRL_REG1", "CTRL_REG2", "CTRL_REG3"))
        fs_double = bool(c3 & FXAS_CTRL_REG3_FS_DOUBLE)
        mode = ("active" if c1 & FXAS_CTRL_REG1_ACTIVE else
                "ready" if c1 & FXAS_CTRL_REG1_READY else "standby")
        ints = {"fifo": _pin(bool(c2 & FXAS_CTRL_REG2_INT_EN_FIFO),
                             bool(c2 & FXAS_CTRL_REG2_INT_CFG_FIFO)),
                "rt": _pin(bool(c2 & FXAS_CTRL_REG2_INT_EN_RT),
                           bool(c2 & FXAS_CTRL_REG2_INT_CFG_RT)),
                "drdy": _pin(bool(c2 & FXAS_CTRL_REG2_INT_EN_DRDY),
                             bool(c2 & FXAS_CTRL_REG2_INT_CFG_DRDY))}
        return {
            "mode": mode,
            "odr_hz": FXAS_ODR_HZ[(c1 & FXAS_CTRL_REG1_DR) >> FXAS_CTRL_REG1_DR_SHIFT],
            "range": FXAS_RANGE_DPS[c0 & FXAS_CTRL_REG0_FS] * (2 if fs_double else 1),
            "unit": "dps",
            "self_test": bool(c1 & FXAS_CTRL_REG1_ST),
            "fifo_mode": FXAS_FIFO_MODES[f >> F_SETUP_F_MODE_SHIFT],
            "fifo_watermark": f & F_SETUP_F_WMRK,
            "interrupts": {k: v for k, v in ints.items() if v},
            "int_polarity": "active-high" if c2 & CTRL_IPOL else "active-low",
            "int_output": "open-drain" if c2 & CTRL_PP_OD else "push-pull",
            "bandwidth_x_odr": FXAS_BW_X_ODR[c0 >> FXAS_CTRL_REG0_BW_SHIFT],
            "hpf": bool(c0 & FXAS_CTRL_REG0_HPF_EN),
            "fs_double": fs_double,
            "wraptoone": bool(c3 & FXAS_CTRL_REG3_WRAPTOONE),
            "extctrlen": bool(c3 & FXAS_CTRL_REG3_EXTCTRLEN),
        }
    c1, c2, c3, c4, c5 = (regs[k] for k in ("CTRL_REG1", "CTRL_REG2", "CTRL_REG3", "CTRL_REG4",
                                            "CTRL_REG5"))
    xyz = regs["XYZ_DATA_CFG"]
    return {
        "mode": "active" if c1 & MMA_CTRL_REG1_ACTIVE else "standby",
        "odr_hz": MMA_ODR_HZ[(c1 & MMA_CTRL_REG1_DR) >> MMA_CTRL_REG1_DR_SHIFT],
        "range": MMA_RANGE_G[xyz & MMA_XYZ_DATA_CFG_FS],
        "unit": "g",
        "self_test": bool(c2 & MMA_CTRL_REG2_ST),
        "fifo_mode": MMA_FIFO_MODES[f >> F_SETUP_F_MODE_SHIFT],
        "fifo_watermark": f & F_SETUP_F_WMRK,
        "interrupts": {k: _pin(True, bool(c5 & m)) for k, m in MMA_INT_SOURCES.items() if c4 & m},
        "int_polarity": "active-high" if c3 & CTRL_IPOL else "active-low",
        "int_output": "open-drain" if c3 & CTRL_PP_OD else "push-pull",
        "sysmod": MMA_SYSMOD[regs["SYSMOD"] & 0x03],
        "oversampling": MMA_MODS[c2 & MMA_CTRL_REG2_MODS],
        "sleep_oversampling": MMA_MODS[(c2 >> MMA_CTRL_REG2_SMODS_SHIFT) & 0x03],
        "auto_sleep": bool(c2 & MMA_CTRL_REG2_SLPE),
        "aslp_rate_hz": MMA_ASLP_HZ[c1 >> MMA_CTRL_REG1_ASLP_RATE_SHIFT],
        "lnoise": bool(c1 & MMA_CTRL_REG1_LNOISE),
        "f_read": bool(c1 & MMA_CTRL_REG1_F_READ),
        "hpf_out": bool(xyz & MMA_XYZ_DATA_CFG_HPF_OUT),
    }


# ---- the daemon's bring-up -----------------------------------------------------------------

def _xfer(step: str, fn: Callable[[], Any]) -> Any:
    """Run one bus call; a failed transfer becomes a :class:`ChipError` of ``step``."""
    try:
        return fn()
    except OSError as e:
        raise ChipError(step, f"{step} failed: {_oserror_text(e)}", e.errno) from None


def _write_verify(bus: Bus, addr: int, name: str, reg: int, val: int, mask: int) -> None:
    """chip_write_verify: write, read back, compare the bits in ``mask``."""
    _xfer("configuration", lambda: bus.write_byte_data(addr, reg, val))
    rb = _xfer("configuration", lambda: bus.read_byte_data(addr, reg))
    if (rb & mask) != (val & mask):
        raise ChipError("configuration", f"configuration: {name} (reg {_h(reg)}) reads {_h(rb)} "
                                         f"after writing {_h(val)}")


def _soft_reset(bus: Bus, addr: int, reg: int, rst: int, what: str,
                sleep: Callable[[float], None]) -> None:
    """chip_soft_reset: set RST (a NACK of that write is expected), then poll every 1 ms,
    tolerating NACKs while the chip boots, until RST reads 0."""
    try:
        bus.write_byte_data(addr, reg, rst)
    except OSError as e:
        if e.errno not in _TRANSFER_ERRNOS:
            raise ChipError("soft reset", f"soft reset failed: {_oserror_text(e)}",
                            e.errno) from None
    for _ in range(RESET_POLL_TRIES):
        sleep(1e-3)
        try:
            v = bus.read_byte_data(addr, reg)
        except OSError as e:
            if e.errno in _TRANSFER_ERRNOS:
                continue
            raise ChipError("soft reset", f"soft reset failed: {_oserror_text(e)}",
                            e.errno) from None
        if not v & rst:
            return
    raise ChipError("soft reset", f"soft reset: {what} still set after {RESET_POLL_TRIES} ms")


def _read_frame(bus: Bus, addr: int, step: str) -> list[int]:
    """STATUS + X/Y/Z: one 7-byte burst from 0x00."""
    return list(_xfer(step, lambda: bus.read_i2c_block_data(addr, 0x00, 7)))


def bring_up(bus: Bus, chip: ChipType, addr: int, odr_hz: float = SELFTEST_ODR_HZ,
             sleep: Callable[[float], None] = time.sleep) -> None:
    """Soft reset and configure ``chip`` at ``addr`` for its self-test, as imulogd does
    (``*_reset``, ``*_configure``: polled, FIFO off, no interrupts) at the range the pass band
    is quoted at (±250 °/s, ±4 g), ``odr_hz``; Active, settled, first frame discarded.

    Raises :class:`ChipError` naming the failed step.
    """
    r = chip.regs
    period_us = int(1e6 / odr_hz)
    if chip is FXAS21002C:
        _soft_reset(bus, addr, r["CTRL_REG1"], FXAS_CTRL_REG1_RST, "CTRL_REG1.RST", sleep)
        _write_verify(bus, addr, "CTRL_REG1", r["CTRL_REG1"], 0x00, 0xFF & ~FXAS_CTRL_REG1_RST)
        fs = FXAS_RANGE_DPS.index(SELFTEST_GYRO_RANGE_DPS)
        _write_verify(bus, addr, "CTRL_REG0", r["CTRL_REG0"], fs, 0xFF)
        _write_verify(bus, addr, "CTRL_REG3", r["CTRL_REG3"], 0x00, 0xFF)
        _write_verify(bus, addr, "F_SETUP", r["F_SETUP"], 0x00, 0xFF)
        _write_verify(bus, addr, "CTRL_REG2", r["CTRL_REG2"], 0x00, 0xFF)
        ctrl1 = (FXAS_ODR_HZ.index(odr_hz) << FXAS_CTRL_REG1_DR_SHIFT) | FXAS_CTRL_REG1_ACTIVE
        _write_verify(bus, addr, "CTRL_REG1", r["CTRL_REG1"], ctrl1,
                      FXAS_CTRL_REG1_ST | FXAS_CTRL_REG1_DR | FXAS_CTRL_REG1_ACTIVE)
        wait_us = FXAS_STANDBY_ACTIVE_US + period_us
    else:
        _soft_reset(bus, addr, r["CTRL_REG2"], MMA_CTRL_REG2_RST, "CTRL_REG2.RST", sleep)
        _write_verify(bus, addr, "CTRL_REG1", r["CTRL_REG1"], 0x00, 0xFF)
        fs = MMA_RANGE_G.index(SELFTEST_ACCEL_RANGE_G)
        _write_verify(bus, addr, "XYZ_DATA_CFG", r["XYZ_DATA_CFG"], fs, 0xFF)
        _write_verify(bus, addr, "CTRL_REG2", r["CTRL_REG2"], MMA_MODS_HIRES,
                      0xFF & ~MMA_CTRL_REG2_RST)
        _write_verify(bus, addr, "F_SETUP", r["F_SETUP"], 0x00, 0xFF)
        _write_verify(bus, addr, "CTRL_REG4", r["CTRL_REG4"], 0x00, 0xFF)
        # LNOISE: the driver sets it at ranges <= 4 g
        ctrl1 = ((MMA_ODR_HZ.index(odr_hz) << MMA_CTRL_REG1_DR_SHIFT) | MMA_CTRL_REG1_LNOISE
                 | MMA_CTRL_REG1_ACTIVE)
        _write_verify(bus, addr, "CTRL_REG1", r["CTRL_REG1"], ctrl1, 0xFF)
        wait_us = max(int(3e6 / odr_hz) + 1000, MMA_MIN_ACTIVE_WAIT_US)
    sleep(wait_us * 1e-6)
    _read_frame(bus, addr, "configuration")  # data from before the transition: discarded


# ---- the self-test -------------------------------------------------------------------------

@dataclass(frozen=True)
class SelfTestSpec:
    """selftest_spec: what the self-test of one chip needs (selftest.c)."""

    chip: ChipType
    unit: str                 #: "dps" or "g"
    range: int                #: the full scale it runs at, in unit
    active_reg: str           #: Standby <-> Active:
    standby_clear: int        #:   bits cleared for Standby
    active_set: int           #:   bits set for Active
    st_reg: str               #: the self-test bit (written in Standby)
    st_mask: int
    settle_us: int            #: wait after activation
    period_us: int            #: 1/ODR
    unit_per_count: float
    lo: tuple[float, float, float]  #: pass band of the deflection per axis, in unit
    hi: tuple[float, float, float]
    band_basis: str           #: where the band comes from, and whether it is verified


def self_test_spec(chip: ChipType, odr_hz: float = SELFTEST_ODR_HZ) -> SelfTestSpec:
    """The self-test of ``chip`` at ``odr_hz``: imulogd's selftest_fxas_spec/selftest_mma_spec."""
    period_us = int(1e6 / odr_hz)
    if chip is FXAS21002C:
        lo, hi = FXAS_ST_BAND_DPS
        return SelfTestSpec(
            chip, "dps", SELFTEST_GYRO_RANGE_DPS, "CTRL_REG1",
            FXAS_CTRL_REG1_ACTIVE | FXAS_CTRL_REG1_READY, FXAS_CTRL_REG1_ACTIVE, "CTRL_REG1",
            FXAS_CTRL_REG1_ST, FXAS_STANDBY_ACTIVE_US + period_us, period_us,
            FXAS_SENSITIVITY_MDPS[SELFTEST_GYRO_RANGE_DPS] / 1000.0, (lo,) * 3, (hi,) * 3,
            "unverified: brackets one user report of +64 dps (NXP Community thread 391207); "
            "the datasheet limits were not available")
    settle = int(3e6 / odr_hz) + 1000
    typ = np.asarray(MMA_ST_TYP_LSB) / MMA_LSB_PER_G_4G
    lo3 = typ * (1.0 - MMA_ST_TOLERANCE)
    hi3 = typ * (1.0 + MMA_ST_TOLERANCE)
    return SelfTestSpec(
        chip, "g", SELFTEST_ACCEL_RANGE_G, "CTRL_REG1", MMA_CTRL_REG1_ACTIVE,
        MMA_CTRL_REG1_ACTIVE, "CTRL_REG2", MMA_CTRL_REG2_ST, max(settle, MMA_MIN_ACTIVE_WAIT_US),
        period_us, 1.0 / MMA_LSB_PER_G_4G, (lo3[0], lo3[1], lo3[2]), (hi3[0], hi3[1], hi3[2]),
        "typical +-50 % (the tolerance is ours): X +181, Y +255 LSB as quoted by NXP support; "
        "Z +2031 LSB from measured off/on pairs (NXP Community); not datasheet limits")


def decode_xyz(chip: ChipType, frames: np.ndarray) -> np.ndarray:
    """Counts per axis of 7-byte STATUS + X/Y/Z frames, shape (n, 7) → (n, 3) int32.

    Both chips are big-endian two's complement; the MMA8451Q's 14 bits are left-justified
    (÷ 4 after dropping the two low bits, as mma_decode_xyz)."""
    b = np.asarray(frames, dtype=np.int32)[:, 1:7]
    raw = (b[:, 0::2] << 8) | b[:, 1::2]
    raw = np.where(raw >= 0x8000, raw - 0x10000, raw)
    if chip is MMA8451Q:
        raw = (raw & ~3) // 4
    return raw


def _average(bus: Bus, spec: SelfTestSpec, addr: int, skip: int, n: int,
             sleep: Callable[[float], None]) -> np.ndarray:
    """Mean of ``n`` new frames (ZYXDR set) in unit, after dropping ``skip`` new ones; polls
    STATUS 4 times per period and gives up after 8 periods per frame wanted."""
    poll_s = max(spec.period_us // SELFTEST_POLLS_PER_PERIOD, 1) * 1e-6
    max_polls = (skip + n) * SELFTEST_MAX_PERIODS * SELFTEST_POLLS_PER_PERIOD
    frames: list[list[int]] = []
    polls = 0
    while len(frames) < skip + n:
        if polls == max_polls:
            raise ChipError("self-test", "self-test: no new data (ZYXDR never set)")
        polls += 1
        f = _read_frame(bus, addr, "self-test")
        if not f[0] & STATUS_ZYXDR:
            sleep(poll_s)
            continue
        frames.append(f)
    counts = decode_xyz(spec.chip, np.asarray(frames[skip:], dtype=np.uint8))
    return counts.mean(axis=0) * spec.unit_per_count


def _update_bits(bus: Bus, addr: int, reg: int, mask: int, val: int) -> None:
    v = bus.read_byte_data(addr, reg)
    bus.write_byte_data(addr, reg, (v & ~mask) | (val & mask))


def _switch_self_test(bus: Bus, spec: SelfTestSpec, addr: int, on: bool,
                      sleep: Callable[[float], None]) -> None:
    """Standby, the self-test bit to ``on`` (read back), then Active and settle if on."""
    r = spec.chip.regs
    active, st = r[spec.active_reg], r[spec.st_reg]
    _xfer("self-test", lambda: _update_bits(bus, addr, active, spec.standby_clear, 0))
    _xfer("self-test", lambda: _update_bits(bus, addr, st, spec.st_mask,
                                            spec.st_mask if on else 0))
    v = _xfer("self-test", lambda: bus.read_byte_data(addr, st))
    if bool(v & spec.st_mask) != on:
        raise ChipError("self-test", "self-test: the self-test bit did not take")
    if on:
        _xfer("self-test", lambda: _update_bits(bus, addr, active, spec.active_set,
                                                spec.active_set))
        sleep(spec.settle_us * 1e-6)


def run_self_test(bus: Bus, spec: SelfTestSpec, addr: int,
                  nsamples: int = SELFTEST_SAMPLES,
                  sleep: Callable[[float], None] = time.sleep) -> dict[str, Any]:
    """selftest_run on a configured, active chip (:func:`bring_up`): the mean output with the
    self-test bit off and on, the deflection = on − off per axis and its verdict.

    Leaves the chip in Standby with the bit clear, also after an error (the measurement's
    error is raised). Returns ``{"unit", "range", "odr_hz", "samples", "discarded", "off",
    "on", "deflection", "band_lo", "band_hi", "pass", "passed", "band_basis"}``.
    """
    err: ChipError | None = None
    off = on = np.zeros(3)
    try:
        off = _average(bus, spec, addr, SELFTEST_DISCARD, nsamples, sleep)
        _switch_self_test(bus, spec, addr, True, sleep)
        on = _average(bus, spec, addr, SELFTEST_DISCARD, nsamples, sleep)
    except ChipError as e:
        err = e
    try:
        _switch_self_test(bus, spec, addr, False, sleep)
    except ChipError as e:
        err = err or e
    if err is not None:
        raise err
    defl = on - off
    ok = (defl >= np.asarray(spec.lo)) & (defl <= np.asarray(spec.hi))
    return {"unit": spec.unit, "range": spec.range, "odr_hz": 1e6 / spec.period_us,
            "samples": nsamples, "discarded": SELFTEST_DISCARD, "off": off.tolist(),
            "on": on.tolist(), "deflection": defl.tolist(), "band_lo": list(spec.lo),
            "band_hi": list(spec.hi), "pass": ok.tolist(), "passed": bool(ok.all()),
            "band_basis": spec.band_basis}


def leave_standby(bus: Bus, chip: ChipType, addr: int) -> bool:
    """Best effort, for after an error: Standby (CTRL_REG1 = 0x00) and the self-test bit clear.
    Returns whether the chip then reads back Standby with the bit clear."""
    r = chip.regs
    st_reg, st_mask = ((r["CTRL_REG1"], FXAS_CTRL_REG1_ST) if chip is FXAS21002C
                       else (r["CTRL_REG2"], MMA_CTRL_REG2_ST))
    try:
        bus.write_byte_data(addr, r["CTRL_REG1"], 0x00)
        _update_bits(bus, addr, st_reg, st_mask, 0)
        active = MMA_CTRL_REG1_ACTIVE if chip is MMA8451Q else FXAS_CTRL_REG1_ACTIVE
        return (not bus.read_byte_data(addr, r["CTRL_REG1"]) & active
                and not bus.read_byte_data(addr, st_reg) & st_mask)
    except OSError:
        return False


# ---- the whole probe -----------------------------------------------------------------------

def _test_chip(bus: Bus, chip: ChipType, addr: int, odr_hz: float,
               sleep: Callable[[float], None]) -> dict[str, Any]:
    """Bring-up, self-test, Standby (CTRL_REG1 = 0x00, as chip_standby); on an error, Standby
    with the bit clear as far as the bus allows, then the error is raised."""
    try:
        bring_up(bus, chip, addr, odr_hz, sleep)
        res = run_self_test(bus, self_test_spec(chip, odr_hz), addr, sleep=sleep)
        _xfer("standby", lambda: bus.write_byte_data(addr, chip.regs["CTRL_REG1"], 0x00))
    except ChipError:
        leave_standby(bus, chip, addr)
        raise
    return res


def probe_bus(bus: Bus, bus_path: str, *, self_test: bool = True,
              odr_hz: float = SELFTEST_ODR_HZ,
              sleep: Callable[[float], None] = time.sleep) -> dict[str, Any]:
    """Probe every chip type of :data:`CHIPS` at each of its addresses on ``bus``.

    For each address that answers with the right WHO_AM_I: the configuration registers as
    found (raw and decoded), then, with ``self_test``, the self-test (:func:`bring_up`,
    :func:`run_self_test`). ``bus_path`` is used in messages only. Returns the JSON-ready
    document of docs/cli.md (``addresses``, ``chips``, ``problems``, ``verdict``,
    ``exit_code``): 0 every chip type found and passed, 1 a chip failed (wrong WHO_AM_I,
    self-test out of band, a chip missing, a bus error talking to it), 2 no address answered.
    """
    addresses = [identify(bus, c, a) for c in CHIPS for a in c.addresses]
    doc: dict[str, Any] = {"bus": bus_path, "self_test": self_test,
                           "odr_hz": odr_hz if self_test else None, "addresses": addresses,
                           "chips": [], "problems": []}
    problems: list[str] = doc["problems"]
    for chip in CHIPS:
        tried = [a for a in addresses if a["chip"] == chip.name]
        for a in tried:
            if a["result"] == "wrong_who_am_i":
                problems.append(f"{chip.name} at {a['address_hex']} on {bus_path}: WHO_AM_I "
                                f"(reg {_h(chip.regs['WHO_AM_I'])}) reads {a['who_am_i_hex']}, "
                                f"expected {a['expected_hex']}")
        found = [a for a in tried if a["result"] == "found"]
        if not found and not any(a["result"] == "wrong_who_am_i" for a in tried):
            why = "; ".join(f"{a['address_hex']}: {a['detail']}" for a in tried)
            problems.append(f"no {chip.name} on {bus_path} ({why})")
        for a in found:
            doc["chips"].append(_probe_chip(bus, chip, a, bus_path, self_test, odr_hz, sleep,
                                            problems))
    answered = any(a["result"] in ("found", "wrong_who_am_i") for a in addresses)
    if not answered:
        doc["verdict"], doc["exit_code"] = "untested", EXIT_UNTESTED
        doc["error"] = (f"no device answers on {bus_path} at "
                        f"{', '.join(a['address_hex'] for a in addresses)} (nothing connected, "
                        "no power, or the wrong bus)")
    elif problems:
        doc["verdict"], doc["exit_code"] = "fail", EXIT_FAILED
    else:
        doc["verdict"], doc["exit_code"] = "pass", EXIT_OK
    return doc


def _probe_chip(bus: Bus, chip: ChipType, ident: Mapping[str, Any], bus_path: str,
                self_test: bool, odr_hz: float, sleep: Callable[[float], None],
                problems: list[str]) -> dict[str, Any]:
    """One chip that answered with its WHO_AM_I: registers, decoded, self-test."""
    addr = ident["address"]
    where = f"{chip.name} at {_h(addr)} on {bus_path}"
    d: dict[str, Any] = {"chip": chip.name, "kind": chip.kind, "address": addr,
                         "address_hex": _h(addr), "who_am_i": ident["who_am_i"],
                         "who_am_i_hex": ident["who_am_i_hex"], "note": ident["note"],
                         "registers": None, "config": None, "self_test": None, "error": None,
                         "passed": False}
    try:
        regs = read_config(bus, chip, addr)
    except OSError as e:
        d["error"] = f"{where}: reading the configuration failed: {_oserror_text(e)}"
        problems.append(d["error"])
        return d
    d["registers"] = [{"name": k, "reg": chip.regs[k], "reg_hex": _h(chip.regs[k]), "value": v,
                       "value_hex": _h(v)} for k, v in regs.items()]
    d["config"] = decode_config(chip, regs)
    if not self_test:
        d["passed"] = True
        return d
    try:
        st = _test_chip(bus, chip, addr, odr_hz, sleep)
    except ChipError as e:
        d["error"] = f"{where}: {e}"
        problems.append(d["error"])
        return d
    d["self_test"] = st
    d["passed"] = st["passed"]
    bad = [ax for ax, ok in zip("XYZ", st["pass"], strict=True) if not ok]
    if bad:
        problems.append(f"{where}: self-test deflection outside the pass band on "
                        f"{', '.join(bad)}")
    return d
