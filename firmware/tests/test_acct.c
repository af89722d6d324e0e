/* test_acct.c - per-sensor accounting: sequence numbers, gaps by cause, the writer backlog,
 * transfer-failure episodes, the READ_ERROR rate limit and the silence warning. Records are read
 * back with the independent parser (imlog_reader.h); log lines are captured from stderr. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "acct.h"
#include "imlog_reader.h"
#include "recorder.h"
#include "timeutil.h"

#define T0 (1000 * NS_PER_SEC) /* an arbitrary CLOCK_MONOTONIC start */
#define MS NS_PER_MS
#define MAX_RECS 16384

static const struct rec_opts sync_opts = { .no_thread = true };

struct tmp {
	char dir[64];
	char path[PATH_MAX];
	struct rec_sensor s;
};

static int setup(void **state)
{
	struct tmp *t = calloc(1, sizeof(*t));

	assert_non_null(t);
	strcpy(t->dir, "/tmp/imulog-acct-XXXXXX");
	assert_non_null(mkdtemp(t->dir));
	snprintf(t->path, sizeof(t->path), "%s/acct.imlog", t->dir);
	t->s.info.chip = "FXAS21002C";
	t->s.info.kind = SENSOR_KIND_GYRO;
	t->s.info.odr_hz = 200;
	t->s.info.unit = "rad/s";
	t->s.info.oversampling = "none";
	t->s.i2c_bus = 1;
	t->s.i2c_addr = 0x21;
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

static struct rec_header header(const struct tmp *t)
{
	return (struct rec_header){ .t0_real_ns = 1, .t0_mono_ns = T0, .hostname = "h",
				    .daemon_version = "imulogd test", .n_sensors = 1,
				    .sensors = &t->s, .file_id = 0x5EED, .recording_id = 0x5EED };
}

static struct rec *open_sync(struct tmp *t)
{
	struct rec_header h = header(t);
	int err = 1;
	struct rec *r = rec_open(t->path, &h, &sync_opts, &err);

	assert_non_null(r);
	assert_int_equal(err, 0);
	return r;
}

static void acct_init(struct acct *a)
{
	memset(a, 0, sizeof(*a));
	a->id = 0;
	a->chip = "FXAS21002C";
	a->addr = 0x21;
	a->bus_path = "/dev/i2c-1";
	a->odr_hz = 200;
}

/* Close the recording with a's totals and parse it. */
static void close_and_parse(struct rec *r, const struct acct *a, const char *path, struct rd_file *f)
{
	const struct rec_end end = { .recorded = a->cnt.recorded, .lost = a->cnt.lost,
				     .read_errors = a->cnt.read_errors, .retries = a->cnt.retries };

	assert_int_equal(rec_close(r, &end, REC_STOP_DURATION, T0 + 100 * NS_PER_SEC), 0);
	assert_int_equal(rd_parse(f, path), 0);
	assert_string_equal(f->error, "");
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

/* The identity of format.md §3.1, checked on the file: every seq in [0, produced) is either
 * one SAMPLE or inside exactly one GAP, and the file's totals are the accounting's. */
static void assert_identity(const struct rd_file *f, const struct acct *a)
{
	static const uint8_t *rec[MAX_RECS];
	uint8_t *seen = calloc(a->next_seq ? a->next_seq : 1, 1);
	uint32_t by_reason[ACCT_N_REASONS] = { 0 }, lost = 0;
	int ns, ng;

	assert_non_null(seen);
	ns = collect(f, REC_TYPE_SAMPLE, rec, MAX_RECS);
	assert_true(ns < MAX_RECS);
	assert_int_equal(ns, a->cnt.recorded);
	for (int i = 0; i < ns; i++) {
		uint32_t seq = rd_u32(rec[i] + 4);

		assert_true(seq < a->next_seq);
		assert_int_equal(seen[seq], 0);
		seen[seq] = 1;
	}
	ng = collect(f, REC_TYPE_GAP, rec, MAX_RECS);
	assert_true(ng < MAX_RECS);
	for (int i = 0; i < ng; i++) {
		uint32_t count = rd_u32(rec[i] + 4), first = rd_u32(rec[i] + 24);
		uint16_t reason = rd_u16(rec[i] + 28);

		assert_true(count >= 1);
		assert_true(first + count <= a->next_seq);
		for (uint32_t s = first; s < first + count; s++) {
			assert_int_equal(seen[s], 0);
			seen[s] = 1;
		}
		lost += count;
		if (reason < ACCT_N_REASONS)
			by_reason[reason] += count;
	}
	for (uint32_t s = 0; s < a->next_seq; s++)
		assert_int_equal(seen[s], 1);
	assert_int_equal(a->cnt.recorded + a->cnt.lost, a->next_seq);
	assert_int_equal(lost, a->cnt.lost);
	for (int i = 0; i < ACCT_N_REASONS; i++)
		assert_int_equal(by_reason[i], a->cnt.lost_by_reason[i]);
	free(seen);
}

/* stderr captured into a temporary file (log_msg writes there). Nothing may assert between
 * cap_start and cap_end: a failure message would be captured too. */
struct cap {
	FILE *fp;
	int saved;
	char text[4096];
};

static void cap_start(struct cap *c)
{
	fflush(stderr);
	c->fp = tmpfile();
	c->saved = dup(STDERR_FILENO);
	if (c->fp && c->saved >= 0)
		dup2(fileno(c->fp), STDERR_FILENO);
}

static void cap_end(struct cap *c)
{
	size_t n = 0;

	fflush(stderr);
	assert_non_null(c->fp);
	assert_true(c->saved >= 0);
	assert_int_equal(dup2(c->saved, STDERR_FILENO), STDERR_FILENO);
	close(c->saved);
	rewind(c->fp);
	n = fread(c->text, 1, sizeof(c->text) - 1, c->fp);
	c->text[n] = '\0';
	fclose(c->fp);
}

static int count_lines_with(const char *text, const char *needle)
{
	int n = 0;

	for (const char *p = text; (p = strstr(p, needle)) != NULL; p += strlen(needle))
		n++;
	return n;
}

static void test_seq_and_gaps(void **state)
{
	struct tmp *t = *state;
	const int16_t raw[3] = { 1, -2, 3 };
	const uint8_t *smp[16], *gap[16];
	struct rd_file f;
	struct acct a;
	struct rec *r = open_sync(t);

	acct_init(&a);
	acct_start(&a, T0);
	assert_int_equal(acct_produced(&a), 0);
	assert_false(a.have_sample);
	/* A gap before the first sample starts at acquisition start. */
	assert_int_equal(acct_gap(r, &a, 2, T0 + 12 * MS, REC_GAP_HOST_STALL, 0), 0); /* 0..1 */
	assert_int_equal(acct_sample(r, &a, raw, T0 + 15 * MS, 0), 0);                 /* 2 */
	assert_true(a.have_sample);
	assert_int_equal(a.last_sample_ns, T0 + 15 * MS);
	assert_int_equal(acct_sample(r, &a, raw, T0 + 20 * MS, REC_SAMPLE_RETRIED), 0); /* 3 */
	assert_int_equal(acct_gap(r, &a, 3, T0 + 40 * MS, REC_GAP_OVERWRITE, REC_GAP_ESTIMATED), 0);
	assert_int_equal(acct_sample(r, &a, raw, T0 + 40 * MS, REC_SAMPLE_OVERWRITE), 0); /* 7 */
	assert_int_equal(acct_gap(r, &a, 0, T0 + 41 * MS, REC_GAP_READ_ERROR, 0), 0); /* nothing */
	assert_int_equal(acct_gap(r, &a, 5, T0 + 70 * MS, REC_GAP_READ_ERROR, REC_GAP_ESTIMATED), 0);
	assert_int_equal(acct_gap(r, &a, 32, T0 + 80 * MS, REC_GAP_FIFO_OVERFLOW, 0), 0); /* exact */
	assert_int_equal(acct_sample(r, &a, raw, T0 + 85 * MS, REC_SAMPLE_TS_RECONSTRUCTED), 0);
	/* A reason the accounting has no slot for: lost, not in lost_by_reason. */
	assert_int_equal(acct_gap(r, &a, 4, T0 + 90 * MS, 9, 0), 0);
	assert_int_equal(acct_gap(r, &a, 6, T0 + 99 * MS, REC_GAP_UNPLUG, REC_GAP_ESTIMATED), 0);

	assert_int_equal(a.cnt.recorded, 4);
	assert_int_equal(a.cnt.lost, 2 + 3 + 5 + 32 + 4 + 6);
	assert_int_equal(a.next_seq, 4 + 52);
	assert_int_equal(acct_produced(&a), 56);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_HOST_STALL], 2);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_OVERWRITE], 3);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_READ_ERROR], 5);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_FIFO_OVERFLOW], 32);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_UNPLUG], 6);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_CHIP_RESET], 0);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_WRITER_BACKLOG], 0);
	assert_int_equal(a.cnt.lost_estimated, 3 + 5 + 6);
	assert_int_equal(a.last_sample_ns, T0 + 85 * MS);
	close_and_parse(r, &a, t->path, &f);

	assert_int_equal(collect(&f, REC_TYPE_SAMPLE, smp, 16), 4);
	assert_int_equal(collect(&f, REC_TYPE_GAP, gap, 16), 6);
	assert_int_equal(rd_u32(smp[0] + 4), 2);
	assert_int_equal(rd_i64(smp[0] + 8), T0 + 15 * MS);
	assert_int_equal((int16_t)rd_u16(smp[0] + 18), -2);
	assert_int_equal(rd_u16(smp[1] + 22), REC_SAMPLE_RETRIED);
	assert_int_equal(rd_u32(smp[2] + 4), 7);
	assert_int_equal(rd_u16(smp[2] + 22), REC_SAMPLE_OVERWRITE);
	assert_int_equal(rd_u32(smp[3] + 4), 45);
	assert_int_equal(rd_u16(smp[3] + 22), REC_SAMPLE_TS_RECONSTRUCTED);
	/* GAP: count, t_start (last sample or start), t_end, seq_first, reason, flags. */
	assert_int_equal(rd_u32(gap[0] + 4), 2);
	assert_int_equal(rd_i64(gap[0] + 8), T0);
	assert_int_equal(rd_i64(gap[0] + 16), T0 + 12 * MS);
	assert_int_equal(rd_u32(gap[0] + 24), 0);
	assert_int_equal(rd_u16(gap[0] + 28), REC_GAP_HOST_STALL);
	assert_int_equal(rd_u16(gap[0] + 30), 0);
	assert_int_equal(rd_i64(gap[1] + 8), T0 + 20 * MS);
	assert_int_equal(rd_u32(gap[1] + 24), 4);
	assert_int_equal(rd_u16(gap[1] + 28), REC_GAP_OVERWRITE);
	assert_int_equal(rd_u16(gap[1] + 30), REC_GAP_ESTIMATED);
	assert_int_equal(rd_u32(gap[2] + 24), 8);
	assert_int_equal(rd_u32(gap[3] + 4), 32);
	assert_int_equal(rd_u32(gap[3] + 24), 13);
	assert_int_equal(rd_u16(gap[3] + 28), REC_GAP_FIFO_OVERFLOW);
	assert_int_equal(rd_u16(gap[3] + 30), 0);
	assert_int_equal(rd_u16(gap[4] + 28), 9);
	assert_int_equal(rd_u32(gap[5] + 24), 50);
	assert_int_equal(rd_i64(gap[5] + 8), T0 + 85 * MS);
	assert_identity(&f, &a);
	rd_free(&f);
}

