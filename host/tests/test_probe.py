"""The bench probe's chip logic (imulog.probe) and its CLI (imulog.cmd_probe) on a fake SMBus.

The fake models what the probe relies on, independently of the probe's own tables: WHO_AM_I,
registers, soft reset, a sample every 1/ODR of a fake clock (advanced only by the probe's
``sleep``), STATUS.ZYXDR cleared by the 7-byte burst, and the self-test deflection in counts at
the range the self-test runs at. Faults: absent or NACKing addresses, a wrong WHO_AM_I, a
self-test bit that does not take, no new data, a register that does not read back, a reset
that never ends, read errors from some point on.
"""

from __future__ import annotations

import errno
import io
import json
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from imulog import cmd_probe
from imulog import probe as P
from imulog.cli import main

ROOT = Path(__file__).resolve().parents[2]

FXAS_WHO, MMA_WHO = 0x0C, 0x0D
FXAS_CTRL1, MMA_CTRL1, MMA_CTRL2 = 0x13, 0x2A, 0x2B
ODR_HZ = (800.0, 400.0, 200.0, 100.0, 50.0, 25.0, 12.5, 12.5)  # DR code -> Hz (the low four)


class FakeChip:
    """One chip on the fake bus (registers, data, self-test deflection)."""

    def __init__(self, gyro: bool, who: int | None = None, st_counts: tuple[int, ...] = (),
                 base_counts: tuple[int, int, int] = (40, -25, 13)) -> None:
        self.gyro = gyro
        self.regs = [0] * 256
        self.who = who if who is not None else (0xD7 if gyro else 0x1A)
        self.st_counts = st_counts or ((8192, 8192, 8192) if gyro else (181, 255, 2031))
        self.base = base_counts
        self.t_active: float | None = None
        self.last_k = -1
        self.st_sticks = True        # does the ST bit take?
        self.data = True             # are new samples produced?
        self.rst_clears = True       # does RST clear after the reset?
        self.readback: dict[int, int] = {}  # reg -> value it reads whatever was written
        self.fail_bursts_after: int | None = None  # bursts that work before EIO
        self.bursts = 0

    @property
    def ctrl1(self) -> int:
        return FXAS_CTRL1 if self.gyro else MMA_CTRL1

    @property
    def st_on(self) -> bool:
        return bool(self.regs[FXAS_CTRL1] & 0x20) if self.gyro else bool(self.regs[MMA_CTRL2]
                                                                           & 0x80)

    @property
    def active(self) -> bool:
        return bool(self.regs[self.ctrl1] & (0x02 if self.gyro else 0x01))

    def odr_hz(self) -> float:
        c1 = self.regs[self.ctrl1]
        return ODR_HZ[(c1 >> 2) & 7] if self.gyro else ODR_HZ[(c1 >> 3) & 7]

    def reset(self) -> None:
        self.regs = [0] * 256
        self.t_active = None
        if not self.rst_clears:
            self.regs[FXAS_CTRL1 if self.gyro else MMA_CTRL2] = 0x40

    def read(self, reg: int) -> int:
        if reg == (FXAS_WHO if self.gyro else MMA_WHO):
            return self.who
        return self.readback.get(reg, self.regs[reg])

    def write(self, reg: int, val: int, now: float) -> None:
        rst_reg = FXAS_CTRL1 if self.gyro else MMA_CTRL2
        if reg == rst_reg and val & 0x40:
            self.reset()
            if self.gyro:  # the FXAS resets before it ACKs the data byte
                raise OSError(errno.EREMOTEIO, "Remote I/O error")
            return
        st = 0x20 if self.gyro else 0x80
        st_reg = FXAS_CTRL1 if self.gyro else MMA_CTRL2
        if reg == st_reg and not self.st_sticks:
            val &= ~st
        was = self.active
        self.regs[reg] = val
        if self.active and not was:
            self.t_active, self.last_k = now, -1

    def frame(self, now: float) -> list[int]:
        self.bursts += 1
        if self.fail_bursts_after is not None and self.bursts > self.fail_bursts_after:
            raise OSError(errno.EIO, "Input/output error")
        status = 0
        if self.active and self.data and self.t_active is not None:
            k = int((now - self.t_active) * self.odr_hz())
            if k > self.last_k:
                status, self.last_k = 0x0F, k
        out = [status]
        for a in range(3):
            c = self.base[a] + (self.st_counts[a] if self.st_on else 0)
            v = (c & 0xFFFF) if self.gyro else ((c << 2) & 0xFFFF)
            out += [v >> 8, v & 0xFF]
        return out


