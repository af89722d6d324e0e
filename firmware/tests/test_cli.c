/* test_cli.c - command-line defaults, every flag, every bad value. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"

#define MAXARGS 32

/* argv = imulogd [--mode=timer] a1 ... (NULL-terminated). --mode=timer first (a later --mode
 * overrides it) keeps these tests independent of which modes are built in; parse_raw omits it. */
static int vparse(struct cli_config *cfg, char *err, bool timer, const char *a1, va_list ap)
{
	char *argv[MAXARGS + 1];
	char store[MAXARGS][128];
	int argc = 0;
	const char *a;

	strcpy(store[argc], "imulogd");
	argv[argc] = store[argc];
	argc++;
	if (timer) {
		strcpy(store[argc], "--mode=timer");
		argv[argc] = store[argc];
		argc++;
	}
	for (a = a1; a; a = va_arg(ap, const char *)) {
		snprintf(store[argc], sizeof(store[argc]), "%s", a);
		argv[argc] = store[argc];
		argc++;
	}
	argv[argc] = NULL;
	assert_true(argc <= MAXARGS);
	return cli_parse(argc, argv, cfg, err, 256);
}

static int parse(struct cli_config *cfg, char *err, const char *a1, ...)
{
	va_list ap;
	int r;

	va_start(ap, a1);
	r = vparse(cfg, err, true, a1, ap);
	va_end(ap);
	return r;
}

static int parse_raw(struct cli_config *cfg, char *err, const char *a1, ...)
{
	va_list ap;
	int r;

	va_start(ap, a1);
	r = vparse(cfg, err, false, a1, ap);
	va_end(ap);
	return r;
}

static bool fifo_built(void)
{
	enum acq_mode m;

	return acq_mode_parse("fifo", &m) == 0;
}

static void test_defaults(void **state)
{
	struct cli_config c;
	char err[256];

	(void)state;
	/* The default mode is fifo: refused with its own message until it is built in. */
	if (fifo_built()) {
		assert_int_equal(parse_raw(&c, err, NULL), 0);
		assert_int_equal(c.mode, ACQ_MODE_FIFO);
	} else {
		assert_int_equal(parse_raw(&c, err, NULL), -EINVAL);
		assert_string_equal(err, "--mode fifo is not built into this imulogd");
	}
	/* ... but not for actions that do not record. */
	assert_int_equal(parse_raw(&c, err, "--self-test", NULL), 0);
	assert_int_equal(c.action, CLI_SELF_TEST);
	assert_int_equal(c.mode, ACQ_MODE_FIFO);
	assert_int_equal(parse_raw(&c, err, "--help", NULL), 0);
	assert_int_equal(c.action, CLI_HELP);

	assert_int_equal(parse(&c, err, NULL), 0);
	assert_int_equal(c.action, CLI_RUN);
	assert_string_equal(c.bus_path, "/dev/i2c-1");
	assert_int_equal(c.bus_num, 1);
	assert_int_equal(c.gyro_addr, 0x21);
	assert_int_equal(c.accel_addr, 0x1D);
	assert_true(c.use_gyro);
	assert_true(c.use_accel);
	assert_true(c.rate_hz == 200.0);
	assert_int_equal(c.gyro_range_dps, 250);
	assert_int_equal(c.accel_range_g, 2);
	assert_string_equal(c.out, ".");
	assert_int_equal(c.duration_ns, 0);
	assert_false(c.quiet);
	assert_int_equal(c.mode, ACQ_MODE_TIMER);
	assert_string_equal(c.config_path, "");
	assert_false(c.gyro_int.wired);
	assert_false(c.accel_int.wired);
	assert_false(c.int_active_high);
	assert_int_equal(c.fifo_watermark, 0); /* auto */
	assert_int_equal(c.fsync_interval_ns, 1000000000LL);
	assert_int_equal(c.rotate_bytes, 0);
	assert_int_equal(c.rotate_interval_ns, 0);
	assert_int_equal(c.status_interval_ns, 60000000000LL);
	assert_int_equal(c.rt_priority, 0);
	assert_int_equal(c.cpu, -1);
	assert_false(c.mlock);
	assert_string_equal(c.user, "");
}

