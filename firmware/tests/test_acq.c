/* test_acq.c - the acquisition layer: the mode table, the descriptor facts, and short real-time
 * runs of the timer and FIFO modes against fake chips behind a test driver-table entry.
 *
 * The loops sleep in real time, so the runs are short (~150-400 ms) and assert only what does
 * not depend on the scheduling: the identity recorded + Σ gaps = produced (the fakes count what
 * they produced), the numbering of every sample, flags, records present, the stop reason. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "acq.h"
#include "acq_drdy.h"
#include "acq_fifo.h"
#include "acq_recover.h"
#include "acq_timer.h"
#include "imlog_reader.h"
#include "recorder.h"
#include "timeutil.h"

#define MS NS_PER_MS
#define MAX_RECS 8192

static const struct rec_opts sync_opts = { .no_thread = true };

/* ---- the fake chip: a test driver-table entry whose state lives around the struct chip ---- */

struct fake {
	struct chip chip;          /* drv -> fake_driver*; the ops get &chip.st */
	/* Frames (timer mode): every other successful read has ZYXDR, raw[0] = its index. */
	unsigned int calls;        /* read_frame calls */
	unsigned int ok_calls;     /* ... that succeeded */
	unsigned int data_frames;  /* ... that returned ZYXDR */
	int fail_call;             /* this call fails with fail_err (-1: none) */
	int fail_err;
	int fatal_call;            /* from this call on: -EBADF (-1: never) */
	/* FIFO (fifo mode): a chip clock at exactly 1/odr from the first read_fifo, stop mode. */
	double period_ns;
	unsigned int wm;
	bool started;
	int64_t t0_ns;
	int64_t produced;          /* samples the chip produced so far */
	int64_t delivered;         /* samples read out (the next one to read is sample `delivered`) */
	unsigned int stored;
	bool ovf;
	unsigned int overflows;    /* reads that found F_OVF (a host stall of 280 ms or more) */
	int64_t produced_at_last_read;
	unsigned int fifo_reads;
	int fifo_fail_read;        /* this read_fifo call fails with -EIO (-1: none) */
	int64_t retried_n;         /* samples delivered by the read after the failed one */
	bool after_fail;
	unsigned int checks, bring_ups;
	int check_err;             /* what check() returns */
	int probe_err;             /* what probe() returns (a failed re-initialisation) */
};

static struct fake *fake_of(void *drv)
{
	return (struct fake *)((char *)drv - offsetof(struct fake, chip.st));
}

static int fake_read_frame(void *drv, struct imu_frame *f)
{
	struct fake *k = fake_of(drv);
	int c = (int)k->calls++;

	if (k->fatal_call >= 0 && c >= k->fatal_call)
		return -EBADF;
	if (c == k->fail_call)
		return k->fail_err;
	memset(f, 0, sizeof(*f));
	if (k->ok_calls % 2) {
		f->status = SENSOR_STATUS_ZYXDR_MASK | 0x07;
		k->data_frames++;
	}
	f->raw[0] = (int16_t)k->ok_calls++;
	return 0;
}

static int fake_read_temp(void *drv, int16_t *raw)
{
	(void)drv;
	*raw = 21;
	return 0;
}

/* Sample k's raw values encode k, so the test can check every SAMPLE's seq against it. */
static void encode_k(int64_t k, int16_t raw[3])
{
	raw[0] = (int16_t)(k & 0x7FFF);
	raw[1] = (int16_t)((k >> 15) & 0x7FFF);
	raw[2] = -1;
}

static int64_t decode_k(const uint8_t *smp)
{
	return (int64_t)rd_u16(smp + 16) | (int64_t)rd_u16(smp + 18) << 15;
}

static int fake_read_fifo(void *drv, unsigned int want, struct fifo_burst *b)
{
	struct fake *k = fake_of(drv);
	int64_t now = time_mono_ns(), n_new;
	unsigned int r = k->fifo_reads++;

	if (want < 1 || want > SENSOR_FIFO_DEPTH)
		return -EINVAL;
	if (!k->started) { /* the chip starts producing at its first read (the mode's prime) */
		k->started = true;
		k->t0_ns = now;
	}
	if ((int)r == k->fifo_fail_read) {
		k->after_fail = true;
		return -EIO;
	}
	n_new = (int64_t)floor((double)(now - k->t0_ns) / k->period_ns) - k->produced;
	for (int64_t i = 0; i < n_new; i++) { /* stop mode: a full FIFO takes no more */
		if (k->stored < SENSOR_FIFO_DEPTH)
			k->stored++;
		else
			k->ovf = true;
	}
	k->overflows += k->ovf;
	k->produced += n_new > 0 ? n_new : 0;
	memset(b, 0, sizeof(*b));
	b->count = k->stored;
	b->overflow = k->ovf;
	b->f_status = (uint8_t)(k->stored | (k->ovf ? SENSOR_F_STATUS_OVF_MASK : 0) |
				(k->stored >= k->wm ? SENSOR_F_STATUS_WMKF_MASK : 0));
	b->n = k->stored < want ? k->stored : want;
	for (unsigned int i = 0; i < b->n; i++)
		encode_k(k->delivered + i, b->raw[i]);
	k->delivered += b->n; /* exact only without overflow (the test requires none) */
	k->stored -= b->n;
	k->ovf = false;
	k->produced_at_last_read = k->produced;
	if (k->after_fail) {
		k->retried_n = b->n;
		k->after_fail = false;
	}
	return 0;
}