class FakeBus:
    """An smbus2.SMBus stand-in: chips by address, a clock advanced by ``sleep``."""

    def __init__(self, chips: dict[int, FakeChip], nack: tuple[int, ...] = ()) -> None:
        self.chips = chips
        self.nack = nack
        self.t = 0.0
        self.writes: list[tuple[int, int, int]] = []
        self.closed = False

    def sleep(self, s: float) -> None:
        assert s > 0
        self.t += s

    def _chip(self, addr: int) -> FakeChip:
        if addr in self.nack:
            raise OSError(errno.EREMOTEIO, "Remote I/O error")
        if addr not in self.chips:
            raise OSError(errno.ENXIO, "No such device or address")
        return self.chips[addr]

    def read_byte_data(self, i2c_addr: int, register: int) -> int:
        return self._chip(i2c_addr).read(register)

    def write_byte_data(self, i2c_addr: int, register: int, value: int) -> None:
        c = self._chip(i2c_addr)
        self.writes.append((i2c_addr, register, value))
        c.write(register, value, self.t)

    def read_i2c_block_data(self, i2c_addr: int, register: int, length: int) -> list[int]:
        c = self._chip(i2c_addr)
        assert (register, length) == (0x00, 7)
        return c.frame(self.t)

    def close(self) -> None:
        self.closed = True


def board(**kw: Any) -> FakeBus:
    """The default board: FXAS21002C at 0x21, MMA8451Q at 0x1D."""
    return FakeBus({0x21: FakeChip(True), 0x1D: FakeChip(False)}, **kw)


def run_probe(bus: FakeBus, **kw: Any) -> dict[str, Any]:
    return P.probe_bus(bus, "/dev/i2c-1", sleep=bus.sleep, **kw)


def assert_standby_st_clear(bus: FakeBus) -> None:
    for c in bus.chips.values():
        assert not c.active
        assert not c.st_on


# ---- decoding ---------------------------------------------------------------------------

def test_decode_fxas_config() -> None:
    regs = {"F_SETUP": 0x90, "CTRL_REG0": 0x43, "CTRL_REG1": 0x2A, "CTRL_REG2": 0xC6,
            "CTRL_REG3": 0x08}
    d = P.decode_config(P.FXAS21002C, regs)
    assert d["mode"] == "active"
    assert d["odr_hz"] == 200.0
    assert (d["range"], d["unit"]) == (250, "dps")
    assert d["self_test"] is True
    assert (d["fifo_mode"], d["fifo_watermark"]) == ("stop", 16)
    assert d["interrupts"] == {"fifo": "INT1", "drdy": "INT2"}
    assert (d["int_polarity"], d["int_output"]) == ("active-high", "push-pull")
    assert d["bandwidth_x_odr"] == 0.16
    assert d["wraptoone"] is True and d["hpf"] is False and d["fs_double"] is False
    # FS_DOUBLE doubles the range; READY without ACTIVE is ready; reset values: standby
    d = P.decode_config(P.FXAS21002C, {**regs, "CTRL_REG1": 0x01, "CTRL_REG3": 0x01,
                                       "CTRL_REG2": 0x01})
    assert (d["mode"], d["range"], d["interrupts"]) == ("ready", 500, {})
    assert d["int_output"] == "open-drain" and d["int_polarity"] == "active-low"
    d = P.decode_config(P.FXAS21002C, dict.fromkeys(regs, 0))
    assert (d["mode"], d["odr_hz"], d["range"], d["fifo_mode"]) == ("standby", 800.0, 2000, "off")


def test_decode_mma_config() -> None:
    regs = {"F_SETUP": 0x50, "SYSMOD": 0x01, "XYZ_DATA_CFG": 0x01, "CTRL_REG1": 0x15,
            "CTRL_REG2": 0x02, "CTRL_REG3": 0x02, "CTRL_REG4": 0x41, "CTRL_REG5": 0x01}
    d = P.decode_config(P.MMA8451Q, regs)
    assert (d["mode"], d["odr_hz"], d["range"], d["unit"]) == ("active", 200.0, 4, "g")
    assert (d["fifo_mode"], d["fifo_watermark"]) == ("circular", 16)
    assert d["interrupts"] == {"drdy": "INT1", "fifo": "INT2"}
    assert d["int_polarity"] == "active-high"
    assert (d["sysmod"], d["oversampling"], d["lnoise"], d["f_read"]) == (
        "wake", "high-resolution", True, False)
    assert d["self_test"] is False
    d = P.decode_config(P.MMA8451Q, {**regs, "XYZ_DATA_CFG": 0x13, "CTRL_REG2": 0x80,
                                     "F_SETUP": 0xC0})
    assert d["range"] is None  # FS = 11 is reserved
    assert d["hpf_out"] is True and d["self_test"] is True and d["fifo_mode"] == "trigger"