static void test_start_resets(void **state)
{
	struct tmp *t = *state;
	const int16_t raw[3] = { 0 };
	struct rec *r = open_sync(t);
	struct rd_file f;
	struct acct a;

	acct_init(&a);
	acct_start(&a, T0);
	assert_int_equal(acct_sample(r, &a, raw, T0 + MS, 0), 0);
	assert_int_equal(acct_gap(r, &a, 3, T0 + 2 * MS, REC_GAP_READ_ERROR, REC_GAP_ESTIMATED), 0);
	a.cnt.read_errors = 7;
	acct_start(&a, T0 + NS_PER_SEC);
	assert_int_equal(a.next_seq, 0);
	assert_int_equal(a.cnt.recorded, 0);
	assert_int_equal(a.cnt.lost, 0);
	assert_int_equal(a.cnt.lost_estimated, 0);
	assert_int_equal(a.cnt.read_errors, 0);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_READ_ERROR], 0);
	assert_false(a.have_sample);
	assert_int_equal(a.last_sample_ns, T0 + NS_PER_SEC);
	assert_int_equal(a.backlog, 0);
	assert_false(a.failing);
	assert_false(a.silent);
	assert_int_equal(rec_close(r, NULL, REC_STOP_DURATION, T0 + 2 * NS_PER_SEC), 0);
	assert_int_equal(rd_parse(&f, t->path), 0);
	rd_free(&f);
}

