/*
 * scenario.c - scenario defaults and the `key = value` file parser (see docs/simulator.md).
 *
 * Linked into both the wrapper and the preload library, so it uses only stdio and no
 * interposed state.  Every key is optional; an unknown key, a key in the wrong section, a
 * repeated key or a bad value is an error naming FILE:LINE.
 */
#include "scenario.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum section { SEC_GLOBAL, SEC_GYRO, SEC_ACCEL, SEC_GPIO, SEC_FAULT };

static void scn_gpio_defaults(struct scn_gpio *g);
static const char *scn_gpio_key(struct scn_gpio *g, const char *key, char *val, unsigned *seen);
static const char *scn_gpio_check(const struct scn_gpio *g);
static void scn_vtime_defaults(struct scenario *s);
static const char *scn_vtime_key(struct scenario *s, const char *key, char *val, unsigned *seen);
static const char *scn_fault_begin(struct scenario *s, int line);
static const char *scn_fault_key(struct scenario *s, const char *key, char *val);
static int scn_faults_finish(struct scenario *s, char *err, size_t errlen, const char *path);
static const char scn_not_mine[] = ""; /* scn_vtime_key: "not a virtual-time key" */
static void scn_signal_defaults(struct scn_signal *g);
static int scn_signal_key(struct scn_signal *g, const char *key, char *val, unsigned *seen,
			  const char **problem);

void scenario_defaults(struct scenario *s)
{
	memset(s, 0, sizeof(*s));
	s->seed = 1;
	s->bus = 1;

	s->gyro.present = true;
	s->gyro.address = 0x21;
	s->gyro.who_am_i = 0xD7;
	s->gyro.odr_error_ppm = 2000.0;
	s->gyro.bias[0] = 0.30;
	s->gyro.bias[1] = -0.20;
	s->gyro.bias[2] = 0.10;
	for (int i = 0; i < 3; i++)
		s->gyro.white_noise[i] = 0.025;
	s->gyro.temperature_c = 25.0;
	s->gyro.reset_time_ms = 1.0;
	s->gyro.reset_write_acked = false;

	s->accel.present = true;
	s->accel.address = 0x1D;
	s->accel.who_am_i = 0x1A;
	s->accel.odr_error_ppm = -1000.0;
	s->accel.bias[0] = 0.005;
	s->accel.bias[1] = -0.010;
	s->accel.bias[2] = 0.008;
	for (int i = 0; i < 3; i++)
		s->accel.white_noise[i] = 99e-6;
	s->accel.gravity[2] = 1.0;
	s->accel.temperature_c = 25.0;
	s->accel.reset_time_ms = 1.0;
	s->accel.reset_write_acked = true;
	scn_signal_defaults(&s->gyro.sig);
	scn_signal_defaults(&s->accel.sig);
	scn_gpio_defaults(&s->gpio);
	scn_vtime_defaults(s);
}

static int parse_u64(const char *t, uint64_t *out)
{
	char *end;

	if (!*t || *t == '-' || *t == '+')
		return -1;
	errno = 0;
	unsigned long long v = strtoull(t, &end, 0);
	if (errno || *end)
		return -1;
	*out = v;
	return 0;
}

int scenario_parse_seed(const char *text, uint64_t *out)
{
	return parse_u64(text, out);
}

int scenario_parse_bus(const char *text, int *out)
{
	uint64_t v;

	if (parse_u64(text, &v) || v > 1023)
		return -1;
	*out = (int)v;
	return 0;
}

/* Split value into up to max doubles separated by whitespace or commas; returns the count or -1. */
static int parse_doubles(char *t, double *out, int max)
{
	int n = 0;
	char *p = t;

	for (;;) {
		while (*p && (isspace((unsigned char)*p) || *p == ','))
			p++;
		if (!*p)
			break;
		if (n == max)
			return -1;
		char *end;
		errno = 0;
		double v = strtod(p, &end);
		if (end == p || errno || !isfinite(v))
			return -1;
		if (*end && !isspace((unsigned char)*end) && *end != ',')
			return -1;
		out[n++] = v;
		p = end;
	}
	return n;
}

