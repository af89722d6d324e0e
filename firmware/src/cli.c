/* cli.c - command-line parsing and help. */
#include "cli.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "timeutil.h"

/* Rates both chips support (CTRL_REG1.DR tables of Linux fxas21002c_core.c, mma8452.c). */
static const double cli_rates[] = { 800.0, 400.0, 200.0, 100.0, 50.0, 12.5 };
#define CLI_RATES_TEXT "800, 400, 200, 100, 50, 12.5"
#define CLI_MAX_DURATION_S 31536000.0 /* one year */

enum {
	OPT_BUS = 256, OPT_GYRO_ADDR, OPT_ACCEL_ADDR, OPT_SENSORS, OPT_RATE, OPT_GYRO_RANGE,
	OPT_ACCEL_RANGE, OPT_OUT, OPT_DURATION, OPT_QUIET, OPT_MODE, OPT_HELP, OPT_VERSION,
};

static const struct option cli_options[] = {
	{ "bus", required_argument, NULL, OPT_BUS },
	{ "gyro-addr", required_argument, NULL, OPT_GYRO_ADDR },
	{ "accel-addr", required_argument, NULL, OPT_ACCEL_ADDR },
	{ "sensors", required_argument, NULL, OPT_SENSORS },
	{ "rate", required_argument, NULL, OPT_RATE },
	{ "gyro-range", required_argument, NULL, OPT_GYRO_RANGE },
	{ "accel-range", required_argument, NULL, OPT_ACCEL_RANGE },
	{ "out", required_argument, NULL, OPT_OUT },
	{ "duration", required_argument, NULL, OPT_DURATION },
	{ "mode", required_argument, NULL, OPT_MODE },
	{ "quiet", no_argument, NULL, 'q' },
	{ "help", no_argument, NULL, 'h' },
	{ "version", no_argument, NULL, 'V' },
	{ NULL, 0, NULL, 0 },
};

void cli_print_help(FILE *f)
{
	fprintf(f,
		"Usage: imulogd [options]\n"
		"Record an FXAS21002C gyroscope and an MMA8451Q accelerometer over Linux i2c-dev\n"
		"into an imulog recording (format v1.0).\n"
		"\n"
		"Options:\n"
		"  --bus N|PATH         I2C bus number or device path (default: 1, i.e. /dev/i2c-1)\n"
		"  --gyro-addr ADDR     FXAS21002C 7-bit address, 0x20 or 0x21 (default: 0x21)\n"
		"  --accel-addr ADDR    MMA8451Q 7-bit address, 0x1C or 0x1D (default: 0x1D)\n"
		"  --sensors LIST       comma-separated sensors to record: gyro,accel (default: gyro,accel)\n"
		"  --rate HZ            output data rate of both chips: " CLI_RATES_TEXT " (default: 200)\n"
		"  --gyro-range DPS     gyroscope full scale: 250, 500, 1000, 2000 (default: 250)\n"
		"  --accel-range G      accelerometer full scale: 2, 4, 8 (default: 2)\n"
		"  --out FILE|DIR       output file, or directory for imulog-YYYYMMDDTHHMMSSZ.imlog (UTC);\n"
		"                       an existing file is never overwritten (default: .)\n"
		"  --duration SECONDS   stop after this long, decimals allowed; 0 = until SIGINT/SIGTERM\n"
		"                       (default: 0)\n"
		"  --mode MODE          acquisition mode: timer (default: timer)\n"
		"  -q, --quiet          no progress or summary messages on stderr (errors still shown)\n"
		"  -h, --help           show this help and exit\n"
		"  -V, --version        show the version and exit\n"
		"\n"
		"At start imulogd prints one line 'recording to PATH' on stdout.\n"
		"\n"
		"Exit status:\n"
		"  0  success (duration reached, SIGINT or SIGTERM)\n"
		"  1  internal error\n"
		"  2  usage error (bad option or value)\n"
		"  3  bus or chip failure (no bus, no I2C_FUNC_I2C, chip absent or not answering,\n"
		"     wrong WHO_AM_I, configuration not taken, fatal bus error during the run)\n"
		"  4  cannot create the output file\n"
		"  5  I/O failure while recording (write or fsync failed; the file keeps what was written)\n");
}

