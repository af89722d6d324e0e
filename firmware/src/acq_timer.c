/* acq_timer.c - the timer-polling mode (see acq_timer.h). */
#include "acq_timer.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "acq_recover.h"
#include "timeutil.h"

/* No ZYXDR for this many sample periods: ask acq_recover whether the chip was reset. */
#define TIMER_SUSPECT_PERIODS 8

/* The measured sample rate replaces the nominal ODR in the gap estimates once a stretch without
 * estimated gaps spans this many samples (10 s at 800 Hz: the two stamps' delays, 0 to one
 * dithered poll interval each, then differ by < 105 ppm of the span, and less as it grows). */
#define TIMER_RATE_MIN_SAMPLES 8000
/* The measured rate is believed only within this fraction of the nominal ODR. */
#define TIMER_RATE_MAX_ERROR 0.05
/* A frame read this much longer than the shortest one was delayed after its data latched. */
#define TIMER_LONG_READ_NS (200 * 1000LL)

struct timer_sensor {
	struct acq_sensor *s;
	bool failed;       /* reads failed since the last kept frame */
	/* The chip's clock, measured from the stamps of a stretch whose seqs are exact. */
	bool anchored;
	uint32_t anchor_seq;
	int64_t anchor_ns;
	double rate_hz;    /* measured; 0 until a stretch is long enough */
	int64_t min_read_ns; /* shortest successful frame read */
	int64_t last_latch_ns; /* latest instant the last kept sample can have been read at */
};

/* The rate for the estimates: measured if there is one, else nominal. */
static double estimate_rate(const struct timer_sensor *ts)
{
	return ts->rate_hz > 0 ? ts->rate_hz : ts->s->a.odr_hz;
}

/* A kept sample at stamp t_ns: extend the stretch (or start one after an estimated gap). */
static void measure(struct timer_sensor *ts, uint32_t seq, int64_t t_ns, bool estimated_gap)
{
	double n, rate;

	if (estimated_gap || !ts->anchored) {
		ts->anchored = true;
		ts->anchor_seq = seq;
		ts->anchor_ns = t_ns;
		return;
	}
	n = (double)(uint32_t)(seq - ts->anchor_seq);
	if (n < TIMER_RATE_MIN_SAMPLES || t_ns <= ts->anchor_ns)
		return;
	rate = n * (double)NS_PER_SEC / (double)(t_ns - ts->anchor_ns);
	if (fabs(rate / ts->s->a.odr_hz - 1.0) <= TIMER_RATE_MAX_ERROR)
		ts->rate_hz = rate;
}

uint32_t acq_timer_estimate_lost(int64_t dt_ns, double odr_hz)
{
	double periods = (double)dt_ns * odr_hz / (double)NS_PER_SEC;
	long long n = llround(periods) - 1;

	if (n < 1)
		return 1;
	if (n > (long long)UINT32_MAX)
		return UINT32_MAX;
	return (uint32_t)n;
}

/* The ZYXDR rule: keep a frame only if it holds a new sample; a GAP first if the chip overwrote
 * unread samples (ZYXOW) or reads failed for longer than a sample period (both estimated from
 * the elapsed time at the nominal ODR). */
static int timer_frame(struct acq_loop *l, struct timer_sensor *ts, const struct imu_frame *f,
		       int64_t t_ns, int64_t latch_ns, uint16_t flags)
{
	struct acq_sensor *s = ts->s;
	const double period_ns = (double)NS_PER_SEC / s->a.odr_hz;
	/* from the last kept sample's read to this one: the samples in between were overwritten */
	int64_t dt = t_ns - (ts->last_latch_ns < s->a.last_sample_ns ? ts->last_latch_ns
								    : s->a.last_sample_ns);
	uint16_t reason = 0;
	uint32_t count = 0;
	int err;

	if (!(f->status & SENSOR_STATUS_ZYXDR_MASK)) {
		/* polled faster than the ODR; long without data: the chip may have reset */
		if ((double)(t_ns - s->last_data_ns) > TIMER_SUSPECT_PERIODS * period_ns)
			acq_recover_suspect(s, t_ns);
		return 0;
	}
	s->last_data_ns = t_ns;
	if (f->status & SENSOR_STATUS_ZYXOW_MASK)
		flags |= REC_SAMPLE_OVERWRITE;
	if (ts->failed && (double)dt > 1.5 * period_ns) {
		reason = REC_GAP_READ_ERROR;
		count = acq_timer_estimate_lost(dt, estimate_rate(ts));
	} else if (f->status & SENSOR_STATUS_ZYXOW_MASK) {
		reason = REC_GAP_OVERWRITE;
		count = acq_timer_estimate_lost(dt, estimate_rate(ts));
	}
	ts->failed = false;
	err = acct_gap(l->p->rec, &s->a, count, t_ns, reason, REC_GAP_ESTIMATED);
	if (err < 0)
		return err;
	measure(ts, s->a.next_seq, t_ns, count > 0);
	ts->last_latch_ns = latch_ns;
	return acct_sample(l->p->rec, &s->a, f->raw, t_ns, flags);
}

void acq_timer_clock_init(struct acq_timer_clock *c, int64_t start_ns, double rate_hz)
{
	/* Poll at twice the ODR: the chip's clock and ours differ, so polling at the ODR itself
	 * would alias (a sample read twice or skipped every 1/(eps*ODR) s); at 2x every sample is
	 * seen at least once between two of its successors, and ZYXDR filters the repeats. */
	c->period_ns = llround((double)NS_PER_SEC / (2.0 * rate_hz));
	c->base_ns = start_ns;
	dither_walk_init(&c->dither, ACQ_TIMER_DITHER_SEED, ACQ_TIMER_DITHER_WALK);
}

