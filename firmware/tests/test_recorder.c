/* test_recorder.c - the recorder writes a file; an independent parser (imlog_reader.h) reads it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "imlog_reader.h"
#include "outpath.h"
#include "recorder.h"
#include "tmpdir.h"

#define T0 1000000000000LL /* an arbitrary CLOCK_MONOTONIC start */
#define FILE_ID 0x1122334455667788ULL
#define FILE_ID2 0x99AABBCCDDEEFF00ULL

static const struct rec_opts sync_opts = { .no_thread = true };

static int setup(void **state)
{
	return tmpdir_setup(state, "rec.imlog");
}

static int teardown(void **state)
{
	return tmpdir_teardown(state);
}

static void make_sensors(struct rec_sensor s[2])
{
	memset(s, 0, 2 * sizeof(*s));
	s[0].info.chip = "FXAS21002C";
	s[0].info.kind = SENSOR_KIND_GYRO;
	s[0].info.who_am_i = 0xD7;
	s[0].info.raw_bits = 16;
	s[0].info.odr_hz = 200.0;
	s[0].info.full_scale = 250 * M_PI / 180;
	s[0].info.scale = 7.8125e-3 * M_PI / 180;
	s[0].info.unit = "rad/s";
	strcpy(s[0].info.range_label, "250dps");
	s[0].info.oversampling = "none";
	s[0].info.has_temp = true;
	s[0].info.temp_scale = 1.0;
	s[0].info.n_config_regs = 5;
	{
		const uint8_t regs[5][2] = { { 0x0D, 0x03 }, { 0x15, 0 }, { 0x09, 0 }, { 0x14, 0 }, { 0x13, 0x0A } };
		memcpy(s[0].info.config_regs, regs, sizeof(regs));
	}
	s[0].i2c_bus = 1;
	s[0].i2c_addr = 0x21;
	s[0].acq_mode = REC_ACQ_FIFO;
	s[0].fifo_watermark = 25;
	s[0].int_wired = true;
	s[0].poll_period_ns = 0;
	s[0].ts_error_bound_ns = 40000;
	s[1].info.chip = "MMA8451Q";
	s[1].info.kind = SENSOR_KIND_ACCEL;
	s[1].info.who_am_i = 0x1A;
	s[1].info.raw_bits = 14;
	s[1].info.odr_hz = 200.0;
	s[1].info.full_scale = 2 * 9.80665;
	s[1].info.scale = 9.80665 / 4096;
	s[1].info.unit = "m/s^2";
	strcpy(s[1].info.range_label, "2g");
	s[1].info.oversampling = "high-res+lnoise";
	s[1].i2c_bus = 1;
	s[1].i2c_addr = 0x1D;
	s[1].acq_mode = REC_ACQ_TIMER;
	s[1].poll_period_ns = 2500000;
	s[1].ts_error_bound_ns = 1300000;
}

static struct rec *open_rec_opts(const char *path, unsigned int n, struct rec_sensor *s,
				 const struct rec_opts *o)
{
	struct rec_header h = { .t0_real_ns = 1700000000123456789LL, .t0_mono_ns = T0,
				.hostname = "benchhost", .daemon_version = "imulogd 0.1.0",
				.n_sensors = n, .sensors = s, .file_id = FILE_ID,
				.recording_id = FILE_ID, .segment_index = 0 };
	int err = 1;
	struct rec *r = rec_open(path, &h, o, &err);

	assert_non_null(r);
	assert_int_equal(err, 0);
	return r;
}

/* The default options: the writer thread. */
static struct rec *open_rec(const char *path, unsigned int n, struct rec_sensor *s)
{
	return open_rec_opts(path, n, s, NULL);
}

static const struct rec_end zero_ends[2];