static int fail(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail(char *err, size_t n, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(err, n, fmt, ap);
	va_end(ap);
	return -EINVAL;
}

static bool parse_ulong(const char *s, int base, unsigned long *out)
{
	char *end;

	if (!*s || *s == '-' || *s == '+' || *s == ' ')
		return false;
	errno = 0;
	*out = strtoul(s, &end, base);
	return errno == 0 && *end == '\0';
}

static bool parse_double(const char *s, double *out)
{
	char *end;

	if (!*s || *s == ' ')
		return false;
	errno = 0;
	*out = strtod(s, &end);
	return errno == 0 && *end == '\0' && isfinite(*out);
}

static int parse_bus(const char *s, struct cli_config *cfg, char *err, size_t n)
{
	unsigned long v;
	char tail;
	unsigned int num;
	int w;

	if (parse_ulong(s, 10, &v)) {
		if (v >= 0xFFFF)
			return fail(err, n, "invalid --bus '%s': bus number out of range", s);
		snprintf(cfg->bus_path, sizeof(cfg->bus_path), "/dev/i2c-%lu", v);
		cfg->bus_num = (uint16_t)v;
		return 0;
	}
	if (s[0] != '/')
		return fail(err, n, "invalid --bus '%s': expected a bus number or a /dev path", s);
	w = snprintf(cfg->bus_path, sizeof(cfg->bus_path), "%s", s);
	if (w < 0 || (size_t)w >= sizeof(cfg->bus_path))
		return fail(err, n, "invalid --bus: path too long");
	cfg->bus_num = 0xFFFF;
	if (sscanf(s, "/dev/i2c-%u%c", &num, &tail) == 1 && num < 0xFFFF && s[9] >= '0' && s[9] <= '9')
		cfg->bus_num = (uint16_t)num;
	return 0;
}

static int parse_addr(const char *opt, const char *s, uint8_t a, uint8_t b, uint8_t *out, char *err,
		      size_t n)
{
	unsigned long v;

	if (!parse_ulong(s, 0, &v) || (v != a && v != b))
		return fail(err, n, "invalid --%s '%s': must be 0x%02X or 0x%02X", opt, s, a, b);
	*out = (uint8_t)v;
	return 0;
}

static int parse_sensors(const char *s, struct cli_config *cfg, char *err, size_t n)
{
	char buf[64];
	char *save = NULL, *tok;

	if (strlen(s) >= sizeof(buf) || !*s)
		return fail(err, n, "invalid --sensors '%s': expected gyro, accel or gyro,accel", s);
	strcpy(buf, s);
	cfg->use_gyro = cfg->use_accel = false;
	for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		if (!strcmp(tok, "gyro"))
			cfg->use_gyro = true;
		else if (!strcmp(tok, "accel"))
			cfg->use_accel = true;
		else
			return fail(err, n, "invalid --sensors: unknown sensor '%s' (known: gyro, accel)",
				    tok);
	}
	if (!cfg->use_gyro && !cfg->use_accel)
		return fail(err, n, "invalid --sensors '%s': no sensor selected", s);
	return 0;
}

static int parse_rate(const char *s, double *out, char *err, size_t n)
{
	double v;

	if (parse_double(s, &v))
		for (size_t i = 0; i < sizeof(cli_rates) / sizeof(cli_rates[0]); i++)
			if (v == cli_rates[i]) {
				*out = v;
				return 0;
			}
	return fail(err, n, "invalid --rate '%s': supported rates are " CLI_RATES_TEXT " Hz", s);
}

static int parse_choice(const char *opt, const char *s, const unsigned int *allowed, size_t count,
			const char *allowed_text, unsigned int *out, char *err, size_t n)
{
	unsigned long v;

	if (parse_ulong(s, 10, &v))
		for (size_t i = 0; i < count; i++)
			if (v == allowed[i]) {
				*out = (unsigned int)v;
				return 0;
			}
	return fail(err, n, "invalid --%s '%s': must be one of %s", opt, s, allowed_text);
}

