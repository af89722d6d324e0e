/* acq_fifo.c - the FIFO mode (see acq_fifo.h; docs/imulogd.md "FIFO mode"). */
#include "acq_fifo.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>

#include "acq_recover.h"
#include "dither.h"
#include "timeutil.h"
#include "tsfit.h"

/* Samples are stamped up to FIFO_LAG_DRAINS drains after their own, and about FIFO_LAG_S: the
 * fit then has observations on both sides of them (a smoother, not a predictor). Bounded in
 * time, not only in drains: at 200 Hz (a drain every 115 ms) 8 drains held samples 0.9 s, so
 * that they reached the recorder nearly 1 s old and every drain had to be flushed at once to
 * keep a crash's loss within ~1 s of sample time. At least FIFO_LAG_MIN drains. */
#define FIFO_LAG_DRAINS 8
#define FIFO_LAG_MIN 2
#define FIFO_LAG_S 0.25
/* Without an INT line the observations are brackets one sample period wide: no stamp before the
 * fit holds this many (5 s of drains at 200 Hz, 0.6 s at 800 Hz). */
#define FIFO_MIN_BRACKETS 64
#define FIFO_PEND_MAX (SENSOR_FIFO_DEPTH * (FIFO_MIN_BRACKETS + FIFO_LAG_DRAINS + 2))
#define FIFO_EDGES_MAX 16
/* An INT-driven chip with no edge for this many watermark periods is drained on a timer (a
 * missed edge, or a chip that reset and has its interrupts off). */
#define FIFO_WATCHDOG_PERIODS 1.5
/* Bus clocks before the first data byte of a burst [S addr+W reg][Sr addr+R data...] P: F_STATUS
 * and F_CNT are latched there (1 + 9 + 9 + 1 + 9), of 30 + 9·len clocks in all. */
#define FIFO_LATCH_CLOCKS 29.0
#define FIFO_BACKOFF_MIN_NS (1 * NS_PER_MS)
/* A due drain's first burst takes at most this many samples when the fullest due FIFO is late;
 * the others are drained before the rest of it (see drain_due). */
#define FIFO_BURST_CAP 8
/* A FIFO is late when it holds more than its watermark plus this many samples: a drain on time
 * finds W, W + 1 (the sample the previous burst left) or, with the dither, W + 2. */
#define FIFO_LATE_MARGIN 2
/* INT-driven chips whose next watermark edges are due within this many sample periods of each
 * other share one wake-up: the loop waits on the last one's line only (see plan_edges). */
#define FIFO_SHARE_PERIODS FIFO_LATE_MARGIN

struct pend {
	int64_t k;          /* run index */
	int16_t raw[3];
	uint16_t flags;
	uint64_t drain;
};

struct fifo_sensor {
	struct acq_sensor *s;
	unsigned int wm;
	double period_ns;        /* nominal sample period */
	int64_t drain_ns;        /* timer drain interval: wm periods */
	unsigned int lag;        /* drains a sample waits before it is stamped (FIFO_LAG_*) */
	struct tsfit fit;
	uint32_t seq0;           /* sequence number of run index 0 */
	int64_t taken;           /* run index of the next sample to take from the FIFO */
	int64_t next_edge_k;     /* run index of the sample the next watermark edge marks */
	int64_t prev_latch_ns;
	int64_t next_base_ns;    /* undithered timer deadline */
	int64_t next_drain_ns;   /* timer drain, or the INT watchdog */
	int64_t hold_ns;         /* INT line not waited on (plan_edges): drain by then, or 0 */
	int64_t backoff_ns;
	int64_t empty_since_ns;  /* first drain that found the FIFO empty since data, or 0 */
	uint64_t drain_no;
	int64_t edges[FIFO_EDGES_MAX];
	unsigned int n_edges;
	struct pend pend[FIFO_PEND_MAX];
	unsigned int pend_head, pend_n;
	int64_t last_stamp_ns;
	unsigned int left;       /* samples the last burst left in the FIFO */
	bool capped;             /* the last burst took FIFO_BURST_CAP of more */
	bool seq_warned;
};

struct fifo_read {
	unsigned int want;
	struct fifo_burst b;
};

