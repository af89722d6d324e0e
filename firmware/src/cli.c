/* cli.c - the option table, its setters (one validation per option), the command line, the
 * config-file mapping (config.c reads the INI syntax), help and the effective-configuration dump. */
#include "cli.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <sched.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "acq_fifo.h"
#include "config.h"
#include "serial_baud.h"
#include "sysops.h"
#include "timeutil.h"

/* Rates both chips support (CTRL_REG1.DR tables of Linux fxas21002c_core.c, mma8452.c). */
static const double cli_rates[] = { 800.0, 400.0, 200.0, 100.0, 50.0, 12.5 };
#define CLI_RATES_TEXT "800, 400, 200, 100, 50, 12.5"
#define CLI_MAX_DURATION_S 31536000.0 /* one year */
#define CLI_MAX_STATUS_S 86400.0      /* one day */
#define CLI_MAX_ROTATE_BYTES (1024ULL * 1024ULL * 1024ULL * 1024ULL) /* 1 TiB */
#define CLI_MAX_GPIO_LINE 65535u

enum opt_id {
	OPT_BUS = 256, OPT_GYRO_ADDR, OPT_GYRO_RANGE, OPT_GYRO_INT, OPT_GYRO_ENABLED, OPT_ACCEL_ADDR,
	OPT_ACCEL_RANGE, OPT_ACCEL_INT, OPT_ACCEL_ENABLED, OPT_SENSORS, OPT_MODE, OPT_RATE,
	OPT_WATERMARK, OPT_INT_ACTIVE, OPT_DURATION, OPT_STATUS_INTERVAL, OPT_OUT,
	OPT_FSYNC_INTERVAL, OPT_ROTATE_SIZE, OPT_ROTATE_TIME, OPT_RT_PRIORITY, OPT_CPU, OPT_MLOCK,
	OPT_USER, OPT_CONFIG, OPT_CHECK_CONFIG, OPT_SELF_TEST, OPT_JSON,
	OPT_SERIAL, OPT_BAUD, OPT_SERIAL_ONLY,
};

/* A setter validates value and stores it; on a bad value it returns -EINVAL with the reason in
 * why, e.g. "must be 0x20 or 0x21". */
typedef int (*cli_setter)(struct cli_config *c, const char *value, char *why, size_t n);

struct cli_opt {
	enum opt_id id;
	const char *name;    /* long option, or NULL: config file only */
	int has_arg;
	const char *section; /* config file section and key, or NULL: command line only */
	const char *key;
	cli_setter set;
};