/* Everything left in a pipe whose write end is closed, in a malloc'd buffer. */
static uint8_t *read_to_end(int fd, size_t *len)
{
	size_t cap = 1 << 20;
	uint8_t *buf = malloc(cap);
	ssize_t n = 1;

	*len = 0;
	while (buf && n > 0 && *len < cap) {
		n = read(fd, buf + *len, cap - *len);
		if (n > 0)
			*len += (size_t)n;
	}
	return buf;
}

/* Storage that does not keep up: a writer-thread recording on a 4 KiB pipe nobody reads, with a
 * queue that takes one flush at a time (as test_recorder.c test_queue_full). The writer takes
 * block 1 (samples 0..4095) and blocks in write(); block 2 fills and stays pending; from sample
 * 8192 on the recorder refuses SAMPLEs with -ENOBUFS. The accounting must take every refused
 * sample (and every refused GAP) into a WRITER_BACKLOG gap and keep the identity exact. The
 * storage moves again when the pipe grows to 1 MiB (which wakes the blocked writer), room for
 * the whole recording; it is read once the recorder has closed it. */
static void test_writer_backlog(void **state)
{
	struct tmp *t = *state;
	struct rec_opts o = { .queue_bytes = 1 };
	struct rec_header h = header(t);
	const int16_t raw[3] = { 4, 5, 6 };
	static const uint8_t *gap[2048];
	struct rd_file f;
	struct acct a;
	struct rec *r;
	uint8_t *data;
	size_t len;
	int pfd[2], err, ng, n_calls;
	uint32_t seq_refused, acc_first = 0, acc_count;
	bool found = false;
	int64_t tt = T0;

	assert_int_equal(pipe(pfd), 0);
	assert_true(fcntl(pfd[1], F_SETPIPE_SZ, 4096) >= 4096);
	r = rec_open_fd(pfd[1], "pipe", &h, &o, &err);
	assert_non_null(r);
	acct_init(&a);
	acct_start(&a, T0);
	for (uint32_t i = 0; i < 2 * REC_SAMPLE_BLOCK_MAX; i++)
		assert_int_equal(acct_sample(r, &a, raw, tt += 5 * MS, 0), 0);
	assert_int_equal(a.cnt.recorded, 2 * REC_SAMPLE_BLOCK_MAX);
	assert_int_equal(a.backlog, 0);

	/* Refused samples: not an error, not recorded, but numbered and lost to the backlog. */
	seq_refused = a.next_seq;
	for (int i = 0; i < 3; i++)
		assert_int_equal(acct_sample(r, &a, raw, tt += 5 * MS, 0), 0);
	assert_int_equal(a.cnt.recorded, 2 * REC_SAMPLE_BLOCK_MAX);
	assert_int_equal(a.next_seq, seq_refused + 3);
	assert_int_equal(a.backlog + a.cnt.lost_by_reason[REC_GAP_WRITER_BACKLOG], 3);
	assert_int_equal(a.cnt.lost, a.cnt.lost_by_reason[REC_GAP_WRITER_BACKLOG]);

	/* GAPs still fit in their own pending block; when that is full too, a refused GAP joins the
	 * backlog as well (count 2, so that its arrival there is visible). */
	n_calls = 0;
	do
		assert_int_equal(acct_gap(r, &a, 2, tt += 5 * MS, REC_GAP_HOST_STALL, 0), 0);
	while (++n_calls < 4096 && a.backlog == 0);
	assert_true(n_calls > 1 && n_calls < 4096);
	assert_int_equal(a.backlog, 2);
	acc_first = a.backlog_seq;
	/* More refused samples accumulate in the same backlog (its GAP cannot be written either). */
	for (int i = 0; i < 5; i++)
		assert_int_equal(acct_sample(r, &a, raw, tt += 5 * MS, 0), 0);
	assert_int_equal(acct_gap(r, &a, 4, tt += 5 * MS, REC_GAP_READ_ERROR, REC_GAP_ESTIMATED), 0);
	acc_count = 2 + 5 + 4;
	assert_int_equal(a.backlog, acc_count);
	assert_int_equal(a.backlog_seq, acc_first);
	assert_int_equal(a.next_seq, acc_first + acc_count);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_READ_ERROR], 0);
	assert_int_equal(a.cnt.recorded + a.cnt.lost + a.backlog, a.next_seq);
	assert_int_equal(rec_error(r), 0);

	/* The storage moves again: the next sample writes the backlog as one GAP first. */
	assert_true(fcntl(pfd[1], F_SETPIPE_SZ, 1 << 20) >= 1 << 20);
	assert_int_equal(rec_flush(r), 0);
	assert_int_equal(acct_sample(r, &a, raw, tt += 5 * MS, 0), 0);
	assert_int_equal(a.backlog, 0);
	assert_int_equal(a.cnt.recorded, 2 * REC_SAMPLE_BLOCK_MAX + 1);
	assert_int_equal(a.next_seq, acc_first + acc_count + 1);
	{
		const struct rec_end end = { .recorded = a.cnt.recorded, .lost = a.cnt.lost };

		assert_int_equal(rec_close(r, &end, REC_STOP_DURATION, tt + MS), 0);
	}
	data = read_to_end(pfd[0], &len);
	close(pfd[0]);
	assert_non_null(data);
	assert_true(len < 1 << 20);
	assert_int_equal(rd_parse_data(&f, data, len), 0);
	assert_string_equal(f.error, "");
	assert_int_equal(f.tail, 0);

	assert_identity(&f, &a);
	ng = collect(&f, REC_TYPE_GAP, gap, 2048);
	for (int i = 0; i < ng; i++) {
		if (rd_u32(gap[i] + 24) != acc_first)
			continue;
		found = true;
		assert_int_equal(rd_u32(gap[i] + 4), acc_count);
		assert_int_equal(rd_u16(gap[i] + 28), REC_GAP_WRITER_BACKLOG);
		assert_int_equal(rd_u16(gap[i] + 30), 0);
	}
	assert_true(found);
	/* The three refused samples and the accumulated backlog: WRITER_BACKLOG; the GAPs that were
	 * accepted keep their reason. */
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_WRITER_BACKLOG], 3 + acc_count);
	assert_int_equal(a.cnt.lost_by_reason[REC_GAP_HOST_STALL], 2 * (uint32_t)(n_calls - 1));
	rd_free(&f);
}