static void test_header(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	struct rd_file f;
	const uint8_t *d;

	make_sensors(s);
	assert_int_equal(rec_close(open_rec(t->path, 2, s), zero_ends, REC_STOP_SIGINT, T0 + 5), 0);
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_string_equal(f.error, "");
	assert_int_equal(f.header_len, 480); /* 144 + 2*152 + 24 + 4 = 476, padded to 8 */
	assert_int_equal(f.n_sensors, 2);
	assert_int_equal(f.desc_len, 152);
	assert_int_equal(f.minor, 1);
	assert_true(f.file_id == FILE_ID);
	assert_true(f.recording_id == FILE_ID);
	assert_int_equal(f.segment_index, 0);
	assert_int_equal(rd_i64(f.data + 24), 1700000000123456789LL);
	assert_int_equal(rd_i64(f.data + 32), T0);
	assert_string_equal((const char *)f.data + 40, "benchhost");
	assert_string_equal((const char *)f.data + 104, "imulogd 0.1.0");
	d = rd_desc(&f, 0);
	assert_int_equal(d[0], 0);
	assert_int_equal(d[1], 1);
	assert_int_equal(d[2], 3);
	assert_int_equal(d[3], 0xD7);
	assert_memory_equal(d + 4, "FXAS21002C\0\0\0\0\0\0", 16);
	assert_int_equal(rd_u16(d + 20), 1);
	assert_int_equal(d[22], 0x21);
	assert_int_equal(d[23], 16);
	assert_true(rd_f64(d + 24) == 200.0);
	assert_true(fabs(rd_f64(d + 32) - 4.363323) < 1e-6);
	assert_true(rd_f64(d + 40) == 7.8125e-3 * M_PI / 180);
	assert_string_equal((const char *)d + 48, "rad/s");
	assert_string_equal((const char *)d + 64, "250dps");
	assert_string_equal((const char *)d + 80, "none");
	assert_memory_equal(d + 96, "XYZ\0", 4);
	assert_int_equal((int8_t)d[100], 1);
	assert_int_equal((int8_t)d[101], 1);
	assert_int_equal((int8_t)d[102], 1);
	assert_int_equal(d[103], 1);
	assert_true(rd_f64(d + 104) == 1.0);
	assert_memory_equal(d + 112, "\x0D\x03\x15\x00\x09\x00\x14\x00\x13\x0A\x00\x00\x00\x00\x00\x00", 16);
	/* 1.1 descriptor fields */
	assert_int_equal(d[128], REC_ACQ_FIFO);
	assert_int_equal(d[129], 25);
	assert_int_equal(d[130], 1);
	assert_memory_equal(d + 131, "\0\0\0\0\0", 5);
	assert_int_equal(rd_i64(d + 136), 0);
	assert_int_equal(rd_i64(d + 144), 40000);
	d = rd_desc(&f, 1);
	assert_int_equal(d[128], REC_ACQ_TIMER);
	assert_int_equal(d[129], 0);
	assert_int_equal(d[130], 0);
	assert_int_equal(rd_i64(d + 136), 2500000);
	assert_int_equal(rd_i64(d + 144), 1300000);
	assert_int_equal(d[0], 1);
	assert_int_equal(d[1], 2);
	assert_int_equal(d[3], 0x1A);
	assert_int_equal(d[22], 0x1D);
	assert_int_equal(d[23], 14);
	assert_string_equal((const char *)d + 48, "m/s^2");
	assert_string_equal((const char *)d + 80, "high-res+lnoise");
	assert_int_equal(d[103], 0);
	assert_true(rd_f64(d + 104) == 0.0);
	/* Closed with nothing recorded: exactly one END block, one record per sensor, tagged. */
	assert_int_equal(f.n_blocks, 1);
	assert_int_equal(rd_u32(f.data + f.blocks[0].offset + 24), (uint32_t)FILE_ID);
	assert_int_equal(f.blocks[0].type, REC_TYPE_END);
	assert_int_equal(f.blocks[0].n, 2);
	assert_int_equal(rd_u16(rd_record(&f.blocks[0], 1) + 28), REC_STOP_SIGINT);
	rd_free(&f);
}

static void test_header_single_sensor_and_hostname(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	struct rec_header h;
	struct rd_file f;
	char host[65] = "";
	struct rec *r;
	int err;

	make_sensors(s);
	h = (struct rec_header){ .t0_real_ns = 1, .t0_mono_ns = 2, .hostname = NULL,
				 .daemon_version = "imulogd 0.1.0", .n_sensors = 1, .sensors = s };
	r = rec_open(t->path, &h, &sync_opts, &err);
	assert_non_null(r);
	assert_int_equal(rec_bytes_written(r), 328);
	assert_int_equal(rec_close(r, NULL, 0, 3), 0);
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_int_equal(f.header_len, 328); /* 144 + 152 + 24 + 4 = 324, padded (format.md §5) */
	gethostname(host, sizeof(host) - 1);
	assert_memory_equal(f.data + 40, host, strlen(host));
	assert_int_equal(f.n_blocks, 0);
	rd_free(&f);
}

/* One of each record type (the same calls for the threaded and the synchronous writer). */
static void write_one_of_each(const char *path, const struct rec_opts *o)
{
	struct rec_sensor s[2];
	struct rec_end ends[2] = { { 2, 3, 4, 1 }, { 1, 0, 0, 0 } };
	const int16_t raw0[3] = { -32768, 32767, -1 }, raw1[3] = { -8192, 8191, 4096 };
	char longtext[80];
	struct rec *r;

	make_sensors(s);
	r = open_rec_opts(path, 2, s, o);
	memset(longtext, 'x', sizeof(longtext));
	longtext[79] = '\0';
	assert_int_equal(rec_event(r, 0xFF, REC_EVENT_START, T0 + 1, "timer mode"), 0);
	assert_int_equal(rec_sample(r, 0, 0, T0 + 10, raw0, 0), 0);
	assert_int_equal(rec_sample(r, 1, 0, T0 + 11, raw1, REC_SAMPLE_RETRIED), 0);
	assert_int_equal(rec_gap(r, 0, 3, T0 + 10, T0 + 30, 1, REC_GAP_OVERWRITE, REC_GAP_ESTIMATED), 0);
	assert_int_equal(rec_sample(r, 0, 4, T0 + 30, raw0, REC_SAMPLE_OVERWRITE), 0);
	assert_int_equal(rec_drain(r, 0, 4, 25, 26, REC_DRAIN_OVERFLOW | REC_DRAIN_EDGE, T0 + 31,
				   T0 + 35, T0 + 29), 0);
	assert_int_equal(rec_temp(r, 0, -25, T0 + 40), 0);
	assert_int_equal(rec_event(r, 0, REC_EVENT_READ_ERROR, T0 + 50, longtext), 0);
	assert_int_equal(rec_close(r, ends, REC_STOP_SIGTERM, T0 + 99), 0);
}

