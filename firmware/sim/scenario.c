/*
 * scenario.c - scenario defaults and the `key = value` file parser (see docs/simulator.md
 * "Scenario file").
 *
 * Linked into both the wrapper and the preload library, so it uses only stdio and no
 * interposed state.  Every key is optional; an unknown key, a key in the wrong section, a
 * repeated key or a bad value is an error naming FILE:LINE.
 *
 * One table (keys[] below) drives parsing and validation of every key of every section: its
 * name, the sections that accept it, the kind of value, the range, the unit, where the value
 * goes and the error messages.  The key groups (core chip keys, noise model, virtual time,
 * [gpio], [fault]) each word their generic problems (repeated key, missing value) their own
 * way; the table's `style` keeps each wording.  After the file, whole-scenario rules are
 * checked: distinct chip addresses, the [gpio] wiring, and each [fault]'s per-type rules.
 */
#include "scenario.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum section { SEC_GLOBAL, SEC_GYRO, SEC_ACCEL, SEC_GPIO, SEC_FAULT, SEC_N };

static const char *const section_name[SEC_N] = { "global section", "[gyro]", "[accel]",
						 "[gpio]", "[fault]" };

static void scn_signal_defaults(struct scn_signal *g);
static void scn_gpio_defaults(struct scn_gpio *g);
static void scn_vtime_defaults(struct scenario *s);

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
	s->gyro.self_test_scale = 1.0;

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
	s->accel.self_test_scale = 1.0;
	scn_signal_defaults(&s->gyro.sig);
	scn_signal_defaults(&s->accel.sig);
	scn_gpio_defaults(&s->gpio);
	scn_vtime_defaults(s);
}