static int fake_check(void *drv)
{
	fake_of(drv)->checks++;
	return fake_of(drv)->check_err;
}

static int fake_probe(void *st, const struct xport *xp, const struct chip_config *c)
{
	(void)xp;
	(void)c;
	fake_of(st)->bring_ups++;
	return fake_of(st)->probe_err;
}

static int fake_step(void *st)
{
	(void)st;
	return 0;
}

static const struct sensor_ops fake_ops = {
	.read_frame = fake_read_frame, .read_temp = fake_read_temp,
	.read_fifo = fake_read_fifo, .check = fake_check,
};
static const struct sensor_ops fake_ops_notemp = {
	.read_frame = fake_read_frame, .read_fifo = fake_read_fifo, .check = fake_check,
};
static const struct chip_driver fake_driver = {
	.name = "FAKEGYRO", .kind = SENSOR_KIND_GYRO, .probe = fake_probe, .reset = fake_step,
	.configure = fake_step, .standby = fake_step, .ops = &fake_ops,
};
static const struct chip_driver fake_driver_notemp = {
	.name = "FAKEACCEL", .kind = SENSOR_KIND_ACCEL, .probe = fake_probe, .reset = fake_step,
	.configure = fake_step, .standby = fake_step, .ops = &fake_ops_notemp,
};

static void fake_init(struct fake *k, struct acq_sensor *s, uint8_t id, bool temp, double odr_hz)
{
	memset(k, 0, sizeof(*k));
	k->chip.drv = temp ? &fake_driver : &fake_driver_notemp;
	k->chip.cfg.addr = (uint8_t)(0x20 + id);
	k->chip.cfg.odr_hz = odr_hz;
	k->fail_call = k->fatal_call = k->fifo_fail_read = -1;
	k->period_ns = 1e9 / odr_hz;
	memset(s, 0, sizeof(*s));
	s->a.id = id;
	s->a.chip = k->chip.drv->name;
	s->a.addr = k->chip.cfg.addr;
	s->a.bus_path = "/dev/i2c-test";
	s->a.odr_hz = odr_hz;
	s->chip = &k->chip;
}

/* ---- recording, records, signals ---- */

struct tmp {
	char dir[64];
	char path[PATH_MAX];
	struct rec_sensor s[2];
};

static int setup(void **state)
{
	struct tmp *t = calloc(1, sizeof(*t));

	assert_non_null(t);
	strcpy(t->dir, "/tmp/imulog-acq-XXXXXX");
	assert_non_null(mkdtemp(t->dir));
	snprintf(t->path, sizeof(t->path), "%s/acq.imlog", t->dir);
	for (int i = 0; i < 2; i++) {
		t->s[i].info.chip = i ? "FAKEACCEL" : "FAKEGYRO";
		t->s[i].info.kind = i ? SENSOR_KIND_ACCEL : SENSOR_KIND_GYRO;
		t->s[i].info.odr_hz = 200;
		t->s[i].info.unit = "x";
		t->s[i].info.oversampling = "none";
	}
	*state = t;
	return 0;
}

static int teardown(void **state)
{
	struct tmp *t = *state;

	unlink(t->path);
	rmdir(t->dir);
	free(t);
	return 0;
}

static struct rec *open_rec(struct tmp *t, unsigned int n)
{
	struct rec_header h = { .t0_real_ns = 1, .t0_mono_ns = time_mono_ns(), .hostname = "h",
				.daemon_version = "imulogd test", .n_sensors = n, .sensors = t->s,
				.file_id = 0xAC0, .recording_id = 0xAC0 };
	int err = 1;
	struct rec *r = rec_open(t->path, &h, &sync_opts, &err);

	assert_non_null(r);
	assert_int_equal(err, 0);
	return r;
}

static void close_and_parse(struct rec *r, const struct acq_sensor *s, unsigned int n,
			    uint16_t stop, const char *path, struct rd_file *f)
{
	struct rec_end ends[ACQ_MAX_SENSORS];

	for (unsigned int i = 0; i < n; i++)
		ends[i] = (struct rec_end){ .recorded = s[i].a.cnt.recorded, .lost = s[i].a.cnt.lost,
					    .read_errors = s[i].a.cnt.read_errors,
					    .retries = s[i].a.cnt.retries };
	assert_int_equal(rec_close(r, ends, stop, time_mono_ns()), 0);
	assert_int_equal(rd_parse(f, path), 0);
	assert_string_equal(f->error, "");
}

/* Records of one type (and one sensor, or REC_SENSOR_NONE for any), in file order. */
static int collect(const struct rd_file *f, uint16_t type, int sensor, const uint8_t **out, int max)
{
	int n = 0;

	for (int b = 0; b < f->n_blocks; b++)
		if (f->blocks[b].type == type)
			for (uint32_t i = 0; i < f->blocks[b].n && n < max; i++) {
				const uint8_t *r = rd_record(&f->blocks[b], i);

				if (sensor == REC_SENSOR_NONE || r[1] == sensor)
					out[n++] = r;
			}
	return n;
}

/* A run's totals for one sensor: everything the fake produced was recorded, nothing lost, no
 * re-initialisation; the transfer errors and retries it was scripted to have. */
static void assert_totals(const struct acq_sensor *s, const struct fake *k, int64_t produced,
			  uint32_t read_errors, uint32_t retries)
{
	assert_int_equal(s->a.cnt.recorded, produced);
	assert_int_equal(s->a.cnt.lost, 0);
	assert_int_equal(s->a.next_seq, produced);
	assert_int_equal(s->a.cnt.read_errors, read_errors);
	assert_int_equal(s->a.cnt.retries, retries);
	assert_int_equal(k->bring_ups, 0);
}

