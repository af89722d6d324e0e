/* acq_timer.h - timer-polling acquisition: absolute deadlines at 2 x ODR, one STATUS+XYZ burst
 * per chip per tick, frames kept when ZYXDR is set (docs/imulogd.md "Timer-polling mode").
 *
 * Error rule: as acq_run() in acq.h.
 */
#ifndef IMULOG_ACQ_TIMER_H
#define IMULOG_ACQ_TIMER_H

#include "acq.h"

/* Fall this many periods behind and the deadline is resynchronised to now (no catch-up burst). */
#define ACQ_TIMER_RESYNC_PERIODS 4

int acq_timer_run(const struct acq_params *p, struct acq_outcome *out);

/* Samples lost between two observations dt_ns apart at odr_hz (the nominal ODR, or the rate
 * measured over a stretch without estimated gaps): round(dt·ODR) − 1,
 * at least 1. */
uint32_t acq_timer_estimate_lost(int64_t dt_ns, double odr_hz);

#endif