static int parse_bool(const char *t, bool *out)
{
	static const char *const yes[] = { "yes", "true", "on", "1" };
	static const char *const no[] = { "no", "false", "off", "0" };

	for (size_t i = 0; i < 4; i++) {
		if (!strcmp(t, yes[i])) {
			*out = true;
			return 0;
		}
		if (!strcmp(t, no[i])) {
			*out = false;
			return 0;
		}
	}
	return -1;
}

static char *trim(char *s)
{
	while (isspace((unsigned char)*s))
		s++;
	char *e = s + strlen(s);
	while (e > s && isspace((unsigned char)e[-1]))
		*--e = '\0';
	return s;
}

/* Key table: which sections accept a key, and a bit to detect repeats. */
struct key_def {
	const char *name;
	unsigned sections; /* bit per enum section */
};

static const struct key_def keys[] = {
	{ "seed", 1u << SEC_GLOBAL },
	{ "bus", 1u << SEC_GLOBAL },
	{ "present", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "address", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "who_am_i", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "odr_error_ppm", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "bias", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "white_noise", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "gravity", 1u << SEC_ACCEL },
	{ "temperature_c", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "reset_time_ms", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "reset_write_acked", 1u << SEC_GYRO },
};
#define NKEYS (sizeof(keys) / sizeof(keys[0]))

static const char *const section_name[] = { "global section", "[gyro]", "[accel]", "[gpio]",
					      "[fault]" };

/* Apply one key; returns NULL or a static problem description. */
static const char *apply(struct scenario *s, enum section sec, const char *key, char *val)
{
	struct scn_chip *c = sec == SEC_GYRO ? &s->gyro : &s->accel;
	double d[3];
	int n;

	if (!strcmp(key, "seed"))
		return parse_u64(val, &s->seed) ? "seed must be an unsigned integer" : NULL;
	if (!strcmp(key, "bus"))
		return scenario_parse_bus(val, &s->bus) ? "bus must be an integer 0..1023" : NULL;
	if (!strcmp(key, "present"))
		return parse_bool(val, &c->present) ? "present must be yes or no" : NULL;
	if (!strcmp(key, "reset_write_acked"))
		return parse_bool(val, &c->reset_write_acked) ? "reset_write_acked must be yes or no"
							       : NULL;
	if (!strcmp(key, "address") || !strcmp(key, "who_am_i")) {
		uint64_t v;
		if (parse_u64(val, &v))
			return "expected an integer (decimal or 0x hex)";
		if (!strcmp(key, "address")) {
			if (v < 0x03 || v > 0x77)
				return "address must be a 7-bit address 0x03..0x77";
			c->address = (uint8_t)v;
		} else {
			if (v > 0xFF)
				return "who_am_i must be 0x00..0xFF";
			c->who_am_i = (uint8_t)v;
		}
		return NULL;
	}
	if (!strcmp(key, "bias") || !strcmp(key, "gravity")) {
		if (parse_doubles(val, d, 3) != 3)
			return "expected 3 numbers (x y z)";
		memcpy(!strcmp(key, "bias") ? c->bias : c->gravity, d, sizeof(d));
		return NULL;
	}
	if (!strcmp(key, "white_noise")) {
		n = parse_doubles(val, d, 3);
		if (n != 1 && n != 3)
			return "expected 1 or 3 numbers (units/sqrt(Hz))";
		for (int i = 0; i < 3; i++) {
			c->white_noise[i] = d[n == 1 ? 0 : i];
			if (c->white_noise[i] < 0)
				return "white_noise must not be negative";
		}
		return NULL;
	}
	n = parse_doubles(val, d, 1);
	if (n != 1)
		return "expected one number";
	if (!strcmp(key, "odr_error_ppm")) {
		if (d[0] <= -100000.0 || d[0] >= 100000.0)
			return "odr_error_ppm must be within +-100000";
		c->odr_error_ppm = d[0];
	} else if (!strcmp(key, "temperature_c")) {
		if (d[0] < -128.0 || d[0] > 127.0)
			return "temperature_c must be within -128..127";
		c->temperature_c = d[0];
	} else if (!strcmp(key, "reset_time_ms")) {
		if (d[0] < 0.0 || d[0] > 10000.0)
			return "reset_time_ms must be within 0..10000";
		c->reset_time_ms = d[0];
	}
	return NULL;
}

static int scn_fail(char *err, size_t errlen, const char *path, int line, const char *fmt, ...)
{
	char msg[SCN_ERR_MAX];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	if (err && errlen) {
		if (line > 0)
			snprintf(err, errlen, "%s:%d: %s", path, line, msg);
		else
			snprintf(err, errlen, "%s: %s", path, msg);
	}
	return -1;
}

