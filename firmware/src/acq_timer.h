/* acq_timer.h - timer-polling acquisition: absolute deadlines at 2 x ODR, one STATUS+XYZ burst
 * per chip per tick, frames kept when ZYXDR is set.
 *
 * Error rule: as acq_run() in acq.h.
 */
#ifndef IMULOG_ACQ_TIMER_H
#define IMULOG_ACQ_TIMER_H

#include "acq.h"

/* Fall this many periods behind and the deadline is resynchronised to now (no catch-up burst). */
#define ACQ_TIMER_RESYNC_PERIODS 4

int acq_timer_run(const struct acq_params *p, struct acq_outcome *out);

#endif