static int fail(char *why, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail(char *why, size_t n, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(why, n, fmt, ap);
	va_end(ap);
	return -EINVAL;
}

/* ---- value syntax ---- */

static bool parse_ulong(const char *s, int base, unsigned long *out)
{
	char *end;

	if (!*s || *s == '-' || *s == '+' || *s == ' ')
		return false;
	errno = 0;
	*out = strtoul(s, &end, base);
	return errno == 0 && *end == '\0';
}

static bool parse_long(const char *s, long *out)
{
	char *end;

	if (!*s || *s == '+' || *s == ' ')
		return false;
	errno = 0;
	*out = strtol(s, &end, 10);
	return errno == 0 && *end == '\0';
}

/* A finite decimal number, optionally followed by one of the suffixes in units (each char a unit
 * whose factor is in factors). */
static bool parse_number(const char *s, const char *units, const double *factors, double *out)
{
	char *end;

	if (!*s || *s == ' ')
		return false;
	errno = 0;
	*out = strtod(s, &end);
	if (errno || !isfinite(*out) || end == s)
		return false;
	if (*end && units) {
		const char *u = strchr(units, *end);

		if (!u || end[1])
			return false;
		*out *= factors[u - units];
		end++;
	}
	return *end == '\0' && isfinite(*out);
}

static bool parse_double(const char *s, double *out)
{
	return parse_number(s, NULL, NULL, out);
}

/* Seconds, with an optional s, m or h suffix. */
static bool parse_seconds(const char *s, double *out)
{
	static const double f[] = { 1.0, 60.0, 3600.0 };

	return parse_number(s, "smh", f, out);
}

static bool parse_bool(const char *s, bool *out)
{
	static const char *const yes[] = { "yes", "true", "on", "1" };
	static const char *const no[] = { "no", "false", "off", "0" };

	for (size_t i = 0; i < 4; i++) {
		if (!strcmp(s, yes[i]))
			return *out = true, true;
		if (!strcmp(s, no[i]))
			return *out = false, true;
	}
	return false;
}

/* ---- setters ---- */

static int set_bus(struct cli_config *c, const char *s, char *why, size_t n)
{
	unsigned long v;
	char tail;
	unsigned int num;
	int w;

	if (parse_ulong(s, 10, &v)) {
		if (v >= 0xFFFF)
			return fail(why, n, "bus number out of range (0..65534)");
		snprintf(c->bus_path, sizeof(c->bus_path), "/dev/i2c-%lu", v);
		c->bus_num = (uint16_t)v;
		return 0;
	}
	if (s[0] != '/')
		return fail(why, n, "expected a bus number or a /dev path");
	w = snprintf(c->bus_path, sizeof(c->bus_path), "%s", s);
	if (w < 0 || (size_t)w >= sizeof(c->bus_path))
		return fail(why, n, "path too long (at most %zu characters)",
				sizeof(c->bus_path) - 1);
	c->bus_num = 0xFFFF;
	if (sscanf(s, "/dev/i2c-%u%c", &num, &tail) == 1 && num < 0xFFFF && s[9] >= '0' && s[9] <= '9')
		c->bus_num = (uint16_t)num;
	return 0;
}

static int set_addr(const char *s, uint8_t a, uint8_t b, uint8_t *out, char *why, size_t n)
{
	unsigned long v;

	if (!parse_ulong(s, 0, &v) || (v != a && v != b))
		return fail(why, n, "must be 0x%02X or 0x%02X", a, b);
	*out = (uint8_t)v;
	return 0;
}

static int set_gyro_addr(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_addr(s, 0x20, 0x21, &c->gyro_addr, why, n);
}

static int set_accel_addr(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_addr(s, 0x1C, 0x1D, &c->accel_addr, why, n);
}

static int set_choice(const char *s, const unsigned int *allowed, size_t count,
		      const char *allowed_text, unsigned int *out, char *why, size_t n)
{
	unsigned long v;

	if (parse_ulong(s, 10, &v))
		for (size_t i = 0; i < count; i++)
			if (v == allowed[i]) {
				*out = (unsigned int)v;
				return 0;
			}
	return fail(why, n, "must be one of %s", allowed_text);
}

static int set_gyro_range(struct cli_config *c, const char *s, char *why, size_t n)
{
	static const unsigned int r[] = { 250, 500, 1000, 2000 };

	return set_choice(s, r, 4, "250, 500, 1000, 2000", &c->gyro_range_dps, why, n);
}

static int set_accel_range(struct cli_config *c, const char *s, char *why, size_t n)
{
	static const unsigned int r[] = { 2, 4, 8 };

	return set_choice(s, r, 3, "2, 4, 8", &c->accel_range_g, why, n);
}

/* CHIP:LINE[:PIN], or "none". CHIP may itself contain ':' unless its last part is a number. */
static int set_int_line(struct cli_int_line *il, const char *s, char *why, size_t n)
{
	char buf[128], *last, *prev;
	unsigned long line, pin = 1;

	if (!strcmp(s, "none")) {
		memset(il, 0, sizeof(*il));
		return 0;
	}
	if (strlen(s) >= sizeof(buf))
		return fail(why, n, "too long (expected CHIP:LINE[:PIN] or none)");
	strcpy(buf, s);
	last = strrchr(buf, ':');
	if (!last)
		return fail(why, n, "expected CHIP:LINE[:PIN] (e.g. gpiochip0:17:1) or none");
	*last++ = '\0';
	prev = strrchr(buf, ':');
	if (prev && parse_ulong(prev + 1, 10, &line)) {
		*prev = '\0';
		if (!parse_ulong(last, 10, &pin) || (pin != 1 && pin != 2))
			return fail(why, n, "PIN must be 1 or 2 (the chip's INT1 or INT2)");
	} else if (!parse_ulong(last, 10, &line)) {
		return fail(why, n, "LINE must be a line offset 0..%u", CLI_MAX_GPIO_LINE);
	}
	if (line > CLI_MAX_GPIO_LINE)
		return fail(why, n, "LINE must be a line offset 0..%u", CLI_MAX_GPIO_LINE);
	if (!buf[0] || strlen(buf) >= sizeof(il->chip))
		return fail(why, n, "CHIP must be a gpiochip name, /dev path or label of 1..%zu "
				"characters", sizeof(il->chip) - 1);
	il->wired = true;
	strcpy(il->chip, buf);
	il->line = (unsigned int)line;
	il->pin = (unsigned int)pin;
	return 0;
}

static int set_gyro_int(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_int_line(&c->gyro_int, s, why, n);
}

static int set_accel_int(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_int_line(&c->accel_int, s, why, n);
}

static int set_bool(const char *s, bool *out, char *why, size_t n)
{
	if (!parse_bool(s, out))
		return fail(why, n, "must be yes or no (true/false, on/off, 1/0)");
	return 0;
}

static int set_gyro_enabled(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_bool(s, &c->use_gyro, why, n);
}

static int set_accel_enabled(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_bool(s, &c->use_accel, why, n);
}

static int set_sensors(struct cli_config *c, const char *s, char *why, size_t n)
{
	char buf[64];
	char *save = NULL, *tok;
	bool gyro = false, accel = false;

	if (strlen(s) >= sizeof(buf) || !*s)
		return fail(why, n, "expected gyro, accel or gyro,accel");
	strcpy(buf, s);
	for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		if (!strcmp(tok, "gyro"))
			gyro = true;
		else if (!strcmp(tok, "accel"))
			accel = true;
		else
			return fail(why, n, "unknown sensor '%s' (known: gyro, accel)", tok);
	}
	if (!gyro && !accel)
		return fail(why, n, "no sensor selected (expected gyro, accel or gyro,accel)");
	c->use_gyro = gyro;
	c->use_accel = accel;
	return 0;
}

/* A mode known but not built in is stored too: the command line may still override a file's,
 * and cli_validate refuses it at the end ("--mode fifo is not built into this imulogd"). */