int64_t acq_timer_clock_next(struct acq_timer_clock *c)
{
	/* Undithered, the polls meet the samples at a phase that moves only at the beat of the two
	 * clocks (at −35 ppm, one poll period in 18 s at 800 Hz): the host's envelope fit then cannot
	 * tell that slow sawtooth from a rate error. Dithered over one poll period, the two polls
	 * of each sample period together sweep all of it within a few dozen polls. */
	c->base_ns += c->period_ns;
	return c->base_ns + dither_walk_next_ns(&c->dither, (double)c->period_ns);
}

void acq_timer_clock_resync(struct acq_timer_clock *c, int64_t now_ns)
{
	c->base_ns = now_ns;
}

int64_t acq_timer_max_poll_gap_ns(int64_t period_ns)
{
	return period_ns + (int64_t)ceil(dither_walk_max_rise(ACQ_TIMER_DITHER_WALK) *
					 (double)period_ns) + 2;
}

static int read_frame_op(struct acq_sensor *s, void *arg)
{
	return s->chip->drv->ops->read_frame(chip_state(s->chip), arg);
}

/* One tick for one sensor. Returns the recorder's result. */
static int poll_sensor(struct acq_loop *l, struct timer_sensor *ts, int64_t now)
{
	struct acq_sensor *s = ts->s;
	struct imu_frame f;
	int64_t t0, t1;
	bool retried;
	int err, rerr;

	err = acq_recover_poll(l, s, now);
	if (err < 0)
		return err;
	if (err == ACQ_CHIP_DOWN)
		return 0;
	if (err == ACQ_CHIP_REINIT) {
		/* The chip stopped somewhere in the episode; the new run's samples produced during
		 * the bring-up's wait were overwritten or discarded. */
		acq_episode_clip_reset(s, (double)NS_PER_SEC / s->a.odr_hz);
		err = acct_gap(l->p->rec, &s->a,
			       acq_episode_estimate(s) + chip_settle_samples(s->chip), now,
			       s->episode_reason, REC_GAP_ESTIMATED);
		if (err < 0)
			return err;
		s->a.last_sample_ns = ts->last_latch_ns = time_mono_ns();
		ts->failed = false;
		ts->anchored = false; /* a new run: its seqs follow an estimate */
		return 0;
	}
	err = acq_xfer(l, s, read_frame_op, &f, &t0, &t1, &retried, &rerr);
	if (rerr)
		return rerr;
	if (err < 0) {
		ts->failed = true;
		return 0;
	}
	/* Timestamp: midpoint of the transfer that returned the data (never before the data were
	 * latched). A read much longer than the shortest was delayed, almost always after the
	 * chip latched the frame (the caller sleeps in the kernel while the bus runs): for the loss
	 * estimate of the next kept sample, its data are from the start of the transfer. */
	if (!ts->min_read_ns || t1 - t0 < ts->min_read_ns)
		ts->min_read_ns = t1 - t0;
	return timer_frame(l, ts, &f, t0 + (t1 - t0) / 2,
			   t1 - t0 > ts->min_read_ns + TIMER_LONG_READ_NS ? t0 + ts->min_read_ns / 2
									 : t0 + (t1 - t0) / 2,
			   retried ? REC_SAMPLE_RETRIED : 0);
}

int acq_timer_run(const struct acq_params *p, struct acq_outcome *out)
{
	struct timer_sensor ts[ACQ_MAX_SENSORS];
	struct acq_timer_clock clock;
	struct acq_loop l;
	int64_t next, now;
	char text[48];
	int err = 0;

	/* Prime: one read per chip, discarded, so ZYXOW left over from samples produced before
	 * acquisition started (bring-up of the other chip, file creation) is cleared and not
	 * counted as loss; sequence numbers count samples produced from here on. A failure here is
	 * harmless: the loop's own reads report it. */
	for (unsigned int i = 0; i < p->n_sensors; i++) {
		struct imu_frame f;

		(void)read_frame_op(&p->sensors[i], &f);
		ts[i] = (struct timer_sensor){ .s = &p->sensors[i], .last_latch_ns = INT64_MAX };
	}
	snprintf(text, sizeof(text), "%s mode, %g Hz, poll %g Hz", acq_mode_name(p->mode), p->rate_hz,
		 2.0 * p->rate_hz);
	err = acq_begin(&l, p, out, text);

	acq_timer_clock_init(&clock, l.start_ns, p->rate_hz);
	while (!err && !l.stop) {
		next = acq_timer_clock_next(&clock);
		(void)time_sleep_until_mono(next); /* only EINVAL possible, deadline is valid */
		now = time_mono_ns();
		if (now - next > ACQ_TIMER_RESYNC_PERIODS * clock.period_ns)
			acq_timer_clock_resync(&clock, now); /* host stall: no burst of late ticks */

		for (unsigned int i = 0; i < p->n_sensors && !err; i++)
			err = poll_sensor(&l, &ts[i], now);
		for (unsigned int i = 0; i < p->n_sensors && !err; i++)
			err = acq_poll_temp(&l, &p->sensors[i], now);
		if (!err)
			err = acq_tail(&l, now);
	}
	return acq_end(&l, acq_finish_lost(&l, err));
}