def test_decode_xyz() -> None:
    f = np.array([[0x0F, 0x80, 0x00, 0x7F, 0xFF, 0xFF, 0xFF],
                  [0x0F, 0x00, 0x01, 0x7F, 0xFC, 0xFF, 0xFC]], dtype=np.uint8)
    assert P.decode_xyz(P.FXAS21002C, f).tolist() == [[-32768, 32767, -1], [1, 32764, -4]]
    # 14 bits left-justified; the two low bits do not count
    assert P.decode_xyz(P.MMA8451Q, f).tolist() == [[-8192, 8191, -1], [0, 8191, -1]]


# ---- the whole probe --------------------------------------------------------------------

def test_default_board_passes_and_is_left_in_standby() -> None:
    bus = board()
    bus.chips[0x21].regs[0x0D], bus.chips[0x21].regs[0x13] = 0x03, 0x0A  # as found
    doc = run_probe(bus)
    assert (doc["verdict"], doc["exit_code"], doc["problems"]) == ("pass", 0, [])
    g, a = doc["chips"]
    assert (g["chip"], g["address_hex"], g["who_am_i_hex"]) == ("FXAS21002C", "0x21", "0xD7")
    assert (a["chip"], a["address_hex"], a["who_am_i_hex"]) == ("MMA8451Q", "0x1D", "0x1A")
    # the registers as found, before the self-test wrote anything
    assert {r["name"]: r["value_hex"] for r in g["registers"]}["CTRL_REG0"] == "0x03"
    assert (g["config"]["mode"], g["config"]["odr_hz"], g["config"]["range"]) == (
        "active", 200.0, 250)
    # 8192 counts x 7.8125 mdps = 64 dps exactly; 181/255/2031 counts / 2048 per g
    assert g["self_test"]["deflection"] == pytest.approx([64.0] * 3, abs=1e-12)
    assert a["self_test"]["deflection"] == pytest.approx(
        [181 / 2048, 255 / 2048, 2031 / 2048], abs=1e-12)
    assert g["self_test"]["pass"] == [True] * 3 and a["self_test"]["passed"]
    assert g["self_test"]["band_lo"] == [50.0] * 3 and g["self_test"]["band_hi"] == [80.0] * 3
    assert a["self_test"]["band_lo"] == pytest.approx([181 * 0.5 / 2048, 255 * 0.5 / 2048,
                                                       2031 * 0.5 / 2048])
    assert (g["self_test"]["samples"], g["self_test"]["discarded"]) == (64, 4)
    assert {x["result"] for x in doc["addresses"]} == {"found", "no_device"}
    assert_standby_st_clear(bus)
    json.dumps(doc, allow_nan=False)


def test_register_sequence_is_the_daemons() -> None:
    """The writes of imulogd --self-test at 200 Hz (chip_soft_reset, *_configure with no FIFO
    or interrupts, selftest_run's switch_self_test, chip_standby)."""
    bus = board()
    run_probe(bus)
    fxas = [(r, v) for a, r, v in bus.writes if a == 0x21]
    mma = [(r, v) for a, r, v in bus.writes if a == 0x1D]
    assert fxas == [(0x13, 0x40), (0x13, 0x00), (0x0D, 0x03), (0x15, 0x00), (0x09, 0x00),
                    (0x14, 0x00), (0x13, 0x0A),
                    (0x13, 0x08), (0x13, 0x28), (0x13, 0x2A),  # Standby, ST, Active
                    (0x13, 0x28), (0x13, 0x08),                # Standby, ST clear
                    (0x13, 0x00)]
    assert mma == [(0x2B, 0x40), (0x2A, 0x00), (0x0E, 0x01), (0x2B, 0x02), (0x09, 0x00),
                   (0x2D, 0x00), (0x2A, 0x15),
                   (0x2A, 0x14), (0x2B, 0x82), (0x2A, 0x15),
                   (0x2A, 0x14), (0x2B, 0x02),
                   (0x2A, 0x00)]


