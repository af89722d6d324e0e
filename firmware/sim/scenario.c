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

enum section { SEC_GLOBAL, SEC_GYRO, SEC_ACCEL };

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
	{ "temperature_c", 1u << SEC_GYRO },
	{ "reset_time_ms", 1u << SEC_GYRO | 1u << SEC_ACCEL },
	{ "reset_write_acked", 1u << SEC_GYRO },
};
#define NKEYS (sizeof(keys) / sizeof(keys[0]))

static const char *const section_name[] = { "global section", "[gyro]", "[accel]" };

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
	unsigned seen[3] = { 0, 0, 0 };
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
	return rc;
}