static int set_mode(struct cli_config *c, const char *s, char *why, size_t n)
{
	int r = acq_mode_parse(s, &c->mode);

	if (r == -ENOSYS) {
		for (int m = 0; strcmp(acq_mode_name((enum acq_mode)m), "?"); m++)
			if (!strcmp(acq_mode_name((enum acq_mode)m), s))
				c->mode = (enum acq_mode)m;
		return 0;
	}
	if (r < 0)
		return fail(why, n, "modes are timer, drdy, fifo");
	return 0;
}

static int set_rate(struct cli_config *c, const char *s, char *why, size_t n)
{
	double v;

	if (parse_double(s, &v))
		for (size_t i = 0; i < sizeof(cli_rates) / sizeof(cli_rates[0]); i++)
			if (v == cli_rates[i]) {
				c->rate_hz = v;
				return 0;
			}
	return fail(why, n, "supported rates are " CLI_RATES_TEXT " Hz");
}

static int set_watermark(struct cli_config *c, const char *s, char *why, size_t n)
{
	unsigned long v;

	if (!strcmp(s, "auto")) {
		c->fifo_watermark = 0;
		return 0;
	}
	if (!parse_ulong(s, 10, &v) || v < 1 || v > 31)
		return fail(why, n, "must be a sample count 1..31 (FIFO depth 32) or auto");
	c->fifo_watermark = (unsigned int)v;
	return 0;
}

static int set_int_active(struct cli_config *c, const char *s, char *why, size_t n)
{
	if (!strcmp(s, "high"))
		c->int_active_high = true;
	else if (!strcmp(s, "low"))
		c->int_active_high = false;
	else
		return fail(why, n, "must be high or low");
	return 0;
}

/* Seconds (s/m/h suffix) in [lo, hi], or 0 when zero_ok; stored in ns. */
static int set_seconds(const char *s, double lo, double hi, bool zero_ok, const char *range_text,
		       int64_t *out, char *why, size_t n)
{
	double v;

	if (!parse_seconds(s, &v) || v < 0 || v > hi || (v < lo && !(zero_ok && v == 0)))
		return fail(why, n, "expected %s", range_text);
	*out = (int64_t)llround(v * (double)NS_PER_SEC);
	if (*out == 0 && v > 0) /* 0 means "off" / "until stopped": a tiny value must not become it */
		return fail(why, n, "shorter than the clock's 1 ns (0 means %s)",
				zero_ok ? "off" : "until stopped");
	return 0;
}

static int set_duration(struct cli_config *c, const char *s, char *why, size_t n)
{
	double v;

	if (!parse_seconds(s, &v) || v < 0 || v > CLI_MAX_DURATION_S)
		return fail(why, n, "expected seconds (s/m/h suffix allowed), 0 to %.0f",
				CLI_MAX_DURATION_S);
	c->duration_ns = (int64_t)llround(v * (double)NS_PER_SEC);
	if (c->duration_ns == 0 && v > 0)
		return fail(why, n, "shorter than the clock's 1 ns (0 means until stopped)");
	return 0;
}

static int set_status_interval(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_seconds(s, 1.0, CLI_MAX_STATUS_S, true, "0 (off) or 1 s to 1 day (s/m/h suffix)",
			   &c->status_interval_ns, why, n);
}

static int set_fsync_interval(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_seconds(s, 0.01, 60.0, false, "0.01 to 60 s (s/m/h suffix)",
			   &c->fsync_interval_ns, why, n);
}

static int set_rotate_time(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_seconds(s, 10.0, CLI_MAX_DURATION_S, true,
			   "0 (off) or 10 s to 1 year (s/m/h suffix, e.g. 1h)",
			   &c->rotate_interval_ns, why, n);
}

static int set_rotate_size(struct cli_config *c, const char *s, char *why, size_t n)
{
	static const double f[] = { 1024.0, 1024.0, 1048576.0, 1073741824.0 };
	double v;

	if (!parse_number(s, "kKMG", f, &v) || v < 0 || v != floor(v) ||
	    v > (double)CLI_MAX_ROTATE_BYTES || (v > 0 && v < (double)CLI_MIN_ROTATE_BYTES))
		return fail(why, n, "expected 0 (off) or 1M to 1024G bytes (k, M, G = KiB, MiB, "
				"GiB)");
	c->rotate_bytes = (uint64_t)v;
	return 0;
}

static int set_out(struct cli_config *c, const char *s, char *why, size_t n)
{
	if (!*s)
		return fail(why, n, "empty path");
	if (strlen(s) >= sizeof(c->out_buf))
		return fail(why, n, "path too long (at most %zu characters)",
				sizeof(c->out_buf) - 1);
	strcpy(c->out_buf, s);
	c->out = c->out_buf;
	return 0;
}

static int set_rt_priority(struct cli_config *c, const char *s, char *why, size_t n)
{
	unsigned long v;

	if (!parse_ulong(s, 10, &v) || v > 99)
		return fail(why, n, "must be a SCHED_FIFO priority 1..99, or 0 (off)");
	c->rt_priority = (int)v;
	return 0;
}

static int set_cpu(struct cli_config *c, const char *s, char *why, size_t n)
{
	long v;

	if (!parse_long(s, &v) || v < -1 || v >= CPU_SETSIZE)
		return fail(why, n, "must be a CPU number 0..%d, or -1 (off)", CPU_SETSIZE - 1);
	c->cpu = (int)v;
	return 0;
}

static int set_mlock(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_bool(s ? s : "yes", &c->mlock, why, n);
}