unsigned int acq_fifo_default_watermark(double odr_hz)
{
	/* margin: the sample a drain leaves behind, the dither of timer drains, the drain latency */
	double room = SENSOR_FIFO_DEPTH - ceil((double)ACQ_FIFO_STALL_BUDGET_NS * odr_hz / 1e9) - 3;
	double per_interval = floor(odr_hz * (double)ACQ_FIFO_MAX_DRAIN_INTERVAL_NS / 1e9);

	if (room > per_interval)
		room = per_interval;
	if (room > ACQ_FIFO_MAX_WATERMARK)
		return ACQ_FIFO_MAX_WATERMARK;
	return room < 1 ? 1 : (unsigned int)room;
}

int64_t acq_fifo_ts_bound_ns(double odr_hz, bool edge)
{
	/* Edge: interrupt latency (assumed <= 100 us on a Pi-class board, unverified) + the fit.
	 * Timer drains: the fit of brackets one sample period wide: a quarter period + 100 us. */
	return edge ? 100 * NS_PER_US : llround(0.25e9 / odr_hz) + 100 * NS_PER_US;
}

static int read_fifo_op(struct acq_sensor *s, void *arg)
{
	struct fifo_read *r = arg;

	return s->chip->drv->ops->read_fifo(chip_state(s->chip), r->want, &r->b);
}

/* Stamp and account the pending samples of drains up to `upto` (all of them for UINT64_MAX). */
static int emit(struct acq_loop *l, struct fifo_sensor *fs, uint64_t upto)
{
	struct acq_sensor *s = fs->s;

	while (fs->pend_n) {
		struct pend *q = &fs->pend[fs->pend_head];
		int64_t t;
		int err;

		if (q->drain > upto)
			break;
		t = tsfit_at(&fs->fit, q->k);
		if (t <= fs->last_stamp_ns)
			t = fs->last_stamp_ns + 1; /* a refit moved the line back: stay monotonic */
		if (s->a.next_seq != fs->seq0 + (uint32_t)q->k && !fs->seq_warned) {
			log_msg("%s: internal: sample %lld numbered %u, expected %u (please report)",
				s->a.chip, (long long)q->k, s->a.next_seq, fs->seq0 + (uint32_t)q->k);
			fs->seq_warned = true;
		}
		err = acct_sample(l->p->rec, &s->a, q->raw, t, q->flags);
		if (err < 0)
			return err;
		fs->last_stamp_ns = t;
		fs->pend_head = (fs->pend_head + 1) % FIFO_PEND_MAX;
		fs->pend_n--;
	}
	return 0;
}

static int push(struct acq_loop *l, struct fifo_sensor *fs, const struct fifo_burst *b,
		uint16_t flags)
{
	for (unsigned int i = 0; i < b->n; i++) {
		struct pend *q;

		if (fs->pend_n == FIFO_PEND_MAX) { /* cannot happen with FIFO_PEND_MAX; be safe */
			int err = emit(l, fs, fs->drain_no);

			if (err < 0)
				return err;
		}
		q = &fs->pend[(fs->pend_head + fs->pend_n) % FIFO_PEND_MAX];
		q->k = fs->taken + i;
		memcpy(q->raw, b->raw[i], sizeof(q->raw));
		q->flags = flags;
		q->drain = fs->drain_no;
		fs->pend_n++;
	}
	return 0;
}

/* A new run of the chip (start, or after re-initialisation). */
static void new_run(struct fifo_sensor *fs, int64_t now)
{
	fs->seq0 = fs->s->a.next_seq;
	fs->taken = 0;
	fs->next_edge_k = fs->wm - 1;
	fs->prev_latch_ns = now;
	fs->next_base_ns = now + fs->drain_ns;
	fs->next_drain_ns = fs->s->irq ? now + llround(FIFO_WATCHDOG_PERIODS * (double)fs->drain_ns)
				       : fs->next_base_ns;
	fs->empty_since_ns = 0;
	fs->n_edges = 0;
	fs->hold_ns = 0;
	tsfit_reset(&fs->fit, fs->period_ns);
}