int scenario_load(struct scenario *s, const char *path, char *err, size_t errlen)
{
	FILE *f = fopen(path, "re");
	char buf[1024];
	enum section sec = SEC_GLOBAL;
	unsigned seen[5] = { 0, 0, 0, 0, 0 };
	unsigned seen_vtime = 0;
	unsigned seen_sig[3] = { 0, 0, 0 }; /* signal keys, per section */
	int line = 0;
	int rc = 0;

	if (!f)
		return scn_fail(err, errlen, path, 0, "cannot open: %s", strerror(errno));
	while (fgets(buf, sizeof(buf), f)) {
		line++;
		size_t len = strlen(buf);
		if (len == sizeof(buf) - 1 && buf[len - 1] != '\n' && !feof(f)) {
			rc = scn_fail(err, errlen, path, line, "line too long");
			break;
		}
		char *hash = strchr(buf, '#');
		if (hash)
			*hash = '\0';
		char *t = trim(buf);
		if (!*t)
			continue;
		if (*t == '[') {
			if (!strcmp(t, "[gyro]")) {
				sec = SEC_GYRO;
			} else if (!strcmp(t, "[accel]")) {
				sec = SEC_ACCEL;
			} else if (!strcmp(t, "[gpio]")) {
				sec = SEC_GPIO;
			} else if (!strcmp(t, "[fault]")) {
				sec = SEC_FAULT;
				const char *problem = scn_fault_begin(s, line);
				if (problem) {
					rc = scn_fail(err, errlen, path, line, "%s", problem);
					break;
				}
			} else {
				rc = scn_fail(err, errlen, path, line,
					  "unknown section %s (expected [gyro] or [accel])", t);
				break;
			}
			continue;
		}
		char *eq = strchr(t, '=');
		if (!eq) {
			rc = scn_fail(err, errlen, path, line, "expected 'key = value'");
			break;
		}
		*eq = '\0';
		char *key = trim(t);
		char *val = trim(eq + 1);
		if (sec == SEC_GPIO) {
			const char *problem = scn_gpio_key(&s->gpio, key, val, &seen[SEC_GPIO]);
			if (problem) {
				rc = scn_fail(err, errlen, path, line, "%s", problem);
				break;
			}
			continue;
		}
		if (sec == SEC_FAULT || sec == SEC_GLOBAL) {
			const char *problem = sec == SEC_FAULT ? scn_fault_key(s, key, val)
							       : scn_vtime_key(s, key, val, &seen_vtime);
			if (problem && problem != scn_not_mine) {
				rc = scn_fail(err, errlen, path, line, "%s: %s", key, problem);
				break;
			}
			if (!problem)
				continue;
		}
		if (sec == SEC_GYRO || sec == SEC_ACCEL) {
			const char *problem;
			struct scn_chip *sc = sec == SEC_GYRO ? &s->gyro : &s->accel;
			if (scn_signal_key(&sc->sig, key, val, &seen_sig[sec], &problem)) {
				if (problem) {
					rc = scn_fail(err, errlen, path, line, "%s: %s", key, problem);
					break;
				}
				continue;
			}
		}
		size_t k;
		for (k = 0; k < NKEYS; k++)
			if (!strcmp(keys[k].name, key))
				break;
		if (k == NKEYS) {
			rc = scn_fail(err, errlen, path, line, "unknown key '%s'", key);
			break;
		}
		if (!(keys[k].sections & (1u << sec))) {
			rc = scn_fail(err, errlen, path, line, "key '%s' is not allowed in the %s", key,
				  section_name[sec]);
			break;
		}
		if (seen[sec] & (1u << k)) {
			rc = scn_fail(err, errlen, path, line, "key '%s' repeated in the %s", key,
				  section_name[sec]);
			break;
		}
		seen[sec] |= 1u << k;
		if (!*val) {
			rc = scn_fail(err, errlen, path, line, "missing value for '%s'", key);
			break;
		}
		const char *problem = apply(s, sec, key, val);
		if (problem) {
			rc = scn_fail(err, errlen, path, line, "%s: %s", key, problem);
			break;
		}
	}
	if (!rc && ferror(f))
		rc = scn_fail(err, errlen, path, 0, "read error");
	fclose(f);
	if (!rc && s->gyro.present && s->accel.present && s->gyro.address == s->accel.address)
		rc = scn_fail(err, errlen, path, 0, "gyro and accel share address 0x%02X",
			  s->gyro.address);
	if (!rc && scn_gpio_check(&s->gpio))
		rc = scn_fail(err, errlen, path, 0, "[gpio]: %s", scn_gpio_check(&s->gpio));
	if (!rc)
		rc = scn_faults_finish(s, err, errlen, path);
	return rc;
}