/* Per sensor: the identity on the file (every seq in [0, produced) a SAMPLE or inside one GAP),
 * strictly increasing SAMPLE stamps, and the file's counts are the accounting's. Returns the
 * number of SAMPLE records. */
static int assert_sensor_file(const struct rd_file *f, const struct acq_sensor *s)
{
	static const uint8_t *smp[MAX_RECS], *gap[MAX_RECS];
	const struct acct *a = &s->a;
	int ns = collect(f, REC_TYPE_SAMPLE, a->id, smp, MAX_RECS);
	int ng = collect(f, REC_TYPE_GAP, a->id, gap, MAX_RECS);
	uint8_t *seen = calloc(a->next_seq + 1, 1);
	uint32_t lost = 0;

	assert_non_null(seen);
	assert_true(ns < MAX_RECS && ng < MAX_RECS);
	assert_int_equal(ns, a->cnt.recorded);
	assert_int_equal(a->cnt.recorded + a->cnt.lost, a->next_seq);
	for (int i = 0; i < ns; i++) {
		uint32_t seq = rd_u32(smp[i] + 4);

		assert_true(seq < a->next_seq);
		assert_int_equal(seen[seq], 0);
		seen[seq] = 1;
		if (i)
			assert_true(rd_i64(smp[i] + 8) > rd_i64(smp[i - 1] + 8));
	}
	for (int i = 0; i < ng; i++) {
		uint32_t count = rd_u32(gap[i] + 4), first = rd_u32(gap[i] + 24);

		assert_true(first + count <= a->next_seq);
		for (uint32_t q = first; q < first + count; q++) {
			assert_int_equal(seen[q], 0);
			seen[q] = 1;
		}
		lost += count;
	}
	for (uint32_t q = 0; q < a->next_seq; q++)
		assert_int_equal(seen[q], 1);
	assert_int_equal(lost, a->cnt.lost);
	free(seen);
	return ns;
}

/* SIGINT and SIGTERM blocked and readable on a non-blocking signalfd, as main() sets them up. */
struct sigs {
	int fd;
	sigset_t old;
};

static void sigs_open(struct sigs *g)
{
	sigset_t m;

	sigemptyset(&m);
	sigaddset(&m, SIGINT);
	sigaddset(&m, SIGTERM);
	sigaddset(&m, SIGHUP);
	assert_int_equal(sigprocmask(SIG_BLOCK, &m, &g->old), 0);
	g->fd = signalfd(-1, &m, SFD_NONBLOCK | SFD_CLOEXEC);
	assert_true(g->fd >= 0);
}

static void sigs_close(struct sigs *g)
{
	close(g->fd);
	assert_int_equal(sigprocmask(SIG_SETMASK, &g->old, NULL), 0);
}

static struct acq_params params(enum acq_mode mode, double rate_hz, int64_t duration_ns,
				const struct sigs *g, struct rec *r, struct acq_sensor *s,
				unsigned int n)
{
	return (struct acq_params){ .mode = mode, .rate_hz = rate_hz, .duration_ns = duration_ns,
				    .sigfd = g->fd, .rec = r, .bus_path = "/dev/i2c-test",
				    .quiet = true, .sensors = s, .n_sensors = n };
}

/* The START and STOP events (sensor 0xFF) and their texts. */
static void assert_start_stop(const struct rd_file *f, const char *start_prefix, const char *stop)
{
	const uint8_t *ev[64];
	int n = collect(f, REC_TYPE_EVENT, REC_SENSOR_NONE, ev, 64), i_start = -1, i_stop = -1;

	for (int i = 0; i < n; i++) {
		if (ev[i][1] != REC_SENSOR_NONE)
			continue;
		if (rd_u16(ev[i] + 4) == REC_EVENT_START)
			i_start = i;
		if (rd_u16(ev[i] + 4) == REC_EVENT_STOP)
			i_stop = i;
	}
	assert_true(i_start >= 0 && i_stop > i_start);
	assert_memory_equal(ev[i_start] + 16, start_prefix, strlen(start_prefix));
	assert_string_equal((const char *)ev[i_stop] + 16, stop);
	assert_true(rd_i64(ev[i_stop] + 8) >= rd_i64(ev[i_start] + 8));
}

/* ---- pure functions ---- */

static void test_mode_names(void **state)
{
	enum acq_mode m = ACQ_MODE_DRDY;

	(void)state;
	assert_int_equal(acq_mode_parse("timer", &m), 0);
	assert_int_equal(m, ACQ_MODE_TIMER);
	assert_int_equal(acq_mode_parse("drdy", &m), 0);
	assert_int_equal(m, ACQ_MODE_DRDY);
	assert_int_equal(acq_mode_parse("fifo", &m), 0);
	assert_int_equal(m, ACQ_MODE_FIFO);
	m = ACQ_MODE_FIFO;
	assert_int_equal(acq_mode_parse("poll", &m), -EINVAL);
	assert_int_equal(acq_mode_parse("Timer", &m), -EINVAL);
	assert_int_equal(acq_mode_parse("", &m), -EINVAL);
	assert_int_equal(acq_mode_parse("fifo ", &m), -EINVAL);
	assert_int_equal(m, ACQ_MODE_FIFO); /* untouched on error */
	assert_string_equal(acq_mode_name(ACQ_MODE_TIMER), "timer");
	assert_string_equal(acq_mode_name(ACQ_MODE_DRDY), "drdy");
	assert_string_equal(acq_mode_name(ACQ_MODE_FIFO), "fifo");
	assert_string_equal(acq_mode_name((enum acq_mode)3), "?");
	assert_string_equal(acq_mode_name((enum acq_mode)-1), "?");
}