/* Samples produced from run index `taken` until the chip stopped in the episode. */
static uint32_t episode_count(const struct fifo_sensor *fs)
{
	const struct acq_sensor *s = fs->s;
	int64_t mid = s->episode_lo_ns + (s->episode_hi_ns - s->episode_lo_ns) / 2;
	int64_t n;

	if (tsfit_empty(&fs->fit))
		return acq_episode_estimate(s);
	n = tsfit_index_at(&fs->fit, mid) - fs->taken + 1;
	return n > 0 ? (uint32_t)n : 0;
}

static int account_episode(struct acq_loop *l, struct fifo_sensor *fs, int64_t now)
{
	int err = emit(l, fs, UINT64_MAX);

	if (err < 0)
		return err;
	return acct_gap(l->p->rec, &fs->s->a, episode_count(fs), now, fs->s->episode_reason,
			REC_GAP_ESTIMATED);
}

static void schedule(struct fifo_sensor *fs, int64_t now)
{
	if (fs->s->irq) {
		fs->next_drain_ns = now + llround(FIFO_WATCHDOG_PERIODS * (double)fs->drain_ns);
		return;
	}
	fs->next_base_ns += fs->drain_ns;
	if (fs->next_base_ns <= now)
		fs->next_base_ns = now + fs->drain_ns; /* after a stall: no burst of late drains */
	/* Dither the deadline over one sample period (golden-ratio sequence), so the drains meet the
	 * chip's samples at every phase and the brackets average to their middle. */
	fs->next_drain_ns = fs->next_base_ns + dither_offset_ns(fs->drain_no, fs->period_ns);
}

/* Samples present now, as the model predicts. */
static int64_t predicted(const struct fifo_sensor *fs, int64_t now)
{
	if (tsfit_empty(&fs->fit))
		return (int64_t)floor((double)(now - fs->prev_latch_ns) / fs->period_ns);
	return tsfit_index_at(&fs->fit, now) - fs->taken + 1;
}

/* The instant of the chip's next watermark edge (sample next_edge_k), as the fit predicts. */
static int64_t edge_due_ns(const struct fifo_sensor *fs)
{
	return tsfit_at(&fs->fit, fs->next_edge_k);
}

/* The latest instant a chip whose FIFO stayed empty can have stopped at: its first empty read,
 * or, for an INT-driven chip, the watermark edge it did not give (a running chip would have). */
static int64_t stopped_by(const struct fifo_sensor *fs)
{
	int64_t t;

	if (!fs->s->irq || tsfit_empty(&fs->fit))
		return fs->empty_since_ns;
	t = edge_due_ns(fs);
	return t > fs->s->last_data_ns && t < fs->empty_since_ns ? t : fs->empty_since_ns;
}

/* The first edge at or after the previous drain's latch (the assertion the drain serves). */
static bool take_edge(struct fifo_sensor *fs, int64_t *t_edge)
{
	bool found = false;

	for (unsigned int i = 0; i < fs->n_edges && !found; i++) {
		if (fs->edges[i] >= fs->prev_latch_ns) {
			*t_edge = fs->edges[i];
			found = true;
		}
	}
	fs->n_edges = 0;
	return found;
}

/* Read the rest of an overflowed FIFO (it held 32 from run index taken_before). */
static int drain_rest(struct acq_loop *l, struct fifo_sensor *fs, unsigned int remaining,
		      uint16_t flags)
{
	while (remaining > 0) {
		struct fifo_read r = { .want = remaining };
		int64_t t0, t1;
		bool retried;
		int err, rerr;

		err = acq_xfer(l, fs->s, read_fifo_op, &r, &t0, &t1, &retried, &rerr);
		if (rerr)
			return rerr;
		if (err < 0 || r.b.n == 0)
			return 0; /* what is not read is counted lost with the overflow */
		if (r.b.n > remaining)
			r.b.n = remaining;
		err = push(l, fs, &r.b, flags);
		if (err < 0)
			return err;
		err = rec_drain(l->p->rec, fs->s->a.id, fs->seq0 + (uint32_t)fs->taken,
				(uint16_t)r.b.n, (uint8_t)r.b.count,
				r.b.overflow ? REC_DRAIN_OVERFLOW : 0, t0, t1, 0);
		if (err < 0 && err != -ENOBUFS)
			return err;
		fs->taken += r.b.n;
		remaining -= r.b.n;
	}
	return 0;
}