static void test_new_options(void **state)
{
	struct cli_config c, a;
	char err[256];

	(void)state;
	assert_int_equal(parse(&a, err, "--watermark", "9", "--watermark", "auto", NULL), 0);
	assert_int_equal(a.fifo_watermark, 0);
	assert_int_equal(parse(&c, err, "--gyro-int", "gpiochip0:17", "--accel-int",
			       "/dev/gpiochip1:4:2", "--int-active", "high", "--watermark", "31",
			       "--fsync-interval", "0.01", "--rotate-size", "64M", "--rotate-time",
			       "1h", "--status-interval", "5m", "--rt-priority", "50", "--cpu", "0",
			       "--mlock", "--user", "nobody", NULL), 0);
	assert_true(c.gyro_int.wired);
	assert_string_equal(c.gyro_int.chip, "gpiochip0");
	assert_int_equal(c.gyro_int.line, 17);
	assert_int_equal(c.gyro_int.pin, 1);
	assert_true(c.accel_int.wired);
	assert_string_equal(c.accel_int.chip, "/dev/gpiochip1");
	assert_int_equal(c.accel_int.line, 4);
	assert_int_equal(c.accel_int.pin, 2);
	assert_true(c.int_active_high);
	assert_int_equal(c.fifo_watermark, 31);
	assert_int_equal(c.fsync_interval_ns, 10000000LL);
	assert_int_equal(c.rotate_bytes, 64ULL << 20);
	assert_int_equal(c.rotate_interval_ns, 3600LL * 1000000000LL);
	assert_int_equal(c.status_interval_ns, 300LL * 1000000000LL);
	assert_int_equal(c.rt_priority, 50);
	assert_int_equal(c.cpu, 0);
	assert_true(c.mlock);
	assert_string_equal(c.user, "nobody");

	/* Label with a colon in it; "none" unwires; --mlock=no; 0 turns things off. */
	assert_int_equal(parse(&c, err, "--gyro-int", "pinctrl:bcm:27:2", "--accel-int", "none",
			       "--mlock=no", "--rotate-size", "0", "--rotate-time", "0",
			       "--status-interval", "0", "--cpu", "-1", "--rt-priority", "0", NULL), 0);
	assert_string_equal(c.gyro_int.chip, "pinctrl:bcm");
	assert_int_equal(c.gyro_int.line, 27);
	assert_int_equal(c.gyro_int.pin, 2);
	assert_false(c.accel_int.wired);
	assert_false(c.mlock);
	assert_int_equal(c.rotate_bytes, 0);
	assert_int_equal(c.rotate_interval_ns, 0);
	assert_int_equal(c.status_interval_ns, 0);
	assert_int_equal(c.cpu, -1);
	assert_int_equal(c.rt_priority, 0);

	/* Suffixes: k = KiB, G = GiB; s, m, h; plain seconds. */
	assert_int_equal(parse(&c, err, "--rotate-size", "1024k", "--duration", "1.5m",
			       "--rotate-time", "10", NULL), 0);
	assert_int_equal(c.rotate_bytes, 1ULL << 20);
	assert_int_equal(c.duration_ns, 90LL * 1000000000LL);
	assert_int_equal(c.rotate_interval_ns, 10LL * 1000000000LL);
	assert_int_equal(parse(&c, err, "--rotate-size", "2G", "--duration", "2h", NULL), 0);
	assert_int_equal(c.rotate_bytes, 2ULL << 30);
	assert_int_equal(c.duration_ns, 7200LL * 1000000000LL);

	assert_int_equal(parse(&c, err, "--check-config", NULL), 0);
	assert_int_equal(c.action, CLI_CHECK_CONFIG);
	assert_int_equal(parse(&c, err, "--self-test", NULL), 0);
	assert_int_equal(c.action, CLI_SELF_TEST);
	assert_false(c.json);
	assert_int_equal(parse(&c, err, "--json", "--self-test", NULL), 0);
	assert_int_equal(c.action, CLI_SELF_TEST);
	assert_true(c.json);
	assert_int_equal(parse(&c, err, "--json", NULL), -EINVAL);
	assert_string_equal(err, "--json is only for --self-test");
	assert_int_equal(parse(&c, err, "--json", "--check-config", NULL), -EINVAL);
}