static void test_records_and_end(void **state)
{
	struct tmp *t = *state;
	struct rd_file f;
	const uint8_t *p;
	char longtext[80];

	memset(longtext, 'x', sizeof(longtext));
	write_one_of_each(t->path, NULL);
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_string_equal(f.error, "");
	assert_int_equal(f.tail, 0);
	/* Flush order EVENT, GAP, DRAIN, SAMPLE, TEMP, then END. */
	assert_int_equal(f.n_blocks, 6);
	assert_int_equal(f.blocks[0].type, REC_TYPE_EVENT);
	assert_int_equal(f.blocks[1].type, REC_TYPE_GAP);
	assert_int_equal(f.blocks[2].type, REC_TYPE_DRAIN);
	assert_int_equal(f.blocks[3].type, REC_TYPE_SAMPLE);
	assert_int_equal(f.blocks[4].type, REC_TYPE_TEMP);
	assert_int_equal(f.blocks[5].type, REC_TYPE_END);
	for (int i = 0; i < 6; i++) {
		assert_int_equal(f.blocks[i].seq, i);
		assert_int_equal(rd_u32(f.data + f.blocks[i].offset + 24), (uint32_t)FILE_ID);
	}

	/* EVENT */
	assert_int_equal(f.blocks[0].len, 64);
	assert_int_equal(f.blocks[0].n, 2);
	p = rd_record(&f.blocks[0], 0);
	assert_int_equal(p[1], 0xFF);
	assert_int_equal(rd_u16(p + 4), REC_EVENT_START);
	assert_int_equal(rd_i64(p + 8), T0 + 1);
	assert_string_equal((const char *)p + 16, "timer mode");
	p = rd_record(&f.blocks[0], 1);
	assert_int_equal(rd_u16(p + 4), REC_EVENT_READ_ERROR);
	assert_memory_equal(p + 16, longtext, 48); /* truncated to the 48-byte field */

	/* GAP */
	assert_int_equal(f.blocks[1].len, 32);
	p = rd_record(&f.blocks[1], 0);
	assert_int_equal(p[1], 0);
	assert_int_equal(rd_u32(p + 4), 3);
	assert_int_equal(rd_i64(p + 8), T0 + 10);
	assert_int_equal(rd_i64(p + 16), T0 + 30);
	assert_int_equal(rd_u32(p + 24), 1);
	assert_int_equal(rd_u16(p + 28), REC_GAP_OVERWRITE);
	assert_int_equal(rd_u16(p + 30), REC_GAP_ESTIMATED);

	/* DRAIN */
	assert_int_equal(f.blocks[2].len, 40);
	assert_int_equal(f.blocks[2].n, 1);
	p = rd_record(&f.blocks[2], 0);
	assert_int_equal(p[0], REC_TYPE_DRAIN);
	assert_int_equal(p[1], 0);
	assert_int_equal(rd_u32(p + 4), 4);
	assert_int_equal(rd_u16(p + 8), 25);
	assert_int_equal(p[10], 26);
	assert_int_equal(p[11], REC_DRAIN_OVERFLOW | REC_DRAIN_EDGE);
	assert_int_equal(rd_u32(p + 12), 0);
	assert_int_equal(rd_i64(p + 16), T0 + 31);
	assert_int_equal(rd_i64(p + 24), T0 + 35);
	assert_int_equal(rd_i64(p + 32), T0 + 29);

	/* SAMPLE */
	assert_int_equal(f.blocks[3].len, 24);
	assert_int_equal(f.blocks[3].n, 3);
	p = rd_record(&f.blocks[3], 0);
	assert_int_equal(p[1], 0);
	assert_int_equal(rd_u32(p + 4), 0);
	assert_int_equal(rd_i64(p + 8), T0 + 10);
	assert_int_equal((int16_t)rd_u16(p + 16), -32768);
	assert_int_equal((int16_t)rd_u16(p + 18), 32767);
	assert_int_equal((int16_t)rd_u16(p + 20), -1);
	assert_int_equal(rd_u16(p + 22), 0);
	p = rd_record(&f.blocks[3], 1);
	assert_int_equal(p[1], 1);
	assert_int_equal((int16_t)rd_u16(p + 16), -8192);
	assert_int_equal((int16_t)rd_u16(p + 18), 8191);
	assert_int_equal(rd_u16(p + 22), REC_SAMPLE_RETRIED);
	p = rd_record(&f.blocks[3], 2);
	assert_int_equal(rd_u32(p + 4), 4); /* 1 + 3 lost: seq continues after the gap */
	assert_int_equal(rd_u16(p + 22), REC_SAMPLE_OVERWRITE);

	/* TEMP */
	assert_int_equal(f.blocks[4].len, 16);
	p = rd_record(&f.blocks[4], 0);
	assert_int_equal((int16_t)rd_u16(p + 4), -25);
	assert_int_equal(rd_u16(p + 6), 0);
	assert_int_equal(rd_i64(p + 8), T0 + 40);

	/* END */
	assert_int_equal(f.blocks[5].len, 32);
	assert_int_equal(f.blocks[5].n, 2);
	p = rd_record(&f.blocks[5], 0);
	assert_int_equal(p[1], 0);
	assert_int_equal(rd_u32(p + 4), 2);
	assert_int_equal(rd_u32(p + 8), 3);
	assert_int_equal(rd_u32(p + 12), 4);
	assert_int_equal(rd_i64(p + 16), T0 + 99);
	assert_int_equal(rd_u32(p + 24), 1);
	assert_int_equal(rd_u16(p + 28), REC_STOP_SIGTERM);
	p = rd_record(&f.blocks[5], 1);
	assert_int_equal(p[1], 1);
	assert_int_equal(rd_u32(p + 4), 1);
	rd_free(&f);
}