static int drain(struct acq_loop *l, struct fifo_sensor *fs, int64_t now, bool final,
		 unsigned int cap)
{
	struct acq_sensor *s = fs->s;
	struct fifo_read r;
	int64_t t0, t1, latch, t_edge = 0, pred;
	bool retried, edge;
	uint16_t flags;
	unsigned int level;
	int err, rerr;

	err = acq_recover_poll(l, s, now);
	if (err < 0)
		return err;
	if (err == ACQ_CHIP_DOWN) {
		fs->next_drain_ns = s->next_probe_ns;
		return 0;
	}
	if (err == ACQ_CHIP_REINIT) {
		err = account_episode(l, fs, now);
		new_run(fs, time_mono_ns());
		return err;
	}
	edge = take_edge(fs, &t_edge);
	pred = predicted(fs, now);
	/* Ask for one sample fewer than predicted: a sample that arrives during the burst must not be
	 * read past F_CNT and thrown away. An edge says at least wm are there. */
	if (final)
		pred += 2;
	else
		pred -= 1;
	if (edge && pred < (int64_t)fs->wm)
		pred = fs->wm;
	r.want = pred < 1 ? 1 : pred > SENSOR_FIFO_DEPTH ? SENSOR_FIFO_DEPTH : (unsigned int)pred;
	fs->capped = r.want > cap;
	if (fs->capped)
		r.want = cap;
	fs->left = 0;

	err = acq_xfer(l, s, read_fifo_op, &r, &t0, &t1, &retried, &rerr);
	if (rerr)
		return rerr;
	if (err < 0) {
		/* bounded backoff: 1 ms, doubling, at most one drain interval */
		fs->backoff_ns = fs->backoff_ns ? 2 * fs->backoff_ns : FIFO_BACKOFF_MIN_NS;
		if (fs->backoff_ns > fs->drain_ns)
			fs->backoff_ns = fs->drain_ns;
		fs->next_drain_ns = t1 + fs->backoff_ns;
		return 0;
	}
	fs->backoff_ns = 0;
	latch = t0 + llround((double)(t1 - t0) * FIFO_LATCH_CLOCKS / (30.0 + 9.0 * (1 + 6 * r.want)));
	fs->drain_no++;
	if (r.b.count == 0 && !r.b.overflow) {
		/* Nothing, where samples were due for three watermark periods: reset, or no clock. */
		if (!fs->empty_since_ns)
			fs->empty_since_ns = latch;
		if ((double)(latch - s->last_data_ns) > 2.0 * (double)fs->drain_ns)
			acq_recover_suspect(s, stopped_by(fs)); /* the chip stopped before this */
		fs->prev_latch_ns = latch;
		schedule(fs, now);
		return 0;
	}
	s->last_data_ns = latch;
	fs->empty_since_ns = 0;
	acct_alive(&s->a, latch);

	/* The observation: a watermark edge is the instant of sample next_edge_k; a timer drain
	 * brackets sample taken + count - 1 in (latch - P, latch]. */
	if (edge && fs->next_edge_k < fs->taken + (int64_t)r.b.count)
		(void)tsfit_add(&fs->fit, fs->next_edge_k, t_edge);
	else if (!s->irq && !r.b.overflow)
		(void)tsfit_add(&fs->fit, fs->taken + r.b.count - 1,
				latch - llround(0.5 * fs->fit.period_ns));

	flags = REC_SAMPLE_TS_RECONSTRUCTED | (retried ? REC_SAMPLE_RETRIED : 0);
	err = push(l, fs, &r.b, flags);
	if (err < 0)
		return err;
	err = rec_drain(l->p->rec, s->a.id, fs->seq0 + (uint32_t)fs->taken, (uint16_t)r.b.n,
			(uint8_t)r.b.count,
			(uint8_t)((r.b.overflow ? REC_DRAIN_OVERFLOW : 0) | (edge ? REC_DRAIN_EDGE : 0)),
			t0, t1, edge ? t_edge : 0);
	if (err < 0 && err != -ENOBUFS)
		return err;
	fs->taken += r.b.n;
	level = r.b.count - r.b.n;

	if (r.b.overflow) {
		/* Stop mode: the FIFO kept the 32 samples after the last drain and discarded the
		 * ones produced while it was full, until this burst's latch. */
		int64_t h;
		uint32_t lost;

		err = drain_rest(l, fs, SENSOR_FIFO_DEPTH - r.b.n, flags);
		if (!err)
			err = emit(l, fs, UINT64_MAX);
		if (err < 0)
			return err;
		h = tsfit_empty(&fs->fit)
			    ? fs->taken - 1 + llround((double)(latch - fs->prev_latch_ns) / fs->period_ns) -
				      SENSOR_FIFO_DEPTH
			    : tsfit_index_at(&fs->fit, latch);
		lost = h - fs->taken + 1 >= 1 ? (uint32_t)(h - fs->taken + 1) : 1;
		err = acct_gap(l->p->rec, &s->a, lost, latch, REC_GAP_FIFO_OVERFLOW, REC_GAP_ESTIMATED);
		if (err < 0)
			return err;
		fs->taken += lost;
		level = 0;
	}
	fs->left = level;
	fs->next_edge_k = level < fs->wm ? fs->taken + fs->wm - 1 : fs->taken + level;
	fs->prev_latch_ns = latch;
	schedule(fs, now);
	if (!s->irq && fs->fit.n < FIFO_MIN_BRACKETS)
		return 0;
	err = emit(l, fs, fs->drain_no >= fs->lag ? fs->drain_no - fs->lag : 0);
	/* The stamps just accounted are fs->lag drains old; the chip's data is as recent as this
	 * burst (for the silence check, which the stamps alone would trip once the lag's drains
	 * take 2 s). */
	acct_alive(&s->a, latch);
	return err;
}