static void test_run_rejects_bad_params(void **state)
{
	struct acq_sensor s[ACQ_MAX_SENSORS + 1];
	struct acq_outcome out;
	struct acq_params p = { .mode = (enum acq_mode)7, .rate_hz = 200, .sensors = s,
				.n_sensors = 1 };

	(void)state;
	memset(s, 0, sizeof(s));
	assert_int_equal(acq_run(&p, &out), -EINVAL);
	p.mode = ACQ_MODE_TIMER;
	p.n_sensors = ACQ_MAX_SENSORS + 1;
	assert_int_equal(acq_run(&p, &out), -EINVAL);
}

static void test_describe(void **state)
{
	struct rec_sensor d;

	(void)state;
	/* Timer: poll at 2 x ODR; bound: the longest dithered poll interval (1 + g + 0.05 poll
	 * periods, + 2 ns of rounding) + three 7-byte reads. */
	memset(&d, 0xAA, sizeof(d));
	acq_describe(ACQ_MODE_TIMER, 200, 0, false, 300000, &d);
	assert_int_equal(d.acq_mode, REC_ACQ_TIMER);
	assert_int_equal(d.poll_period_ns, 2500000);
	assert_int_equal(d.ts_error_bound_ns, 2500000 + 1670085 + 2 + 3 * 300000);
	assert_int_equal(d.fifo_watermark, 0);
	assert_false(d.int_wired);
	acq_describe(ACQ_MODE_TIMER, 800, 0, true, 250000, &d);
	assert_int_equal(d.poll_period_ns, 625000);
	assert_int_equal(d.ts_error_bound_ns, 625000 + 417522 + 2 + 750000);
	assert_true(d.int_wired);
	/* Data-ready: stamped with the edge; the stated interrupt latency. */
	acq_describe(ACQ_MODE_DRDY, 400, 0, true, 300000, &d);
	assert_int_equal(d.acq_mode, REC_ACQ_DRDY);
	assert_int_equal(d.poll_period_ns, 0);
	assert_int_equal(d.ts_error_bound_ns, ACQ_DRDY_TS_BOUND_NS);
	assert_true(d.int_wired);
	/* FIFO with the watermark edge: no polling. */
	acq_describe(ACQ_MODE_FIFO, 200, 16, true, 300000, &d);
	assert_int_equal(d.acq_mode, REC_ACQ_FIFO);
	assert_int_equal(d.fifo_watermark, 16);
	assert_int_equal(d.poll_period_ns, 0);
	assert_int_equal(d.ts_error_bound_ns, acq_fifo_ts_bound_ns(200, true));
	assert_int_equal(acq_fifo_ts_bound_ns(200, true), 100000);
	/* FIFO on a timer: a drain every W periods; brackets one period wide. */
	acq_describe(ACQ_MODE_FIFO, 200, 16, false, 300000, &d);
	assert_int_equal(d.poll_period_ns, 16 * 5000000LL);
	assert_false(d.int_wired);
	assert_int_equal(d.ts_error_bound_ns, 1250000 + 100000);
	acq_describe(ACQ_MODE_FIFO, 800, 7, false, 300000, &d);
	assert_int_equal(d.fifo_watermark, 7);
	assert_int_equal(d.poll_period_ns, 7 * 1250000LL);
	assert_int_equal(d.ts_error_bound_ns, 312500 + 100000);
}

static void test_default_watermark(void **state)
{
	const double rates[] = { 1.5625, 12.5, 50, 100, 200, 400, 800 };

	(void)state;
	assert_int_equal(acq_fifo_default_watermark(800), 5);  /* 32 - 24 - 3 */
	assert_int_equal(acq_fifo_default_watermark(400), 17); /* 32 - 12 - 3 */
	assert_int_equal(acq_fifo_default_watermark(200), 23); /* 32 - 6 - 3 */
	assert_int_equal(acq_fifo_default_watermark(100), 24); /* 26, capped */
	assert_int_equal(acq_fifo_default_watermark(50), 24);
	assert_int_equal(acq_fifo_default_watermark(12.5), 12); /* a drain every second */
	assert_int_equal(acq_fifo_default_watermark(1.5625), 1);
	/* The transaction budget at 200 and 400 Hz: a drain per chip every W samples plus the gyro's
	 * TEMP read once a second, over the samples of both chips: <= 1/16. */
	for (int odr = 200; odr <= 400; odr *= 2) {
		unsigned int w = acq_fifo_default_watermark(odr);

		assert_true(1.0 / w + 1.0 / (2.0 * odr) <= 1.0 / 16);
	}
	/* The reason for the rule: a 30 ms stall plus one sample fits in what the FIFO has left. */
	for (size_t i = 0; i < sizeof(rates) / sizeof(rates[0]); i++) {
		unsigned int w = acq_fifo_default_watermark(rates[i]);
		double stall = ceil((double)ACQ_FIFO_STALL_BUDGET_NS * rates[i] / 1e9);

		assert_true(w >= 1 && w <= ACQ_FIFO_MAX_WATERMARK);
		assert_true(w + stall + 1 <= SENSOR_FIFO_DEPTH);
		assert_true(w == 1 || w / rates[i] <= 1.0); /* drained at least once a second */
	}
}