/* The writer thread changes when bytes are written, never which bytes. */
static void test_threaded_writes_the_same_bytes(void **state)
{
	struct tmp *t = *state;
	char path2[PATH_MAX + 8];
	struct rd_file a, b;

	snprintf(path2, sizeof(path2), "%s.sync", t->path);
	write_one_of_each(t->path, NULL);
	write_one_of_each(path2, &sync_opts);
	assert_int_equal(rd_parse(&a, t->path), 0);
	assert_int_equal(rd_parse(&b, path2), 0);
	assert_int_equal(a.size, b.size);
	assert_memory_equal(a.data, b.data, a.size);
	rd_free(&a);
	rd_free(&b);
	unlink(path2);
}

static void test_gap_flushed_before_sample(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	const int16_t raw[3] = { 1, 2, 3 };
	struct rd_file f;
	struct rec *r;

	make_sensors(s);
	r = open_rec(t->path, 1, s);
	assert_int_equal(rec_sample(r, 0, 0, T0 + 1, raw, 0), 0);
	assert_int_equal(rec_sample(r, 0, 1, T0 + 2, raw, 0), 0);
	assert_int_equal(rec_gap(r, 0, 5, T0 + 2, T0 + 40, 2, REC_GAP_READ_ERROR, 0), 0);
	assert_int_equal(rec_sample(r, 0, 7, T0 + 40, raw, 0), 0);
	assert_int_equal(rec_flush(r), 0);
	assert_int_equal(rec_blocks_written(r), 2);
	assert_int_equal(rec_close(r, zero_ends, 0, T0 + 50), 0);
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_int_equal(f.n_blocks, 3);
	assert_int_equal(f.blocks[0].type, REC_TYPE_GAP);
	assert_int_equal(f.blocks[1].type, REC_TYPE_SAMPLE);
	assert_int_equal(f.blocks[1].n, 3);
	assert_int_equal(f.blocks[2].type, REC_TYPE_END);
	rd_free(&f);
}

static void test_sample_block_flushed_at_4096(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	const int16_t raw[3] = { 0, 0, 0 };
	struct rd_file f;
	struct rec *r;

	make_sensors(s);
	r = open_rec(t->path, 1, s);
	assert_int_equal(rec_temp(r, 0, 20, T0), 0);
	for (uint32_t i = 0; i < 4095; i++)
		assert_int_equal(rec_sample(r, 0, i, T0 + i, raw, 0), 0);
	assert_int_equal(rec_blocks_written(r), 0);
	assert_int_equal(rec_sample(r, 0, 4095, T0 + 4095, raw, 0), 0);
	/* The 4096th record flushes the SAMPLE block and, with it, the pending TEMP block. */
	assert_int_equal(rec_blocks_written(r), 2);
	assert_int_equal(rec_sample(r, 0, 4096, T0 + 4096, raw, 0), 0);
	assert_int_equal(rec_close(r, zero_ends, 0, T0 + 5000), 0);
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_string_equal(f.error, "");
	assert_int_equal(f.n_blocks, 4);
	assert_int_equal(f.blocks[0].type, REC_TYPE_SAMPLE);
	assert_int_equal(f.blocks[0].n, 4096);
	assert_int_equal(f.blocks[1].type, REC_TYPE_TEMP);
	assert_int_equal(f.blocks[2].type, REC_TYPE_SAMPLE);
	assert_int_equal(f.blocks[2].n, 1);
	assert_int_equal(rd_u32(rd_record(&f.blocks[2], 0) + 4), 4096);
	for (uint32_t i = 0; i < 4096; i++)
		assert_int_equal(rd_u32(rd_record(&f.blocks[0], i) + 4), i);
	assert_int_equal(f.blocks[3].type, REC_TYPE_END);
	rd_free(&f);
}

