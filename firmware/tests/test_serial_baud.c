/* test_serial_baud.c - the standard rates, the stream's byte budget, the refusal message, and
 * the serial options of the command line and the config file (serial_baud.h, cli.h). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "serial_baud.h"
#include "tmpdir.h"

static void test_standard_rates(void **state)
{
	speed_t sp;

	(void)state;
	assert_int_equal(serial_baud_speed(115200, &sp), 0);
	assert_int_equal(sp, B115200);
	assert_int_equal(serial_baud_speed(921600, &sp), 0);
	assert_int_equal(sp, B921600);
	assert_int_equal(serial_baud_speed(4000000, &sp), 0);
	assert_int_equal(serial_baud_speed(12345, &sp), -EINVAL);
	assert_int_equal(serial_baud_speed(0, &sp), -EINVAL);
	assert_non_null(strstr(serial_baud_list(), ", 460800, "));
}

static const struct serial_load timer800 = {
	.rate_hz = 800, .n_sensors = 2, .n_temp = 1, .flush_interval_ns = 1000000000,
};

/* 800 Hz x 2 sensors x 24 B = 38 400 B/s of SAMPLE records; the budget adds, per second, one
 * SAMPLE and one TEMP block with their frames, 16 B of TEMP, the header again, the COBS bytes. */
static void test_budget_adds_every_overhead(void **state)
{
	struct serial_load l = timer800;
	double b = serial_stream_bytes_per_s(&l), hdr = 144 + 2 * 152 + 24 + 4 + 4 /* pad */;
	double frames = 38400 + 32 + 20 + 16 + 32 + 20 + hdr + 20;

	(void)state;
	assert_true(b > frames + frames / 254.0);
	assert_true(b < frames * 1.005 + 10);
	l.fifo_watermark = 5; /* 320 drains a second, 40 B each */
	assert_true(serial_stream_bytes_per_s(&l) > b + 320 * 40);
	l = timer800;
	l.flush_interval_ns = 100000000; /* ten flushes a second: ten times the block overhead */
	assert_true(serial_stream_bytes_per_s(&l) > b + 9 * 2 * (32 + 20));
}

static void test_needed_rate_and_message(void **state)
{
	char msg[256];

	(void)state;
	assert_int_equal(serial_baud_needed(1000), 19200);
	assert_int_equal(serial_baud_needed(46080 / 1.1), 460800);
	assert_int_equal(serial_baud_needed(46080 / 1.1 + 1), 500000);
	assert_int_equal(serial_baud_needed(400000 / 1.1 + 1), 0);
	assert_int_equal(serial_baud_check(460800, &timer800, msg, sizeof(msg)), 0);
	assert_int_equal(serial_baud_check(115200, &timer800, msg, sizeof(msg)), -ERANGE);
	assert_string_equal(msg, "--baud 115200 carries 11.5 kB/s; 800 Hz with 2 sensors needs "
			    "43.1 kB/s (39.2 kB/s + 10 % margin): use 460800 or more");
	struct serial_load big = { .rate_hz = 800, .n_sensors = 16, .fifo_watermark = 1 };

	assert_int_equal(serial_baud_check(4000000, &big, msg, sizeof(msg)), -ERANGE);
	assert_non_null(strstr(msg, ": no standard rate carries it"));
}

static int parse(struct cli_config *c, char *err, const char *const *args)
{
	char *argv[16];
	int argc = 0;

	argv[argc++] = (char *)"imulogd";
	for (; *args; args++)
		argv[argc++] = (char *)*args;
	argv[argc] = NULL;
	return cli_parse(argc, argv, c, err, 512);
}

static void test_cli_options(void **state)
{
	struct cli_config c;
	char err[512];

	(void)state;
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", NULL }), 0);
	assert_string_equal(c.serial_path, "");
	assert_int_equal(c.baud, SERIAL_DEFAULT_BAUD);
	assert_false(c.serial_only);
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", "--serial", "/dev/ttyS1",
							  "--baud", "460800", "--serial-only",
							  NULL }), 0);
	assert_string_equal(c.serial_path, "/dev/ttyS1");
	assert_int_equal(c.baud, 460800);
	assert_true(c.serial_only);
	assert_int_equal(parse(&c, err, (const char *[]){ "--baud", "12345", NULL }), -EINVAL);
	assert_non_null(strstr(err, "invalid --baud '12345': not a standard rate (50, 75,"));
	assert_int_equal(parse(&c, err, (const char *[]){ "--serial", "ttyS1", NULL }), -EINVAL);
	assert_non_null(strstr(err, "invalid --serial 'ttyS1': expected a tty path"));
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", "--serial-only", NULL }),
			 -EINVAL);
	assert_string_equal(err, "--serial-only needs --serial TTY");
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", "--serial", "/dev/ttyS1",
							  "--serial-only", "--rotate-time", "1h",
							  NULL }), -EINVAL);
	assert_non_null(strstr(err, "--serial-only writes no file to rotate"));
	/* the budget: checked for a run and --check-config, not for --self-test */
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", "--rate", "800",
							  "--serial", "/dev/ttyS1", "--baud",
							  "115200", NULL }), -EINVAL);
	assert_non_null(strstr(err, "use 460800 or more"));
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", "--rate", "800",
							  "--serial", "/dev/ttyS1", "--baud",
							  "115200", "--check-config", NULL }), -EINVAL);
	assert_int_equal(parse(&c, err, (const char *[]){ "--mode=timer", "--rate", "800",
							  "--sensors", "gyro", "--serial",
							  "/dev/ttyS1", "--baud", "230400", NULL }), 0);
}

static int setup(void **state)
{
	return tmpdir_setup(state, "imulogd.conf");
}

static int teardown(void **state)
{
	return tmpdir_teardown(state);
}

/* [serial] device, baud, only: read from the file, and written back by the effective
 * configuration. */
static void test_config_file_keys(void **state)
{
	struct tmp *t = *state;
	struct cli_config c;
	char err[512], dump[4096];
	FILE *f = fopen(t->path, "w");
	size_t n;

	assert_non_null(f);
	fputs("[acquisition]\nmode = timer\n[serial]\ndevice = /dev/ttyAMA0\nbaud = 460800\n"
	      "only = yes\n", f);
	fclose(f);
	assert_int_equal(parse(&c, err, (const char *[]){ "--config", t->path, NULL }), 0);
	assert_string_equal(c.serial_path, "/dev/ttyAMA0");
	assert_int_equal(c.baud, 460800);
	assert_true(c.serial_only);
	f = fmemopen(dump, sizeof(dump), "w");
	assert_int_equal(cli_print_config(&c, f), 0);
	n = (size_t)ftell(f);
	fclose(f);
	dump[n < sizeof(dump) ? n : sizeof(dump) - 1] = '\0';
	assert_non_null(strstr(dump, "[serial]\ndevice = /dev/ttyAMA0\nbaud = 460800\nonly = yes\n"));
	f = fopen(t->path, "w");
	assert_non_null(f);
	fputs("[serial]\nbaud = 1\n", f);
	fclose(f);
	assert_int_equal(parse(&c, err, (const char *[]){ "--config", t->path, NULL }), -EINVAL);
	assert_non_null(strstr(err, ":2: invalid [serial] baud '1': not a standard rate"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_standard_rates),
		cmocka_unit_test(test_budget_adds_every_overhead),
		cmocka_unit_test(test_needed_rate_and_message),
		cmocka_unit_test(test_cli_options),
		cmocka_unit_test_setup_teardown(test_config_file_keys, setup, teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