static void test_timer_estimate_lost(void **state)
{
	(void)state;
	assert_int_equal(acq_timer_estimate_lost(0, 200), 1);        /* at least 1 */
	assert_int_equal(acq_timer_estimate_lost(5 * MS, 200), 1);   /* one period: 0 -> 1 */
	assert_int_equal(acq_timer_estimate_lost(20 * MS, 200), 3);  /* 4 periods: 3 between */
	assert_int_equal(acq_timer_estimate_lost(21 * MS, 200), 3);
	assert_int_equal(acq_timer_estimate_lost(22 * MS, 200), 3);  /* 4.4 rounds to 4 */
	assert_int_equal(acq_timer_estimate_lost(23 * MS, 200), 4);  /* 4.6 rounds to 5 */
	assert_int_equal(acq_timer_estimate_lost(1000 * MS, 800), 799);
	assert_int_equal(acq_timer_estimate_lost(3600 * NS_PER_SEC, 800), 2880000 - 1);
	assert_int_equal(acq_timer_estimate_lost(INT64_MAX / 2, 800), UINT32_MAX);
}

static void test_episode_estimate(void **state)
{
	struct acq_sensor s;

	(void)state;
	memset(&s, 0, sizeof(s));
	s.a.odr_hz = 200;
	s.a.last_sample_ns = 1000 * MS;
	s.episode_lo_ns = 1100 * MS;
	s.episode_hi_ns = 1200 * MS;
	assert_int_equal(acq_episode_estimate(&s), 30); /* midpoint 150 ms after: 30 samples */
	s.episode_lo_ns = s.episode_hi_ns = 1002 * MS;   /* 0.4 sample: none */
	assert_int_equal(acq_episode_estimate(&s), 0);
	s.episode_lo_ns = s.episode_hi_ns = 900 * MS;    /* before the last sample: none */
	assert_int_equal(acq_episode_estimate(&s), 0);
}

/* ---- recovery (acq_recover.c), step by step on a fake chip ---- */

struct rtest {
	struct fake k;
	struct acq_sensor s;
	struct sigs g;
	struct rec *r;
	struct acq_params p;
	struct acq_outcome out;
	struct acq_loop l;
};

static void rtest_open(struct tmp *t, struct rtest *x, int64_t t0)
{
	memset(x, 0, sizeof(*x));
	sigs_open(&x->g);
	x->r = open_rec(t, 1);
	fake_init(&x->k, &x->s, 0, false, 200);
	x->p = params(ACQ_MODE_TIMER, 200, 0, &x->g, x->r, &x->s, 1);
	x->l = (struct acq_loop){ .p = &x->p, .out = &x->out };
	acq_recover_start(&x->s, t0);
}

/* Close the recording; the sensor's EVENT records (at most 8) in ev, their number returned. */
static int rtest_close(struct tmp *t, struct rtest *x, struct rd_file *f, const uint8_t **ev)
{
	int n;

	close_and_parse(x->r, &x->s, 1, REC_STOP_DURATION, t->path, f);
	n = collect(f, REC_TYPE_EVENT, 0, ev, 8);
	sigs_close(&x->g);
	return n;
}

static void test_recover_lost_probe_resume_reinit(void **state)
{
	struct tmp *t = *state;
	struct rtest x;
	struct rd_file f;
	const uint8_t *ev[8];
	const int64_t t0 = 1000 * MS;

	rtest_open(t, &x, t0);
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0), ACQ_CHIP_OK);
	/* three failures, but within 100 ms: not lost yet */
	acq_recover_failed(&x.s, t0 + 10 * MS);
	acq_recover_failed(&x.s, t0 + 20 * MS);
	acq_recover_failed(&x.s, t0 + 30 * MS);
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 90 * MS), ACQ_CHIP_OK);
	assert_false(x.s.lost);
	/* 100 ms after the last success: lost, probed at once (a transfer error: still down) */
	x.k.check_err = -EREMOTEIO;
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 100 * MS), ACQ_CHIP_DOWN);
	assert_true(x.s.lost);
	assert_int_equal(x.k.checks, 1);
	assert_int_equal(x.s.next_probe_ns, t0 + 300 * MS); /* every 0.2 s */
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 299 * MS), ACQ_CHIP_DOWN);
	assert_int_equal(x.k.checks, 1); /* not before its time */
	/* it answers with its configuration: resumed, no re-initialisation */
	x.k.check_err = 0;
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 300 * MS), ACQ_CHIP_RESUMED);
	assert_false(x.s.lost);
	assert_int_equal(x.k.bring_ups, 0);
	/* lost again; this time it answers with its registers at their defaults: brought up again,
	 * an UNPLUG episode from the last success to the first failure */
	acq_recover_ok(&x.s, t0 + 400 * MS);
	acq_recover_failed(&x.s, t0 + 410 * MS);
	acq_recover_failed(&x.s, t0 + 420 * MS);
	acq_recover_failed(&x.s, t0 + 430 * MS);
	x.k.check_err = -EREMOTEIO;
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 500 * MS), ACQ_CHIP_DOWN);
	x.k.check_err = -ESTALE;
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 700 * MS), ACQ_CHIP_REINIT);
	assert_int_equal(x.k.bring_ups, 1);
	assert_false(x.s.lost);
	assert_int_equal(x.s.episode_reason, REC_GAP_UNPLUG);
	assert_int_equal(x.s.episode_lo_ns, t0 + 400 * MS);
	assert_int_equal(x.s.episode_hi_ns, t0 + 410 * MS);
	assert_int_equal(x.s.a.cnt.recoveries, 1);
	/* an unplug's episode is not narrowed like a reset's */
	acq_episode_clip_reset(&x.s, 5 * MS);
	assert_int_equal(x.s.episode_hi_ns, t0 + 410 * MS);

	assert_int_equal(rtest_close(t, &x, &f, ev), 1);
	assert_int_equal(rd_u16(ev[0] + 4), REC_EVENT_CHIP_REINIT);
	assert_non_null(strstr((const char *)ev[0] + 16, "unplugged"));
	rd_free(&f);
}