def test_no_self_test_writes_nothing() -> None:
    bus = board()
    doc = run_probe(bus, self_test=False)
    assert (doc["verdict"], doc["exit_code"]) == ("pass", 0)
    assert bus.writes == []
    assert all(c["self_test"] is None and c["passed"] for c in doc["chips"])


def test_other_addresses_and_engineering_sample() -> None:
    bus = FakeBus({0x20: FakeChip(True, who=0xD6), 0x1C: FakeChip(False)})
    doc = run_probe(bus)
    assert doc["exit_code"] == 0
    assert [(c["address_hex"], c["note"]) for c in doc["chips"]] == [
        ("0x20", "engineering sample"), ("0x1C", None)]


def test_wrong_who_am_i() -> None:
    bus = board()
    bus.chips[0x1D].who = 0x2A
    doc = run_probe(bus)
    assert (doc["verdict"], doc["exit_code"]) == ("fail", 1)
    assert doc["problems"] == [
        "MMA8451Q at 0x1D on /dev/i2c-1: WHO_AM_I (reg 0x0D) reads 0x2A, expected 0x1A"]
    assert not [w for w in bus.writes if w[0] == 0x1D]  # an unknown part is not written to
    assert [c["chip"] for c in doc["chips"]] == ["FXAS21002C"]


def test_missing_and_nacking_chips() -> None:
    bus = FakeBus({0x21: FakeChip(True)})
    doc = run_probe(bus)
    assert doc["exit_code"] == 1
    assert doc["problems"] == ["no MMA8451Q on /dev/i2c-1 (0x1C: No such device or address "
                               "(ENXIO); 0x1D: No such device or address (ENXIO))"]
    bus = board(nack=(0x21,))
    doc = run_probe(bus)
    assert doc["exit_code"] == 1
    assert doc["problems"] == ["no FXAS21002C on /dev/i2c-1 (0x20: No such device or address "
                               "(ENXIO); 0x21: Remote I/O error (EREMOTEIO))"]
    assert [a["result"] for a in doc["addresses"] if a["chip"] == "FXAS21002C"] == [
        "no_device", "nack"]


def test_nothing_on_the_bus_is_untested() -> None:
    doc = run_probe(FakeBus({}))
    assert (doc["verdict"], doc["exit_code"]) == ("untested", 2)
    assert doc["error"] == ("no device answers on /dev/i2c-1 at 0x20, 0x21, 0x1C, 0x1D "
                            "(nothing connected, no power, or the wrong bus)")


@pytest.mark.parametrize("scale", [0.3, 2.0])
def test_self_test_out_of_band(scale: float) -> None:
    bus = board()
    g = bus.chips[0x21]
    g.st_counts = tuple(int(c * scale) for c in g.st_counts)
    doc = run_probe(bus)
    assert (doc["verdict"], doc["exit_code"]) == ("fail", 1)
    assert doc["chips"][0]["self_test"]["pass"] == [False] * 3
    assert doc["chips"][1]["self_test"]["passed"]
    assert doc["problems"] == ["FXAS21002C at 0x21 on /dev/i2c-1: self-test deflection "
                               "outside the pass band on X, Y, Z"]
    assert_standby_st_clear(bus)


def test_one_axis_out_of_band() -> None:
    bus = board()
    bus.chips[0x1D].st_counts = (181, 20, 2031)
    doc = run_probe(bus)
    assert doc["chips"][1]["self_test"]["pass"] == [True, False, True]
    assert doc["problems"][-1].endswith("outside the pass band on Y")


def test_self_test_bit_does_not_take() -> None:
    bus = board()
    bus.chips[0x1D].st_sticks = False
    doc = run_probe(bus)
    assert doc["exit_code"] == 1
    assert doc["problems"] == ["MMA8451Q at 0x1D on /dev/i2c-1: self-test: the self-test bit "
                               "did not take"]
    assert doc["chips"][1]["self_test"] is None
    assert_standby_st_clear(bus)


def test_no_new_data() -> None:
    bus = FakeBus({0x21: FakeChip(True)})
    bus.chips[0x21].data = False
    doc = run_probe(bus)
    assert doc["problems"][0] == ("FXAS21002C at 0x21 on /dev/i2c-1: self-test: no new data "
                                  "(ZYXDR never set)")
    assert_standby_st_clear(bus)
    # the reset poll (1 ms), the Standby -> Active wait (62 ms + 1/ODR), then it gave up after
    # 8 periods per frame wanted (68 frames at 200 Hz, polled 4 times a period)
    assert bus.t == pytest.approx(0.001 + 0.062 + 0.005 + 68 * 8 * 0.005, rel=1e-9)