/* ---- [gpio] section (owner: gpio_sim.c; docs/simulator.md "GPIO edges") ------------------ */

static const char *const gpio_pin_key[SCN_NPINS] = { "gyro_int1", "gyro_int2", "accel_int1",
						     "accel_int2" };

static void scn_gpio_defaults(struct scn_gpio *g)
{
	snprintf(g->chip_name, sizeof(g->chip_name), "gpiochip0");
	snprintf(g->chip_path, sizeof(g->chip_path), "/dev/gpiochip0");
	snprintf(g->chip_label, sizeof(g->chip_label), "imusim");
	g->num_lines = 54; /* a BCM2835 gpiochip0 */
	g->line[SCN_GYRO_INT1] = 17;
	g->line[SCN_GYRO_INT2] = 27;
	g->line[SCN_ACCEL_INT1] = 22;
	g->line[SCN_ACCEL_INT2] = 23;
	g->queue_depth = 16;
	g->irq_latency_us = 0.0;
}

static const char *scn_gpio_str(char *dst, size_t n, const char *val)
{
	if (strlen(val) >= n)
		return "value too long";
	if (strchr(val, ' ') || strchr(val, '\t'))
		return "value must not contain blanks";
	memcpy(dst, val, strlen(val) + 1);
	return NULL;
}

static const char *scn_gpio_key(struct scn_gpio *g, const char *key, char *val, unsigned *seen)
{
	static const char *const names[] = { "chip_name", "chip_path", "chip_label", "num_lines",
					     "queue_depth", "irq_latency_us", "gyro_int1",
					     "gyro_int2", "accel_int1", "accel_int2" };
	static char msg[96];
	unsigned k;
	uint64_t v;
	double d;

	for (k = 0; k < sizeof(names) / sizeof(names[0]); k++)
		if (!strcmp(names[k], key))
			break;
	if (k == sizeof(names) / sizeof(names[0])) {
		snprintf(msg, sizeof(msg), "unknown key '%.40s' in the [gpio] section", key);
		return msg;
	}
	if (*seen & (1u << k)) {
		snprintf(msg, sizeof(msg), "key '%.40s' repeated in the [gpio] section", key);
		return msg;
	}
	*seen |= 1u << k;
	if (!*val)
		return "missing value";
	switch (k) {
	case 0:
		return scn_gpio_str(g->chip_name, sizeof(g->chip_name), val);
	case 1:
		if (val[0] != '/')
			return "chip_path must be an absolute path";
		return scn_gpio_str(g->chip_path, sizeof(g->chip_path), val);
	case 2:
		return scn_gpio_str(g->chip_label, sizeof(g->chip_label), val);
	case 3:
		if (parse_u64(val, &v) || v < 1 || v > 1024)
			return "num_lines must be 1..1024";
		g->num_lines = (unsigned)v;
		return NULL;
	case 4:
		if (parse_u64(val, &v) || v < 1 || v > 1024)
			return "queue_depth must be 1..1024";
		g->queue_depth = (unsigned)v;
		return NULL;
	case 5:
		if (parse_doubles(val, &d, 1) != 1 || d < 0 || d > 1e6)
			return "irq_latency_us must be within 0..1000000";
		g->irq_latency_us = d;
		return NULL;
	default:
		if (!strcmp(val, "none")) {
			g->line[k - 6] = -1;
			return NULL;
		}
		if (parse_u64(val, &v) || v > 1023)
			return "a line offset must be 0..1023 or none";
		g->line[k - 6] = (int)v;
		return NULL;
	}
}