/* ---- value parsers ----------------------------------------------------------------------- */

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
static int parse_doubles(const char *t, double *out, int max)
{
	int n = 0;
	const char *p = t;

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

/* ---- the key table ----------------------------------------------------------------------- */

/* Every key, in table order; the [fault] rules name their keys by these ids. */
enum key_id {
	/* global */
	K_SEED, K_BUS, K_MONOTONIC_START, K_START_TIME, K_BUS_SPEED_HZ,
	/* [gyro], [accel] */
	K_PRESENT, K_ADDRESS, K_WHO_AM_I, K_ODR_ERROR_PPM, K_BIAS, K_WHITE_NOISE, K_GRAVITY,
	K_TEMPERATURE_C, K_RESET_TIME_MS, K_RESET_WRITE_ACKED, K_SELF_TEST_SCALE,
	/* [gyro], [accel]: the noise model (signal.c) */
	K_BIAS_INSTABILITY, K_FLICKER_BAND_S, K_RATE_RANDOM_WALK, K_RATE_RAMP, K_BIAS_TEMPCO,
	K_TEMPERATURE_RAMP, K_TEMPERATURE_SINE, K_VIBRATION, K_MOTION, K_ODR_DRIFT,
	/* [gpio] */
	K_CHIP_NAME, K_CHIP_PATH, K_CHIP_LABEL, K_NUM_LINES, K_QUEUE_DEPTH, K_IRQ_LATENCY_US,
	K_GYRO_INT1, K_GYRO_INT2, K_ACCEL_INT1, K_ACCEL_INT2, K_HELD_LINE,
	/* [fault] */
	K_F_TYPE, K_F_CHIP, K_F_AT, K_F_DURATION, K_F_RATE, K_F_TIMEOUT_MS, K_F_DELAY_MS,
	K_F_ERRNO, K_F_VALUE,
	K_N
};

#define KEY_BIT(k) (1ull << (k))

enum key_kind {
	KIND_DOUBLE,     /* one number within [lo, hi] (ends open per `open`) */
	KIND_SECONDS_NS, /* one number of seconds within [lo, hi], stored as int64 ns */
	KIND_INT,        /* an unsigned integer (decimal or 0x hex) within [imin, imax];
			  * with `none`, also the word none (stored as -1) */
	KIND_BOOL,       /* yes/no, true/false, on/off, 1/0 */
	KIND_STRING,     /* a word without blanks that fits the member (with `abs_path`: /...) */
	KIND_ENUM,       /* one of names[], stored as the int values[i] */
	KIND_TRIPLE,     /* 3 numbers x y z (with `broadcast`, 1 stands for all 3), each >= lo */
	KIND_CUSTOM,     /* several numbers or words: parse() */
};

/* Wording of the generic problems, per key group (kept as each group had it). */
enum key_style { STYLE_CORE, STYLE_SIGNAL, STYLE_VTIME, STYLE_GPIO, STYLE_FAULT };

enum { OPEN_LO = 1, OPEN_HI = 2 };

struct key_def;
typedef const char *(*key_parse_fn)(const struct key_def *k, void *dst, const char *val);

struct key_def {
	const char *name;
	unsigned sections;      /* bit per enum section */
	enum key_style style;
	enum key_kind kind;
	size_t off, size;       /* the member, in the section's object (section_object()) */
	double lo, hi;          /* DOUBLE, SECONDS_NS: range; TRIPLE: lo only */
	unsigned open;          /* OPEN_LO, OPEN_HI: that end is excluded */
	uint64_t imin, imax;    /* INT */
	bool none;              /* INT: "none" is accepted (-1) */
	bool abs_path;          /* STRING: must start with '/' (else `bad`) */
	bool broadcast;         /* TRIPLE: 1 number stands for x, y and z */
	const char *const *names; /* ENUM: NULL-terminated */
	const int *values;        /* ENUM */
	key_parse_fn parse;       /* CUSTOM */
	const char *unit;       /* of the value, "" if none ("out" = the chip's output unit) */
	const char *bad;        /* the value does not parse */
	const char *range;      /* it parses but is out of range; NULL = `bad` */
};

#define IN(sec) (1u << (sec))
#define IN_CHIPS (IN(SEC_GYRO) | IN(SEC_ACCEL))
#define AT(type, member) .off = offsetof(type, member), .size = sizeof(((type *)0)->member)
#define SCN(member) AT(struct scenario, member)
#define CHIP(member) AT(struct scn_chip, member)
#define FAULT(member) AT(struct scn_fault, member)

static const char *parse_start_time(const struct key_def *k, void *dst, const char *val);
static const char *parse_flicker_band(const struct key_def *k, void *dst, const char *val);
static const char *parse_temperature_sine(const struct key_def *k, void *dst, const char *val);
static const char *parse_vibration(const struct key_def *k, void *dst, const char *val);
static const char *parse_motion(const struct key_def *k, void *dst, const char *val);

static const char *const fault_type_names[SCN_FAULT_NTYPES + 1] = {
	"nack", "timeout", "lockup", "slow", "reset", "unplug", "who_am_i", "stuck", "stall", NULL
};
static const int fault_type_values[SCN_FAULT_NTYPES] = {
	SCN_FAULT_NACK, SCN_FAULT_TIMEOUT, SCN_FAULT_LOCKUP, SCN_FAULT_SLOW, SCN_FAULT_RESET,
	SCN_FAULT_UNPLUG, SCN_FAULT_WHO_AM_I, SCN_FAULT_STUCK, SCN_FAULT_STALL
};
static const char *const fault_chip_names[] = { "gyro", "accel", "bus", NULL };
static const int fault_chip_values[] = { SCN_TARGET_GYRO, SCN_TARGET_ACCEL, SCN_TARGET_BUS };
static const char *const fault_errno_names[] = { "ETIMEDOUT", "EIO", NULL };
static const int fault_errno_values[] = { ETIMEDOUT, EIO };

static const char one_number[] = "expected one number";
static const char an_integer[] = "expected an integer (decimal or 0x hex)";
static const char line_offset[] = "a line offset must be 0..1023 or none";
static const char xyz_1_or_3[] = "expected 1 or 3 numbers (x y z)";
static const char not_negative[] = "must not be negative";

#define CORE_CHIP IN_CHIPS, STYLE_CORE
#define SIGNAL IN_CHIPS, STYLE_SIGNAL
#define GPIO IN(SEC_GPIO), STYLE_GPIO
#define FAULTK IN(SEC_FAULT), STYLE_FAULT
#define GPIO_LINE(pin) \
	GPIO, KIND_INT, SCN(gpio.line[pin]), .imax = 1023, .none = true, .unit = "", \
	.bad = line_offset

static const struct key_def keys[K_N] = {
	[K_SEED] = { "seed", IN(SEC_GLOBAL), STYLE_CORE, KIND_INT, SCN(seed),
		     .imax = UINT64_MAX, .unit = "", .bad = "seed must be an unsigned integer" },
	[K_BUS] = { "bus", IN(SEC_GLOBAL), STYLE_CORE, KIND_INT, SCN(bus), .imax = 1023,
		    .unit = "", .bad = "bus must be an integer 0..1023" },
	[K_MONOTONIC_START] = { "monotonic_start", IN(SEC_GLOBAL), STYLE_VTIME, KIND_SECONDS_NS,
				SCN(vtime.monotonic_start_ns), .lo = 0, .hi = 1e9, .unit = "s",
				.bad = one_number,
				.range = "monotonic_start must be within 0..1e9 s" },
	[K_START_TIME] = { "start_time", IN(SEC_GLOBAL), STYLE_VTIME, KIND_CUSTOM,
			   SCN(vtime.start_time_ns), .parse = parse_start_time, .unit = "UTC",
			   .bad = "start_time must be YYYY-MM-DDTHH:MM:SSZ (UTC, 1970..2200)" },
	[K_BUS_SPEED_HZ] = { "bus_speed_hz", IN(SEC_GLOBAL), STYLE_VTIME, KIND_DOUBLE,
			     SCN(vtime.bus_speed_hz), .lo = 1000, .hi = 1e8, .unit = "Hz",
			     .bad = one_number, .range = "bus_speed_hz must be within 1000..1e8" },

	[K_PRESENT] = { "present", CORE_CHIP, KIND_BOOL, CHIP(present), .unit = "",
			.bad = "present must be yes or no" },
	[K_ADDRESS] = { "address", CORE_CHIP, KIND_INT, CHIP(address), .imin = 0x03,
			.imax = 0x77, .unit = "", .bad = an_integer,
			.range = "address must be a 7-bit address 0x03..0x77" },
	[K_WHO_AM_I] = { "who_am_i", CORE_CHIP, KIND_INT, CHIP(who_am_i), .imax = 0xFF,
			 .unit = "", .bad = an_integer, .range = "who_am_i must be 0x00..0xFF" },
	[K_ODR_ERROR_PPM] = { "odr_error_ppm", CORE_CHIP, KIND_DOUBLE, CHIP(odr_error_ppm),
			      .lo = -100000, .hi = 100000, .open = OPEN_LO | OPEN_HI,
			      .unit = "ppm", .bad = one_number,
			      .range = "odr_error_ppm must be within +-100000" },
	[K_BIAS] = { "bias", CORE_CHIP, KIND_TRIPLE, CHIP(bias), .lo = -INFINITY, .unit = "out",
		     .bad = "expected 3 numbers (x y z)" },
	[K_WHITE_NOISE] = { "white_noise", CORE_CHIP, KIND_TRIPLE, CHIP(white_noise), .lo = 0,
			    .broadcast = true, .unit = "out/sqrt(Hz)",
			    .bad = "expected 1 or 3 numbers (units/sqrt(Hz))",
			    .range = "white_noise must not be negative" },
	[K_GRAVITY] = { "gravity", IN(SEC_ACCEL), STYLE_CORE, KIND_TRIPLE, CHIP(gravity),
			.lo = -INFINITY, .unit = "g", .bad = "expected 3 numbers (x y z)" },
	[K_TEMPERATURE_C] = { "temperature_c", CORE_CHIP, KIND_DOUBLE, CHIP(temperature_c),
			      .lo = -128, .hi = 127, .unit = "degC", .bad = one_number,
			      .range = "temperature_c must be within -128..127" },
	[K_RESET_TIME_MS] = { "reset_time_ms", CORE_CHIP, KIND_DOUBLE, CHIP(reset_time_ms),
			      .lo = 0, .hi = 10000, .unit = "ms", .bad = one_number,
			      .range = "reset_time_ms must be within 0..10000" },
	[K_RESET_WRITE_ACKED] = { "reset_write_acked", IN(SEC_GYRO), STYLE_CORE, KIND_BOOL,
				  CHIP(reset_write_acked), .unit = "",
				  .bad = "reset_write_acked must be yes or no" },
	[K_SELF_TEST_SCALE] = { "self_test_scale", CORE_CHIP, KIND_DOUBLE, CHIP(self_test_scale),
				.lo = 0, .hi = 10, .unit = "", .bad = one_number,
				.range = "self_test_scale must be within 0..10" },

	[K_BIAS_INSTABILITY] = { "bias_instability", SIGNAL, KIND_TRIPLE,
				 CHIP(sig.bias_instability), .lo = 0, .broadcast = true,
				 .unit = "out", .bad = xyz_1_or_3, .range = not_negative },
	[K_FLICKER_BAND_S] = { "flicker_band_s", SIGNAL, KIND_CUSTOM, CHIP(sig.flicker_band_s),
			       .parse = parse_flicker_band, .unit = "s",
			       .bad = "expected LO HI (s) with 0.001 <= LO, HI <= 100000, "
				      "HI >= 10 LO" },
	[K_RATE_RANDOM_WALK] = { "rate_random_walk", SIGNAL, KIND_TRIPLE,
				 CHIP(sig.rate_random_walk), .lo = 0, .broadcast = true,
				 .unit = "out/sqrt(s)", .bad = xyz_1_or_3, .range = not_negative },
	[K_RATE_RAMP] = { "rate_ramp", SIGNAL, KIND_TRIPLE, CHIP(sig.rate_ramp), .lo = -INFINITY,
			  .broadcast = true, .unit = "out/s", .bad = xyz_1_or_3 },
	[K_BIAS_TEMPCO] = { "bias_tempco", SIGNAL, KIND_TRIPLE, CHIP(sig.bias_tempco),
			    .lo = -INFINITY, .broadcast = true, .unit = "out/degC",
			    .bad = xyz_1_or_3 },
	[K_TEMPERATURE_RAMP] = { "temperature_ramp_c_per_hour", SIGNAL, KIND_DOUBLE,
				 CHIP(sig.temp_ramp_c_per_hour), .lo = -1000, .hi = 1000,
				 .unit = "degC/h",
				 .bad = "expected one number within +-1000 (degC per hour)" },
	[K_TEMPERATURE_SINE] = { "temperature_sine", SIGNAL, KIND_CUSTOM, CHIP(sig.temp_sine),
				 .parse = parse_temperature_sine, .unit = "degC, s",
				 .bad = "expected AMPLITUDE_C (0..100) PERIOD_S (> 0)" },
	[K_VIBRATION] = { "vibration", SIGNAL, KIND_CUSTOM, CHIP(sig.vibration),
			  .parse = parse_vibration, .unit = "out, Hz",
			  .bad = "expected AMP_X AMP_Y AMP_Z FREQ_HZ (0 < FREQ_HZ <= 100000)" },
	[K_MOTION] = { "motion", SIGNAL, KIND_CUSTOM, CHIP(sig), .parse = parse_motion,
		       .unit = "out, s",
		       .bad = "expected constant X Y Z | rocking X Y Z PERIOD_S | "
			      "step X Y Z T_ON_S T_OFF_S" },
	[K_ODR_DRIFT] = { "odr_drift_ppm_per_hour", SIGNAL, KIND_DOUBLE,
			  CHIP(sig.odr_drift_ppm_per_hour), .lo = -10000, .hi = 10000,
			  .unit = "ppm/h", .bad = "expected one number within +-10000 (ppm per hour)" },

	[K_CHIP_NAME] = { "chip_name", GPIO, KIND_STRING, SCN(gpio.chip_name), .unit = "" },
	[K_CHIP_PATH] = { "chip_path", GPIO, KIND_STRING, SCN(gpio.chip_path), .abs_path = true,
			  .unit = "", .bad = "chip_path must be an absolute path" },
	[K_CHIP_LABEL] = { "chip_label", GPIO, KIND_STRING, SCN(gpio.chip_label), .unit = "" },
	[K_NUM_LINES] = { "num_lines", GPIO, KIND_INT, SCN(gpio.num_lines), .imin = 1,
			  .imax = 1024, .unit = "", .bad = "num_lines must be 1..1024" },
	[K_QUEUE_DEPTH] = { "queue_depth", GPIO, KIND_INT, SCN(gpio.queue_depth), .imin = 1,
			    .imax = 1024, .unit = "events", .bad = "queue_depth must be 1..1024" },
	[K_IRQ_LATENCY_US] = { "irq_latency_us", GPIO, KIND_DOUBLE, SCN(gpio.irq_latency_us),
			       .lo = 0, .hi = 1e6, .unit = "us",
			       .bad = "irq_latency_us must be within 0..1000000" },
	[K_GYRO_INT1] = { "gyro_int1", GPIO_LINE(SCN_GYRO_INT1) },
	[K_GYRO_INT2] = { "gyro_int2", GPIO_LINE(SCN_GYRO_INT2) },
	[K_ACCEL_INT1] = { "accel_int1", GPIO_LINE(SCN_ACCEL_INT1) },
	[K_ACCEL_INT2] = { "accel_int2", GPIO_LINE(SCN_ACCEL_INT2) },
	[K_HELD_LINE] = { "held_line", GPIO, KIND_INT, SCN(gpio.held_line), .imax = 1023,
			  .none = true, .unit = "", .bad = line_offset },

	[K_F_TYPE] = { "type", FAULTK, KIND_ENUM, FAULT(type), .names = fault_type_names,
		       .values = fault_type_values, .unit = "",
		       .bad = "type must be nack, timeout, lockup, slow, reset, unplug, "
			      "who_am_i, stuck or stall" },
	[K_F_CHIP] = { "chip", FAULTK, KIND_ENUM, FAULT(target), .names = fault_chip_names,
		       .values = fault_chip_values, .unit = "",
		       .bad = "chip must be gyro, accel or bus" },
	[K_F_AT] = { "at", FAULTK, KIND_DOUBLE, FAULT(at_s), .lo = 0, .hi = 1e7, .unit = "s",
		     .bad = one_number, .range = "at must be within 0..1e7 s" },
	[K_F_DURATION] = { "duration", FAULTK, KIND_DOUBLE, FAULT(duration_s), .lo = 0,
			   .hi = 1e7, .unit = "s", .bad = one_number,
			   .range = "duration must be within 0..1e7 s" },
	[K_F_RATE] = { "rate", FAULTK, KIND_DOUBLE, FAULT(rate), .lo = 0, .hi = 1,
		       .open = OPEN_LO, .unit = "", .bad = one_number,
		       .range = "rate must be a probability in (0, 1]" },
	[K_F_TIMEOUT_MS] = { "timeout_ms", FAULTK, KIND_DOUBLE, FAULT(timeout_ms), .lo = 0,
			     .hi = 60000, .open = OPEN_LO, .unit = "ms", .bad = one_number,
			     .range = "timeout_ms must be within (0, 60000]" },
	[K_F_DELAY_MS] = { "delay_ms", FAULTK, KIND_DOUBLE, FAULT(delay_ms), .lo = 0,
			   .hi = 60000, .open = OPEN_LO, .unit = "ms", .bad = one_number,
			   .range = "delay_ms must be within (0, 60000]" },
	[K_F_ERRNO] = { "errno", FAULTK, KIND_ENUM, FAULT(err), .names = fault_errno_names,
			.values = fault_errno_values, .unit = "",
			.bad = "errno must be ETIMEDOUT or EIO" },
	[K_F_VALUE] = { "value", FAULTK, KIND_INT, FAULT(who_am_i), .imax = 0xFF, .unit = "",
			.bad = "value must be 0x00..0xFF" },
};

/* The object a section's keys are members of. */
static void *section_object(struct scenario *s, enum section sec)
{
	switch (sec) {
	case SEC_GYRO:
		return &s->gyro;
	case SEC_ACCEL:
		return &s->accel;
	case SEC_FAULT:
		return &s->faults[s->nfaults - 1];
	default:
		return s; /* global and [gpio] keys are members of struct scenario */
	}
}

static bool in_range(const struct key_def *k, double d)
{
	bool lo = (k->open & OPEN_LO) ? d > k->lo : d >= k->lo;
	bool hi = (k->open & OPEN_HI) ? d < k->hi : d <= k->hi;
	return lo && hi;
}

static const char *out_of_range(const struct key_def *k)
{
	return k->range ? k->range : k->bad;
}

/* Store an integer that is within the key's range into a member of k->size bytes. */
static void store_int(const struct key_def *k, void *dst, int64_t v)
{
	uint8_t u8 = (uint8_t)v;
	uint32_t u32 = (uint32_t)v;
	uint64_t u64 = (uint64_t)v;

	memcpy(dst, k->size == 1 ? (void *)&u8 : k->size == 4 ? (void *)&u32 : (void *)&u64,
	       k->size);
}

/* Parse val as k says and store it at dst; NULL or the problem. */
static const char *parse_value(const struct key_def *k, void *dst, const char *val)
{
	double d[3];
	uint64_t v;
	int n;

	switch (k->kind) {
	case KIND_DOUBLE:
	case KIND_SECONDS_NS:
		if (parse_doubles(val, d, 1) != 1)
			return k->bad;
		if (!in_range(k, d[0]))
			return out_of_range(k);
		if (k->kind == KIND_DOUBLE) {
			memcpy(dst, &d[0], sizeof(double));
		} else {
			int64_t ns = (int64_t)llround(d[0] * 1e9);
			memcpy(dst, &ns, sizeof(ns));
		}
		return NULL;
	case KIND_INT:
		if (k->none && !strcmp(val, "none")) {
			store_int(k, dst, -1);
			return NULL;
		}
		if (parse_u64(val, &v))
			return k->bad;
		if (v < k->imin || v > k->imax)
			return out_of_range(k);
		store_int(k, dst, (int64_t)v);
		return NULL;
	case KIND_BOOL:
		return parse_bool(val, (bool *)dst) ? k->bad : NULL;
	case KIND_STRING:
		if (k->abs_path && val[0] != '/')
			return k->bad;
		if (strlen(val) >= k->size)
			return "value too long";
		if (strchr(val, ' ') || strchr(val, '\t'))
			return "value must not contain blanks";
		memcpy(dst, val, strlen(val) + 1);
		return NULL;
	case KIND_ENUM:
		for (size_t i = 0; k->names[i]; i++)
			if (!strcmp(val, k->names[i])) {
				memcpy(dst, &k->values[i], sizeof(int));
				return NULL;
			}
		return k->bad;
	case KIND_TRIPLE:
		n = parse_doubles(val, d, 3);
		if (n != 3 && !(k->broadcast && n == 1))
			return k->bad;
		for (int i = 0; i < 3; i++) {
			double x = d[n == 1 ? 0 : i];
			if (x < k->lo)
				return out_of_range(k);
			memcpy((double *)dst + i, &x, sizeof(x));
		}
		return NULL;
	default: /* KIND_CUSTOM */
		return k->parse(k, dst, val);
	}
}

/* ---- the file ---------------------------------------------------------------------------- */

static int scn_fail(char *err, size_t errlen, const char *path, int line, const char *fmt, ...)
	__attribute__((format(printf, 5, 6)));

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

struct parse_ctx {
	struct scenario *s;
	const char *path;
	int line;
	char *err;
	size_t errlen;
	enum section sec;
	uint64_t seen[SEC_N]; /* keys given per section type; a [fault] keeps its own */
};

#define FAIL(c, ...) scn_fail((c)->err, (c)->errlen, (c)->path, (c)->line, __VA_ARGS__)

/* A key that no table entry of this section has. */
static int unknown_key(const struct parse_ctx *c, const char *key)
{
	bool core_section = c->sec == SEC_GLOBAL || c->sec == SEC_GYRO || c->sec == SEC_ACCEL;

	if (c->sec == SEC_GPIO)
		return FAIL(c, "unknown key '%.40s' in the [gpio] section", key);
	if (c->sec == SEC_FAULT)
		return FAIL(c, "%s: unknown key '%.40s' in a [fault] section", key, key);
	for (unsigned i = 0; core_section && i < K_N; i++)
		if (keys[i].style == STYLE_CORE && !strcmp(keys[i].name, key))
			return FAIL(c, "key '%s' is not allowed in the %s", key,
				    section_name[c->sec]);
	return FAIL(c, "unknown key '%s'", key);
}

static int repeated_key(const struct parse_ctx *c, const struct key_def *k)
{
	switch (k->style) {
	case STYLE_CORE:
		return FAIL(c, "key '%s' repeated in the %s", k->name, section_name[c->sec]);
	case STYLE_SIGNAL:
		return FAIL(c, "%s: repeated in this section", k->name);
	case STYLE_GPIO:
		return FAIL(c, "key '%.40s' repeated in the [gpio] section", k->name);
	case STYLE_VTIME:
		return FAIL(c, "%s: key '%s' repeated in the global section", k->name, k->name);
	default: /* STYLE_FAULT */
		return FAIL(c, "%s: key '%s' repeated in the [fault] section", k->name, k->name);
	}
}

/* One `key = value` line of the current section. */
static int apply_key(struct parse_ctx *c, const char *key, const char *val)
{
	const struct key_def *k = NULL;

	for (unsigned i = 0; i < K_N && !k; i++)
		if ((keys[i].sections & IN(c->sec)) && !strcmp(keys[i].name, key))
			k = &keys[i];
	if (!k)
		return unknown_key(c, key);
	uint64_t *seen = c->sec == SEC_FAULT ? &c->s->faults[c->s->nfaults - 1].seen
					     : &c->seen[c->sec];
	uint64_t bit = KEY_BIT(k - keys);
	if (*seen & bit)
		return repeated_key(c, k);
	*seen |= bit;
	if (!*val)
		return k->style == STYLE_CORE ? FAIL(c, "missing value for '%s'", key)
		       : k->style == STYLE_GPIO ? FAIL(c, "missing value")
						: FAIL(c, "%s: missing value", key);
	const char *problem = parse_value(k, (char *)section_object(c->s, c->sec) + k->off, val);
	if (!problem)
		return 0;
	return k->style == STYLE_GPIO ? FAIL(c, "%s", problem) : FAIL(c, "%s: %s", key, problem);
}

static const char *scn_fault_begin(struct scenario *s, int line);
static const char *scn_gpio_check(const struct scn_gpio *g);
static int scn_faults_finish(struct scenario *s, char *err, size_t errlen, const char *path);

/* A [section] header line. */
static int begin_section(struct parse_ctx *c, const char *t)
{
	static const char *const headers[SEC_N] = { NULL, "[gyro]", "[accel]", "[gpio]",
						    "[fault]" };
	unsigned i;

	for (i = 1; i < SEC_N; i++)
		if (!strcmp(t, headers[i]))
			break;
	if (i == SEC_N)
		return FAIL(c, "unknown section %s (expected [gyro] or [accel])", t);
	c->sec = (enum section)i;
	if (c->sec == SEC_FAULT) {
		const char *problem = scn_fault_begin(c->s, c->line);
		if (problem)
			return FAIL(c, "%s", problem);
	}
	return 0;
}

int scenario_load(struct scenario *s, const char *path, char *err, size_t errlen)
{
	FILE *f = fopen(path, "re");
	char buf[1024];
	struct parse_ctx c = { .s = s, .path = path, .err = err, .errlen = errlen,
			       .sec = SEC_GLOBAL };
	int rc = 0;

	if (!f)
		return scn_fail(err, errlen, path, 0, "cannot open: %s", strerror(errno));
	while (!rc && fgets(buf, sizeof(buf), f)) {
		c.line++;
		size_t len = strlen(buf);
		if (len == sizeof(buf) - 1 && buf[len - 1] != '\n' && !feof(f)) {
			rc = FAIL(&c, "line too long");
			break;
		}
		char *hash = strchr(buf, '#');
		if (hash)
			*hash = '\0';
		char *t = trim(buf);
		if (!*t)
			continue;
		if (*t == '[') {
			rc = begin_section(&c, t);
			continue;
		}
		char *eq = strchr(t, '=');
		if (!eq) {
			rc = FAIL(&c, "expected 'key = value'");
			break;
		}
		*eq = '\0';
		rc = apply_key(&c, trim(t), trim(eq + 1));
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
	g->held_line = -1;
}

/* The wiring: every wired pin's line below num_lines, no two pins on one line. */
static const char *scn_gpio_check(const struct scn_gpio *g)
{
	static char msg[96];
	const char *pin_key[SCN_NPINS];

	for (unsigned i = 0; i < SCN_NPINS; i++)
		pin_key[i] = keys[K_GYRO_INT1 + i].name;
	for (unsigned i = 0; i < SCN_NPINS; i++) {
		if (g->line[i] >= (int)g->num_lines) {
			snprintf(msg, sizeof(msg), "%s = %d is not below num_lines = %u",
				 pin_key[i], g->line[i], g->num_lines);
			return msg;
		}
		for (unsigned j = 0; j < i; j++)
			if (g->line[i] >= 0 && g->line[i] == g->line[j]) {
				snprintf(msg, sizeof(msg), "%s and %s share line %d", pin_key[j],
					 pin_key[i], g->line[i]);
				return msg;
			}
	}
	if (g->held_line >= (int)g->num_lines) {
		snprintf(msg, sizeof(msg), "held_line = %d is not below num_lines = %u", g->held_line,
			 g->num_lines);
		return msg;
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

/* flicker_band_s = LO HI: 0.001 <= LO, HI <= 100000, HI >= 10 LO. */
static const char *parse_flicker_band(const struct key_def *k, void *dst, const char *val)
{
	double d[2];

	if (parse_doubles(val, d, 2) != 2 || d[0] < 1e-3 || d[1] > 1e5 || d[1] < 10 * d[0])
		return k->bad;
	memcpy(dst, d, sizeof(d));
	return NULL;
}

/* temperature_sine = AMPLITUDE_C (0..100) PERIOD_S (> 0). */
static const char *parse_temperature_sine(const struct key_def *k, void *dst, const char *val)
{
	double d[2];

	if (parse_doubles(val, d, 2) != 2 || d[0] < 0 || d[0] > 100 || !(d[1] > 0))
		return k->bad;
	memcpy(dst, d, sizeof(d));
	return NULL;
}

/* vibration = AMP_X AMP_Y AMP_Z FREQ_HZ (0 < FREQ_HZ <= 100000). */
static const char *parse_vibration(const struct key_def *k, void *dst, const char *val)
{
	double d[4];

	if (parse_doubles(val, d, 4) != 4 || !(d[3] > 0) || d[3] > 1e5)
		return k->bad;
	memcpy(dst, d, sizeof(d));
	return NULL;
}

/* motion = constant X Y Z | rocking X Y Z PERIOD_S | step X Y Z T_ON_S T_OFF_S (dst: the
 * chip's struct scn_signal). */
static const char *parse_motion(const struct key_def *k, void *dst, const char *val)
{
	static const char *const kinds[] = { "constant", "rocking", "step" };
	static const int nparam[] = { 0, 1, 2 };
	struct scn_signal *g = dst;
	double d[5];
	const char *p = val;
	size_t i;

	while (*p && !isspace((unsigned char)*p))
		p++;
	size_t len = (size_t)(p - val);
	for (i = 0; i < 3; i++)
		if (strlen(kinds[i]) == len && !strncmp(val, kinds[i], len))
			break;
	if (i == 3)
		return k->bad;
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

/* start_time: YYYY-MM-DDTHH:MM:SS[.frac]Z (UTC), 1970..2200, into int64 ns. */
static const char *parse_start_time(const struct key_def *k, void *dst, const char *t)
{
	int y, mo, d, h, mi, n = 0;
	double sec;
	static const unsigned mdays[] = { 31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31 };

	if (sscanf(t, "%4d-%2d-%2dT%2d:%2d:%lf%n", &y, &mo, &d, &h, &mi, &sec, &n) != 6)
		return k->bad;
	if (strcmp(t + n, "Z") || y < 1970 || y > 2200 || mo < 1 || mo > 12 || d < 1 ||
	    (unsigned)d > mdays[mo - 1] || h > 23 || mi > 59 || !(sec >= 0 && sec < 60))
		return k->bad;
	if (mo == 2 && d == 29 && !(y % 4 == 0 && (y % 100 != 0 || y % 400 == 0)))
		return k->bad;
	int64_t s = scn_days_from_civil(y, (unsigned)mo, (unsigned)d) * 86400 + h * 3600 + mi * 60;
	int64_t ns = s * 1000000000ll + (int64_t)llround(sec * 1e9);
	memcpy(dst, &ns, sizeof(ns));
	return NULL;
}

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

/* Per-type rules, checked at the end of the file: keys allowed, keys required. */
static const char *scn_fault_check(const struct scn_fault *f)
{
	static char msg[128];
	const uint64_t common = KEY_BIT(K_F_TYPE) | KEY_BIT(K_F_AT);
	static const struct { uint64_t allowed, required; } rule[SCN_FAULT_NTYPES] = {
		[SCN_FAULT_NACK] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION) | KEY_BIT(K_F_RATE),
				     0 },
		[SCN_FAULT_TIMEOUT] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION) |
					KEY_BIT(K_F_TIMEOUT_MS), 0 },
		[SCN_FAULT_LOCKUP] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION) |
				       KEY_BIT(K_F_TIMEOUT_MS) | KEY_BIT(K_F_ERRNO),
				       KEY_BIT(K_F_DURATION) },
		[SCN_FAULT_SLOW] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION) |
				     KEY_BIT(K_F_DELAY_MS), KEY_BIT(K_F_DELAY_MS) },
		[SCN_FAULT_RESET] = { KEY_BIT(K_F_CHIP), KEY_BIT(K_F_CHIP) },
		[SCN_FAULT_UNPLUG] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION),
				       KEY_BIT(K_F_CHIP) },
		[SCN_FAULT_WHO_AM_I] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION) |
					 KEY_BIT(K_F_VALUE), KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_VALUE) },
		[SCN_FAULT_STUCK] = { KEY_BIT(K_F_CHIP) | KEY_BIT(K_F_DURATION), KEY_BIT(K_F_CHIP) },
		[SCN_FAULT_STALL] = { KEY_BIT(K_F_DURATION), KEY_BIT(K_F_DURATION) },
	};

	if (f->type < 0)
		return "missing 'type'";
	uint64_t allowed = rule[f->type].allowed | common;
	uint64_t required = rule[f->type].required;
	for (unsigned k = K_F_TYPE; k <= K_F_VALUE; k++) {
		if ((f->seen & KEY_BIT(k)) && !(allowed & KEY_BIT(k))) {
			snprintf(msg, sizeof(msg), "key '%s' is not allowed with type = %s",
				 keys[k].name, fault_type_names[f->type]);
			return msg;
		}
		if ((required & KEY_BIT(k)) && !(f->seen & KEY_BIT(k))) {
			snprintf(msg, sizeof(msg), "type = %s needs '%s'", fault_type_names[f->type],
				 keys[k].name);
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
