"""Write tests/data/golden-v1.1.imlog and its -torn, -flipped and -spliced variants.

Until the daemon has a FIFO mode, the 1.1 golden recording is written by the independent test
writer (host/tests/recwriter.py, written from docs/format.md), laid out as imulogd lays out a
recording (format.md §4): a flush every 0.5 s of EVENT, GAP, DRAIN, SAMPLE and TEMP blocks, then
END. Its content is deterministic (seeded): a FIFO gyroscope with an INT line (watermark 25,
reconstructed timestamps, one DRAIN record per drain, one FIFO overflow with an ESTIMATED gap)
and a timer-polled accelerometer (stamps up to one poll period late), 4 s at 100 Hz.

Usage: python3 tests/data/make_golden_v11.py DIR
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host" / "tests"))

import recwriter as W

FILE_ID = 0x5EED_0001_C0DE_1111
OTHER_ID = 0x0BAD_0002_F00D_2222
RATE_HZ = 100.0
SECONDS = 4
T0_NS = 1_000_000_000_000
WATERMARK = 25
GYRO_PPM = 1500.0
ACCEL_PPM = -700.0
POLL_NS = 5_000_000  # the accelerometer is polled at 2 x ODR
FLAG_TS_RECONSTRUCTED = 4
GAP_FIFO_OVERFLOW, GAP_READ_ERROR = 3, 2
GAP_ESTIMATED = 1
DRAIN_OVERFLOW, DRAIN_EDGE = 1, 2


def sensors() -> list[W.Sensor]:
    gyro = W.Sensor(odr_hz=RATE_HZ, acq_mode=3, fifo_watermark=WATERMARK, int_wired=1,
                    poll_period_ns=0, ts_error_bound_ns=40_000)
    accel = W.Sensor(kind=2, who_am_i=0x1A, chip="MMA8451Q", i2c_addr=0x1D, raw_bits=14,
                     odr_hz=RATE_HZ, full_scale=2 * 9.80665, scale=9.80665 / 4096,
                     unit="m/s^2", range_label="2g", oversampling="high-res", has_temp=0,
                     temp_scale=0.0, config_regs=[(0x0E, 0x00), (0x2A, 0x19), (0x2B, 0x02)],
                     acq_mode=1, poll_period_ns=POLL_NS, ts_error_bound_ns=POLL_NS)
    return [gyro, accel]


def recording(file_id: int = FILE_ID) -> W.Writer:
    rnd = random.Random(11)
    w = W.Writer(sensors(), minor=1, file_id=file_id, t0_mono_ns=T0_NS,
                 t0_real_ns=1_767_225_600_000_000_000, hostname="golden",
                 daemon_version="imulogd 0.1.0")
    n = int(SECONDS * RATE_HZ)
    g_period = 1e9 / (RATE_HZ * (1 + GYRO_PPM * 1e-6))
    a_period = 1e9 / (RATE_HZ * (1 + ACCEL_PPM * 1e-6))
    lost_g = range(200, 212)   # a FIFO overflow: 12 gyro samples never read
    lost_a = range(150, 160)   # a NACK burst: 10 accel samples
    pend: dict[int, list[bytes]] = {t: [] for t in (5, 2, 6, 1, 3)}  # flush order
    flushes = 0

    def flush() -> None:
        nonlocal flushes
        for t, recs in pend.items():
            if recs:
                w.add(t, recs)
                recs.clear()
        flushes += 1

    pend[5].append(W.event(0xFF, 1, T0_NS, "fifo+timer mode, 100 Hz"))
    for k in range(n):
        t_g = T0_NS + round(k * g_period)
        if k % WATERMARK == WATERMARK - 1 or k == n - 1:  # a drain at the watermark edge
            first = (k // WATERMARK) * WATERMARK
            taken = [q for q in range(first, k + 1) if q not in lost_g]
            over = any(q in lost_g for q in range(first, k + 1))
            if over:
                pend[2].append(W.gap(0, len(lost_g), T0_NS + round((lost_g[0] - 1) * g_period),
                                     t_g + 150_000, lost_g[0], GAP_FIFO_OVERFLOW, GAP_ESTIMATED))
            if taken:
                start = t_g + 20_000 + rnd.randint(0, 30_000)
                pend[6].append(W.drain(0, taken[0], len(taken), min(len(taken), 32),
                                       DRAIN_EDGE | (DRAIN_OVERFLOW if over else 0), start,
                                       start + 120_000 + 40 * len(taken), t_g + 10_000))
                for q in taken:
                    raw = (rnd.randint(-40, 40), rnd.randint(-40, 40), rnd.randint(-40, 40))
                    pend[1].append(W.sample(0, q, T0_NS + round(q * g_period), raw,
                                            FLAG_TS_RECONSTRUCTED))
        if k not in lost_a:
            t_a = T0_NS + round(k * a_period) + rnd.randint(0, POLL_NS - 1)
            if k == lost_a.stop:
                pend[2].append(W.gap(1, len(lost_a), T0_NS + round((lost_a[0] - 1) * a_period),
                                     t_a, lost_a[0], GAP_READ_ERROR, GAP_ESTIMATED))
                pend[5].append(W.event(1, 3, t_a, "EREMOTEIO: Remote I/O error"))
            raw = (rnd.randint(-30, 30), rnd.randint(-30, 30), 4096 + rnd.randint(-30, 30))
            pend[1].append(W.sample(1, k, t_a, raw, 0))
        if k % 100 == 0:
            pend[3].append(W.temp(0, 25 + (k // 200), t_g))
        if k % 50 == 49:  # 0.5 s
            if k % 200 == 199:
                pend[5].append(W.event(0xFF, 8, t_g, f"status: {k + 1} samples per sensor"))
            flush()
    flush()
    t_end = T0_NS + round(n * g_period) + 1_000_000
    w.add(4, [W.end(0, n - len(lost_g), len(lost_g), 0, t_end, 0, 0),
              W.end(1, n - len(lost_a), len(lost_a), 20, t_end, 0, 0)])
    return w


def main(out: Path) -> None:
    w = recording()
    b = w.bytes()
    (out / "golden-v1.1.imlog").write_bytes(b)
    # A torn tail: cut 100 bytes before the end (inside the END block).
    (out / "golden-v1.1-torn.imlog").write_bytes(b[:-100])
    # One flipped byte 1000 bytes into the first block's payload (a CRC error, then resync).
    hlen = len(w.parts[0])
    f = bytearray(b)
    f[hlen + 32 + 1000] ^= 0x40
    (out / "golden-v1.1-flipped.imlog").write_bytes(bytes(f))
    # Another recording's header (its own file_id) in front of these blocks: all are foreign.
    other = recording(OTHER_ID).parts[0]
    (out / "golden-v1.1-spliced.imlog").write_bytes(other + b[hlen:])


if __name__ == "__main__":
    main(Path(sys.argv[1]))