/* A transfer-failure episode: one "retrying" line at its first failure, one line of counts when
 * it ends ACCT_EPISODE_QUIET_NS after its last failure; a later failure starts a new one. */
static void test_failure_episode(void **state)
{
	struct tmp *t = *state;
	const uint8_t *ev[32];
	struct rec *r = open_sync(t);
	struct rd_file f;
	struct cap cap;
	struct acct a;
	int rc[8] = { 0 }, n_ev;
	bool failing_before_quiet, failing_after_quiet, failing_again;
	uint32_t fc, fr;

	acct_init(&a);
	acct_start(&a, T0);
	cap_start(&cap);
	rc[0] = acct_transfer_failed(r, &a, -EIO, T0 + 1 * MS);
	acct_transfer_ok(&a, T0 + 1 * MS, true);
	rc[1] = acct_transfer_failed(r, &a, -EIO, T0 + 2 * MS);
	rc[2] = acct_transfer_failed(r, &a, -EIO, T0 + 3 * MS); /* the retry failed too */
	rc[3] = acct_transfer_failed(r, &a, -EREMOTEIO, T0 + 500 * MS);
	acct_transfer_ok(&a, T0 + 500 * MS, true);
	acct_transfer_ok(&a, T0 + 510 * MS, false);
	fc = a.fail_count;
	fr = a.fail_retried;
	acct_check(&a, T0 + 500 * MS + ACCT_EPISODE_QUIET_NS - 1);
	failing_before_quiet = a.failing;
	acct_check(&a, T0 + 500 * MS + ACCT_EPISODE_QUIET_NS);
	failing_after_quiet = a.failing;
	acct_check(&a, T0 + 600 * MS + ACCT_EPISODE_QUIET_NS);
	rc[4] = acct_transfer_failed(r, &a, -ETIMEDOUT, T0 + 5 * NS_PER_SEC);
	failing_again = a.failing;
	cap_end(&cap);

	for (int i = 0; i < 5; i++)
		assert_int_equal(rc[i], 0);
	assert_int_equal(fc, 4);
	assert_int_equal(fr, 2);
	assert_true(failing_before_quiet);
	assert_false(failing_after_quiet);
	assert_true(failing_again);
	assert_int_equal(a.fail_count, 1);
	assert_int_equal(a.fail_err, -ETIMEDOUT);
	assert_int_equal(a.cnt.read_errors, 5);
	assert_int_equal(a.cnt.retries, 2);
	/* Two episodes: two "retrying" lines, the first naming the first error; one end line. */
	assert_int_equal(count_lines_with(cap.text, "; retrying"), 2);
	assert_non_null(strstr(cap.text, "imulogd: FXAS21002C at 0x21 on /dev/i2c-1: transfer failed: "
					 "Input/output error; retrying\n"));
	assert_non_null(strstr(cap.text, "transfer failed: Connection timed out; retrying\n"));
	assert_int_equal(count_lines_with(cap.text, "transfers work again"), 1);
	assert_non_null(strstr(cap.text, "transfers work again: 4 failed (EIO) over 0.499 s, 2 "
					 "succeeded on a retry\n"));
	assert_int_equal(count_lines_with(cap.text, "\n"), 3);

	close_and_parse(r, &a, t->path, &f);
	n_ev = collect(&f, REC_TYPE_EVENT, ev, 32);
	assert_int_equal(n_ev, 5); /* each failed transfer: a READ_ERROR EVENT (under the limit) */
	for (int i = 0; i < n_ev; i++) {
		assert_int_equal(rd_u16(ev[i] + 4), REC_EVENT_READ_ERROR);
		assert_int_equal(ev[i][1], 0);
	}
	assert_int_equal(rd_i64(ev[0] + 8), T0 + 1 * MS);
	assert_string_equal((const char *)ev[0] + 16, "EIO: Input/output error");
	assert_string_equal((const char *)ev[3] + 16, "EREMOTEIO: Remote I/O error");
	assert_int_equal(rd_i64(ev[4] + 8), T0 + 5 * NS_PER_SEC);
	rd_free(&f);
}