static int set_user(struct cli_config *c, const char *s, char *why, size_t n)
{
	size_t len = strlen(s);

	if (len >= sizeof(c->user) || s[0] == '-' || strspn(s, "abcdefghijklmnopqrstuvwxyz"
			"ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") != len)
		return fail(why, n, "expected a user name (letters, digits, '.', '_', '-'; at "
				"most %zu characters), or empty for none", sizeof(c->user) - 1);
	strcpy(c->user, s);
	return 0;
}

static int set_config_path(struct cli_config *c, const char *s, char *why, size_t n)
{
	if (!*s || strlen(s) >= sizeof(c->config_path))
		return fail(why, n, "expected a file path of 1..%zu characters",
				sizeof(c->config_path) - 1);
	strcpy(c->config_path, s);
	return 0;
}

static int set_serial(struct cli_config *c, const char *s, char *why, size_t n)
{
	if (*s && s[0] != '/')
		return fail(why, n, "expected a tty path (/dev/ttyUSB0, /dev/serial0, ...), or empty "
				"for none");
	if (strlen(s) >= sizeof(c->serial_path))
		return fail(why, n, "path too long (at most %zu characters)",
				sizeof(c->serial_path) - 1);
	strcpy(c->serial_path, s);
	return 0;
}

static int set_baud(struct cli_config *c, const char *s, char *why, size_t n)
{
	unsigned long v;
	speed_t speed;

	if (!parse_ulong(s, 10, &v) || v > UINT_MAX || serial_baud_speed((unsigned int)v, &speed) < 0)
		return fail(why, n, "not a standard rate (%s)", serial_baud_list());
	c->baud = (unsigned int)v;
	return 0;
}

static int set_serial_only(struct cli_config *c, const char *s, char *why, size_t n)
{
	return set_bool(s ? s : "yes", &c->serial_only, why, n);
}

/* The options, in the order of --help and of the effective configuration. */
static const struct cli_opt cli_opts[] = {
	{ OPT_BUS, "bus", required_argument, "bus", "path", set_bus },
	{ OPT_GYRO_ENABLED, NULL, 0, "gyro", "enabled", set_gyro_enabled },
	{ OPT_GYRO_ADDR, "gyro-addr", required_argument, "gyro", "address", set_gyro_addr },
	{ OPT_GYRO_RANGE, "gyro-range", required_argument, "gyro", "range", set_gyro_range },
	{ OPT_GYRO_INT, "gyro-int", required_argument, "gyro", "int", set_gyro_int },
	{ OPT_ACCEL_ENABLED, NULL, 0, "accel", "enabled", set_accel_enabled },
	{ OPT_ACCEL_ADDR, "accel-addr", required_argument, "accel", "address", set_accel_addr },
	{ OPT_ACCEL_RANGE, "accel-range", required_argument, "accel", "range", set_accel_range },
	{ OPT_ACCEL_INT, "accel-int", required_argument, "accel", "int", set_accel_int },
	{ OPT_SENSORS, "sensors", required_argument, NULL, NULL, set_sensors },
	{ OPT_MODE, "mode", required_argument, "acquisition", "mode", set_mode },
	{ OPT_RATE, "rate", required_argument, "acquisition", "rate", set_rate },
	{ OPT_WATERMARK, "watermark", required_argument, "acquisition", "watermark", set_watermark },
	{ OPT_INT_ACTIVE, "int-active", required_argument, "acquisition", "int_active",
	  set_int_active },
	{ OPT_DURATION, "duration", required_argument, "acquisition", "duration", set_duration },
	{ OPT_STATUS_INTERVAL, "status-interval", required_argument, "acquisition",
	  "status_interval", set_status_interval },
	{ OPT_OUT, "out", required_argument, "output", "out", set_out },
	{ OPT_FSYNC_INTERVAL, "fsync-interval", required_argument, "output", "fsync_interval",
	  set_fsync_interval },
	{ OPT_ROTATE_SIZE, "rotate-size", required_argument, "output", "rotate_size",
	  set_rotate_size },
	{ OPT_ROTATE_TIME, "rotate-time", required_argument, "output", "rotate_time",
	  set_rotate_time },
	{ OPT_RT_PRIORITY, "rt-priority", required_argument, "system", "rt_priority",
	  set_rt_priority },
	{ OPT_CPU, "cpu", required_argument, "system", "cpu", set_cpu },
	{ OPT_MLOCK, "mlock", optional_argument, "system", "mlock", set_mlock },
	{ OPT_USER, "user", required_argument, "system", "user", set_user },
	{ OPT_SERIAL, "serial", required_argument, "serial", "device", set_serial },
	{ OPT_BAUD, "baud", required_argument, "serial", "baud", set_baud },
	{ OPT_SERIAL_ONLY, "serial-only", optional_argument, "serial", "only", set_serial_only },
	{ OPT_CONFIG, "config", required_argument, NULL, NULL, set_config_path },
};

#define CLI_N_OPTS (sizeof(cli_opts) / sizeof(cli_opts[0]))

static const char *const cli_sections[] = { "bus", "gyro", "accel", "acquisition", "output",
					    "system", "serial" };
#define CLI_N_SECTIONS (sizeof(cli_sections) / sizeof(cli_sections[0]))