/* Pending blocks go out at each fsync tick (one hand-over with the fsync). */
static void test_flush_at_the_fsync_tick(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	const int16_t raw[3] = { 0, 0, 0 };
	struct rec *r;

	make_sensors(s);
	r = open_rec(t->path, 1, s); /* fsync interval 1 s from T0 */
	assert_int_equal(rec_sample(r, 0, 0, T0 + 600000000, raw, 0), 0);
	assert_int_equal(rec_tick(r, T0 + 999999999), 0);
	assert_int_equal(rec_blocks_written(r), 0);
	assert_int_equal(rec_tick(r, T0 + 1000000000), 0); /* 0.4 s old, but the tick is due */
	assert_int_equal(rec_blocks_written(r), 1);
	/* An EVENT alone (no samples, e.g. every read failing) goes out by the same rule. */
	assert_int_equal(rec_event(r, 0, REC_EVENT_READ_ERROR, T0 + 1500000000, "EIO"), 0);
	assert_int_equal(rec_tick(r, T0 + 1999999999), 0);
	assert_int_equal(rec_blocks_written(r), 1);
	assert_int_equal(rec_tick(r, T0 + 2000000000), 0);
	assert_int_equal(rec_blocks_written(r), 2);
	assert_int_equal(rec_close(r, zero_ends, 0, T0 + 3 * 1000000000LL), 0);
}

/* With a long fsync interval, a block is still completed 1 s after its first record. */
static void test_time_based_flush(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	const int16_t raw[3] = { 0, 0, 0 };
	const struct rec_opts o = { .fsync_interval_ns = 10 * 1000000000LL };
	struct rec *r;

	make_sensors(s);
	r = open_rec_opts(t->path, 1, s, &o);
	assert_int_equal(rec_sample(r, 0, 0, T0 + 1000, raw, 0), 0);
	assert_int_equal(rec_tick(r, T0 + 1000 + 999999999), 0);
	assert_int_equal(rec_blocks_written(r), 0);
	assert_int_equal(rec_tick(r, T0 + 1000 + 1000000000), 0);
	assert_int_equal(rec_blocks_written(r), 1);
	assert_int_equal(rec_event(r, 0, REC_EVENT_READ_ERROR, T0 + 2 * 1000000000LL, "EIO"), 0);
	assert_int_equal(rec_tick(r, T0 + 3 * 1000000000LL - 1), 0);
	assert_int_equal(rec_blocks_written(r), 1);
	assert_int_equal(rec_tick(r, T0 + 3 * 1000000000LL), 0);
	assert_int_equal(rec_blocks_written(r), 2);
	assert_int_equal(rec_close(r, zero_ends, 0, T0 + 4 * 1000000000LL), 0);
}

static void test_dev_full_at_open(void **state)
{
	struct rec_sensor s[2];
	struct rec_header h;
	int fd, err = 0;

	(void)state;
	make_sensors(s);
	h = (struct rec_header){ .t0_real_ns = 1, .t0_mono_ns = 2, .hostname = "h",
				 .daemon_version = "imulogd", .n_sensors = 2, .sensors = s };
	fd = open("/dev/full", O_WRONLY);
	assert_true(fd >= 0);
	assert_null(rec_open_fd(fd, "/dev/full", &h, NULL, &err)); /* writer thread */
	assert_int_equal(err, -ENOSPC);
	fd = open("/dev/full", O_WRONLY);
	assert_true(fd >= 0);
	assert_null(rec_open_fd(fd, "/dev/full", &h, &sync_opts, &err));
	assert_int_equal(err, -ENOSPC);
}

static void test_disk_full_during_run(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	struct rec_header h;
	const int16_t raw[3] = { 7, 8, 9 };
	struct rd_file f;
	struct rec *r;
	int fd, full, err = 0;

	make_sensors(s);
	h = (struct rec_header){ .t0_real_ns = 1, .t0_mono_ns = T0, .hostname = "h",
				 .daemon_version = "imulogd", .n_sensors = 1, .sensors = s };
	fd = open(t->path, O_WRONLY | O_CREAT | O_EXCL, 0644);
	assert_true(fd >= 0);
	r = rec_open_fd(fd, t->path, &h, NULL, &err);
	assert_non_null(r);
	assert_int_equal(rec_sample(r, 0, 0, T0 + 1, raw, 0), 0);
	assert_int_equal(rec_flush(r), 0); /* one good block on disk */
	/* Fault injection at fd level: the recorder's fd now refers to /dev/full. */
	full = open("/dev/full", O_WRONLY);
	assert_true(full >= 0);
	assert_int_equal(dup2(full, fd), fd);
	close(full);
	assert_int_equal(rec_sample(r, 0, 1, T0 + 2, raw, 0), 0); /* queued only */
	assert_int_equal(rec_flush(r), -ENOSPC);
	assert_int_equal(rec_error(r), -ENOSPC);
	assert_int_equal(rec_sample(r, 0, 2, T0 + 3, raw, 0), -ENOSPC); /* sticky */
	assert_int_equal(rec_tick(r, T0 + 10 * 1000000000LL), -ENOSPC);
	assert_int_equal(rec_close(r, zero_ends, REC_STOP_IO_ERROR, T0 + 4), -ENOSPC);
	/* What was written before the failure is still a valid recording. */
	assert_int_equal(rd_parse(&f, t->path), 0);
	assert_int_equal(f.n_blocks, 1);
	assert_int_equal(f.blocks[0].type, REC_TYPE_SAMPLE);
	rd_free(&f);
}