/* READ_ERROR EVENTs: at most 10 per 10 s per sensor; every failure is counted regardless. */
static void test_read_error_event_rate_limit(void **state)
{
	struct tmp *t = *state;
	const uint8_t *ev[64];
	struct rec *r = open_sync(t);
	struct rd_file f;
	struct cap cap;
	struct acct a;
	int bad = 0, n_ev;

	acct_init(&a);
	acct_start(&a, T0);
	cap_start(&cap);
	for (int i = 0; i < 50; i++) /* 50 failures within 0.5 s */
		bad += acct_transfer_failed(r, &a, -EIO, T0 + i * 10 * MS) != 0;
	/* 9.99 s after the window opened: still suppressed. */
	bad += acct_transfer_failed(r, &a, -EIO, T0 + 9990 * MS) != 0;
	/* 10 s after: a new window. */
	for (int i = 0; i < 12; i++)
		bad += acct_transfer_failed(r, &a, -EIO, T0 + 10 * NS_PER_SEC + i * MS) != 0;
	cap_end(&cap);

	assert_int_equal(bad, 0);
	assert_int_equal(a.cnt.read_errors, 63);
	/* No acct_check ran in between, so it is all one episode: one log line. */
	assert_int_equal(count_lines_with(cap.text, "; retrying"), 1);
	close_and_parse(r, &a, t->path, &f);
	n_ev = collect(&f, REC_TYPE_EVENT, ev, 64);
	assert_int_equal(n_ev, 20);
	assert_int_equal(rd_i64(ev[9] + 8), T0 + 90 * MS);
	assert_int_equal(rd_i64(ev[10] + 8), T0 + 10 * NS_PER_SEC);
	assert_int_equal(rd_i64(ev[19] + 8), T0 + 10 * NS_PER_SEC + 9 * MS);
	rd_free(&f);
}