void cli_print_help(FILE *f)
{
	fprintf(f,
		"Usage: imulogd [options]\n"
		"Record an FXAS21002C gyroscope and an MMA8451Q accelerometer over Linux i2c-dev\n"
		"into an imulog recording (format v1.1).\n"
		"\n"
		"Every option can also be set in the INI file given with --config (docs/config.md);\n"
		"the command line overrides the file.\n"
		"\n"
		"Chips:\n"
		"  --bus N|PATH         I2C bus number or device path (default: 1, i.e. /dev/i2c-1)\n"
		"  --gyro-addr ADDR     FXAS21002C 7-bit address, 0x20 or 0x21 (default: 0x21)\n"
		"  --accel-addr ADDR    MMA8451Q 7-bit address, 0x1C or 0x1D (default: 0x1D)\n"
		"  --sensors LIST       comma-separated sensors to record: gyro,accel (default: gyro,accel)\n"
		"  --gyro-range DPS     gyroscope full scale: 250, 500, 1000, 2000 (default: 250)\n"
		"  --accel-range G      accelerometer full scale: 2, 4, 8 (default: 2)\n"
		"  --gyro-int CHIP:LINE[:PIN]  GPIO line the gyro's INT1 or INT2 (PIN 1|2, default 1)\n"
		"                       is wired to; CHIP = gpiochip name, /dev path or label; none = not\n"
		"                       wired (default: none)\n"
		"  --accel-int CHIP:LINE[:PIN] the same for the accelerometer (default: none)\n"
		"  --int-active high|low  interrupt polarity programmed into both chips (default: low)\n"
		"\n"
		"Acquisition:\n"
		"  --mode MODE          timer, drdy or fifo (default: fifo)\n"
		"  --rate HZ            output data rate of both chips: " CLI_RATES_TEXT " (default: 200)\n"
		"  --watermark N|auto   FIFO watermark in samples, 1..31; auto: the most (at most 24,\n"
		"                       and a drain a second) that a 30 ms stall leaves room for: 23\n"
		"                       at 200 Hz, 17 at 400, 5 at 800 (default: auto)\n"
		"  --duration SECONDS   stop after this long (s/m/h suffix, decimals allowed);\n"
		"                       0 = until SIGINT/SIGTERM (default: 0)\n"
		"  --status-interval S  a status line on stderr every S seconds, 0 = off (default: 60)\n"
		"\n"
		"Output:\n"
		"  --out FILE|DIR       output file, or directory for imulog-YYYYMMDDTHHMMSSZ.imlog (UTC);\n"
		"                       an existing file is never overwritten (default: .)\n"
		"  --fsync-interval S   fsync at most every S seconds, 0.01..60 (default: 1)\n"
		"  --rotate-size SIZE   start a new file after SIZE bytes (k/M/G = KiB/MiB/GiB, at least\n"
		"                       1M); 0 = off (default: 0)\n"
		"  --rotate-time S      start a new file every S seconds (s/m/h, at least 10 s); 0 = off\n"
		"                       (default: 0)\n"
		"  -q, --quiet          no progress or summary messages on stderr (errors still shown)\n"
		"\n"
		"Serial stream (docs/imulogd.md, \"Serial streaming\"):\n"
		"  --serial TTY         also stream the recording's blocks to TTY in frames\n"
		"                       (docs/format.md, \"Serial stream\"; default: none)\n"
		"  --baud B             line rate, a standard rate; refused when it cannot carry the\n"
		"                       configuration with 10 %% to spare (default: 921600)\n"
		"  --serial-only[=yes|no]  the stream instead of a file (default: no)\n"
		"\n"
		"System:\n"
		"  --rt-priority N      run under SCHED_FIFO priority N, 1..99; 0 = off (default: 0)\n"
		"  --cpu N              pin to CPU N; -1 = off (default: -1)\n"
		"  --mlock[=yes|no]     lock all memory (mlockall) against paging (default: no)\n"
		"  --user NAME          drop root to NAME after opening the devices (default: none)\n"
		"\n"
		"Actions:\n"
		"  --config FILE        read options from FILE first\n"
		"  --check-config       check the file and options (also that --user and the --out\n"
		"                       directory exist), print the effective configuration, exit\n"
		"  --self-test          run both chips' self-test and report the deflections, exit\n"
		"  --json               with --self-test: the report as one JSON document on stdout\n"
		"  -h, --help           show this help and exit\n"
		"  -V, --version        show the version and exit\n"
		"\n"
		"At start imulogd prints one line 'recording to PATH' on stdout.\n"
		"\n"
		"Exit status:\n"
		"  0  success (duration reached, SIGINT or SIGTERM; --check-config: valid; --self-test:\n"
		"     every axis passed)\n"
		"  1  internal error\n"
		"  2  usage error (bad option, value or config file)\n"
		"  3  bus or chip failure (no bus, no I2C_FUNC_I2C, chip absent or not answering,\n"
		"     wrong WHO_AM_I, configuration not taken, fatal bus error during the run);\n"
		"     scheduling, memory lock or privilege drop refused\n"
		"  4  cannot create the output file\n"
		"  5  I/O failure while recording (write or fsync failed; the file keeps what was written)\n"
		"  6  --self-test: a deflection outside its pass band\n");
}

/* ---- the effective configuration ---- */