static void test_refuses_to_overwrite(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	struct rec_header h;
	struct stat st;
	FILE *fp;
	int err = 0;

	make_sensors(s);
	fp = fopen(t->path, "w");
	fputs("precious", fp);
	fclose(fp);
	h = (struct rec_header){ .n_sensors = 1, .sensors = s, .daemon_version = "imulogd" };
	assert_null(rec_open(t->path, &h, NULL, &err));
	assert_int_equal(err, -EEXIST);
	assert_int_equal(stat(t->path, &st), 0);
	assert_int_equal(st.st_size, 8);
}

static void test_outpath(void **state)
{
	struct tmp *t = *state;
	char buf[PATH_MAX], want[PATH_MAX], slash[128], missing[160];
	bool dir;

	/* 2023-11-14T22:13:20Z */
	assert_int_equal(outpath_resolve(t->dir, 1700000000LL * 1000000000LL + 5, 0, buf,
					 sizeof(buf), &dir), 0);
	snprintf(want, sizeof(want), "%s/imulog-20231114T221320Z.imlog", t->dir);
	assert_string_equal(buf, want);
	assert_true(dir);
	snprintf(slash, sizeof(slash), "%s/", t->dir);
	assert_int_equal(outpath_resolve(slash, 1700000000LL * 1000000000LL, 0, buf, sizeof(buf),
					 &dir), 0);
	assert_string_equal(buf, want);
	/* a second start in the same second: the next name */
	assert_int_equal(outpath_resolve(slash, 1700000000LL * 1000000000LL, 2, buf, sizeof(buf),
					 &dir), 0);
	snprintf(want, sizeof(want), "%s/imulog-20231114T221320Z-2.imlog", t->dir);
	assert_string_equal(buf, want);
	assert_int_equal(outpath_resolve(t->path, 0, 0, buf, sizeof(buf), &dir), 0);
	assert_string_equal(buf, t->path);
	assert_false(dir);
	assert_int_equal(outpath_resolve(t->dir, 0, 0, buf, 10, &dir), -ENAMETOOLONG);
	/* a directory meant (trailing '/') that does not exist; a file in a missing folder */
	snprintf(missing, sizeof(missing), "%s/nope/", t->dir);
	assert_int_equal(outpath_resolve(missing, 0, 0, buf, sizeof(buf), &dir), -ENOTDIR);
	snprintf(missing, sizeof(missing), "%s/nope/x.imlog", t->dir);
	assert_int_equal(outpath_resolve(missing, 0, 0, buf, sizeof(buf), &dir), -ENOENT);
	assert_int_equal(outpath_resolve("x.imlog", 0, 0, buf, sizeof(buf), &dir), 0);
}

static void test_open_leaves_no_empty_file(void **state)
{
	struct tmp *t = *state;
	struct rec_header h = { 0 }; /* n_sensors 0: the header cannot be written */
	struct stat st;
	int err;

	assert_null(rec_open(t->path, &h, NULL, &err));
	assert_int_equal(err, -EINVAL);
	assert_int_equal(stat(t->path, &st), -1); /* nothing left behind to block the next start */
	/* a symlink planted at the name is not followed */
	assert_int_equal(symlink("/tmp/imulog-no-such-target", t->path), 0);
	h.n_sensors = 1;
	assert_null(rec_open(t->path, &h, NULL, &err));
	assert_true(err == -EEXIST || err == -ELOOP);
	unlink(t->path);
}

static void test_open_refuses_negative_times(void **state)
{
	struct tmp *t = *state;
	struct rec_sensor s[2];
	struct rec_header h;
	int err = 0;

	make_sensors(s);
	h = (struct rec_header){ .n_sensors = 2, .sensors = s, .daemon_version = "imulogd" };
	s[1].ts_error_bound_ns = -1; /* the reader would refuse the file (format.md §2 rule 8) */
	assert_null(rec_open(t->path, &h, NULL, &err));
	assert_int_equal(err, -EINVAL);
	s[1].ts_error_bound_ns = 0;
	s[0].poll_period_ns = -5;
	assert_null(rec_open(t->path, &h, NULL, &err));
	assert_int_equal(err, -EINVAL);
}

/* Rotation: segment 0 ends with END(ROTATED) and the totals so far; segment 1 has the same
 * recording_id, segment_index 1, a new file_id and tag, block_seq from 0, and the sample seqs
 * continue. A name that exists is refused and the recording goes on in the current file. */
