/* test_acq.c - loss accounting and the timer loop, with scripted in-process sensors. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "acq.h"
#include "imlog_reader.h"
#include "recorder.h"
#include "timeutil.h"

#define MS 1000000LL

struct tmp {
	char dir[64];
	char path[PATH_MAX];
	struct rec_sensor s[2];
};

static int setup(void **state)
{
	struct tmp *t = calloc(1, sizeof(*t));

	strcpy(t->dir, "/tmp/imulog-acq-XXXXXX");
	assert_non_null(mkdtemp(t->dir));
	snprintf(t->path, sizeof(t->path), "%s/acq.imlog", t->dir);
	for (int i = 0; i < 2; i++) {
		t->s[i].info.chip = i ? "MMA8451Q" : "FXAS21002C";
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
				.daemon_version = "imulogd test", .n_sensors = n, .sensors = t->s };
	int err;
	struct rec *r = rec_open(t->path, &h, NULL, &err);

	assert_non_null(r);
	return r;
}

/* All records of one type, in file order. */
static int collect(const struct rd_file *f, uint16_t type, const uint8_t **out, int max)
{
	int n = 0;

	for (int b = 0; b < f->n_blocks; b++)
		if (f->blocks[b].type == type)
			for (uint32_t i = 0; i < f->blocks[b].n && n < max; i++)
				out[n++] = rd_record(&f->blocks[b], i);
	return n;
}

static void test_estimate_lost(void **state)
{
	(void)state;
	assert_int_equal(acq_estimate_lost(0, 200), 1);
	assert_int_equal(acq_estimate_lost(5 * MS, 200), 1);     /* one period: at least 1 */
	assert_int_equal(acq_estimate_lost(20 * MS, 200), 3);    /* 4 periods: 3 lost */
	assert_int_equal(acq_estimate_lost(21 * MS, 200), 3);
	assert_int_equal(acq_estimate_lost(1000 * MS, 800), 799);
}

static void test_frame_accounting(void **state)
{
	struct tmp *t = *state;
	struct acq_sensor s = { .id = 0, .chip = "FXAS21002C", .addr = 0x21, .odr_hz = 200 };
	struct imu_frame fr = { .status = 0x0F, .raw = { 1, 2, 3 } };
	const int64_t t0 = 1000 * MS;
	const uint8_t *smp[16], *gap[16], *ev[16];
	struct rd_file f;
	struct rec *r = open_rec(t, 1);
	int ns, ng;

	acq_sensor_start(&s, t0);
	assert_int_equal(acq_sensor_frame(r, &s, &fr, t0 + 5 * MS, 0), 0);    /* seq 0 */
	fr.status = 0x00;                                                      /* no new data */
	assert_int_equal(acq_sensor_frame(r, &s, &fr, t0 + 7 * MS, 0), 0);
	fr.status = 0x0F;
	assert_int_equal(acq_sensor_frame(r, &s, &fr, t0 + 10 * MS, REC_SAMPLE_RETRIED), 0); /* 1 */
	fr.status = 0x8F;                                                      /* ZYXOW */
	assert_int_equal(acq_sensor_frame(r, &s, &fr, t0 + 30 * MS, 0), 0);   /* gap 2..4, seq 5 */
	fr.status = 0x0F;
	/* A failed read, then success within one period: no gap. */
	assert_int_equal(acq_sensor_read_failed(r, &s, "/dev/i2c-x", -EIO, t0 + 32 * MS), 0);
	assert_int_equal(acq_sensor_frame(r, &s, &fr, t0 + 35 * MS, 0), 0);   /* seq 6 */
	/* Failed reads for 30 ms: a READ_ERROR gap of round(6) - 1 = 5. */
	assert_int_equal(acq_sensor_read_failed(r, &s, "/dev/i2c-x", -EREMOTEIO, t0 + 40 * MS), 0);
	assert_int_equal(acq_sensor_read_failed(r, &s, "/dev/i2c-x", -EREMOTEIO, t0 + 50 * MS), 0);
	assert_int_equal(acq_sensor_frame(r, &s, &fr, t0 + 65 * MS, 0), 0);   /* gap 7..11, seq 12 */
	assert_int_equal(s.cnt.recorded, 5);
	assert_int_equal(s.cnt.lost, 8);
	assert_int_equal(s.next_seq, 13);
	assert_int_equal(rec_close(r, NULL, 0, t0 + 100 * MS), 0);

	assert_int_equal(rd_parse(&f, t->path), 0);
	ns = collect(&f, REC_TYPE_SAMPLE, smp, 16);
	ng = collect(&f, REC_TYPE_GAP, gap, 16);
	assert_int_equal(ns, 5);
	assert_int_equal(ng, 2);
	assert_int_equal(rd_u32(smp[0] + 4), 0);
	assert_int_equal(rd_i64(smp[0] + 8), t0 + 5 * MS);
	assert_int_equal(rd_u32(smp[1] + 4), 1);
	assert_int_equal(rd_u16(smp[1] + 22), REC_SAMPLE_RETRIED);
	assert_int_equal(rd_u32(smp[2] + 4), 5);
	assert_int_equal(rd_u16(smp[2] + 22), REC_SAMPLE_OVERWRITE);
	assert_int_equal(rd_u32(smp[3] + 4), 6);
	assert_int_equal(rd_u32(smp[4] + 4), 12);
	assert_int_equal(rd_u32(gap[0] + 4), 3);
	assert_int_equal(rd_i64(gap[0] + 8), t0 + 10 * MS);
	assert_int_equal(rd_i64(gap[0] + 16), t0 + 30 * MS);
	assert_int_equal(rd_u32(gap[0] + 24), 2);
	assert_int_equal(rd_u16(gap[0] + 28), REC_GAP_OVERWRITE);
	assert_int_equal(rd_u32(gap[1] + 4), 5);
	assert_int_equal(rd_u32(gap[1] + 24), 7);
	assert_int_equal(rd_u16(gap[1] + 28), REC_GAP_READ_ERROR);
	/* recorded + lost = last seq + 1 */
	assert_int_equal(ns + 3 + 5, (int)rd_u32(smp[4] + 4) + 1);
	/* Each failed read produced an EVENT (under the rate limit). */
	assert_int_equal(collect(&f, REC_TYPE_EVENT, ev, 16), 3);
	assert_int_equal(rd_u16(ev[0] + 4), REC_EVENT_READ_ERROR);
	assert_non_null(strstr((const char *)ev[0] + 16, "EIO"));
	rd_free(&f);
}