/* No SAMPLE and no GAP for ACCT_SILENT_NS: one warning (not repeated), a notice when data comes
 * back; ever_silent stays set for the exit status. */
static void test_silence(void **state)
{
	struct tmp *t = *state;
	const int16_t raw[3] = { 0 };
	struct rec *r = open_sync(t);
	struct rd_file f;
	struct cap cap;
	struct acct a;
	bool s_early, s_at, s_after_sample, s_late, s_after_gap, s_kept;
	int rc = 0;

	acct_init(&a);
	acct_start(&a, T0);
	cap_start(&cap);
	acct_check(&a, T0 + ACCT_SILENT_NS - 1);
	s_early = a.silent;
	acct_check(&a, T0 + ACCT_SILENT_NS);
	s_at = a.silent;
	acct_check(&a, T0 + ACCT_SILENT_NS + NS_PER_SEC); /* no second warning */
	rc |= acct_sample(r, &a, raw, T0 + 3500 * MS, 0);
	s_after_sample = a.silent;
	acct_check(&a, T0 + 3500 * MS + ACCT_SILENT_NS - 1); /* measured from the sample */
	s_kept = a.silent;
	acct_check(&a, T0 + 3500 * MS + ACCT_SILENT_NS + 500 * MS);
	s_late = a.silent;
	rc |= acct_gap(r, &a, 3, T0 + 6 * NS_PER_SEC, REC_GAP_UNPLUG, REC_GAP_ESTIMATED); /* progress */
	s_after_gap = a.silent;
	cap_end(&cap);

	assert_int_equal(rc, 0);
	assert_false(s_early);
	assert_true(s_at);
	assert_false(s_after_sample);
	assert_false(s_kept);
	assert_true(s_late);
	assert_false(s_after_gap);
	assert_true(a.ever_silent);
	assert_int_equal(a.last_progress_ns, T0 + 6 * NS_PER_SEC);
	assert_int_equal(count_lines_with(cap.text, "no data for"), 2);
	assert_non_null(strstr(cap.text, "imulogd: warning: FXAS21002C at 0x21 on /dev/i2c-1: no data "
					 "for 2.0 s\n"));
	assert_non_null(strstr(cap.text, "no data for 2.5 s\n"));
	assert_int_equal(count_lines_with(cap.text, "data again"), 2);
	close_and_parse(r, &a, t->path, &f);
	assert_identity(&f, &a);
	rd_free(&f);
}