/* ns as decimal seconds, exactly ("1", "0.01", "1.5"). */
static void print_seconds(FILE *f, int64_t ns)
{
	char frac[16];
	size_t len;

	if (ns % NS_PER_SEC == 0) {
		fprintf(f, "%lld", (long long)(ns / NS_PER_SEC));
		return;
	}
	snprintf(frac, sizeof(frac), "%09lld", (long long)(ns % NS_PER_SEC));
	len = strlen(frac);
	while (len > 1 && frac[len - 1] == '0')
		frac[--len] = '\0';
	fprintf(f, "%lld.%s", (long long)(ns / NS_PER_SEC), frac);
}

static void print_size(FILE *f, uint64_t b)
{
	static const char suffix[] = "GMk";
	static const uint64_t unit[] = { 1ULL << 30, 1ULL << 20, 1ULL << 10 };

	for (size_t i = 0; i < 3; i++)
		if (b && b % unit[i] == 0) {
			fprintf(f, "%llu%c", (unsigned long long)(b / unit[i]), suffix[i]);
			return;
		}
	fprintf(f, "%llu", (unsigned long long)b);
}

static void print_int_line(FILE *f, const struct cli_int_line *il)
{
	if (il->wired)
		fprintf(f, "%s:%u:%u", il->chip, il->line, il->pin);
	else
		fputs("none", f);
}

static void print_value(FILE *f, const struct cli_config *c, enum opt_id id)
{
	switch (id) {
	case OPT_BUS: fputs(c->bus_path, f); break;
	case OPT_GYRO_ENABLED: fputs(c->use_gyro ? "yes" : "no", f); break;
	case OPT_GYRO_ADDR: fprintf(f, "0x%02X", c->gyro_addr); break;
	case OPT_GYRO_RANGE: fprintf(f, "%u", c->gyro_range_dps); break;
	case OPT_GYRO_INT: print_int_line(f, &c->gyro_int); break;
	case OPT_ACCEL_ENABLED: fputs(c->use_accel ? "yes" : "no", f); break;
	case OPT_ACCEL_ADDR: fprintf(f, "0x%02X", c->accel_addr); break;
	case OPT_ACCEL_RANGE: fprintf(f, "%u", c->accel_range_g); break;
	case OPT_ACCEL_INT: print_int_line(f, &c->accel_int); break;
	case OPT_MODE: fputs(acq_mode_name(c->mode), f); break;
	case OPT_RATE: fprintf(f, "%g", c->rate_hz); break;
	case OPT_WATERMARK:
		if (c->fifo_watermark)
			fprintf(f, "%u", c->fifo_watermark);
		else
			fprintf(f, "auto");
		break;
	case OPT_INT_ACTIVE: fputs(c->int_active_high ? "high" : "low", f); break;
	case OPT_DURATION: print_seconds(f, c->duration_ns); break;
	case OPT_STATUS_INTERVAL: print_seconds(f, c->status_interval_ns); break;
	case OPT_OUT: fputs(c->out, f); break;
	case OPT_FSYNC_INTERVAL: print_seconds(f, c->fsync_interval_ns); break;
	case OPT_ROTATE_SIZE: print_size(f, c->rotate_bytes); break;
	case OPT_ROTATE_TIME: print_seconds(f, c->rotate_interval_ns); break;
	case OPT_RT_PRIORITY: fprintf(f, "%d", c->rt_priority); break;
	case OPT_CPU: fprintf(f, "%d", c->cpu); break;
	case OPT_MLOCK: fputs(c->mlock ? "yes" : "no", f); break;
	case OPT_USER: fputs(c->user, f); break;
	case OPT_SERIAL: fputs(c->serial_path, f); break;
	case OPT_BAUD: fprintf(f, "%u", c->baud); break;
	case OPT_SERIAL_ONLY: fputs(c->serial_only ? "yes" : "no", f); break;
	case OPT_SENSORS: case OPT_CONFIG: case OPT_CHECK_CONFIG: case OPT_SELF_TEST:
	case OPT_JSON: break;
	}
}

int cli_print_config(const struct cli_config *c, FILE *f)
{
	fputs("# imulogd effective configuration (imulogd --check-config)\n", f);
	for (size_t s = 0; s < CLI_N_SECTIONS; s++) {
		fprintf(f, "%s[%s]\n", s ? "\n" : "", cli_sections[s]);
		for (size_t i = 0; i < CLI_N_OPTS; i++) {
			if (!cli_opts[i].section || strcmp(cli_opts[i].section, cli_sections[s]))
				continue;
			fprintf(f, "%s =", cli_opts[i].key);
			if ((cli_opts[i].id != OPT_USER || c->user[0]) &&
			    (cli_opts[i].id != OPT_SERIAL || c->serial_path[0])) { /* "key =": none */
				fputc(' ', f);
				print_value(f, c, cli_opts[i].id);
			}
			fputc('\n', f);
		}
	}
	return fflush(f) == 0 && !ferror(f) ? 0 : -EIO;
}

int cli_check_config_main(const struct cli_config *cfg)
{
	char err[512];

	if (sysops_check(cfg, err, sizeof(err)) < 0) {
		fprintf(stderr, "imulogd: %s\n", err);
		return EXIT_USAGE;
	}
	if (cli_print_config(cfg, stdout) < 0) {
		fprintf(stderr, "imulogd: cannot write the configuration to stdout\n");
		return EXIT_INTERNAL;
	}
	return EXIT_OK;
}

