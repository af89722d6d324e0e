/* acq_drdy.c - the data-ready mode (see acq_drdy.h). */
#include "acq_drdy.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>

#include "acq_recover.h"
#include "timeutil.h"
#include "tsfit.h"

/* No edge for this many sample periods: read anyway (a lost edge), and check the chip. */
#define DRDY_WATCHDOG_PERIODS 4
#define DRDY_SUSPECT_PERIODS 8
#define DRDY_EDGES_MAX 16

struct drdy_sensor {
	struct acq_sensor *s;
	double period_ns;
	struct tsfit fit;        /* edge time vs run index */
	uint32_t seq0;
	int64_t next_k;          /* run index of the next sample to read */
	int64_t last_read_ns;    /* start of the last frame read: earlier edges are served */
	int64_t watchdog_ns;
	bool have_edge;
	int64_t edge_ns;
};

static int read_frame_op(struct acq_sensor *s, void *arg)
{
	return s->chip->drv->ops->read_frame(chip_state(s->chip), arg);
}

static void new_run(struct drdy_sensor *ds, int64_t now)
{
	ds->seq0 = ds->s->a.next_seq;
	ds->next_k = 0;
	ds->have_edge = false;
	ds->watchdog_ns = now + llround(DRDY_WATCHDOG_PERIODS * ds->period_ns);
	tsfit_reset(&ds->fit, ds->period_ns);
}

static int on_sample(struct acq_loop *l, struct drdy_sensor *ds, int64_t now)
{
	struct acq_sensor *s = ds->s;
	struct imu_frame f;
	int64_t t0, t1, t;
	uint16_t flags;
	bool retried, edge = ds->have_edge;
	int err, rerr;

	err = acq_recover_poll(l, s, now);
	if (err < 0)
		return err;
	if (err == ACQ_CHIP_DOWN) {
		ds->watchdog_ns = s->next_probe_ns;
		return 0;
	}
	if (err == ACQ_CHIP_REINIT) {
		/* the chip stopped in the episode; the new run's samples produced during the
		 * bring-up's wait were overwritten or discarded */
		int64_t mid, n;

		acq_episode_clip_reset(s, ds->period_ns);
		mid = s->episode_lo_ns + (s->episode_hi_ns - s->episode_lo_ns) / 2;
		n = tsfit_empty(&ds->fit) ? (int64_t)acq_episode_estimate(s)
					  : tsfit_index_at(&ds->fit, mid) - ds->next_k + 1;

		err = acct_gap(l->p->rec, &s->a,
			       (uint32_t)(n > 0 ? n : 0) + chip_settle_samples(s->chip), now,
			       s->episode_reason, REC_GAP_ESTIMATED);
		new_run(ds, time_mono_ns());
		return err;
	}
	ds->have_edge = false;
	ds->watchdog_ns = now + llround(DRDY_WATCHDOG_PERIODS * ds->period_ns);
	err = acq_xfer(l, s, read_frame_op, &f, &t0, &t1, &retried, &rerr);
	ds->last_read_ns = t0;
	if (rerr)
		return rerr;
	if (err < 0)
		return 0; /* the line stays asserted: the next wake reads again */
	if (!(f.status & SENSOR_STATUS_ZYXDR_MASK)) {
		if ((double)(t1 - s->last_data_ns) > DRDY_SUSPECT_PERIODS * ds->period_ns)
			acq_recover_suspect(s, now);
		return 0;
	}
	s->last_data_ns = t1;
	flags = retried ? REC_SAMPLE_RETRIED : 0;
	if (edge && !(f.status & SENSOR_STATUS_ZYXOW_MASK)) {
		/* the sample the edge announced, and no other since */
		t = ds->edge_ns;
		(void)tsfit_add(&ds->fit, ds->next_k, t);
	} else {
		/* Overrun, or data without its edge: the frame holds the latest sample, produced
		 * before the read's start; the ones since next_k were overwritten. */
		int64_t h = tsfit_empty(&ds->fit)
				    ? ds->next_k + (edge ? llround((double)(t0 - ds->edge_ns) /
								  ds->period_ns)
							 : 0)
				    : tsfit_index_at(&ds->fit, t0);

		if (h < ds->next_k)
			h = ds->next_k;
		err = acct_gap(l->p->rec, &s->a, (uint32_t)(h - ds->next_k), t0,
			       REC_GAP_OVERWRITE, REC_GAP_ESTIMATED);
		if (err < 0)
			return err;
		ds->next_k = h;
		t = tsfit_empty(&ds->fit) ? t0 : tsfit_at(&ds->fit, h);
		if (t <= s->a.last_sample_ns && s->a.have_sample)
			t = s->a.last_sample_ns + 1;
		flags |= REC_SAMPLE_TS_RECONSTRUCTED;
		if (f.status & SENSOR_STATUS_ZYXOW_MASK)
			flags |= REC_SAMPLE_OVERWRITE;
	}
	err = acct_sample(l->p->rec, &s->a, f.raw, t, flags);
	ds->next_k++;
	return err;
}

