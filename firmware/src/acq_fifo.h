/* acq_fifo.h - FIFO acquisition: each chip's 32-sample FIFO (stop mode, watermark W) drained in
 * ONE I2C_RDWR burst (F_STATUS + samples through the 0x06 -> 0x01 wrap) when the watermark edge
 * fires on the chip's INT line, or on a timer every W sample periods when no line is wired.
 *
 * Counts are exact: F_CNT says how many samples each burst holds, so nothing is estimated unless
 * the FIFO overflowed (F_OVF), the chip reset or was unplugged. Sample instants are reconstructed
 * (tsfit.h) from the watermark edges (the instant of a known sample) or, without a line, from the
 * timer drains (the last sample before the burst's latch); stamps are monotonic and flagged
 * TS_RECONSTRUCTED, and every drain is recorded as a DRAIN record with its raw times.
 *
 * Error rule: as acq_run() in acq.h.
 */
#ifndef IMULOG_ACQ_FIFO_H
#define IMULOG_ACQ_FIFO_H

#include "acq.h"

/* Host stall the default watermark rides through with zero loss. */
#define ACQ_FIFO_STALL_BUDGET_NS (30 * 1000000LL)
/* The largest default watermark: stamps come FIFO_LAG_DRAINS drains late and the clock fit gets
 * one observation per drain, so W stays below the FIFO's depth where a stall would allow more
 * (at 100 Hz and below); 24 gives 200 Hz all the room a 30 ms stall leaves. */
#define ACQ_FIFO_MAX_WATERMARK 24
/* ... and drains come at least this often (W <= ODR · 1 s): well inside the silence check's 2 s
 * (acct.h ACCT_SILENT_NS) at low rates. */
#define ACQ_FIFO_MAX_DRAIN_INTERVAL_NS (1000 * 1000000LL)

/* The default watermark at odr_hz: the largest W <= 24 and <= ODR · 1 s that leaves room in the
 * 32-sample FIFO for a 30 ms stall plus three samples of margin (the sample a drain leaves, the
 * dither, the drain latency): 32 - ceil(30 ms · ODR) - 3, i.e. 5 at 800 Hz (1/5 transfer per
 * sample), 17 at 400 Hz, 23 at 200 Hz (with the one TEMP read a second, <= 1/16 transfer per
 * sample at both), 24 at 100 and 50 Hz, 12 at 12.5 Hz, 1 at 1.5625 Hz. */
unsigned int acq_fifo_default_watermark(double odr_hz);

/* The stated bound of the reconstructed timestamps' error, ns (format.md, ts_error_bound_ns). */
int64_t acq_fifo_ts_bound_ns(double odr_hz, bool edge);

int acq_fifo_run(const struct acq_params *p, struct acq_outcome *out);

#endif