def test_register_does_not_read_back() -> None:
    bus = board()
    bus.chips[0x21].readback[0x0D] = 0x00
    doc = run_probe(bus)
    assert doc["problems"] == ["FXAS21002C at 0x21 on /dev/i2c-1: configuration: CTRL_REG0 "
                               "(reg 0x0D) reads 0x00 after writing 0x03"]
    assert_standby_st_clear(bus)


def test_reset_never_ends() -> None:
    bus = board()
    bus.chips[0x1D].rst_clears = False
    doc = run_probe(bus)
    assert doc["problems"] == ["MMA8451Q at 0x1D on /dev/i2c-1: soft reset: CTRL_REG2.RST "
                               "still set after 50 ms"]


def test_read_error_with_the_bit_set_leaves_standby_bit_clear() -> None:
    bus = board()
    a = bus.chips[0x1D]
    a.fail_bursts_after = 1 + 68 + 10  # the discarded frame, the 'off' frames, then 10 'on'
    doc = run_probe(bus)
    assert doc["problems"] == ["MMA8451Q at 0x1D on /dev/i2c-1: self-test failed: "
                               "Input/output error (EIO)"]
    assert a.bursts > 1 + 68  # it failed with the self-test bit set ...
    assert_standby_st_clear(bus)  # ... and the bit was cleared all the same


def test_leave_standby_reports_a_dead_chip() -> None:
    bus = board()
    assert P.leave_standby(bus, P.MMA8451Q, 0x1D)
    assert not P.leave_standby(bus, P.MMA8451Q, 0x1C)


# ---- the daemon's figures ---------------------------------------------------------------

def _c_define(path: Path, name: str) -> str:
    m = re.search(rf"#define {name}\s+(\S+)", path.read_text())
    assert m, f"{name} not in {path}"
    return m.group(1)


def test_figures_are_the_daemons() -> None:
    """The bands, averaging, polling and rate are read from firmware/src (selftest.[ch],
    cli.h), the register addresses from the *_regs.h headers."""
    src = ROOT / "firmware" / "src"
    st_c, st_h = src / "selftest.c", src / "selftest.h"
    assert int(_c_define(st_h, "SELFTEST_SAMPLES")) == P.SELFTEST_SAMPLES
    assert int(_c_define(st_h, "SELFTEST_DISCARD")) == P.SELFTEST_DISCARD
    assert int(_c_define(st_c, "SELFTEST_POLLS_PER_PERIOD")) == P.SELFTEST_POLLS_PER_PERIOD
    assert int(_c_define(st_c, "SELFTEST_MAX_PERIODS")) == P.SELFTEST_MAX_PERIODS
    assert int(_c_define(st_c, "SELFTEST_GYRO_RANGE_DPS")) == P.SELFTEST_GYRO_RANGE_DPS
    assert int(_c_define(st_c, "SELFTEST_ACCEL_RANGE_G")) == P.SELFTEST_ACCEL_RANGE_G
    assert (float(_c_define(st_c, "FXAS_ST_LO_DPS")),
            float(_c_define(st_c, "FXAS_ST_HI_DPS"))) == P.FXAS_ST_BAND_DPS
    assert float(_c_define(st_c, "MMA_ST_TOLERANCE")) == P.MMA_ST_TOLERANCE
    assert float(_c_define(st_c, "MMA_LSB_PER_G_4G")) == P.MMA_LSB_PER_G_4G
    m = re.search(r"mma_st_typ_lsb\[3\] = \{([^}]*)\}", st_c.read_text())
    assert m and tuple(float(x) for x in m.group(1).split(",")) == P.MMA_ST_TYP_LSB
    assert float(_c_define(src / "cli.h", "CLI_DEFAULT_RATE_HZ")) == P.SELFTEST_ODR_HZ
    assert int(_c_define(src / "fxas21002c.c", "FXAS_STANDBY_ACTIVE_US")) == \
        P.FXAS_STANDBY_ACTIVE_US
    assert int(_c_define(src / "mma8451q.c", "MMA_MIN_ACTIVE_WAIT_US")) == \
        P.MMA_MIN_ACTIVE_WAIT_US
    assert int(_c_define(src / "chip_setup.c", "CHIP_RESET_POLL_TRIES")) == P.RESET_POLL_TRIES
    for chip, header, prefix in ((P.FXAS21002C, "fxas21002c_regs.h", "FXAS_REG_"),
                                 (P.MMA8451Q, "mma8451q_regs.h", "MMA_REG_")):
        for name, reg in chip.regs.items():
            assert int(_c_define(src / header, prefix + name), 16) == reg, name
    assert int(_c_define(src / "fxas21002c_regs.h", "FXAS_WHO_AM_I_PROD"), 16) == 0xD7
    assert int(_c_define(src / "mma8451q_regs.h", "MMA_WHO_AM_I_VALUE"), 16) == 0x1A