static void rotate_in(const char *dir, const struct rec_opts *o)
{
	char p0[PATH_MAX], p1[PATH_MAX];
	struct rec_sensor s[2];
	struct rec_end ends[1] = { { 10, 0, 0, 0 } };
	const int16_t raw[3] = { 1, 2, 3 };
	struct rd_file f;
	struct rec *r;
	uint64_t before;
	int fd;

	snprintf(p0, sizeof(p0), "%s/seg0.imlog", dir);
	snprintf(p1, sizeof(p1), "%s/seg1.imlog", dir);
	make_sensors(s);
	r = open_rec_opts(p0, 1, s, o);
	for (uint32_t i = 0; i < 10; i++)
		assert_int_equal(rec_sample(r, 0, i, T0 + i, raw, 0), 0);
	fd = open(p1, O_WRONLY | O_CREAT | O_EXCL, 0600);
	assert_true(fd >= 0);
	close(fd);
	before = rec_bytes_written(r);
	assert_int_equal(rec_rotate(r, p1, FILE_ID2, ends, T0 + 20), -EEXIST);
	assert_int_equal(rec_error(r), 0);
	assert_true(rec_bytes_written(r) == before); /* nothing changed */
	assert_string_equal(rec_path(r), p0);
	unlink(p1);
	assert_int_equal(rec_rotate(r, p1, FILE_ID2, ends, T0 + 20), 0);
	assert_string_equal(rec_path(r), p1);
	assert_int_equal(rec_blocks_written(r), 0);
	assert_int_equal(rec_bytes_written(r), 328);
	for (uint32_t i = 10; i < 20; i++)
		assert_int_equal(rec_sample(r, 0, i, T0 + i, raw, 0), 0);
	assert_int_equal(rec_flush(r), 0);
	assert_int_equal(rec_bytes_written(r), 328 + 32 + 10 * 24);
	ends[0].recorded = 20;
	assert_int_equal(rec_close(r, ends, REC_STOP_SIGINT, T0 + 30), 0);

	assert_int_equal(rd_parse(&f, p0), 0);
	assert_true(f.file_id == FILE_ID && f.recording_id == FILE_ID);
	assert_int_equal(f.segment_index, 0);
	assert_int_equal(f.n_blocks, 2);
	assert_int_equal(f.blocks[0].type, REC_TYPE_SAMPLE);
	assert_int_equal(f.blocks[0].n, 10);
	assert_int_equal(f.blocks[1].type, REC_TYPE_END);
	assert_int_equal(rd_u32(rd_record(&f.blocks[1], 0) + 4), 10);
	assert_int_equal(rd_i64(rd_record(&f.blocks[1], 0) + 16), T0 + 20);
	assert_int_equal(rd_u16(rd_record(&f.blocks[1], 0) + 28), REC_STOP_ROTATED);
	rd_free(&f);
	assert_int_equal(rd_parse(&f, p1), 0); /* checks every tag against FILE_ID2 */
	assert_true(f.file_id == FILE_ID2 && f.recording_id == FILE_ID);
	assert_int_equal(f.segment_index, 1);
	assert_int_equal(f.n_blocks, 2);
	assert_int_equal(f.blocks[0].seq, 0);
	assert_int_equal(rd_u32(rd_record(&f.blocks[0], 0) + 4), 10);
	assert_int_equal(rd_u32(rd_record(&f.blocks[0], 9) + 4), 19);
	assert_int_equal(rd_u32(rd_record(&f.blocks[1], 0) + 4), 20);
	assert_int_equal(rd_u16(rd_record(&f.blocks[1], 0) + 28), REC_STOP_SIGINT);
	rd_free(&f);
	unlink(p0);
	unlink(p1);
}

static void test_rotate(void **state)
{
	struct tmp *t = *state;

	rotate_in(t->dir, NULL);
	rotate_in(t->dir, &sync_opts);
}

/* Reads a pipe to its end into a buffer (the slow storage of test_queue_full). */
struct drain_ctx {
	int fd;
	uint8_t *buf;
	size_t len, cap;
};

static void *drain_pipe(void *arg)
{
	struct drain_ctx *c = arg;
	ssize_t n;

	for (;;) {
		if (c->len == c->cap) {
			c->cap = c->cap ? 2 * c->cap : 1 << 16;
			c->buf = realloc(c->buf, c->cap);
		}
		n = read(c->fd, c->buf + c->len, c->cap - c->len);
		if (n <= 0)
			break;
		c->len += (size_t)n;
	}
	return NULL;
}

/* Storage that does not keep up (a pipe nobody reads): the queue fills, the record that needs a
 * flush is refused with -ENOBUFS (not sticky), and once the storage moves again everything
 * accepted is in the file, in order. Deterministic: a 4 KiB pipe cannot take a 98 KiB block. */
