/* test_rotate.c - segment names and the rotation rules (rotate.h), with a real recorder. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "rotate.h"
#include "tmpdir.h"

#define T0 1000000000000LL
#define SEC 1000000000LL

static int setup(void **state)
{
	return tmpdir_setup(state, "run.imlog");
}

static int teardown(void **state)
{
	return tmpdir_teardown(state);
}

static struct rec *open_rec(const char *path)
{
	static struct rec_sensor s;
	struct rec_header h = { .t0_real_ns = 1700000000000000000LL, .t0_mono_ns = T0,
				.daemon_version = "imulogd test", .n_sensors = 1, .sensors = &s,
				.file_id = 1, .recording_id = 1 };
	const struct rec_opts o = { .no_thread = true };
	int err = 1;
	struct rec *r;

	memset(&s, 0, sizeof(s));
	s.info.chip = "FXAS21002C";
	s.info.kind = SENSOR_KIND_GYRO;
	s.info.who_am_i = 0xD7;
	s.info.raw_bits = 16;
	s.info.odr_hz = 200.0;
	s.info.full_scale = 4.36;
	s.info.scale = 1e-4;
	s.info.unit = "rad/s";
	strcpy(s.info.range_label, "250dps");
	s.info.oversampling = "none";
	r = rec_open(path, &h, &o, &err);
	assert_non_null(r);
	assert_int_equal(err, 0);
	return r;
}

static void test_segment_names(void **state)
{
	char buf[PATH_MAX];

	(void)state;
	assert_int_equal(rotate_segment_path("/d/run.imlog", 1, buf, sizeof(buf)), 0);
	assert_string_equal(buf, "/d/run.s001.imlog");
	assert_int_equal(rotate_segment_path("run.imlog", 1234, buf, sizeof(buf)), 0);
	assert_string_equal(buf, "run.s1234.imlog");
	assert_int_equal(rotate_segment_path("/d/run.dat", 2, buf, sizeof(buf)), 0);
	assert_string_equal(buf, "/d/run.dat.s002");
	assert_int_equal(rotate_segment_path(".imlog", 3, buf, sizeof(buf)), 0);
	assert_string_equal(buf, ".imlog.s003"); /* (no name before the suffix: appended) */
	assert_int_equal(rotate_segment_path("/d/run.imlog", 1, buf, 17), -ENAMETOOLONG);
	assert_int_equal(rotate_segment_path("/d/run.imlog", 1, buf, 18), 0);
}

static void test_init_refuses_a_path_whose_segments_do_not_fit(void **state)
{
	struct rotate r;
	char *longp = malloc(PATH_MAX);

	(void)state;
	memset(longp, 'a', PATH_MAX - 8);
	strcpy(longp + PATH_MAX - 8, ".imlog"); /* fits, but NAME.s4294967295.imlog does not */
	assert_int_equal(rotate_init(&r, longp, 0, 0, T0), -ENAMETOOLONG);
	assert_int_equal(rotate_init(&r, "/d/run.imlog", 0, 0, T0), 0);
	free(longp);
}

static void test_rules(void **state)
{
	struct tmp *t = *state;
	struct rotate r;
	struct rec *rec = open_rec(t->path);
	const struct rec_end ends[1] = { { 0 } };

	/* off: never due */
	assert_int_equal(rotate_init(&r, t->path, 0, 0, T0), 0);
	assert_false(rotate_due(&r, rec, T0 + 1000 * SEC));
	r.requested = true; /* SIGHUP: due even with no rule */
	assert_true(rotate_due(&r, rec, T0 + SEC));
	/* time */
	assert_int_equal(rotate_init(&r, t->path, 0, 10 * SEC, T0), 0);
	assert_false(rotate_due(&r, rec, T0 + 10 * SEC - 1));
	assert_true(rotate_due(&r, rec, T0 + 10 * SEC));
	/* size: the header alone is a few hundred bytes */
	assert_int_equal(rotate_init(&r, t->path, rec_bytes_written(rec) + 1, 0, T0), 0);
	assert_false(rotate_due(&r, rec, T0));
	for (uint32_t i = 0; i < 5000; i++) {
		const int16_t raw[3] = { 1, 2, 3 };

		assert_int_equal(rec_sample(rec, 0, i, T0 + i, raw, 0), 0);
	}
	assert_true(rotate_due(&r, rec, T0)); /* a SAMPLE block completed at 4096 records */
	assert_int_equal(rec_close(rec, ends, REC_STOP_DURATION, T0 + SEC), 0);
}

static void test_rotate_now_and_a_failed_new_file(void **state)
{
	struct tmp *t = *state;
	struct rotate r;
	struct rec *rec = open_rec(t->path);
	const struct rec_end ends[1] = { { .recorded = 3 } };
	char seg1[PATH_MAX], seg2[PATH_MAX];
	struct stat st;
	int why = 1, fd;

	assert_int_equal(rotate_init(&r, t->path, 0, 10 * SEC, T0), 0);
	assert_int_equal(rotate_now(&r, rec, ends, T0 + 10 * SEC, &why), 0);
	assert_int_equal(why, 0);
	assert_int_equal(r.index, 1);
	assert_int_equal(rotate_segment_path(t->path, 1, seg1, sizeof(seg1)), 0);
	assert_string_equal(r.current, seg1);
	assert_string_equal(rec_path(rec), seg1);
	assert_int_equal(stat(seg1, &st), 0);
	assert_false(rotate_due(&r, rec, T0 + 19 * SEC)); /* the clock restarted with the segment */
	assert_true(rotate_due(&r, rec, T0 + 20 * SEC));

	/* the next name is taken: the recording stays where it is, retried 10 s later */
	assert_int_equal(rotate_segment_path(t->path, 2, seg2, sizeof(seg2)), 0);
	fd = open(seg2, O_CREAT | O_EXCL | O_WRONLY, 0600);
	assert_true(fd >= 0);
	close(fd);
	assert_int_equal(rotate_now(&r, rec, ends, T0 + 20 * SEC, &why), 0);
	assert_int_equal(why, -EEXIST);
	assert_int_equal(r.index, 1);
	assert_string_equal(rec_path(rec), seg1);
	assert_int_equal(stat(seg2, &st), 0);
	assert_int_equal(st.st_size, 0); /* someone else's file is left alone */
	assert_false(rotate_due(&r, rec, T0 + 20 * SEC + ROTATE_RETRY_NS - 1));
	assert_true(rotate_due(&r, rec, T0 + 20 * SEC + ROTATE_RETRY_NS));
	assert_int_equal(unlink(seg2), 0);
	assert_int_equal(rotate_now(&r, rec, ends, T0 + 31 * SEC, &why), 0);
	assert_int_equal(why, 0);
	assert_int_equal(r.index, 2);
	assert_string_equal(rec_path(rec), seg2);
	assert_int_equal(rec_close(rec, ends, REC_STOP_DURATION, T0 + 32 * SEC), 0);
}

static void test_file_ids_differ(void **state)
{
	uint64_t a = 0, b = 0;

	(void)state;
	assert_int_equal(rotate_file_id(&a), 0);
	assert_int_equal(rotate_file_id(&b), 0);
	assert_true(a != b);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_segment_names),
		cmocka_unit_test(test_init_refuses_a_path_whose_segments_do_not_fit),
		cmocka_unit_test_setup_teardown(test_rules, setup, teardown),
		cmocka_unit_test_setup_teardown(test_rotate_now_and_a_failed_new_file, setup, teardown),
		cmocka_unit_test(test_file_ids_differ),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
