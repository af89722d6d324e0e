/* acq_drdy.h - data-ready acquisition: each chip's data-ready interrupt on its INT line
 * (libgpiod edge events); one STATUS+XYZ read per edge, stamped with the kernel's edge time (the
 * sample's instant plus interrupt latency). The line fds and the signalfd are in one ppoll set.
 * An overrun (ZYXOW: the read came after the next sample) is counted against a fit of the edge
 * times, and the sample read is stamped from the fit (TS_RECONSTRUCTED).
 *
 * Error rule: as acq_run() in acq.h.
 */
#ifndef IMULOG_ACQ_DRDY_H
#define IMULOG_ACQ_DRDY_H

#include "acq.h"

/* Stated timestamp bound: the interrupt latency, assumed <= 100 us (unverified on a given
 * board; the simulator's is 0 unless irq_latency_us is set). */
#define ACQ_DRDY_TS_BOUND_NS (100 * 1000LL)

int acq_drdy_run(const struct acq_params *p, struct acq_outcome *out);

#endif
