"""Transfer counts in the truth file (docs/simulator.md "Truth file").

An smbus2 client makes a known set of transfers under ``imusim --truth``; the truth file counts,
per chip, the transfers addressed to it (``transfers``) and those that succeeded
(``transfers_ok``), and in ``chips.bus`` every transfer on the bus.  Non-transfer ioctls and
calls refused before the bus (EINVAL) do not count.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from simrun import IMUSIM

SCRIPT = r'''
import errno, json, sys
from smbus2 import SMBus, i2c_msg

out = {}

def err(fn):
    try:
        fn()
    except OSError as e:
        return errno.errorcode.get(e.errno, str(e.errno))
    return "ok"

with SMBus(1) as bus:                      # I2C_FUNCS, then I2C_SLAVE per call: no transfers
    out["gyro_who"] = err(lambda: bus.read_byte_data(0x21, 0x0C))          # gyro
    out["gyro_on"] = err(lambda: bus.write_byte_data(0x21, 0x13, 0x0E))    # gyro: a run
    out["accel_who"] = err(lambda: bus.read_byte_data(0x1D, 0x0D))         # accel
    out["absent"] = err(lambda: bus.read_byte_data(0x50, 0x00))            # bus only
    msgs = [i2c_msg.write(0x1D, [0x0D]) for _ in range(43)]
    out["rdwr43"] = err(lambda: bus.i2c_rdwr(*msgs))                       # EINVAL: none
    w, r = i2c_msg.write(0x21, [0x0C]), i2c_msg.read(0x1D, 1)
    out["both"] = err(lambda: bus.i2c_rdwr(w, r))                          # gyro and accel
    out["mma_rst"] = err(lambda: bus.write_byte_data(0x1D, 0x2B, 0x40))    # accel
    out["mma_nack"] = err(lambda: bus.read_byte_data(0x1D, 0x0D))          # accel, fails
json.dump(out, sys.stdout)
'''


def run_client(tmp_path: Path, scenario: str) -> tuple[dict[str, str], dict]:
    """Run the client under imusim (virtual time) with a scenario; its results and truth."""
    script = tmp_path / "client.py"
    script.write_text(SCRIPT)
    scen = tmp_path / "scenario.ini"
    scen.write_text(scenario)
    truth = tmp_path / "truth.json"
    proc = subprocess.run(
        [str(IMUSIM), "--virtual-time", "--scenario", str(scen), "--truth", str(truth), "--",
         sys.executable, str(script)],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout), json.loads(truth.read_text())


@pytest.mark.usefixtures("firmware")
def test_transfer_counts_per_chip_and_bus(tmp_path: Path) -> None:
    out, truth = run_client(tmp_path, "[accel]\nreset_time_ms = 200\n")
    assert out == {"gyro_who": "ok", "gyro_on": "ok", "accel_who": "ok", "absent": "ENXIO",
                   "rdwr43": "EINVAL", "both": "ok", "mma_rst": "ok", "mma_nack": "EREMOTEIO"}
    chips = truth["chips"]
    assert (chips["gyro"]["transfers"], chips["gyro"]["transfers_ok"]) == (3, 3)
    assert (chips["accel"]["transfers"], chips["accel"]["transfers_ok"]) == (4, 3)
    assert chips["bus"] == {"transfers": 7}
    assert truth["bus"] == 1  # the bus number stays where it was


@pytest.mark.usefixtures("firmware")
def test_failed_transfers_count_but_not_as_ok(tmp_path: Path) -> None:
    # every gyro transfer NACKed by a fault: counted, none ok; the accel is untouched
    out, truth = run_client(tmp_path, "[accel]\nreset_time_ms = 200\n"
                                      "[fault]\ntype = nack\nchip = gyro\n")
    assert out["gyro_who"] == out["gyro_on"] == out["both"] == "EREMOTEIO"
    chips = truth["chips"]
    # the fault hook sees the first address only: the mixed transfer is the gyro's
    assert (chips["gyro"]["transfers"], chips["gyro"]["transfers_ok"]) == (3, 0)
    assert (chips["accel"]["transfers"], chips["accel"]["transfers_ok"]) == (3, 2)
    assert chips["bus"] == {"transfers": 7}
    (fault,) = truth["faults"]
    assert "transfers=3" in fault["detail"]