static const char *scn_gpio_check(const struct scn_gpio *g)
{
	static char msg[96];

	for (unsigned i = 0; i < SCN_NPINS; i++) {
		if (g->line[i] >= (int)g->num_lines) {
			snprintf(msg, sizeof(msg), "%s = %d is not below num_lines = %u",
				 gpio_pin_key[i], g->line[i], g->num_lines);
			return msg;
		}
		for (unsigned j = 0; j < i; j++)
			if (g->line[i] >= 0 && g->line[i] == g->line[j]) {
				snprintf(msg, sizeof(msg), "%s and %s share line %d",
					 gpio_pin_key[j], gpio_pin_key[i], g->line[i]);
				return msg;
			}
	}
	return NULL;
}
/* ---- end [gpio] ---- */

/* ---- signal terms of [gyro]/[accel] (owner: sim/signal.c, sim/sampleclock.h;
 * docs/simulator.md "Noise model", "Sensor clock") ---------------------------------------- */

static void scn_signal_defaults(struct scn_signal *g)
{
	memset(g, 0, sizeof(*g));
	g->flicker_band_s[0] = 1.0;
	g->flicker_band_s[1] = 2000.0;
}

/* 1 or 3 numbers into v[3]; nonneg: reject negatives. */
static const char *scn_signal_triple(char *val, double v[3], bool nonneg)
{
	double d[3];
	int n = parse_doubles(val, d, 3);

	if (n != 1 && n != 3)
		return "expected 1 or 3 numbers (x y z)";
	for (int i = 0; i < 3; i++) {
		v[i] = d[n == 1 ? 0 : i];
		if (nonneg && v[i] < 0)
			return "must not be negative";
	}
	return NULL;
}

static const char *scn_signal_motion(struct scn_signal *g, char *val)
{
	static const char *const kinds[] = { "constant", "rocking", "step" };
	static const int nparam[] = { 0, 1, 2 };
	double d[5];
	char *p = val;
	size_t i;

	while (*p && !isspace((unsigned char)*p))
		p++;
	size_t len = (size_t)(p - val);
	for (i = 0; i < 3; i++)
		if (strlen(kinds[i]) == len && !strncmp(val, kinds[i], len))
			break;
	if (i == 3)
		return "expected constant X Y Z | rocking X Y Z PERIOD_S | step X Y Z T_ON_S T_OFF_S";
	int n = parse_doubles(p, d, 5);
	if (n != 3 + nparam[i])
		return i == 0 ? "constant needs X Y Z"
		       : i == 1 ? "rocking needs X Y Z PERIOD_S" : "step needs X Y Z T_ON_S T_OFF_S";
	g->motion = (enum scn_motion)(SCN_MOTION_CONSTANT + (int)i);
	memcpy(g->motion_value, d, sizeof(g->motion_value));
	g->motion_param[0] = n > 3 ? d[3] : 0.0;
	g->motion_param[1] = n > 4 ? d[4] : 0.0;
	if (i == 1 && !(g->motion_param[0] > 0.0))
		return "rocking period must be > 0";
	if (i == 2 && !(g->motion_param[1] > g->motion_param[0]))
		return "step needs T_OFF_S > T_ON_S";
	return NULL;
}