/* acct_event: an EVENT record for this sensor; the log line unless quiet, except for the chip
 * lost / re-initialised events, which are always logged. */
static void test_event(void **state)
{
	struct tmp *t = *state;
	const uint8_t *ev[8];
	struct rec *r = open_sync(t);
	struct rd_file f;
	struct cap cap;
	struct acct a;
	int rc = 0;

	acct_init(&a);
	acct_start(&a, T0);
	cap_start(&cap);
	rc |= acct_event(r, &a, REC_EVENT_STATUS, T0 + MS, true, "quiet status");
	rc |= acct_event(r, &a, REC_EVENT_STATUS, T0 + 2 * MS, false, "loud status");
	rc |= acct_event(r, &a, REC_EVENT_CHIP_REINIT, T0 + 3 * MS, true, "re-initialised");
	rc |= acct_event(r, &a, REC_EVENT_CHIP_LOST, T0 + 4 * MS, true, "not answering");
	cap_end(&cap);

	assert_int_equal(rc, 0);
	assert_null(strstr(cap.text, "quiet status"));
	assert_non_null(strstr(cap.text, "imulogd: FXAS21002C at 0x21 on /dev/i2c-1: loud status\n"));
	assert_non_null(strstr(cap.text, ": re-initialised\n"));
	assert_non_null(strstr(cap.text, ": not answering\n"));
	close_and_parse(r, &a, t->path, &f);
	assert_int_equal(collect(&f, REC_TYPE_EVENT, ev, 8), 4);
	assert_int_equal(rd_u16(ev[0] + 4), REC_EVENT_STATUS);
	assert_string_equal((const char *)ev[0] + 16, "quiet status");
	assert_int_equal(rd_u16(ev[2] + 4), REC_EVENT_CHIP_REINIT);
	assert_int_equal(rd_u16(ev[3] + 4), REC_EVENT_CHIP_LOST);
	assert_int_equal(rd_i64(ev[3] + 8), T0 + 4 * MS);
	rd_free(&f);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_seq_and_gaps, setup, teardown),
		cmocka_unit_test_setup_teardown(test_start_resets, setup, teardown),
		cmocka_unit_test_setup_teardown(test_writer_backlog, setup, teardown),
		cmocka_unit_test_setup_teardown(test_failure_episode, setup, teardown),
		cmocka_unit_test_setup_teardown(test_read_error_event_rate_limit, setup, teardown),
		cmocka_unit_test_setup_teardown(test_silence, setup, teardown),
		cmocka_unit_test_setup_teardown(test_event, setup, teardown),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