/* ---- the config file ---- */

struct file_ctx {
	struct cli_config *cfg;
	unsigned int line_of[CLI_N_OPTS]; /* line an option was set on, 0 = not yet */
};

static void list_keys(const char *section, char *buf, size_t n)
{
	size_t used = 0;

	buf[0] = '\0';
	for (size_t i = 0; i < CLI_N_OPTS && used < n; i++)
		if (cli_opts[i].section && !strcmp(cli_opts[i].section, section)) {
			int w = snprintf(buf + used, n - used, "%s%s", used ? ", " : "",
					 cli_opts[i].key);
			if (w < 0)
				break;
			used += (size_t)w;
		}
}

static int file_entry(void *vctx, const char *section, const char *key, const char *value,
		      unsigned int line, char *why, size_t n)
{
	struct file_ctx *ctx = vctx;
	char reason[256], keys[256];
	size_t s;
	int r;

	if (!section)
		return fail(why, n, "key '%s' before any [section] (sections: bus, gyro, accel, "
				"acquisition, output, system, serial)", key);
	for (s = 0; s < CLI_N_SECTIONS && strcmp(section, cli_sections[s]); s++)
		;
	if (s == CLI_N_SECTIONS)
		return fail(why, n, "unknown section [%s] (sections: bus, gyro, accel, "
				"acquisition, output, system, serial)", section);
	if (!key)
		return 0;
	for (size_t i = 0; i < CLI_N_OPTS; i++) {
		const struct cli_opt *o = &cli_opts[i];

		if (!o->section || strcmp(o->section, section) || strcmp(o->key, key))
			continue;
		if (ctx->line_of[i])
			return fail(why, n, "duplicate key '%s' in [%s] (first set on line %u)",
					key, section, ctx->line_of[i]);
		ctx->line_of[i] = line;
		reason[0] = '\0';
		r = o->set(ctx->cfg, value, reason, sizeof(reason));
		if (r < 0)
			return fail(why, n, "invalid [%s] %s '%s': %s", section, key, value,
					reason);
		return 0;
	}
	list_keys(section, keys, sizeof(keys));
	return fail(why, n, "unknown key '%s' in [%s] (keys: %s)", key, section, keys);
}

/* ---- the command line ---- */

static void cli_defaults(struct cli_config *cfg)
{
	memset(cfg, 0, sizeof(*cfg));
	cfg->action = CLI_RUN;
	snprintf(cfg->bus_path, sizeof(cfg->bus_path), "/dev/i2c-%s", CLI_DEFAULT_BUS);
	cfg->bus_num = 1;
	cfg->gyro_addr = CLI_DEFAULT_GYRO_ADDR;
	cfg->accel_addr = CLI_DEFAULT_ACCEL_ADDR;
	cfg->use_gyro = true;
	cfg->use_accel = true;
	cfg->rate_hz = CLI_DEFAULT_RATE_HZ;
	cfg->gyro_range_dps = CLI_DEFAULT_GYRO_RANGE;
	cfg->accel_range_g = CLI_DEFAULT_ACCEL_RANGE;
	cfg->out = CLI_DEFAULT_OUT;
	cfg->mode = CLI_DEFAULT_MODE;
	cfg->fifo_watermark = CLI_DEFAULT_WATERMARK;
	cfg->fsync_interval_ns = CLI_DEFAULT_FSYNC_NS;
	cfg->status_interval_ns = CLI_DEFAULT_STATUS_NS;
	cfg->cpu = -1;
	cfg->baud = SERIAL_DEFAULT_BAUD;
}

/* The getopt table: every named option of cli_opts, then the plain flags. */
static void build_longopts(struct option *lo)
{
	size_t k = 0;

	for (size_t i = 0; i < CLI_N_OPTS; i++)
		if (cli_opts[i].name)
			lo[k++] = (struct option){ cli_opts[i].name, cli_opts[i].has_arg, NULL,
						   (int)cli_opts[i].id };
	lo[k++] = (struct option){ "check-config", no_argument, NULL, OPT_CHECK_CONFIG };
	lo[k++] = (struct option){ "self-test", no_argument, NULL, OPT_SELF_TEST };
	lo[k++] = (struct option){ "json", no_argument, NULL, OPT_JSON };
	lo[k++] = (struct option){ "quiet", no_argument, NULL, 'q' };
	lo[k++] = (struct option){ "help", no_argument, NULL, 'h' };
	lo[k++] = (struct option){ "version", no_argument, NULL, 'V' };
	lo[k] = (struct option){ NULL, 0, NULL, 0 };
}

static const struct cli_opt *find_opt(int id)
{
	for (size_t i = 0; i < CLI_N_OPTS; i++)
		if ((int)cli_opts[i].id == id)
			return &cli_opts[i];
	return NULL;
}

/* One getopt pass over argv. Pass 0 takes only --config (and reports syntax errors); pass 1
 * applies everything else. */