/* Returns 1 if key is a signal key (then *problem is NULL or the problem), 0 otherwise. */
static int scn_signal_key(struct scn_signal *g, const char *key, char *val, unsigned *seen,
			  const char **problem)
{
	static const char *const names[] = {
		"bias_instability", "flicker_band_s", "rate_random_walk", "rate_ramp",
		"bias_tempco", "temperature_ramp_c_per_hour", "temperature_sine", "vibration",
		"motion", "odr_drift_ppm_per_hour",
	};
	double d[4];
	unsigned k;

	for (k = 0; k < sizeof(names) / sizeof(names[0]); k++)
		if (!strcmp(names[k], key))
			break;
	if (k == sizeof(names) / sizeof(names[0]))
		return 0;
	*problem = NULL;
	if (*seen & (1u << k)) {
		*problem = "repeated in this section";
		return 1;
	}
	*seen |= 1u << k;
	if (!*val) {
		*problem = "missing value";
		return 1;
	}
	switch (k) {
	case 0:
		*problem = scn_signal_triple(val, g->bias_instability, true);
		break;
	case 1:
		if (parse_doubles(val, d, 2) != 2 || d[0] < 1e-3 || d[1] > 1e5 || d[1] < 10 * d[0])
			*problem = "expected LO HI (s) with 0.001 <= LO, HI <= 100000, HI >= 10 LO";
		else
			memcpy(g->flicker_band_s, d, 2 * sizeof(double));
		break;
	case 2:
		*problem = scn_signal_triple(val, g->rate_random_walk, true);
		break;
	case 3:
		*problem = scn_signal_triple(val, g->rate_ramp, false);
		break;
	case 4:
		*problem = scn_signal_triple(val, g->bias_tempco, false);
		break;
	case 5:
		if (parse_doubles(val, d, 1) != 1 || fabs(d[0]) > 1000.0)
			*problem = "expected one number within +-1000 (degC per hour)";
		else
			g->temp_ramp_c_per_hour = d[0];
		break;
	case 6:
		if (parse_doubles(val, d, 2) != 2 || d[0] < 0 || d[0] > 100 || !(d[1] > 0))
			*problem = "expected AMPLITUDE_C (0..100) PERIOD_S (> 0)";
		else
			memcpy(g->temp_sine, d, 2 * sizeof(double));
		break;
	case 7:
		if (parse_doubles(val, d, 4) != 4 || !(d[3] > 0) || d[3] > 1e5)
			*problem = "expected AMP_X AMP_Y AMP_Z FREQ_HZ (0 < FREQ_HZ <= 100000)";
		else
			memcpy(g->vibration, d, 4 * sizeof(double));
		break;
	case 8:
		*problem = scn_signal_motion(g, val);
		break;
	default:
		if (parse_doubles(val, d, 1) != 1 || fabs(d[0]) > 10000.0)
			*problem = "expected one number within +-10000 (ppm per hour)";
		else
			g->odr_drift_ppm_per_hour = d[0];
		break;
	}
	return 1;
}
/* ---- end signal terms ---- */

/* ---- virtual time keys and [fault] sections (owner: H3, vtime.c / faults.c;
 *      docs/simulator.md "Virtual time" and "Faults") ------------------------------------- */


static void scn_vtime_defaults(struct scenario *s)
{
	s->vtime.monotonic_start_ns = 1000ll * 1000000000ll;
	s->vtime.start_time_ns = 1767225600ll * 1000000000ll; /* 2026-01-01T00:00:00Z */
	s->vtime.bus_speed_hz = 400000.0;
	s->nfaults = 0;
}

/* Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's days_from_civil). */
static int64_t scn_days_from_civil(int64_t y, unsigned m, unsigned d)
{
	y -= m <= 2;
	int64_t era = (y >= 0 ? y : y - 399) / 400;
	unsigned yoe = (unsigned)(y - era * 400);
	unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
	unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
	return era * 146097 + (int64_t)doe - 719468;
}

/* start_time: YYYY-MM-DDTHH:MM:SS[.frac]Z (UTC), 1970..2200. */
static int scn_parse_utc(const char *t, int64_t *ns)
{
	int y, mo, d, h, mi, n = 0;
	double sec;
	static const unsigned mdays[] = { 31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31 };

	if (sscanf(t, "%4d-%2d-%2dT%2d:%2d:%lf%n", &y, &mo, &d, &h, &mi, &sec, &n) != 6)
		return -1;
	if (strcmp(t + n, "Z") || y < 1970 || y > 2200 || mo < 1 || mo > 12 || d < 1 ||
	    (unsigned)d > mdays[mo - 1] || h > 23 || mi > 59 || !(sec >= 0 && sec < 60))
		return -1;
	if (mo == 2 && d == 29 && !(y % 4 == 0 && (y % 100 != 0 || y % 400 == 0)))
		return -1;
	int64_t s = scn_days_from_civil(y, (unsigned)mo, (unsigned)d) * 86400 + h * 3600 + mi * 60;
	*ns = s * 1000000000ll + (int64_t)llround(sec * 1e9);
	return 0;
}