static void test_every_flag(void **state)
{
	struct cli_config c;
	char err[256];

	(void)state;
	assert_int_equal(parse(&c, err, "--bus", "3", "--gyro-addr", "0x20", "--accel-addr", "0x1c",
			       "--sensors", "accel", "--rate", "12.5", "--gyro-range", "2000",
			       "--accel-range", "8", "--duration", "1.5", "--quiet", "--mode", "timer",
			       NULL), 0);
	assert_string_equal(c.bus_path, "/dev/i2c-3");
	assert_int_equal(c.bus_num, 3);
	assert_int_equal(c.gyro_addr, 0x20);
	assert_int_equal(c.accel_addr, 0x1C);
	assert_false(c.use_gyro);
	assert_true(c.use_accel);
	assert_true(c.rate_hz == 12.5);
	assert_int_equal(c.gyro_range_dps, 2000);
	assert_int_equal(c.accel_range_g, 8);
	assert_int_equal(c.duration_ns, 1500000000LL);
	assert_true(c.quiet);

	assert_int_equal(parse(&c, err, "--out", "/tmp/x.imlog", "-q", NULL), 0);
	assert_true(c.quiet);
	assert_int_equal(parse(&c, err, "--out=/tmp/x.imlog", NULL), 0);
	assert_int_equal(parse(&c, err, "--sensors", "gyro", NULL), 0);
	assert_true(c.use_gyro);
	assert_false(c.use_accel);
	assert_int_equal(parse(&c, err, "--sensors", "accel,gyro", NULL), 0);
	assert_true(c.use_gyro && c.use_accel);
	assert_int_equal(parse(&c, err, "--gyro-addr", "33", "--accel-addr", "29", NULL), 0);
	assert_int_equal(c.gyro_addr, 0x21);
	assert_int_equal(c.accel_addr, 0x1D);
	assert_int_equal(parse(&c, err, "--help", NULL), 0);
	assert_int_equal(c.action, CLI_HELP);
	assert_int_equal(parse(&c, err, "-h", NULL), 0);
	assert_int_equal(c.action, CLI_HELP);
	assert_int_equal(parse(&c, err, "--version", NULL), 0);
	assert_int_equal(c.action, CLI_VERSION);
	assert_int_equal(parse(&c, err, "--duration", "0", NULL), 0);
	assert_int_equal(c.duration_ns, 0);
	assert_int_equal(parse(&c, err, "--duration", "7200", NULL), 0);
	assert_int_equal(c.duration_ns, 7200LL * 1000000000LL);
}

static void test_rates(void **state)
{
	static const char *ok[] = { "800", "400", "200", "100", "50", "12.5", "800.0" };
	struct cli_config c;
	char err[256];

	(void)state;
	for (size_t i = 0; i < sizeof(ok) / sizeof(ok[0]); i++)
		assert_int_equal(parse(&c, err, "--rate", ok[i], NULL), 0);
	assert_int_equal(parse(&c, err, "--rate", "25", NULL), -EINVAL); /* FXAS only */
	assert_non_null(strstr(err, "800, 400, 200, 100, 50, 12.5"));
}

static void test_bus_forms(void **state)
{
	struct cli_config c;
	char err[256];

	(void)state;
	assert_int_equal(parse(&c, err, "--bus", "/dev/i2c-7", NULL), 0);
	assert_string_equal(c.bus_path, "/dev/i2c-7");
	assert_int_equal(c.bus_num, 7);
	assert_int_equal(parse(&c, err, "--bus", "/dev/i2c-sim", NULL), 0);
	assert_string_equal(c.bus_path, "/dev/i2c-sim");
	assert_int_equal(c.bus_num, 0xFFFF);
	assert_int_equal(parse(&c, err, "--bus", "/tmp/i2c-1", NULL), 0);
	assert_int_equal(c.bus_num, 0xFFFF);
	assert_int_equal(parse(&c, err, "--bus", "/dev/i2c-3x", NULL), 0);
	assert_int_equal(c.bus_num, 0xFFFF);
	assert_int_equal(parse(&c, err, "--bus", "0", NULL), 0);
	assert_string_equal(c.bus_path, "/dev/i2c-0");
	assert_int_equal(c.bus_num, 0);
}

static void expect_bad(const char *what, const char *a, const char *b)
{
	struct cli_config c;
	char err[256] = "";

	if (parse(&c, err, a, b, NULL) != -EINVAL)
		fail_msg("accepted %s: %s %s", what, a, b ? b : "");
	assert_true(strlen(err) > 0);
	assert_null(strchr(err, '\n'));
}