static int read_edges(struct fifo_sensor *fs, int64_t now)
{
	int64_t t[FIFO_EDGES_MAX];
	int n = acq_read_edges(fs->s, t, FIFO_EDGES_MAX, now);

	if (n < 0)
		return n;
	for (int i = 0; i < n; i++) {
		if (fs->n_edges == FIFO_EDGES_MAX)
			break; /* keep the oldest: the one a drain serves */
		fs->edges[fs->n_edges++] = t[i];
	}
	return n;
}

/* Drain the sensors that are due, the fullest FIFO first.  When it is late (after a stall every
 * FIFO is nearly full, and one 32-sample burst, 4.4 ms at 400 kHz, takes bus time in which the
 * other would overflow), in bursts of at most FIFO_BURST_CAP samples until each is down to its
 * usual level; when none is, each in one burst (a FIFO at its usual level gains a few samples
 * during another's burst and has room for them).  Each drain predicts from the time it starts. */
static int drain_due(struct acq_loop *l, struct fifo_sensor *fs, unsigned int n, int64_t now)
{
	unsigned int order[ACQ_MAX_SENSORS], k = 0, cap = SENSOR_FIFO_DEPTH;
	int err = 0;

	bool due[ACQ_MAX_SENSORS], any = false;

	for (unsigned int i = 0; i < n; i++) {
		due[i] = fs[i].n_edges || now >= fs[i].next_drain_ns ||
			 (fs[i].hold_ns && now >= fs[i].hold_ns);
		any = any || (fs[i].s->irq && fs[i].n_edges);
	}
	for (unsigned int i = 0; i < n && any; i++) /* align the INT-driven chips: see plan_edges */
		due[i] = due[i] || (fs[i].s->irq && !fs[i].s->lost && !tsfit_empty(&fs[i].fit) &&
				    2 * predicted(&fs[i], now) >= (int64_t)fs[i].wm);
	for (unsigned int i = 0; i < n; i++) {
		unsigned int j = k++;

		if (!due[i]) {
			k--;
			continue;
		}
		while (j > 0 && predicted(&fs[order[j - 1]], now) < predicted(&fs[i], now)) {
			order[j] = order[j - 1];
			j--;
		}
		order[j] = i;
	}
	if (k > 1 && predicted(&fs[order[0]], now) > (int64_t)fs[order[0]].wm + FIFO_LATE_MARGIN)
		cap = FIFO_BURST_CAP;
	for (unsigned int j = 0; j < k && !err; j++)
		err = drain(l, &fs[order[j]], j ? time_mono_ns() : now, false, cap);
	for (unsigned int j = 0; j < k && !err; j++) { /* the rest, in the same wake-up */
		struct fifo_sensor *f = &fs[order[j]];
		int64_t base = f->next_base_ns, next = f->next_drain_ns;

		if (!f->capped || f->left <= 1)
			continue;
		err = drain(l, f, time_mono_ns(), false, SENSOR_FIFO_DEPTH);
		if (!f->s->irq) { /* (one scheduled drain, read in two bursts: keep its schedule) */
			f->next_base_ns = base;
			f->next_drain_ns = next;
		}
	}
	return err;
}

