/* test_config.c - the INI config file: syntax, every error class with its FILE:LINE message, the
 * mapping onto the option setters, command line over file, and the --check-config dump read back. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "config.h"

#define MAXARGS 16

/* A temporary config file holding text; path receives its name. */
static void write_conf(char path[64], const char *text)
{
	int fd;
	FILE *f;

	snprintf(path, 64, "/tmp/imulog-test-config-XXXXXX");
	fd = mkstemp(path);
	assert_true(fd >= 0);
	f = fdopen(fd, "w");
	assert_non_null(f);
	fputs(text, f);
	assert_int_equal(fclose(f), 0);
}

/* cli_parse of: imulogd --mode=timer --config PATH extra... (NULL-terminated). */
static int parse_conf(struct cli_config *c, char *err, const char *path, ...)
{
	char *argv[MAXARGS + 1];
	char store[MAXARGS][128];
	int argc = 0;
	va_list ap;

	const char *fixed[] = { "imulogd", "--mode=timer", "--config", path };
	for (size_t i = 0; i < 4; i++) {
		snprintf(store[argc], sizeof(store[argc]), "%s", fixed[i]);
		argv[argc] = store[argc];
		argc++;
	}
	va_start(ap, path);
	for (const char *a = va_arg(ap, const char *); a; a = va_arg(ap, const char *)) {
		snprintf(store[argc], sizeof(store[argc]), "%s", a);
		argv[argc] = store[argc];
		argc++;
	}
	va_end(ap);
	argv[argc] = NULL;
	return cli_parse(argc, argv, c, err, 512);
}

/* Parse text as a config file and return cli_parse's result; err gets the message with the
 * file's name replaced by "F". */
static int parse_text(struct cli_config *c, char *err, const char *text)
{
	char path[64], raw[512];
	int r;

	write_conf(path, text);
	r = parse_conf(c, raw, path, NULL);
	unlink(path);
	if (!strncmp(raw, path, strlen(path)))
		snprintf(err, 512, "F%s", raw + strlen(path));
	else
		snprintf(err, 512, "%s", raw);
	return r;
}

static void expect_error(const char *text, const char *message)
{
	struct cli_config c;
	char err[512];

	if (parse_text(&c, err, text) != -EINVAL)
		fail_msg("accepted: %s", text);
	assert_string_equal(err, message);
}

static const char full_file[] =
	"# imulogd test configuration\n"
	"; a comment of the other kind\n"
	"\n"
	"[bus]\n"
	"path = /dev/i2c-3\n"
	"  [ gyro ]   # section with spaces and a comment\n"
	"enabled = yes\n"
	"address=0x20\n"
	"   range   =   500   \n"
	"int = gpiochip0:17:2 ; routed to INT2\n"
	"[accel]\n"
	"enabled = off\n"
	"address = 0x1C\n"
	"range = 8\n"
	"int = gpiochip0:27\n"
	"[acquisition]\n"
	"mode = timer\n"
	"rate = 400\n"
	"watermark = 8\n"
	"int_active = high\n"
	"duration = 2h\n"
	"status_interval = 10\n"
	"[output]\n"
	"out = /data/run#1/\n"
	"fsync_interval = 0.5\n"
	"rotate_size = 256M\n"
	"rotate_time = 30m\n"
	"[system]\n"
	"rt_priority = 40\n"
	"cpu = 1\n"
	"mlock = yes\n"
	"user = imulog\n";

static void test_every_key(void **state)
{
	struct cli_config c;
	char err[512];

	(void)state;
	assert_int_equal(parse_text(&c, err, full_file), 0);
	assert_string_equal(c.bus_path, "/dev/i2c-3");
	assert_int_equal(c.bus_num, 3);
	assert_true(c.use_gyro);
	assert_int_equal(c.gyro_addr, 0x20);
	assert_int_equal(c.gyro_range_dps, 500);
	assert_true(c.gyro_int.wired);
	assert_string_equal(c.gyro_int.chip, "gpiochip0");
	assert_int_equal(c.gyro_int.line, 17);
	assert_int_equal(c.gyro_int.pin, 2);
	assert_false(c.use_accel);
	assert_int_equal(c.accel_addr, 0x1C);
	assert_int_equal(c.accel_range_g, 8);
	assert_int_equal(c.accel_int.line, 27);
	assert_int_equal(c.accel_int.pin, 1);
	assert_int_equal(c.mode, ACQ_MODE_TIMER);
	assert_true(c.rate_hz == 400.0);
	assert_int_equal(c.fifo_watermark, 8);
	assert_true(c.int_active_high);
	assert_int_equal(c.duration_ns, 7200LL * 1000000000LL);
	assert_int_equal(c.status_interval_ns, 10LL * 1000000000LL);
	assert_string_equal(c.out, "/data/run#1/"); /* '#' not after white space: not a comment */
	assert_int_equal(c.fsync_interval_ns, 500000000LL);
	assert_int_equal(c.rotate_bytes, 256ULL << 20);
	assert_int_equal(c.rotate_interval_ns, 1800LL * 1000000000LL);
	assert_int_equal(c.rt_priority, 40);
	assert_int_equal(c.cpu, 1);
	assert_true(c.mlock);
	assert_string_equal(c.user, "imulog");
	assert_int_equal(c.action, CLI_RUN);
}