static void test_bad_values(void **state)
{
	(void)state;
	expect_bad("bus", "--bus", "");
	expect_bad("bus", "--bus", "i2c-1");
	expect_bad("bus", "--bus", "-1");
	expect_bad("bus", "--bus", "65535");
	expect_bad("bus", "--bus", "1x");
	expect_bad("gyro addr", "--gyro-addr", "0x1D");
	expect_bad("gyro addr", "--gyro-addr", "0x22");
	expect_bad("gyro addr", "--gyro-addr", "abc");
	expect_bad("gyro addr", "--gyro-addr", "");
	expect_bad("accel addr", "--accel-addr", "0x21");
	expect_bad("accel addr", "--accel-addr", "0x1E");
	expect_bad("accel addr", "--accel-addr", "-0x1D");
	expect_bad("sensors", "--sensors", "");
	expect_bad("sensors", "--sensors", "mag");
	expect_bad("sensors", "--sensors", "gyro,mag");
	expect_bad("sensors", "--sensors", ",");
	expect_bad("rate", "--rate", "0");
	expect_bad("rate", "--rate", "-200");
	expect_bad("rate", "--rate", "1000");
	expect_bad("rate", "--rate", "6.25");
	expect_bad("rate", "--rate", "200Hz");
	expect_bad("rate", "--rate", "nan");
	expect_bad("rate", "--rate", "");
	expect_bad("gyro range", "--gyro-range", "125");
	expect_bad("gyro range", "--gyro-range", "4000");
	expect_bad("gyro range", "--gyro-range", "250.0");
	expect_bad("gyro range", "--gyro-range", "-250");
	expect_bad("accel range", "--accel-range", "16");
	expect_bad("accel range", "--accel-range", "0");
	expect_bad("accel range", "--accel-range", "2g");
	expect_bad("out", "--out", "");
	expect_bad("duration", "--duration", "-1");
	expect_bad("duration", "--duration", "abc");
	expect_bad("duration", "--duration", "inf");
	expect_bad("duration", "--duration", "1e99");
	expect_bad("duration", "--duration", "");
	expect_bad("duration below the clock resolution", "--duration", "1e-10");
	expect_bad("mode", "--mode", "poll");
	expect_bad("gyro int", "--gyro-int", "gpiochip0");
	expect_bad("gyro int", "--gyro-int", "gpiochip0:x");
	expect_bad("gyro int", "--gyro-int", ":17");
	expect_bad("gyro int pin", "--gyro-int", "gpiochip0:17:3");
	expect_bad("gyro int pin", "--gyro-int", "gpiochip0:17:0");
	expect_bad("gyro int line", "--gyro-int", "gpiochip0:70000");
	expect_bad("accel int", "--accel-int", "");
	expect_bad("int active", "--int-active", "rising");
	expect_bad("watermark", "--watermark", "0");
	expect_bad("watermark", "--watermark", "32");
	expect_bad("watermark", "--watermark", "Auto");
	expect_bad("fsync", "--fsync-interval", "0");
	expect_bad("fsync", "--fsync-interval", "0.001");
	expect_bad("fsync", "--fsync-interval", "61");
	expect_bad("fsync", "--fsync-interval", "2h");
	expect_bad("rotate size", "--rotate-size", "1000k");
	expect_bad("rotate size", "--rotate-size", "1.5");
	expect_bad("rotate size", "--rotate-size", "2T");
	expect_bad("rotate size", "--rotate-size", "-1M");
	expect_bad("rotate size", "--rotate-size", "1025G");
	expect_bad("rotate time", "--rotate-time", "9");
	expect_bad("rotate time", "--rotate-time", "1d");
	expect_bad("status interval", "--status-interval", "0.5");
	expect_bad("status interval", "--status-interval", "2d");
	expect_bad("rt priority", "--rt-priority", "100");
	expect_bad("rt priority", "--rt-priority", "-1");
	expect_bad("cpu", "--cpu", "-2");
	expect_bad("cpu", "--cpu", "x");
	expect_bad("cpu", "--cpu", "1024");
	expect_bad("mlock", "--mlock=maybe", NULL);
	expect_bad("user", "--user", "-root");
	expect_bad("user", "--user", "a b");
	expect_bad("user", "--user", "0123456789012345678901234567890123456789012345678901234567890123");
	expect_bad("config", "--config", "");
	expect_bad("same interrupt line", "--gyro-int=c:1", "--accel-int=c:1:2");
	expect_bad("unknown option", "--frobnicate", NULL);
	expect_bad("unknown short option", "-x", NULL);
	expect_bad("missing argument", "--rate", NULL);
	expect_bad("missing argument", "--out", NULL);
	expect_bad("stray argument", "extra", NULL);
	expect_bad("argument to flag", "--quiet=yes", NULL);
}