static void test_recover_suspect_reset_and_failed_reinit(void **state)
{
	struct tmp *t = *state;
	struct rtest x;
	struct rd_file f;
	const uint8_t *ev[8];
	const int64_t t0 = 1000 * MS;
	bool pending = true;

	rtest_open(t, &x, t0);
	x.s.last_data_ns = t0 + 5 * MS;
	/* suspect, but configured: nothing happens */
	acq_recover_suspect(&x.s, t0 + 45 * MS);
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 46 * MS), ACQ_CHIP_OK);
	assert_int_equal(x.k.checks, 1);
	assert_false(x.s.suspect);
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 47 * MS), ACQ_CHIP_OK);
	assert_int_equal(x.k.checks, 1); /* checked only when suspect */
	/* suspect and reset: a CHIP_RESET episode from the last data to the suspicion, which the
	 * modes that see every sample narrow to one period */
	x.k.check_err = -ESTALE;
	acq_recover_suspect(&x.s, t0 + 45 * MS);
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 46 * MS), ACQ_CHIP_REINIT);
	assert_int_equal(x.s.episode_reason, REC_GAP_CHIP_RESET);
	assert_int_equal(x.s.episode_lo_ns, t0 + 5 * MS);
	assert_int_equal(x.s.episode_hi_ns, t0 + 45 * MS);
	acq_episode_clip_reset(&x.s, 5e6);
	assert_int_equal(x.s.episode_hi_ns, t0 + 10 * MS);
	/* a reset chip whose bring-up fails: lost, re-probed, and still lost at the stop */
	x.k.probe_err = -EREMOTEIO;
	x.s.last_data_ns = t0 + 100 * MS;
	acq_recover_suspect(&x.s, t0 + 140 * MS);
	assert_int_equal(acq_recover_poll(&x.l, &x.s, t0 + 141 * MS), ACQ_CHIP_DOWN);
	assert_true(x.s.lost);
	assert_int_equal(x.k.bring_ups, 2);
	assert_int_equal(acq_recover_finish(&x.l, &x.s, t0 + 900 * MS, &pending), 0);
	assert_true(pending);
	assert_int_equal(x.s.episode_reason, REC_GAP_UNPLUG);
	assert_int_equal(rtest_close(t, &x, &f, ev), 2);
	assert_int_equal(rd_u16(ev[0] + 4), REC_EVENT_CHIP_REINIT);
	assert_int_equal(rd_u16(ev[1] + 4), REC_EVENT_CHIP_LOST);
	rd_free(&f);
}

static void test_check_signal(void **state)
{
	struct sigs g;
	uint16_t reason = 0xFFFF;

	(void)state;
	sigs_open(&g);
	assert_int_equal(acq_check_signal(g.fd, &reason), 0);
	assert_int_equal(reason, 0xFFFF);
	assert_int_equal(raise(SIGINT), 0); /* blocked: pending, readable on the signalfd */
	assert_int_equal(acq_check_signal(g.fd, &reason), SIGINT);
	assert_int_equal(reason, REC_STOP_SIGINT);
	assert_int_equal(acq_check_signal(g.fd, &reason), 0);
	assert_int_equal(raise(SIGTERM), 0);
	assert_int_equal(acq_check_signal(g.fd, &reason), SIGTERM);
	assert_int_equal(reason, REC_STOP_SIGTERM);
	reason = 0xFFFF;
	assert_int_equal(raise(SIGHUP), 0); /* a rotation request: no stop reason */
	assert_int_equal(acq_check_signal(g.fd, &reason), SIGHUP);
	assert_int_equal(reason, 0xFFFF);
	sigs_close(&g);
	assert_int_equal(acq_check_signal(-1, &reason), -EBADF);
}

/* ---- timer mode ---- */

/* 150 ms at 200 Hz, two chips: every frame with ZYXDR is recorded with its sequence number, a
 * transfer that fails once is retried at once (RETRIED, no gap), TEMP for the chip that has it,
 * START and STOP events. */