/* Global keys of virtual time; scn_not_mine if key is not one of them. */
static const char *scn_vtime_key(struct scenario *s, const char *key, char *val, unsigned *seen)
{
	static const char *const names[] = { "monotonic_start", "start_time", "bus_speed_hz" };
	static char msg[96];
	unsigned k;
	double d;

	for (k = 0; k < 3; k++)
		if (!strcmp(names[k], key))
			break;
	if (k == 3)
		return scn_not_mine;
	if (*seen & (1u << (16 + k))) {
		snprintf(msg, sizeof(msg), "key '%s' repeated in the global section", key);
		return msg;
	}
	*seen |= 1u << (16 + k);
	if (!*val)
		return "missing value";
	if (k == 1)
		return scn_parse_utc(val, &s->vtime.start_time_ns)
			       ? "start_time must be YYYY-MM-DDTHH:MM:SSZ (UTC, 1970..2200)"
			       : NULL;
	if (parse_doubles(val, &d, 1) != 1)
		return "expected one number";
	if (k == 0) {
		if (d < 0 || d > 1e9)
			return "monotonic_start must be within 0..1e9 s";
		s->vtime.monotonic_start_ns = (int64_t)llround(d * 1e9);
	} else {
		if (d < 1000 || d > 1e8)
			return "bus_speed_hz must be within 1000..1e8";
		s->vtime.bus_speed_hz = d;
	}
	return NULL;
}

enum { FK_TYPE, FK_CHIP, FK_AT, FK_DURATION, FK_RATE, FK_TIMEOUT, FK_DELAY, FK_ERRNO, FK_VALUE,
       FK_N };
static const char *const scn_fault_keys[FK_N] = { "type", "chip", "at", "duration", "rate",
						  "timeout_ms", "delay_ms", "errno", "value" };
static const char *const scn_fault_types[SCN_FAULT_NTYPES] = {
	"nack", "timeout", "lockup", "slow", "reset", "unplug", "who_am_i", "stuck", "stall"
};

/* [fault] header: start a new fault with the defaults. */
static const char *scn_fault_begin(struct scenario *s, int line)
{
	if (s->nfaults == SCN_MAX_FAULTS)
		return "too many [fault] sections (at most 32)";
	struct scn_fault *f = &s->faults[s->nfaults++];
	memset(f, 0, sizeof(*f));
	f->type = -1;
	f->target = SCN_TARGET_BUS;
	f->line = line;
	f->duration_s = -1.0;
	f->rate = 1.0;
	f->timeout_ms = -1.0;
	f->err = ETIMEDOUT;
	return NULL;
}

static const char *scn_fault_key(struct scenario *s, const char *key, char *val)
{
	static char msg[96];
	struct scn_fault *f = &s->faults[s->nfaults - 1];
	unsigned k;
	double d;
	uint64_t v;

	for (k = 0; k < FK_N; k++)
		if (!strcmp(scn_fault_keys[k], key))
			break;
	if (k == FK_N) {
		snprintf(msg, sizeof(msg), "unknown key '%.40s' in a [fault] section", key);
		return msg;
	}
	if (f->seen & (1u << k)) {
		snprintf(msg, sizeof(msg), "key '%s' repeated in the [fault] section", key);
		return msg;
	}
	f->seen |= 1u << k;
	if (!*val)
		return "missing value";
	switch (k) {
	case FK_TYPE:
		for (int i = 0; i < SCN_FAULT_NTYPES; i++)
			if (!strcmp(val, scn_fault_types[i]))
				f->type = i;
		return f->type < 0 ? "type must be nack, timeout, lockup, slow, reset, unplug, "
				     "who_am_i, stuck or stall"
				   : NULL;
	case FK_CHIP:
		if (!strcmp(val, "gyro"))
			f->target = SCN_TARGET_GYRO;
		else if (!strcmp(val, "accel"))
			f->target = SCN_TARGET_ACCEL;
		else if (!strcmp(val, "bus"))
			f->target = SCN_TARGET_BUS;
		else
			return "chip must be gyro, accel or bus";
		return NULL;
	case FK_ERRNO:
		if (!strcmp(val, "ETIMEDOUT"))
			f->err = ETIMEDOUT;
		else if (!strcmp(val, "EIO"))
			f->err = EIO;
		else
			return "errno must be ETIMEDOUT or EIO";
		return NULL;
	case FK_VALUE:
		if (parse_u64(val, &v) || v > 0xFF)
			return "value must be 0x00..0xFF";
		f->who_am_i = (int)v;
		return NULL;
	default:
		break;
	}
	if (parse_doubles(val, &d, 1) != 1)
		return "expected one number";
	switch (k) {
	case FK_AT:
		if (d < 0 || d > 1e7)
			return "at must be within 0..1e7 s";
		f->at_s = d;
		break;
	case FK_DURATION:
		if (d < 0 || d > 1e7)
			return "duration must be within 0..1e7 s";
		f->duration_s = d;
		break;
	case FK_RATE:
		if (!(d > 0 && d <= 1))
			return "rate must be a probability in (0, 1]";
		f->rate = d;
		break;
	case FK_TIMEOUT:
		if (!(d > 0 && d <= 60000))
			return "timeout_ms must be within (0, 60000]";
		f->timeout_ms = d;
		break;
	default: /* FK_DELAY */
		if (!(d > 0 && d <= 60000))
			return "delay_ms must be within (0, 60000]";
		f->delay_ms = d;
		break;
	}
	return NULL;
}