/* Which INT lines the loop waits on (wait[i]). Each chip's edge is its own wake-up unless the
 * INT-driven chips' next edges are all due within FIFO_SHARE_PERIODS of the last of them: then
 * only the last one's line is waited on, and its edge wakes the loop once for all. The others'
 * edges wait in the kernel's event queue with their exact times and are read at that wake-up
 * (read_held); each of them must be drained by FIFO_SHARE_PERIODS after its own edge (hold_ns:
 * the FIFO then holds W + FIFO_SHARE_PERIODS, the room the watermark leaves) should the last
 * edge be late. Chips drained together stay together: their counts restart at the same burst.
 * Chips apart are brought together by drain_due, which drains an INT-driven chip at least half
 * way to its watermark along with one that is due. */
static void plan_edges(struct fifo_sensor *fs, unsigned int n, bool *wait)
{
	int64_t last = INT64_MIN, first = INT64_MAX, due[ACQ_MAX_SENSORS];
	unsigned int n_irq = 0, lead = 0;
	bool share = true;

	for (unsigned int i = 0; i < n; i++) {
		fs[i].hold_ns = 0;
		wait[i] = fs[i].s->irq != NULL;
		if (!wait[i])
			continue;
		n_irq++;
		if (tsfit_empty(&fs[i].fit) || fs[i].s->lost || fs[i].n_edges) {
			share = false;
			continue;
		}
		due[i] = edge_due_ns(&fs[i]);
		if (due[i] > last) {
			last = due[i];
			lead = i;
		}
		if (due[i] < first)
			first = due[i];
	}
	if (n_irq < 2 || !share || (double)(last - first) > FIFO_SHARE_PERIODS * fs[lead].period_ns)
		return;
	for (unsigned int i = 0; i < n; i++) {
		if (!fs[i].s->irq || i == lead)
			continue;
		wait[i] = false;
		fs[i].hold_ns = due[i] + llround(FIFO_SHARE_PERIODS * fs[i].period_ns);
	}
}

/* The queued edges of the lines the loop did not wait on (one poll with no timeout). */
static int read_held(struct fifo_sensor *fs, unsigned int n, const bool *wait, int64_t now)
{
	struct pollfd pfd[ACQ_MAX_SENSORS];
	unsigned int map[ACQ_MAX_SENSORS], m = 0;
	struct timespec zero = { 0, 0 };
	int err = 0;

	for (unsigned int i = 0; i < n; i++) {
		if (fs[i].s->irq && !wait[i]) {
			pfd[m] = (struct pollfd){ .fd = gpio_line_fd(fs[i].s->irq), .events = POLLIN };
			map[m++] = i;
		}
	}
	if (!m)
		return 0;
	if (ppoll(pfd, m, &zero, NULL) < 0)
		return errno == EINTR ? 0 : -errno;
	for (unsigned int j = 0; j < m && err >= 0; j++)
		if (pfd[j].revents & POLLIN)
			err = read_edges(&fs[map[j]], now);
	return err < 0 ? err : 0;
}