static void test_event_rate_limit(void **state)
{
	struct tmp *t = *state;
	struct acq_sensor s = { .id = 0, .chip = "FXAS21002C", .addr = 0x21, .odr_hz = 200 };
	const uint8_t *ev[64];
	struct rd_file f;
	struct rec *r = open_rec(t, 1);

	acq_sensor_start(&s, 0);
	for (int i = 0; i < 50; i++) /* 50 failures within 0.5 s */
		assert_int_equal(acq_sensor_read_failed(r, &s, "/dev/i2c-x", -EIO, i * 10 * MS), 0);
	assert_int_equal(rec_close(r, NULL, 0, 1), 0);
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_int_equal(collect(&f, REC_TYPE_EVENT, ev, 64), 10);
	rd_free(&f);
}

/* A scripted sensor: data ready on every other read; fails scripted reads. */
struct script {
	int calls;
	int fail_call;   /* this call number fails with fail_err (-1: none) */
	int fail_err;
	int fatal_after; /* from this call on return -EBADF (0: never) */
};

static int script_read(void *drv, struct imu_frame *f)
{
	struct script *s = drv;
	int c = s->calls++;

	if (c == s->fail_call)
		return s->fail_err;
	if (s->fatal_after && c >= s->fatal_after)
		return -EBADF;
	f->status = (c % 2) ? 0x00 : 0x0F;
	f->raw[0] = (int16_t)c;
	f->raw[1] = 0;
	f->raw[2] = 0;
	return 0;
}

static int script_temp(void *drv, int16_t *raw)
{
	(void)drv;
	*raw = 21;
	return 0;
}

static const struct sensor_ops script_ops = { .read_frame = script_read, .read_temp = script_temp };
static const struct sensor_ops script_ops_notemp = { .read_frame = script_read };

static int make_sigfd(void)
{
	sigset_t m;

	sigemptyset(&m);
	sigaddset(&m, SIGTERM);
	sigprocmask(SIG_BLOCK, &m, NULL);
	return signalfd(-1, &m, SFD_NONBLOCK | SFD_CLOEXEC);
}