static void test_error_messages(void **state)
{
	struct cli_config c;
	char err[256];

	(void)state;
	assert_int_equal(parse(&c, err, "--gyro-addr", "0x30", NULL), -EINVAL);
	assert_string_equal(err, "invalid --gyro-addr '0x30': must be 0x20 or 0x21");
	assert_int_equal(parse(&c, err, "--bogus", NULL), -EINVAL);
	assert_string_equal(err, "unknown option '--bogus'");
	assert_int_equal(parse(&c, err, "--duration", NULL), -EINVAL);
	assert_string_equal(err, "option '--duration' requires an argument");
	assert_int_equal(parse(&c, err, "--watermark", "40", NULL), -EINVAL);
	assert_string_equal(err, "invalid --watermark '40': must be a sample count 1..31 (FIFO "
			    "depth 32) or auto");
	assert_int_equal(parse(&c, err, "--sensors", "gyro", "--sensors", "mag", NULL), -EINVAL);
	assert_string_equal(err, "invalid --sensors 'mag': unknown sensor 'mag' (known: gyro, accel)");
	if (!fifo_built()) {
		assert_int_equal(parse(&c, err, "--mode", "fifo", NULL), -EINVAL);
		assert_string_equal(err, "--mode fifo is not built into this imulogd");
	}
}

static void test_help_lists_defaults_and_exit_codes(void **state)
{
	char buf[8192];
	FILE *f = fmemopen(buf, sizeof(buf), "w");

	(void)state;
	assert_non_null(f);
	cli_print_help(f);
	fclose(f);
	assert_non_null(strstr(buf, "--bus N|PATH"));
	assert_non_null(strstr(buf, "(default: 1"));
	assert_non_null(strstr(buf, "(default: 0x21)"));
	assert_non_null(strstr(buf, "(default: 0x1D)"));
	assert_non_null(strstr(buf, "(default: gyro,accel)"));
	assert_non_null(strstr(buf, "(default: 200)"));
	assert_non_null(strstr(buf, "(default: 250)"));
	assert_non_null(strstr(buf, "(default: 2)"));
	assert_non_null(strstr(buf, "(default: .)"));
	assert_non_null(strstr(buf, "(default: 0)"));
	assert_non_null(strstr(buf, "--quiet"));
	assert_non_null(strstr(buf, "--version"));
	assert_non_null(strstr(buf, "format v1.1"));
	assert_non_null(strstr(buf, "(default: fifo)"));
	assert_non_null(strstr(buf, "(default: auto)"));
	assert_non_null(strstr(buf, "(default: 60)"));
	assert_non_null(strstr(buf, "(default: -1)"));
	assert_non_null(strstr(buf, "(default: low)"));
	static const char *const opts[] = { "--config FILE", "--check-config", "--self-test",
		"--json",
		"--gyro-int", "--accel-int", "--int-active", "--watermark", "--fsync-interval",
		"--rotate-size", "--rotate-time", "--status-interval", "--rt-priority", "--cpu",
		"--mlock", "--user" };
	for (size_t i = 0; i < sizeof(opts) / sizeof(opts[0]); i++)
		if (!strstr(buf, opts[i]))
			fail_msg("--help lacks %s", opts[i]);
	for (int code = 0; code <= 6; code++) {
		char key[8];

		snprintf(key, sizeof(key), "  %d  ", code);
		assert_non_null(strstr(buf, key));
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_defaults),
		cmocka_unit_test(test_every_flag),
		cmocka_unit_test(test_new_options),
		cmocka_unit_test(test_rates),
		cmocka_unit_test(test_bus_forms),
		cmocka_unit_test(test_bad_values),
		cmocka_unit_test(test_error_messages),
		cmocka_unit_test(test_help_lists_defaults_and_exit_codes),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