static void test_command_line_overrides_file(void **state)
{
	struct cli_config c;
	char path[64], err[512];

	(void)state;
	write_conf(path, full_file);
	/* After --config and before it: the command line wins either way. */
	assert_int_equal(parse_conf(&c, err, path, "--rate", "50", "--sensors", "accel",
				    "--mlock=no", "--user", "", "--accel-int", "none", "--out",
				    "/tmp/x.imlog", NULL), 0);
	assert_true(c.rate_hz == 50.0);
	assert_false(c.use_gyro);
	assert_true(c.use_accel);
	assert_false(c.mlock);
	assert_string_equal(c.user, "");
	assert_false(c.accel_int.wired);
	assert_string_equal(c.out, "/tmp/x.imlog");
	assert_int_equal(c.gyro_range_dps, 500); /* untouched: from the file */
	{
		char *argv[] = { "imulogd", "--rate=800", "--mode=timer", "--config", path, NULL };

		assert_int_equal(cli_parse(5, argv, &c, err, sizeof(err)), 0);
		assert_true(c.rate_hz == 800.0);
		assert_string_equal(c.config_path, path);
	}
	/* A bad value on the command line is reported as such, not as the file's. */
	assert_int_equal(parse_conf(&c, err, path, "--rate", "7", NULL), -EINVAL);
	assert_string_equal(err, "invalid --rate '7': supported rates are 800, 400, 200, 100, 50, "
			    "12.5 Hz");
	unlink(path);
}

static void test_error_classes(void **state)
{
	(void)state;
	expect_error("[bus]\npath = /dev/i2c-1\n[gyroscope]\nrange = 250\n",
		     "F:3: unknown section [gyroscope] (sections: bus, gyro, accel, acquisition, "
		     "output, system, serial)");
	expect_error("[gyro]\nrange = 250\nodr = 200\n",
		     "F:3: unknown key 'odr' in [gyro] (keys: enabled, address, range, int)");
	expect_error("[acquisition]\nrate = 200\n\nrate = 400\n",
		     "F:4: duplicate key 'rate' in [acquisition] (first set on line 2)");
	expect_error("[acquisition]\nrate = 200\n[acquisition]\nrate = 400\n",
		     "F:4: duplicate key 'rate' in [acquisition] (first set on line 2)");
	expect_error("[output]\nout /data\n",
		     "F:2: expected 'key = value' or '[section]', got 'out /data' (missing '=')");
	expect_error("[acquisition]\nrate = 300 # Hz\n",
		     "F:2: invalid [acquisition] rate '300': supported rates are 800, 400, 200, 100, "
		     "50, 12.5 Hz");
	expect_error("[gyro]\naddress = 0x30\n",
		     "F:2: invalid [gyro] address '0x30': must be 0x20 or 0x21");
	expect_error("[accel]\nenabled = maybe\n",
		     "F:2: invalid [accel] enabled 'maybe': must be yes or no (true/false, on/off, "
		     "1/0)");
	expect_error("[system]\nrt_priority = 120\n",
		     "F:2: invalid [system] rt_priority '120': must be a SCHED_FIFO priority 1..99, "
		     "or 0 (off)");
	expect_error("[output]\nout =\n", "F:2: invalid [output] out '': empty path");
	expect_error("rate = 200\n", "F:1: key 'rate' before any [section] (sections: bus, gyro, "
		     "accel, acquisition, output, system, serial)");
	expect_error("[gyro\n", "F:1: section header '[gyro' lacks its closing ']'");
	expect_error("[]\n", "F:1: invalid section name '[]' (letters, digits, '_', '-')");
	expect_error("[gyro]\n = 1\n", "F:2: invalid key '' before '='");
	expect_error("[gyro]\nenabled = no\n[accel]\nenabled = no\n",
		     "no sensor selected ([gyro] and [accel] enabled = no)");
}