static void test_timer_run_duration(void **state)
{
	struct tmp *t = *state;
	struct script sc[2] = { { .fail_call = 1, .fail_err = -EIO }, { .fail_call = -1 } };
	struct acq_sensor s[2] = {
		{ .id = 0, .chip = "FXAS21002C", .addr = 0x21, .odr_hz = 200, .ops = &script_ops, .drv = &sc[0] },
		{ .id = 1, .chip = "MMA8451Q", .addr = 0x1D, .odr_hz = 200, .ops = &script_ops_notemp, .drv = &sc[1] },
	};
	const uint8_t *smp[512], *tmp[8], *ev[8];
	struct acq_outcome out;
	struct rd_file f;
	struct rec *r = open_rec(t, 2);
	int sigfd = make_sigfd();
	struct acq_params p = { .mode = ACQ_MODE_TIMER, .rate_hz = 200, .duration_ns = 200 * MS,
				.sigfd = sigfd, .rec = r, .bus_path = "/dev/i2c-x", .quiet = true,
				.sensors = s, .n_sensors = 2 };
	int ns, nt, ne, retried = 0;

	assert_true(sigfd >= 0);
	assert_int_equal(acq_run(&p, &out), 0);
	assert_int_equal(out.stop_reason, REC_STOP_DURATION);
	assert_true(out.t_stop_ns - out.t_start_ns >= 200 * MS);
	assert_int_equal(s[0].cnt.retries, 1);
	assert_int_equal(s[0].cnt.read_errors, 1);
	assert_true(s[0].cnt.recorded > 5);
	assert_true(s[1].cnt.recorded > 5);
	assert_int_equal(rec_close(r, NULL, 0, time_mono_ns()), 0);
	close(sigfd);

	assert_int_equal(rd_parse(&f, t->path), 0);
	ns = collect(&f, REC_TYPE_SAMPLE, smp, 512);
	assert_int_equal(ns, (int)(s[0].cnt.recorded + s[1].cnt.recorded));
	for (int i = 0; i < ns; i++)
		if (smp[i][1] == 0 && (rd_u16(smp[i] + 22) & REC_SAMPLE_RETRIED))
			retried++;
	assert_int_equal(retried, 1);
	nt = collect(&f, REC_TYPE_TEMP, tmp, 8);
	assert_true(nt >= 1); /* one at start, then once per second */
	assert_int_equal(tmp[0][1], 0);
	assert_int_equal((int16_t)rd_u16(tmp[0] + 4), 21);
	ne = collect(&f, REC_TYPE_EVENT, ev, 8);
	assert_int_equal(ne, 2);
	assert_int_equal(rd_u16(ev[0] + 4), REC_EVENT_START);
	assert_int_equal(rd_u16(ev[1] + 4), REC_EVENT_STOP);
	rd_free(&f);
}

static void test_timer_run_fatal_chip_error(void **state)
{
	struct tmp *t = *state;
	struct script sc = { .fail_call = -1, .fatal_after = 6 };
	struct acq_sensor s = { .id = 0, .chip = "FXAS21002C", .addr = 0x21, .odr_hz = 400,
				.ops = &script_ops_notemp, .drv = &sc };
	struct acq_outcome out;
	struct rec *r = open_rec(t, 1);
	int sigfd = make_sigfd();
	struct acq_params p = { .mode = ACQ_MODE_TIMER, .rate_hz = 400, .duration_ns = 0,
				.sigfd = sigfd, .rec = r, .bus_path = "/dev/i2c-x", .quiet = true,
				.sensors = &s, .n_sensors = 1 };

	assert_int_equal(acq_run(&p, &out), 0);
	assert_int_equal(out.stop_reason, REC_STOP_CHIP_ERROR);
	assert_int_equal(out.chip_err, -EBADF);
	assert_int_equal(s.cnt.recorded, 2); /* call 0 primes; data on calls 2 and 4 */
	assert_int_equal(rec_close(r, NULL, 0, time_mono_ns()), 0);
	close(sigfd);
}

static void test_timer_run_sigterm(void **state)
{
	struct tmp *t = *state;
	struct script sc = { .fail_call = -1 };
	struct acq_sensor s = { .id = 0, .chip = "MMA8451Q", .addr = 0x1D, .odr_hz = 800,
				.ops = &script_ops_notemp, .drv = &sc };
	struct acq_outcome out;
	struct rec *r = open_rec(t, 1);
	int sigfd = make_sigfd();
	struct acq_params p = { .mode = ACQ_MODE_TIMER, .rate_hz = 800, .duration_ns = 0,
				.sigfd = sigfd, .rec = r, .bus_path = "/dev/i2c-x", .quiet = true,
				.sensors = &s, .n_sensors = 1 };

	assert_int_equal(kill(getpid(), SIGTERM), 0); /* blocked: stays pending for the signalfd */
	assert_int_equal(acq_run(&p, &out), 0);
	assert_int_equal(out.stop_reason, REC_STOP_SIGTERM);
	assert_int_equal(rec_close(r, NULL, 0, time_mono_ns()), 0);
	close(sigfd);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_estimate_lost),
		cmocka_unit_test_setup_teardown(test_frame_accounting, setup, teardown),
		cmocka_unit_test_setup_teardown(test_event_rate_limit, setup, teardown),
		cmocka_unit_test_setup_teardown(test_timer_run_duration, setup, teardown),
		cmocka_unit_test_setup_teardown(test_timer_run_fatal_chip_error, setup, teardown),
		cmocka_unit_test_setup_teardown(test_timer_run_sigterm, setup, teardown),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