static void test_timer_run(void **state)
{
	struct tmp *t = *state;
	static const uint8_t *smp[MAX_RECS];
	const uint8_t *tmp[16], *ev[16];
	struct fake k[2];
	struct acq_sensor s[2];
	struct acq_outcome out;
	struct rd_file f;
	struct sigs g;
	struct rec *r;
	struct acq_params p;
	int ns, n_retried = 0, nt, ne;

	fake_init(&k[0], &s[0], 0, true, 200);
	fake_init(&k[1], &s[1], 1, false, 200);
	k[0].fail_call = 3; /* call 3 fails; its retry (call 4) returns a frame with data */
	k[0].fail_err = -EIO;
	sigs_open(&g);
	r = open_rec(t, 2);
	p = params(ACQ_MODE_TIMER, 200, 150 * MS, &g, r, s, 2);
	assert_int_equal(acq_run(&p, &out), 0);
	sigs_close(&g);

	assert_int_equal(out.stop_reason, REC_STOP_DURATION);
	assert_int_equal(out.chip_err, 0);
	assert_true(out.t_stop_ns - out.t_start_ns >= 150 * MS);
	/* The prime read (call 0) has no data; every data frame after it is a sample. */
	assert_true(k[0].calls > 10 && k[1].calls > 10);
	assert_totals(&s[0], &k[0], k[0].data_frames, 1, 1);
	assert_totals(&s[1], &k[1], k[1].data_frames, 0, 0);
	close_and_parse(r, s, 2, out.stop_reason, t->path, &f);

	for (int i = 0; i < 2; i++) {
		ns = assert_sensor_file(&f, &s[i]);
		collect(&f, REC_TYPE_SAMPLE, i, smp, MAX_RECS);
		for (int j = 0; j < ns; j++) {
			/* sample seq j is the (2j+1)-th successful read: raw[0] = 2j + 1 */
			assert_int_equal(rd_u32(smp[j] + 4), j);
			assert_int_equal((int16_t)rd_u16(smp[j] + 16), 2 * j + 1);
			if (rd_u16(smp[j] + 22) & REC_SAMPLE_RETRIED) {
				assert_int_equal(i, 0);
				assert_int_equal(j, 1); /* successful read 3: the retry of call 3 */
				n_retried++;
			} else {
				assert_int_equal(rd_u16(smp[j] + 22), 0);
			}
		}
	}
	assert_int_equal(n_retried, 1);
	nt = collect(&f, REC_TYPE_TEMP, 0, tmp, 16);
	assert_true(nt >= 1); /* at the start, then once a second */
	assert_int_equal((int16_t)rd_u16(tmp[0] + 4), 21);
	assert_int_equal(collect(&f, REC_TYPE_TEMP, 1, tmp, 16), 0);
	ne = collect(&f, REC_TYPE_EVENT, 0, ev, 16);
	assert_int_equal(ne, 1);
	assert_int_equal(rd_u16(ev[0] + 4), REC_EVENT_READ_ERROR);
	assert_string_equal((const char *)ev[0] + 16, "EIO: Input/output error");
	assert_start_stop(&f, "timer mode, 200 Hz, poll 400 Hz", "duration reached");
	rd_free(&f);
}

/* A non-transfer errno from a read stops the run: chip_err, REC_STOP_CHIP_ERROR, and the STOP
 * event says so (the 2 s duration is only a safety net). */
static void test_timer_fatal_chip_error(void **state)
{
	struct tmp *t = *state;
	struct fake k;
	struct acq_sensor s;
	struct acq_outcome out;
	struct rd_file f;
	struct sigs g;
	struct rec *r;
	struct acq_params p;

	fake_init(&k, &s, 0, false, 400);
	k.fatal_call = 6; /* calls 1, 3, 5 have data; call 6 returns -EBADF */
	sigs_open(&g);
	r = open_rec(t, 1);
	p = params(ACQ_MODE_TIMER, 400, 2 * NS_PER_SEC, &g, r, &s, 1);
	assert_int_equal(acq_run(&p, &out), 0);
	sigs_close(&g);

	assert_int_equal(out.stop_reason, REC_STOP_CHIP_ERROR);
	assert_int_equal(out.chip_err, -EBADF);
	assert_int_equal(s.fatal_err, -EBADF);
	assert_int_equal(k.calls, 7); /* no retry of a non-transfer error, no read after it */
	assert_int_equal(s.a.cnt.recorded, 3);
	assert_int_equal(s.a.cnt.read_errors, 0);
	close_and_parse(r, &s, 1, out.stop_reason, t->path, &f);
	assert_int_equal(assert_sensor_file(&f, &s), 3);
	assert_start_stop(&f, "timer mode, 400 Hz", "chip error");
	rd_free(&f);
}

/* SIGTERM through the signalfd ends the run at the next wake-up. */
static void test_timer_sigterm(void **state)
{
	struct tmp *t = *state;
	struct fake k;
	struct acq_sensor s;
	struct acq_outcome out;
	struct rd_file f;
	struct sigs g;
	struct rec *r;
	struct acq_params p;

	fake_init(&k, &s, 0, false, 800);
	sigs_open(&g);
	r = open_rec(t, 1);
	p = params(ACQ_MODE_TIMER, 800, 2 * NS_PER_SEC, &g, r, &s, 1);
	assert_int_equal(raise(SIGTERM), 0); /* blocked: pending until the loop reads it */
	assert_int_equal(acq_run(&p, &out), 0);
	sigs_close(&g);

	assert_int_equal(out.stop_reason, REC_STOP_SIGTERM);
	assert_int_equal(out.chip_err, 0);
	assert_true(k.calls >= 2 && k.calls <= 3); /* the prime read and the first tick */
	close_and_parse(r, &s, 1, out.stop_reason, t->path, &f);
	assert_sensor_file(&f, &s);
	assert_start_stop(&f, "timer mode, 800 Hz", "SIGTERM");
	rd_free(&f);
}

/* ---- FIFO mode ---- */

/* Drains of the sensor: contiguous seq_first, counts, raw read times; returns Σ n_samples. */
static int64_t assert_drains(const struct rd_file *f, int sensor)
{
	static const uint8_t *dr[MAX_RECS];
	int nd = collect(f, REC_TYPE_DRAIN, sensor, dr, MAX_RECS);
	int64_t next = 0;

	assert_true(nd >= 3);
	for (int i = 0; i < nd; i++) {
		uint32_t first = rd_u32(dr[i] + 4);
		uint16_t n = rd_u16(dr[i] + 8);

		assert_int_equal(first, next);
		assert_true(dr[i][10] >= n);          /* F_CNT: at least what was taken */
		assert_true(dr[i][10] <= SENSOR_FIFO_DEPTH);
		assert_int_equal(dr[i][11], 0);        /* no overflow, no edge */
		assert_true(rd_i64(dr[i] + 16) <= rd_i64(dr[i] + 24));
		assert_int_equal(rd_i64(dr[i] + 32), 0);
		if (i)
			assert_true(rd_i64(dr[i] + 16) > rd_i64(dr[i - 1] + 24));
		next += n;
	}
	return next;
}