static int parse_duration(const char *s, int64_t *out, char *err, size_t n)
{
	double v;

	if (!parse_double(s, &v) || v < 0 || v > CLI_MAX_DURATION_S)
		return fail(err, n, "invalid --duration '%s': expected seconds, 0 to %.0f", s,
			    CLI_MAX_DURATION_S);
	*out = (int64_t)llround(v * (double)NS_PER_SEC);
	if (*out == 0 && v > 0) /* 0 means "until stopped": a tiny duration must not become that */
		return fail(err, n, "invalid --duration '%s': shorter than the clock's 1 ns (0 means "
			    "until stopped)", s);
	return 0;
}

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
	cfg->duration_ns = 0;
	cfg->quiet = false;
	cfg->mode = ACQ_MODE_TIMER;
}

int cli_parse(int argc, char **argv, struct cli_config *cfg, char *err, size_t errlen)
{
	static const unsigned int gyro_ranges[] = { 250, 500, 1000, 2000 };
	static const unsigned int accel_ranges[] = { 2, 4, 8 };
	int c, r = 0;

	cli_defaults(cfg);
	err[0] = '\0';
	optind = 0; /* full getopt reset (GNU), so the parser can run more than once */
	opterr = 0; /* we print our own messages */
	while ((c = getopt_long(argc, argv, ":qhV", cli_options, NULL)) != -1) {
		switch (c) {
		case OPT_BUS: r = parse_bus(optarg, cfg, err, errlen); break;
		case OPT_GYRO_ADDR:
			r = parse_addr("gyro-addr", optarg, 0x20, 0x21, &cfg->gyro_addr, err, errlen);
			break;
		case OPT_ACCEL_ADDR:
			r = parse_addr("accel-addr", optarg, 0x1C, 0x1D, &cfg->accel_addr, err, errlen);
			break;
		case OPT_SENSORS: r = parse_sensors(optarg, cfg, err, errlen); break;
		case OPT_RATE: r = parse_rate(optarg, &cfg->rate_hz, err, errlen); break;
		case OPT_GYRO_RANGE:
			r = parse_choice("gyro-range", optarg, gyro_ranges, 4, "250, 500, 1000, 2000",
					 &cfg->gyro_range_dps, err, errlen);
			break;
		case OPT_ACCEL_RANGE:
			r = parse_choice("accel-range", optarg, accel_ranges, 3, "2, 4, 8",
					 &cfg->accel_range_g, err, errlen);
			break;
		case OPT_OUT:
			if (!*optarg)
				r = fail(err, errlen, "invalid --out: empty path");
			cfg->out = optarg;
			break;
		case OPT_DURATION: r = parse_duration(optarg, &cfg->duration_ns, err, errlen); break;
		case OPT_MODE:
			switch (acq_mode_parse(optarg, &cfg->mode)) {
			case 0: break;
			case -ENOSYS:
				r = fail(err, errlen, "--mode %s is not built into this imulogd", optarg);
				break;
			default:
				r = fail(err, errlen, "invalid --mode '%s': modes are timer, drdy, fifo",
					 optarg);
			}
			break;
		case 'q': cfg->quiet = true; break;
		case 'h': cfg->action = CLI_HELP; break;
		case 'V': cfg->action = CLI_VERSION; break;
		case ':':
			r = fail(err, errlen, "option '%s' requires an argument", argv[optind - 1]);
			break;
		case '?':
		default:
			if (optopt)
				r = fail(err, errlen, "unknown option '-%c'", optopt);
			else
				r = fail(err, errlen, "unknown option '%s'", argv[optind - 1]);
			break;
		}
		if (r < 0)
			return r;
	}
	if (optind < argc)
		return fail(err, errlen, "unexpected argument '%s'", argv[optind]);
	return 0;
}