static int cli_pass(int argc, char **argv, struct cli_config *cfg, int pass, char *err,
		    size_t errlen)
{
	struct option lo[CLI_N_OPTS + 7];
	char why[256];
	int c, r;

	build_longopts(lo);
	optind = 0; /* full getopt reset (GNU), so the parser can run more than once */
	opterr = 0; /* we print our own messages */
	while ((c = getopt_long(argc, argv, ":qhV", lo, NULL)) != -1) {
		const struct cli_opt *o;

		switch (c) {
		case ':':
			return fail(err, errlen, "option '%s' requires an argument", argv[optind - 1]);
		case '?':
			if (optopt)
				return fail(err, errlen, "unknown option '-%c'", optopt);
			return fail(err, errlen, "unknown option '%s'", argv[optind - 1]);
		case 'q':
			cfg->quiet = true;
			continue;
		case 'h':
			cfg->action = CLI_HELP;
			continue;
		case 'V':
			cfg->action = CLI_VERSION;
			continue;
		case OPT_CHECK_CONFIG:
			cfg->action = CLI_CHECK_CONFIG;
			continue;
		case OPT_SELF_TEST:
			cfg->action = CLI_SELF_TEST;
			continue;
		case OPT_JSON:
			cfg->json = true;
			continue;
		default:
			break;
		}
		o = find_opt(c);
		if (!o)
			return fail(err, errlen, "unknown option '%s'", argv[optind - 1]);
		if ((pass == 0) != (o->id == OPT_CONFIG))
			continue;
		why[0] = '\0';
		r = o->set(cfg, optarg, why, sizeof(why));
		if (r < 0)
			return fail(err, errlen, "invalid --%s '%s': %s", o->name, optarg ? optarg : "",
				    why);
	}
	if (optind < argc)
		return fail(err, errlen, "unexpected argument '%s'", argv[optind]);
	return 0;
}

/* What the configured recording streams per second (serial_baud.h). */
static void serial_load_of(const struct cli_config *cfg, struct serial_load *l)
{
	unsigned int wm = cfg->fifo_watermark ? cfg->fifo_watermark
					      : acq_fifo_default_watermark(cfg->rate_hz);

	*l = (struct serial_load){
		.rate_hz = cfg->rate_hz,
		.n_sensors = (cfg->use_gyro ? 1u : 0u) + (cfg->use_accel ? 1u : 0u),
		.n_temp = cfg->use_gyro ? 1u : 0u, /* the FXAS21002C's TEMP register */
		.fifo_watermark = cfg->mode == ACQ_MODE_FIFO ? wm : 0,
		.flush_interval_ns = cfg->fsync_interval_ns < 1000000000LL ? cfg->fsync_interval_ns
									 : 1000000000LL,
		.status_interval_ns = cfg->status_interval_ns,
	};
}

/* The serial options together: a stream needs a tty, and its rate must carry it. */
static int check_serial(const struct cli_config *cfg, char *err, size_t n)
{
	struct serial_load l;

	if (cfg->serial_only && !cfg->serial_path[0])
		return fail(err, n, "--serial-only needs --serial TTY");
	if (cfg->serial_only && (cfg->rotate_bytes || cfg->rotate_interval_ns))
		return fail(err, n, "--serial-only writes no file to rotate (--rotate-size, "
			    "--rotate-time)");
	if (!cfg->serial_path[0])
		return 0;
	serial_load_of(cfg, &l);
	return serial_baud_check(cfg->baud, &l, err, n) < 0 ? -EINVAL : 0;
}

/* Checks across options, after the file and the command line. */
static int cli_validate(const struct cli_config *cfg, char *err, size_t n)
{
	enum acq_mode m;

	if (!cfg->use_gyro && !cfg->use_accel)
		return fail(err, n, "no sensor selected ([gyro] and [accel] enabled = no)");
	if (cfg->json && cfg->action != CLI_SELF_TEST)
		return fail(err, n, "--json is only for --self-test");
	if (cfg->gyro_int.wired && cfg->accel_int.wired &&
	    !strcmp(cfg->gyro_int.chip, cfg->accel_int.chip) &&
	    cfg->gyro_int.line == cfg->accel_int.line)
		return fail(err, n, "--gyro-int and --accel-int name the same line %s:%u",
			    cfg->gyro_int.chip, cfg->gyro_int.line);
	if ((cfg->action == CLI_RUN || cfg->action == CLI_CHECK_CONFIG) &&
	    acq_mode_parse(acq_mode_name(cfg->mode), &m) == -ENOSYS)
		return fail(err, n, "--mode %s is not built into this imulogd", acq_mode_name(cfg->mode));
	if (cfg->action == CLI_RUN || cfg->action == CLI_CHECK_CONFIG)
		return check_serial(cfg, err, n);
	return 0;
}

int cli_parse(int argc, char **argv, struct cli_config *cfg, char *err, size_t errlen)
{
	int r;

	cli_defaults(cfg);
	err[0] = '\0';
	r = cli_pass(argc, argv, cfg, 0, err, errlen);
	if (r < 0)
		return r;
	if (cfg->action == CLI_HELP || cfg->action == CLI_VERSION)
		return 0;
	if (cfg->config_path[0]) {
		struct file_ctx ctx = { .cfg = cfg };

		if (config_read(cfg->config_path, file_entry, &ctx, err, errlen) < 0)
			return -EINVAL;
	}
	cfg->action = CLI_RUN;
	cfg->quiet = false;
	r = cli_pass(argc, argv, cfg, 1, err, errlen);
	if (r < 0)
		return r;
	if (cfg->action == CLI_HELP || cfg->action == CLI_VERSION)
		return 0;
	return cli_validate(cfg, err, errlen);
}