int acq_drdy_run(const struct acq_params *p, struct acq_outcome *out)
{
	struct drdy_sensor ds[ACQ_MAX_SENSORS];
	struct pollfd pfd[1 + ACQ_MAX_SENSORS];
	struct acq_loop l;
	char text[48];
	int err;

	memset(ds, 0, sizeof(ds));
	for (unsigned int i = 0; i < p->n_sensors; i++) {
		struct imu_frame f;

		if (!p->sensors[i].irq)
			return -EINVAL; /* main checks this: every sensor needs its line */
		ds[i].s = &p->sensors[i];
		ds[i].period_ns = 1e9 / p->sensors[i].a.odr_hz;
		/* Prime: clear what bring-up left (ZYXDR/ZYXOW, an asserted line). */
		ds[i].last_read_ns = time_mono_ns();
		(void)read_frame_op(ds[i].s, &f);
	}
	snprintf(text, sizeof(text), "drdy mode, %g Hz", p->rate_hz);
	err = acq_begin(&l, p, out, text);
	for (unsigned int i = 0; i < p->n_sensors; i++)
		new_run(&ds[i], l.start_ns);

	while (!err && !l.stop) {
		int64_t wake = acq_deadline(&l), now;
		struct timespec ts;

		pfd[0] = (struct pollfd){ .fd = p->sigfd, .events = POLLIN };
		for (unsigned int i = 0; i < p->n_sensors; i++) {
			pfd[1 + i] = (struct pollfd){ .fd = gpio_line_fd(p->sensors[i].irq),
						      .events = POLLIN };
			if (ds[i].watchdog_ns < wake)
				wake = ds[i].watchdog_ns;
			if (p->sensors[i].chip->drv->ops->read_temp && p->sensors[i].next_temp_ns < wake)
				wake = p->sensors[i].next_temp_ns;
		}
		now = time_mono_ns();
		ts = ns_to_ts(wake > now ? wake - now : 0);
		if (ppoll(pfd, 1 + p->n_sensors, &ts, NULL) < 0 && errno != EINTR) {
			err = -errno;
			break;
		}
		now = time_mono_ns();
		for (unsigned int i = 0; i < p->n_sensors && !err; i++) {
			if (pfd[1 + i].revents & POLLIN) {
				int64_t t[DRDY_EDGES_MAX];
				int n = acq_read_edges(&p->sensors[i], t, DRDY_EDGES_MAX, now);

				/* level-triggered: one assertion per read; the first after the last read
				 * (edges from before it, e.g. from bring-up, were served by it) */
				for (int j = 0; j < n && !ds[i].have_edge; j++) {
					if (t[j] >= ds[i].last_read_ns) {
						ds[i].have_edge = true;
						ds[i].edge_ns = t[j];
					}
				}
			}
			if (ds[i].have_edge || now >= ds[i].watchdog_ns)
				err = on_sample(&l, &ds[i], now);
		}
		for (unsigned int i = 0; i < p->n_sensors && !err; i++)
			err = acq_poll_temp(&l, &p->sensors[i], now);
		if (!err)
			err = acq_tail(&l, now);
	}
	return acq_end(&l, acq_finish_lost(&l, err));
}