/* Per-type rules, checked at the end of the file: keys allowed, keys required. */
static const char *scn_fault_check(const struct scn_fault *f)
{
	static char msg[128];
	const unsigned common = 1u << FK_TYPE | 1u << FK_AT;
	static const struct { unsigned allowed, required; } rule[SCN_FAULT_NTYPES] = {
		[SCN_FAULT_NACK] = { 1u << FK_CHIP | 1u << FK_DURATION | 1u << FK_RATE, 0 },
		[SCN_FAULT_TIMEOUT] = { 1u << FK_CHIP | 1u << FK_DURATION | 1u << FK_TIMEOUT, 0 },
		[SCN_FAULT_LOCKUP] = { 1u << FK_CHIP | 1u << FK_DURATION | 1u << FK_TIMEOUT |
				       1u << FK_ERRNO, 1u << FK_DURATION },
		[SCN_FAULT_SLOW] = { 1u << FK_CHIP | 1u << FK_DURATION | 1u << FK_DELAY,
				     1u << FK_DELAY },
		[SCN_FAULT_RESET] = { 1u << FK_CHIP, 1u << FK_CHIP },
		[SCN_FAULT_UNPLUG] = { 1u << FK_CHIP | 1u << FK_DURATION, 1u << FK_CHIP },
		[SCN_FAULT_WHO_AM_I] = { 1u << FK_CHIP | 1u << FK_DURATION | 1u << FK_VALUE,
					 1u << FK_CHIP | 1u << FK_VALUE },
		[SCN_FAULT_STUCK] = { 1u << FK_CHIP | 1u << FK_DURATION, 1u << FK_CHIP },
		[SCN_FAULT_STALL] = { 1u << FK_DURATION, 1u << FK_DURATION },
	};

	if (f->type < 0)
		return "missing 'type'";
	unsigned allowed = rule[f->type].allowed | common;
	unsigned required = rule[f->type].required;
	for (unsigned k = 0; k < FK_N; k++) {
		if ((f->seen & (1u << k)) && !(allowed & (1u << k))) {
			snprintf(msg, sizeof(msg), "key '%s' is not allowed with type = %s",
				 scn_fault_keys[k], scn_fault_types[f->type]);
			return msg;
		}
		if ((required & (1u << k)) && !(f->seen & (1u << k))) {
			snprintf(msg, sizeof(msg), "type = %s needs '%s'", scn_fault_types[f->type],
				 scn_fault_keys[k]);
			return msg;
		}
	}
	if ((f->type == SCN_FAULT_RESET || f->type == SCN_FAULT_UNPLUG ||
	     f->type == SCN_FAULT_WHO_AM_I || f->type == SCN_FAULT_STUCK) &&
	    f->target == SCN_TARGET_BUS)
		return "chip must be gyro or accel for this type";
	if (f->type == SCN_FAULT_LOCKUP && f->target != SCN_TARGET_BUS)
		return "a lockup is of the whole bus: chip must be bus";
	if (f->type == SCN_FAULT_STALL && f->duration_s <= 0)
		return "a stall needs duration > 0";
	return NULL;
}

/* After the file: check every fault; stalls have no chip. */
static int scn_faults_finish(struct scenario *s, char *err, size_t errlen, const char *path)
{
	for (unsigned i = 0; i < s->nfaults; i++) {
		struct scn_fault *f = &s->faults[i];
		const char *problem = scn_fault_check(f);
		if (problem)
			return scn_fail(err, errlen, path, f->line, "[fault]: %s", problem);
		if (f->type == SCN_FAULT_STALL)
			f->target = SCN_TARGET_HOST;
	}
	return 0;
}
/* ---- end virtual time and [fault] ---- */