int acq_fifo_run(const struct acq_params *p, struct acq_outcome *out)
{
	struct fifo_sensor fs[ACQ_MAX_SENSORS];
	struct pollfd pfd[1 + ACQ_MAX_SENSORS];
	struct acq_loop l;
	char text[48];
	int err;

	memset(fs, 0, sizeof(fs));
	for (unsigned int i = 0; i < p->n_sensors; i++) {
		struct fifo_read r = { .want = SENSOR_FIFO_DEPTH };

		fs[i].s = &p->sensors[i];
		fs[i].wm = p->fifo_watermark;
		fs[i].period_ns = 1e9 / p->sensors[i].a.odr_hz;
		fs[i].drain_ns = llround(fs[i].wm * fs[i].period_ns);
		fs[i].lag = (unsigned int)lround(FIFO_LAG_S * 1e9 / (double)fs[i].drain_ns);
		fs[i].lag = fs[i].lag < FIFO_LAG_MIN ? FIFO_LAG_MIN
			    : fs[i].lag > FIFO_LAG_DRAINS ? FIFO_LAG_DRAINS : fs[i].lag;
		p->sensors[i].probe_interval_ns = fs[i].drain_ns;
		/* Prime: empty the FIFO of what bring-up left in it; seq 0 is the first sample after. */
		(void)read_fifo_op(fs[i].s, &r);
	}
	snprintf(text, sizeof(text), "fifo mode, %g Hz, watermark %u", p->rate_hz, p->fifo_watermark);
	err = acq_begin(&l, p, out, text);
	for (unsigned int i = 0; i < p->n_sensors; i++)
		new_run(&fs[i], l.start_ns);

	while (!err && !l.stop) {
		int64_t wake = acq_deadline(&l), now, dt;
		unsigned int nfd = 0;
		int map[1 + ACQ_MAX_SENSORS];
		bool wait[ACQ_MAX_SENSORS];
		struct timespec ts;

		plan_edges(fs, p->n_sensors, wait);
		for (unsigned int i = 0; i < p->n_sensors; i++) {
			if (fs[i].next_drain_ns < wake)
				wake = fs[i].next_drain_ns;
			if (fs[i].hold_ns && fs[i].hold_ns < wake)
				wake = fs[i].hold_ns;
			if (p->sensors[i].chip->drv->ops->read_temp && p->sensors[i].next_temp_ns < wake)
				wake = p->sensors[i].next_temp_ns;
		}
		pfd[nfd] = (struct pollfd){ .fd = p->sigfd, .events = POLLIN };
		map[nfd++] = -1;
		for (unsigned int i = 0; i < p->n_sensors; i++) {
			if (!wait[i])
				continue;
			pfd[nfd] = (struct pollfd){ .fd = gpio_line_fd(p->sensors[i].irq), .events = POLLIN };
			map[nfd++] = (int)i;
		}
		now = time_mono_ns();
		dt = wake > now ? wake - now : 0;
		ts = ns_to_ts(dt);
		if (ppoll(pfd, nfd, &ts, NULL) < 0 && errno != EINTR) {
			err = -errno;
			break;
		}
		now = time_mono_ns();
		for (unsigned int j = 1; j < nfd && !err; j++) {
			if (!(pfd[j].revents & POLLIN))
				continue;
			err = read_edges(&fs[map[j]], now);
			if (err > 0)
				err = 0;
		}
		if (!err)
			err = read_held(fs, p->n_sensors, wait, now);
		if (!err)
			err = drain_due(&l, fs, p->n_sensors, now);
		for (unsigned int i = 0; i < p->n_sensors && !err; i++)
			err = acq_poll_temp(&l, &p->sensors[i], now);
		if (!err)
			err = acq_tail(&l, now);
	}
	for (unsigned int i = 0; i < p->n_sensors && !err; i++) {
		bool pending;

		if (!p->sensors[i].lost && !p->sensors[i].fatal_err)
			err = drain(&l, &fs[i], time_mono_ns(), true, SENSOR_FIFO_DEPTH);
		if (!err)
			err = emit(&l, &fs[i], UINT64_MAX);
		if (!err)
			err = acq_recover_finish(&l, &p->sensors[i], time_mono_ns(), &pending);
		if (!err && pending)
			err = account_episode(&l, &fs[i], time_mono_ns());
	}
	return acq_end(&l, err);
}
