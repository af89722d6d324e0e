/* acq_timer.h - timer-polling acquisition: absolute deadlines at 2 x ODR, dithered over one poll
 * period, one STATUS+XYZ burst per chip per tick, frames kept when ZYXDR is set
 * (docs/imulogd.md "Timer-polling mode").
 *
 * Error rule: as acq_run() in acq.h.
 */
#ifndef IMULOG_ACQ_TIMER_H
#define IMULOG_ACQ_TIMER_H

#include "acq.h"
#include "dither.h"

/* Fall this many periods behind and the deadline is resynchronised to now (no catch-up burst). */
#define ACQ_TIMER_RESYNC_PERIODS 4
/* The poll deadlines' dither (dither.h): the golden-ratio sequence over one poll period, its
 * phase walking in steps of up to ±ACQ_TIMER_DITHER_WALK/2 of it, from a fixed seed (the same
 * deadlines every run). */
#define ACQ_TIMER_DITHER_WALK 0.1
#define ACQ_TIMER_DITHER_SEED 0x696D756C6F67ull /* "imulog" */

/* The poll schedule: undithered deadlines one poll period apart from the start (or from the
 * last resynchronisation), each moved by the dither, so the polls meet every phase of the
 * chips' sample period within a few dozen polls whatever the beat of the two clocks. */
struct acq_timer_clock {
	int64_t period_ns;  /* poll period: half the nominal sample period */
	int64_t base_ns;    /* the undithered deadline of the latest poll */
	struct dither_walk dither;
};

void acq_timer_clock_init(struct acq_timer_clock *c, int64_t start_ns, double rate_hz);
/* The next poll's deadline, ns. */
int64_t acq_timer_clock_next(struct acq_timer_clock *c);
/* After a host stall: the following deadlines count from now_ns (no burst of late polls). */
void acq_timer_clock_resync(struct acq_timer_clock *c, int64_t now_ns);

/* The longest interval between two consecutive deadlines at poll period period_ns, ns:
 * (1 + g + walk/2)·period (1.668 poll periods, 0.834 sample periods) and 2 ns of rounding. */
int64_t acq_timer_max_poll_gap_ns(int64_t period_ns);

int acq_timer_run(const struct acq_params *p, struct acq_outcome *out);

/* Samples lost between two observations dt_ns apart at odr_hz (the nominal ODR, or the rate
 * measured over a stretch without estimated gaps): round(dt·ODR) − 1,
 * at least 1. */
uint32_t acq_timer_estimate_lost(int64_t dt_ns, double odr_hz);

#endif