static void test_queue_full(void **state)
{
	struct rec_opts o = { .queue_bytes = 1 }; /* the queue takes one flush at a time */
	struct rec_sensor s[2];
	struct rec_header h;
	const int16_t raw[3] = { 4, 5, 6 };
	struct drain_ctx c = { 0 };
	struct rd_file f;
	pthread_t th;
	struct rec *r;
	int pfd[2], err;
	uint32_t seq;

	(void)state;
	make_sensors(s);
	assert_int_equal(pipe(pfd), 0);
	assert_true(fcntl(pfd[1], F_SETPIPE_SZ, 4096) >= 4096);
	h = (struct rec_header){ .t0_real_ns = 1, .t0_mono_ns = T0, .hostname = "h",
				 .daemon_version = "imulogd", .n_sensors = 1, .sensors = s,
				 .file_id = FILE_ID, .recording_id = FILE_ID };
	r = rec_open_fd(pfd[1], "pipe", &h, &o, &err); /* the 328-byte header fits in the pipe */
	assert_non_null(r);
	/* Block 1 (samples 0..4095) is taken by the thread, which then blocks in write(); block 2
	 * (4096..8191) fills and stays pending; sample 8192 needs a flush: refused. */
	for (seq = 0; seq < 8192; seq++)
		assert_int_equal(rec_sample(r, 0, seq, T0 + seq, raw, 0), 0);
	assert_int_equal(rec_sample(r, 0, seq, T0 + seq, raw, 0), -ENOBUFS);
	assert_int_equal(rec_sample(r, 0, seq, T0 + seq, raw, 0), -ENOBUFS);
	assert_int_equal(rec_error(r), 0);
	assert_int_equal(rec_tick(r, T0 + 2000000000LL), 0); /* not an error for the tick */
	/* An event only needs room in its own pending block: accepted. */
	assert_int_equal(rec_event(r, 0, REC_EVENT_STATUS, T0 + seq, "backlog"), 0);
	c.fd = pfd[0];
	assert_int_equal(pthread_create(&th, NULL, drain_pipe, &c), 0);
	assert_int_equal(rec_flush(r), 0); /* waits for the storage */
	assert_int_equal(rec_gap(r, 0, 1, T0 + seq - 1, T0 + seq + 1, seq, REC_GAP_WRITER_BACKLOG,
				 0), 0);
	seq++;
	assert_int_equal(rec_sample(r, 0, seq, T0 + seq, raw, 0), 0);
	assert_int_equal(rec_close(r, zero_ends, REC_STOP_DURATION, T0 + seq + 1), 0);
	assert_int_equal(pthread_join(th, NULL), 0);
	close(pfd[0]);
	assert_int_equal(rd_parse_data(&f, c.buf, c.len), 0);
	assert_string_equal(f.error, "");
	assert_int_equal(f.tail, 0);
	/* SAMPLE 4096, then the flush of EVENT and SAMPLE 4096, then GAP, SAMPLE 1, END */
	assert_int_equal(f.n_blocks, 6);
	assert_int_equal(f.blocks[0].n, 4096);
	assert_int_equal(f.blocks[1].type, REC_TYPE_EVENT);
	assert_int_equal(f.blocks[2].n, 4096);
	for (uint32_t i = 0; i < 8192; i++)
		assert_int_equal(rd_u32(rd_record(&f.blocks[i < 4096 ? 0 : 2], i % 4096) + 4), i);
	assert_int_equal(f.blocks[3].type, REC_TYPE_GAP);
	assert_int_equal(rd_u32(rd_record(&f.blocks[3], 0) + 24), 8192);
	assert_int_equal(f.blocks[4].type, REC_TYPE_SAMPLE);
	assert_int_equal(rd_u32(rd_record(&f.blocks[4], 0) + 4), 8193);
	assert_int_equal(f.blocks[5].type, REC_TYPE_END);
	rd_free(&f);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_header, setup, teardown),
		cmocka_unit_test_setup_teardown(test_header_single_sensor_and_hostname, setup, teardown),
		cmocka_unit_test_setup_teardown(test_records_and_end, setup, teardown),
		cmocka_unit_test_setup_teardown(test_threaded_writes_the_same_bytes, setup, teardown),
		cmocka_unit_test_setup_teardown(test_rotate, setup, teardown),
		cmocka_unit_test(test_queue_full),
		cmocka_unit_test_setup_teardown(test_open_refuses_negative_times, setup, teardown),
		cmocka_unit_test_setup_teardown(test_gap_flushed_before_sample, setup, teardown),
		cmocka_unit_test_setup_teardown(test_sample_block_flushed_at_4096, setup, teardown),
		cmocka_unit_test_setup_teardown(test_flush_at_the_fsync_tick, setup, teardown),
		cmocka_unit_test_setup_teardown(test_time_based_flush, setup, teardown),
		cmocka_unit_test(test_dev_full_at_open),
		cmocka_unit_test_setup_teardown(test_open_leaves_no_empty_file, setup, teardown),
		cmocka_unit_test_setup_teardown(test_disk_full_during_run, setup, teardown),
		cmocka_unit_test_setup_teardown(test_refuses_to_overwrite, setup, teardown),
		cmocka_unit_test_setup_teardown(test_outpath, setup, teardown),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