def test_spec_timing() -> None:
    g, a = P.self_test_spec(P.FXAS21002C), P.self_test_spec(P.MMA8451Q)
    assert (g.period_us, g.settle_us, g.unit_per_count) == (5000, 67000, 0.0078125)
    assert (a.period_us, a.settle_us) == (5000, 20000)  # 3/ODR + 1 ms = 16 ms < 20 ms
    assert P.self_test_spec(P.MMA8451Q, 50.0).settle_us == 61000


# ---- the command ------------------------------------------------------------------------

def _cli(argv: list[str], monkeypatch: pytest.MonkeyPatch, bus: Any) -> tuple[int, str, str]:
    def fake_open(n: int) -> Any:
        assert n == 1
        if isinstance(bus, Exception):
            raise bus
        return bus

    monkeypatch.setattr(cmd_probe, "open_bus", fake_open)
    monkeypatch.setattr(cmd_probe, "probe_bus",
                        lambda b, path, **kw: P.probe_bus(b, path, sleep=b.sleep, **kw))
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_cli_text_and_json(monkeypatch: pytest.MonkeyPatch) -> None:
    bus = board()
    bus.chips[0x21].st_counts = (8192, 2000, 8192)
    code, out, err = _cli(["probe", "--bus", "1"], monkeypatch, bus)
    assert (code, err) == (1, "")
    assert "FXAS21002C at 0x21: WHO_AM_I 0xD7\n" in out
    assert "  FXAS21002C X: deflection +64.0 dps (pass 50..80)\n" in out
    assert "  FXAS21002C Y: deflection +15.6 dps (pass 50..80) FAILED\n" in out
    assert "  MMA8451Q Z: deflection +0.992 g (pass 0.496..1.49)\n" in out
    assert out.endswith("probe FAILED: 1 problem\n")
    assert bus.closed
    code, out, err = _cli(["probe", "--bus", "1", "--json"], monkeypatch, board())
    doc = json.loads(out)
    assert (code, doc["verdict"], doc["exit_code"]) == (0, "pass", 0)
    code, out, _ = _cli(["probe", "--bus", "1", "--no-self-test"], monkeypatch, board())
    assert code == 0
    assert out.endswith("probe passed: FXAS21002C at 0x21, MMA8451Q at 0x1D: found "
                        "(self-test not run)\n")


def test_cli_could_not_test(monkeypatch: pytest.MonkeyPatch) -> None:
    e = cmd_probe.BusOpenError("no such I2C bus /dev/i2c-1 (is i2c-dev loaded?)")
    code, out, err = _cli(["probe", "--bus", "1"], monkeypatch, e)
    assert (code, out, err) == (2, "", "imulog: no such I2C bus /dev/i2c-1 (is i2c-dev "
                                       "loaded?)\n")
    code, out, err = _cli(["probe", "--bus", "1", "--json"], monkeypatch, e)
    assert code == 2 and json.loads(out)["verdict"] == "untested"
    code, out, err = _cli(["probe", "--bus", "1"], monkeypatch, FakeBus({}))
    assert code == 2
    assert err == ("imulog: no device answers on /dev/i2c-1 at 0x20, 0x21, 0x1C, 0x1D "
                   "(nothing connected, no power, or the wrong bus)\n")
    assert _cli(["probe"], monkeypatch, FakeBus({}))[0] == 2  # --bus is required: usage


def test_open_bus_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    import smbus2

    def refuse(n: int) -> None:
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(smbus2, "SMBus", refuse)
    with pytest.raises(cmd_probe.BusOpenError, match=r"^cannot open /dev/i2c-3: Permission "
                                                     r"denied \(add your user to the 'i2c'"):
        cmd_probe.open_bus(3)
    monkeypatch.setitem(__import__("sys").modules, "smbus2", None)
    with pytest.raises(cmd_probe.BusOpenError, match="smbus2 is not installed"):
        cmd_probe.open_bus(3)