static void test_line_too_long(void **state)
{
	char text[CONFIG_MAX_LINE + 64];
	struct cli_config c;
	char err[512];

	(void)state;
	/* The longest line allowed: CONFIG_MAX_LINE - 2 characters. */
	snprintf(text, sizeof(text), "[output]\nout = /");
	memset(text + strlen(text), 'a', CONFIG_MAX_LINE - 2 - strlen("out = /"));
	text[9 + CONFIG_MAX_LINE - 2] = '\0';
	strcat(text, "\n");
	assert_int_equal(parse_text(&c, err, text), 0);
	assert_int_equal(strlen(c.out), CONFIG_MAX_LINE - 2 - strlen("out = "));
	/* One more. */
	text[strlen(text) - 1] = 'a';
	strcat(text, "\n");
	expect_error(text, "F:2: line too long (at most 1022 characters)");
}

static void test_unreadable(void **state)
{
	struct cli_config c;
	char err[512];

	(void)state;
	assert_int_equal(parse_conf(&c, err, "/nonexistent/imulogd.conf", NULL), -EINVAL);
	assert_string_equal(err, "cannot read config file /nonexistent/imulogd.conf: No such file "
			    "or directory");
	assert_int_equal(parse_conf(&c, err, "/", NULL), -EINVAL); /* a directory */
	assert_string_equal(err, "cannot read config file /: Is a directory");
}

static void test_mode_not_built(void **state)
{
	struct cli_config c;
	char err[512];
	enum acq_mode m;

	(void)state;
	if (acq_mode_parse("drdy", &m) == 0)
		skip();
	{
		char path[64];
		char *argv[] = { "imulogd", "--config", path, NULL };

		write_conf(path, "[acquisition]\nmode = drdy\n");
		assert_int_equal(cli_parse(3, argv, &c, err, sizeof(err)), -EINVAL);
		assert_string_equal(err, "--mode drdy is not built into this imulogd");
		unlink(path);
	}
	assert_int_equal(parse_text(&c, err, "[acquisition]\nmode = timer\n"), 0);
	/* The command line overrides a file's mode that is not built in. */
	{
		char path[64];

		write_conf(path, "[acquisition]\nmode = drdy\n");
		assert_int_equal(parse_conf(&c, err, path, "--mode", "timer", NULL), 0);
		assert_int_equal(c.mode, ACQ_MODE_TIMER);
		unlink(path);
	}
}

/* --check-config's dump is a config file that reads back to the same configuration. */
static void test_dump_reads_back(void **state)
{
	struct cli_config a, b;
	char path[64], path2[64], err[512], dump1[8192], dump2[8192];
	FILE *f;

	(void)state;
	write_conf(path, full_file);
	assert_int_equal(parse_conf(&a, err, path, "--duration", "1.25", NULL), 0);
	f = fmemopen(dump1, sizeof(dump1), "w");
	assert_int_equal(cli_print_config(&a, f), 0);
	fclose(f);
	write_conf(path2, dump1);
	assert_int_equal(parse_conf(&b, err, path2, NULL), 0);
	f = fmemopen(dump2, sizeof(dump2), "w");
	assert_int_equal(cli_print_config(&b, f), 0);
	fclose(f);
	assert_string_equal(dump1, dump2);
	assert_non_null(strstr(dump1, "[acquisition]\nmode = timer\nrate = 400\nwatermark = 8\n"
				      "int_active = high\nduration = 1.25\n"));
	assert_non_null(strstr(dump1, "rotate_size = 256M\nrotate_time = 1800\n"));
	assert_non_null(strstr(dump1, "int = gpiochip0:17:2\n"));
	assert_int_equal(b.duration_ns, 1250000000LL);
	assert_int_equal(b.rotate_bytes, a.rotate_bytes);
	assert_string_equal(b.user, "imulog");
	unlink(path);
	unlink(path2);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_every_key),
		cmocka_unit_test(test_command_line_overrides_file),
		cmocka_unit_test(test_error_classes),
		cmocka_unit_test(test_line_too_long),
		cmocka_unit_test(test_unreadable),
		cmocka_unit_test(test_mode_not_built),
		cmocka_unit_test(test_dump_reads_back),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