static int cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;

	return (x > y) - (x < y);
}

/* The median of n values (sorted in place). */
static int64_t median(int64_t *v, int n)
{
	qsort(v, (size_t)n, sizeof(*v), cmp_i64);
	return v[n / 2];
}

/* Two chips on timer drains (no INT line) at 100 Hz, watermark 4: the fakes' FIFOs count
 * exactly, so every sample they produced up to their last read is a SAMPLE with the right
 * sequence number (the raw values carry it), stamped monotonically and flagged
 * TS_RECONSTRUCTED, and every drain is a DRAIN record. A FIFO read that fails once is retried
 * at once and its samples are flagged RETRIED. The FIFO holds 280 ms beyond the watermark: a
 * host stall that long is needed to make a fake overflow. */
static void test_fifo_run(void **state)
{
	struct tmp *t = *state;
	static const uint8_t *smp[MAX_RECS];
	static int64_t dt[MAX_RECS];
	int64_t med;
	struct fake k[2];
	struct acq_sensor s[2];
	struct acq_outcome out;
	struct rd_file f;
	struct sigs g;
	struct rec *r;
	struct acq_params p;

	for (int i = 0; i < 2; i++) {
		fake_init(&k[i], &s[i], (uint8_t)i, i == 0, 100);
		k[i].wm = 4;
	}
	k[1].fifo_fail_read = 3;
	sigs_open(&g);
	r = open_rec(t, 2);
	p = params(ACQ_MODE_FIFO, 100, 400 * MS, &g, r, s, 2);
	p.fifo_watermark = 4;
	assert_int_equal(acq_run(&p, &out), 0);
	sigs_close(&g);

	assert_int_equal(out.stop_reason, REC_STOP_DURATION);
	assert_int_equal(out.chip_err, 0);
	for (int i = 0; i < 2; i++) {
		assert_int_equal(k[i].overflows, 0); /* else the host stalled for 280 ms */
		assert_true(k[i].produced >= 30);    /* 400 ms at 100 Hz */
		/* Nothing estimated: every sample produced up to the last read was read and recorded. */
		assert_int_equal(k[i].delivered, k[i].produced_at_last_read);
		assert_totals(&s[i], &k[i], k[i].produced_at_last_read, i, i);
	}
	close_and_parse(r, s, 2, out.stop_reason, t->path, &f);

	for (int i = 0; i < 2; i++) {
		int ns = assert_sensor_file(&f, &s[i]), n_retried = 0;

		assert_int_equal(assert_drains(&f, i), ns);
		collect(&f, REC_TYPE_SAMPLE, i, smp, MAX_RECS);
		for (int j = 0; j < ns; j++) {
			uint16_t flags = rd_u16(smp[j] + 22);

			assert_int_equal(rd_u32(smp[j] + 4), j);
			assert_int_equal(decode_k(smp[j]), j);
			assert_true(flags & REC_SAMPLE_TS_RECONSTRUCTED);
			assert_int_equal(flags & ~(REC_SAMPLE_TS_RECONSTRUCTED | REC_SAMPLE_RETRIED), 0);
			n_retried += (flags & REC_SAMPLE_RETRIED) != 0;
		}
		assert_int_equal(n_retried, i ? k[1].retried_n : 0);
		/* The stamps come from the fitted clock, one period apart (the fit keeps the period
		 * within 10 % of nominal), near the fake's true instants t0 + (k + 1)·P: compared by
		 * their medians, which one scheduling delay cannot move. */
		for (int j = 0; j + 1 < ns; j++)
			dt[j] = rd_i64(smp[j + 1] + 8) - rd_i64(smp[j] + 8);
		med = median(dt, ns - 1);
		assert_true(med >= 9 * MS && med <= 11 * MS);
		for (int j = 0; j < ns; j++)
			dt[j] = llabs(rd_i64(smp[j] + 8) - (k[i].t0_ns + (j + 1) * 10 * MS));
		assert_true(median(dt, ns) < 5 * MS);
	}
	assert_start_stop(&f, "fifo mode, 100 Hz, watermark 4", "duration reached");
	rd_free(&f);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_mode_names),
		cmocka_unit_test(test_run_rejects_bad_params),
		cmocka_unit_test(test_describe),
		cmocka_unit_test(test_default_watermark),
		cmocka_unit_test(test_timer_estimate_lost),
		cmocka_unit_test(test_episode_estimate),
		cmocka_unit_test(test_check_signal),
		cmocka_unit_test_setup_teardown(test_recover_lost_probe_resume_reinit, setup, teardown),
		cmocka_unit_test_setup_teardown(test_recover_suspect_reset_and_failed_reinit, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_timer_run, setup, teardown),
		cmocka_unit_test_setup_teardown(test_timer_fatal_chip_error, setup, teardown),
		cmocka_unit_test_setup_teardown(test_timer_sigterm, setup, teardown),
		cmocka_unit_test_setup_teardown(test_fifo_run, setup, teardown),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
