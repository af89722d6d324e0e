/*
 * test_sim_faults.c - the fault scheduler (sim/faults.c) and the [fault] / virtual-time keys
 * of the scenario parser.  The chips are local stand-ins that count the fault hooks' calls;
 * sim_truth_fault is a local stand-in that keeps what it is given (truth.c is tested by its
 * owner; here only what the scheduler hands it matters).
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "noise.c"
#include "scenario.c"
#include "faults.c"

#define S 1000000000ll
#define MS 1000000ll
#define ORIGIN (1000 * S)

/* ---- stand-ins ---- */

struct fake_chip {
	struct chip chip;
	int resets;
	int64_t last_reset;
	int who; /* last set_who_am_i value; 0 = never called */
	int stuck_calls;
	bool stuck;
};

static void fk_reset(struct chip *c, int64_t now)
{
	struct fake_chip *f = (struct fake_chip *)c;
	f->resets++;
	f->last_reset = now;
}

static void fk_who(struct chip *c, int value)
{
	((struct fake_chip *)c)->who = value;
}

static void fk_stuck(struct chip *c, bool stuck)
{
	struct fake_chip *f = (struct fake_chip *)c;
	f->stuck = stuck;
	f->stuck_calls++;
}

static const struct chip_ops fk_ops = { .name = "fake", .reset = fk_reset, .set_who_am_i = fk_who,
					.set_stuck = fk_stuck };

struct truth_entry {
	char chip[16], type[16], detail[128];
	int64_t t0, t1;
};
static struct truth_entry truth[SCN_MAX_FAULTS];
static unsigned ntruth;

void sim_truth_fault(const char *chip, const char *type, int64_t t_start_ns, int64_t t_end_ns,
		     const char *detail)
{
	struct truth_entry *e = &truth[ntruth++];
	snprintf(e->chip, sizeof(e->chip), "%s", chip);
	snprintf(e->type, sizeof(e->type), "%s", type);
	snprintf(e->detail, sizeof(e->detail), "%s", detail ? detail : "");
	e->t0 = t_start_ns;
	e->t1 = t_end_ns;
}

/* ---- rig ---- */

struct rig {
	struct scenario scn;
	struct fake_chip g, a;
	struct sim_faults f;
	char path[64];
};

static struct rig *rig_new(const char *text)
{
	static struct rig r;
	char err[SCN_ERR_MAX];

	memset(&r, 0, sizeof(r));
	ntruth = 0;
	r.g.chip = (struct chip){ .ops = &fk_ops, .addr = 0x21, .id = 0 };
	r.a.chip = (struct chip){ .ops = &fk_ops, .addr = 0x1D, .id = 1 };
	scenario_defaults(&r.scn);
	snprintf(r.path, sizeof(r.path), "/tmp/test_sim_faults.%d.ini", (int)getpid());
	FILE *fp = fopen(r.path, "w");
	assert_non_null(fp);
	fputs(text, fp);
	fclose(fp);
	int rc = scenario_load(&r.scn, r.path, err, sizeof(err));
	unlink(r.path);
	if (rc)
		fail_msg("scenario: %s", err);
	sim_faults_init(&r.f, &r.scn, ORIGIN, &r.g.chip, &r.a.chip);
	return &r;
}

/* Parse text; return the error message (empty string if it parsed). */
static const char *parse_err(const char *text)
{
	static char err[SCN_ERR_MAX];
	struct scenario s;
	char path[64];

	snprintf(path, sizeof(path), "/tmp/test_sim_faults_e.%d.ini", (int)getpid());
	FILE *fp = fopen(path, "w");
	assert_non_null(fp);
	fputs(text, fp);
	fclose(fp);
	scenario_defaults(&s);
	err[0] = '\0';
	(void)scenario_load(&s, path, err, sizeof(err));
	unlink(path);
	return err;
}

static int xfer(struct rig *r, struct chip *c, int64_t t, int64_t *extra)
{
	int64_t dummy;
	return sim_faults_transfer(&r->f, c, t, extra ? extra : &dummy);
}

/* ---- parser ---- */

static void test_parse_all_types_and_defaults(void **state)
{
	(void)state;
	struct rig *r = rig_new("start_time = 2030-06-15T12:30:00Z\n"
				"monotonic_start = 5\n"
				"bus_speed_hz = 100000\n"
				"[fault]\ntype = nack\n"
				"[fault]\ntype = nack\nchip = accel\nrate = 0.25\nat = 1.5\nduration = 2\n"
				"[fault]\ntype = timeout\ntimeout_ms = 20\n"
				"[fault]\ntype = lockup\nduration = 0.01\nerrno = EIO\n"
				"[fault]\ntype = slow\ndelay_ms = 0.5\n"
				"[fault]\ntype = reset\nchip = gyro\nat = 3\n"
				"[fault]\ntype = unplug\nchip = accel\n"
				"[fault]\ntype = who_am_i\nchip = gyro\nvalue = 0x42\n"
				"[fault]\ntype = stuck\nchip = gyro\n"
				"[fault]\ntype = stall\nduration = 0.2\n");
	const struct scenario *s = &r->scn;
	assert_int_equal(s->vtime.start_time_ns, 1907757000ll * S);
	assert_int_equal(s->vtime.monotonic_start_ns, 5 * S);
	assert_true(s->vtime.bus_speed_hz == 100000.0);
	assert_int_equal(s->nfaults, 10);
	assert_int_equal(s->faults[0].type, SCN_FAULT_NACK);
	assert_int_equal(s->faults[0].target, SCN_TARGET_BUS); /* default */
	assert_true(s->faults[0].rate == 1.0);                 /* default: a burst */
	assert_true(s->faults[0].duration_s < 0);              /* default: to the end */
	assert_true(s->faults[0].at_s == 0.0);
	assert_int_equal(s->faults[1].target, SCN_TARGET_ACCEL);
	assert_true(s->faults[1].rate == 0.25 && s->faults[1].at_s == 1.5);
	assert_true(s->faults[2].timeout_ms == 20.0);
	assert_int_equal(s->faults[3].err, EIO);
	assert_true(s->faults[4].delay_ms == 0.5);
	assert_int_equal(s->faults[7].who_am_i, 0x42);
	assert_int_equal(s->faults[9].target, SCN_TARGET_HOST);
}

static void test_parse_defaults_without_keys(void **state)
{
	struct scenario s;
	(void)state;

	scenario_defaults(&s);
	assert_int_equal(s.vtime.start_time_ns, 1767225600ll * S);
	assert_int_equal(s.vtime.monotonic_start_ns, 1000 * S);
	assert_true(s.vtime.bus_speed_hz == 400000.0);
	assert_int_equal(s.nfaults, 0);
}

static void test_parse_errors(void **state)
{
	(void)state;
	assert_string_equal(parse_err("[fault]\ntype = nack\n"), "");
	assert_non_null(strstr(parse_err("[fault]\nchip = gyro\n"), ":1: [fault]: missing 'type'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = boom\n"), ":2: type: type must be"));
	assert_non_null(strstr(parse_err("[fault]\ntype = reset\nchip = gyro\nduration = 1\n"),
			       "key 'duration' is not allowed with type = reset"));
	assert_non_null(strstr(parse_err("[fault]\ntype = reset\n"), "type = reset needs 'chip'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = stuck\nchip = bus\n"),
			       "chip must be gyro or accel"));
	assert_non_null(strstr(parse_err("[fault]\ntype = lockup\nchip = gyro\nduration = 1\n"),
			       "chip must be bus"));
	assert_non_null(strstr(parse_err("[fault]\ntype = lockup\n"), "needs 'duration'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = stall\n"), "needs 'duration'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = stall\nduration = 0\n"), "duration > 0"));
	assert_non_null(strstr(parse_err("[fault]\ntype = stall\nchip = gyro\nduration = 1\n"),
			       "key 'chip' is not allowed"));
	assert_non_null(strstr(parse_err("[fault]\ntype = slow\n"), "needs 'delay_ms'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = nack\nrate = 0\n"), "rate must be"));
	assert_non_null(strstr(parse_err("[fault]\ntype = nack\nrate = 0.5\nrate = 0.5\n"),
			       "repeated"));
	assert_non_null(strstr(parse_err("[fault]\ntype = nack\nat = -1\n"), "at must be"));
	assert_non_null(strstr(parse_err("[fault]\ntype = nack\nwho = 1\n"), "unknown key 'who'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = lockup\nduration = 1\nerrno = EPERM\n"),
			       "errno must be"));
	assert_non_null(strstr(parse_err("[fault]\ntype = who_am_i\nchip = gyro\n"), "needs 'value'"));
	assert_non_null(strstr(parse_err("start_time = 2026-02-30T00:00:00Z\n"), "start_time must"));
	assert_non_null(strstr(parse_err("start_time = 2026-01-01 00:00:00\n"), "start_time must"));
	assert_string_equal(parse_err("start_time = 2028-02-29T23:59:59.5Z\n"), "");
	assert_non_null(strstr(parse_err("bus_speed_hz = 10\n"), "bus_speed_hz must"));
	assert_non_null(strstr(parse_err("monotonic_start = 1\nmonotonic_start = 2\n"), "repeated"));
	/* the fault keys are not global keys, and chip keys are not fault keys */
	assert_non_null(strstr(parse_err("type = nack\n"), "unknown key 'type'"));
	assert_non_null(strstr(parse_err("[fault]\ntype = nack\nbias = 1 2 3\n"), "unknown key"));
	char many[40 * 24] = "";
	for (int i = 0; i < 33; i++)
		strcat(many, "[fault]\ntype = nack\n");
	assert_non_null(strstr(parse_err(many), ":65: too many [fault] sections"));
}

/* ---- transfer faults ---- */

static void test_nack_burst_window(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = nack\nchip = gyro\nat = 2\nduration = 0.5\n");
	struct chip *g = &r->g.chip, *a = &r->a.chip;

	assert_int_equal(xfer(r, g, ORIGIN + 2 * S - 1, NULL), 0);
	assert_int_equal(xfer(r, g, ORIGIN + 2 * S, NULL), -EREMOTEIO);
	assert_int_equal(xfer(r, a, ORIGIN + 2 * S, NULL), 0); /* the other chip is fine */
	assert_int_equal(xfer(r, NULL, ORIGIN + 2 * S, NULL), 0);
	assert_int_equal(xfer(r, g, ORIGIN + 2500 * MS - 1, NULL), -EREMOTEIO);
	assert_int_equal(xfer(r, g, ORIGIN + 2500 * MS, NULL), 0);
	sim_faults_finish(&r->f, ORIGIN + 10 * S);
	assert_int_equal(ntruth, 1);
	assert_string_equal(truth[0].chip, "gyro");
	assert_string_equal(truth[0].type, "nack");
	assert_int_equal(truth[0].t0, ORIGIN + 2 * S);
	assert_int_equal(truth[0].t1, ORIGIN + 2500 * MS);
	assert_string_equal(truth[0].detail, "rate=1 transfers=2 nacked=2");
}

static unsigned count_nacks(uint64_t seed, unsigned n, uint8_t *pattern)
{
	char text[160];
	snprintf(text, sizeof(text), "seed = %llu\n[fault]\ntype = nack\nrate = 0.25\n",
		 (unsigned long long)seed);
	struct rig *r = rig_new(text);
	unsigned k = 0;
	for (unsigned i = 0; i < n; i++) {
		int rc = xfer(r, &r->g.chip, ORIGIN + i * MS, NULL);
		assert_true(rc == 0 || rc == -EREMOTEIO);
		pattern[i] = rc != 0;
		k += rc != 0;
	}
	return k;
}

static void test_random_nack_rate_is_seeded(void **state)
{
	static uint8_t p1[10000], p2[10000], p3[10000];
	(void)state;

	unsigned k1 = count_nacks(7, 10000, p1);
	unsigned k2 = count_nacks(7, 10000, p2);
	unsigned k3 = count_nacks(8, 10000, p3);
	assert_in_range(k3, 2500 - 217, 2500 + 217);
	/* binomial(10000, 0.25): sd 43; 5 sd = 217 */
	assert_in_range(k1, 2500 - 217, 2500 + 217);
	assert_int_equal(k1, k2);
	assert_memory_equal(p1, p2, sizeof(p1));
	assert_memory_not_equal(p1, p3, sizeof(p1));
}

static void test_timeout_takes_the_adapter_timeout(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = timeout\nchip = accel\nduration = 1\n"
				"[fault]\ntype = timeout\nat = 5\ntimeout_ms = 20\n");
	int64_t extra;

	assert_int_equal(xfer(r, &r->a.chip, ORIGIN, &extra), -ETIMEDOUT);
	assert_int_equal(extra, FAULTS_DEFAULT_ADAPTER_TIMEOUT_NS);
	r->f.adapter_timeout_ns = 50 * MS; /* I2C_TIMEOUT changed it */
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 1, &extra), -ETIMEDOUT);
	assert_int_equal(extra, 50 * MS);
	assert_int_equal(xfer(r, &r->g.chip, ORIGIN + 1, &extra), 0);
	assert_int_equal(extra, 0);
	assert_int_equal(xfer(r, &r->g.chip, ORIGIN + 5 * S, &extra), -ETIMEDOUT);
	assert_int_equal(extra, 20 * MS);
}

static void test_lockup_fails_the_whole_bus_until_released(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = lockup\nat = 1\nduration = 0.3\ntimeout_ms = 100\n"
				"[fault]\ntype = lockup\nat = 4\nduration = 1\nerrno = EIO\n");
	int64_t extra;

	assert_int_equal(xfer(r, &r->g.chip, ORIGIN + 1 * S, &extra), -ETIMEDOUT);
	assert_int_equal(extra, 100 * MS);
	assert_int_equal(xfer(r, NULL, ORIGIN + 1100 * MS, &extra), -ETIMEDOUT);
	/* the adapter gives up at the release if that comes first */
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 1250 * MS, &extra), -ETIMEDOUT);
	assert_int_equal(extra, 50 * MS);
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 1300 * MS, &extra), 0);
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 4 * S, &extra), -EIO);
	assert_int_equal(extra, 1 * S); /* 1 s adapter timeout = the whole lock-up */
}

static void test_slow_adds_time_and_succeeds(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = slow\nchip = gyro\ndelay_ms = 1.5\nduration = 1\n"
				"[fault]\ntype = slow\ndelay_ms = 0.5\nduration = 1\n");
	int64_t extra;

	assert_int_equal(xfer(r, &r->g.chip, ORIGIN, &extra), 0);
	assert_int_equal(extra, 2 * MS); /* both apply */
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN, &extra), 0);
	assert_int_equal(extra, 500000);
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + S, &extra), 0);
	assert_int_equal(extra, 0);
}

/* ---- chip-state faults ---- */

static void test_reset_acts_at_its_instant(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = reset\nchip = gyro\nat = 2\n");

	sim_faults_apply(&r->f, ORIGIN + 2 * S - 1);
	assert_int_equal(r->g.resets, 0);
	assert_int_equal(xfer(r, &r->g.chip, ORIGIN + 7 * S, NULL), 0);
	assert_int_equal(r->g.resets, 1);
	assert_int_equal(r->g.last_reset, ORIGIN + 2 * S); /* at `at`, not at the next transfer */
	assert_int_equal(r->a.resets, 0);
	sim_faults_apply(&r->f, ORIGIN + 9 * S);
	assert_int_equal(r->g.resets, 1); /* once */
	sim_faults_finish(&r->f, ORIGIN + 10 * S);
	assert_int_equal(ntruth, 1);
	assert_int_equal(truth[0].t0, ORIGIN + 2 * S);
	assert_int_equal(truth[0].t1, ORIGIN + 2 * S);
}

static void test_unplug_gives_enxio_then_power_on_state(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = unplug\nchip = accel\nat = 1\nduration = 2\n");

	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 999 * MS, NULL), 0);
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 1 * S, NULL), -ENXIO);
	assert_int_equal(r->a.resets, 1); /* power lost */
	assert_int_equal(xfer(r, &r->g.chip, ORIGIN + 2 * S, NULL), 0);
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 3 * S - 1, NULL), -ENXIO);
	assert_int_equal(xfer(r, &r->a.chip, ORIGIN + 3 * S, NULL), 0);
	assert_int_equal(r->a.resets, 2); /* power back: reset state */
	assert_int_equal(r->a.last_reset, ORIGIN + 3 * S);
	sim_faults_finish(&r->f, ORIGIN + 10 * S);
	assert_string_equal(truth[0].detail, "ENXIO transfers=2");
}

static void test_who_am_i_and_stuck_use_the_model_hooks(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = who_am_i\nchip = gyro\nvalue = 0x2A\nat = 1\n"
				"duration = 1\n"
				"[fault]\ntype = stuck\nchip = accel\nat = 1.5\nduration = 0.25\n");

	sim_faults_apply(&r->f, ORIGIN + 1 * S);
	assert_int_equal(r->g.who, 0x2A);
	assert_int_equal(r->a.stuck_calls, 0);
	sim_faults_apply(&r->f, ORIGIN + 1600 * MS);
	assert_true(r->a.stuck);
	/* a late look applies the end too, in time order */
	sim_faults_apply(&r->f, ORIGIN + 5 * S);
	assert_false(r->a.stuck);
	assert_int_equal(r->a.stuck_calls, 2);
	assert_int_equal(r->g.who, -1); /* back to the configured value */
}

static void test_fault_on_absent_chip_is_harmless(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = reset\nchip = accel\nat = 1\n");
	sim_faults_init(&r->f, &r->scn, ORIGIN, &r->g.chip, NULL);
	assert_int_equal(xfer(r, NULL, ORIGIN + 2 * S, NULL), 0);
	assert_int_equal(r->a.resets, 0);
}

/* ---- host stalls ---- */

static void test_stall_is_taken_once_at_the_next_call(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = stall\nat = 2\nduration = 0.25\n");

	assert_false(sim_faults_stall_pending(&r->f, ORIGIN + 2 * S - 1));
	assert_int_equal(sim_faults_stall_due(&r->f, ORIGIN + 2 * S - 1), 0);
	assert_true(sim_faults_stall_pending(&r->f, ORIGIN + 2 * S + 7));
	assert_int_equal(sim_faults_stall_due(&r->f, ORIGIN + 2 * S + 7), 250 * MS);
	assert_false(sim_faults_stall_pending(&r->f, ORIGIN + 9 * S));
	assert_int_equal(sim_faults_stall_due(&r->f, ORIGIN + 9 * S), 0);
	sim_faults_finish(&r->f, ORIGIN + 10 * S);
	assert_int_equal(ntruth, 1);
	assert_string_equal(truth[0].chip, "host");
	assert_int_equal(truth[0].t0, ORIGIN + 2 * S + 7);
	assert_int_equal(truth[0].t1, ORIGIN + 2250 * MS + 7);
	assert_string_equal(truth[0].detail, "stall_ms=250.000");
}

static void test_finish_logs_only_faults_that_began(void **state)
{
	(void)state;
	struct rig *r = rig_new("[fault]\ntype = nack\nat = 1\n"
				"[fault]\ntype = nack\nat = 100\n"
				"[fault]\ntype = stuck\nchip = gyro\nat = 2\n");

	sim_faults_finish(&r->f, ORIGIN + 5 * S);
	assert_int_equal(ntruth, 2);
	assert_string_equal(truth[0].type, "nack");
	assert_int_equal(truth[0].t1, ORIGIN + 5 * S); /* ongoing: ends at exit */
	assert_string_equal(truth[1].type, "stuck");
	assert_int_equal(truth[1].t0, ORIGIN + 2 * S);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_parse_all_types_and_defaults),
		cmocka_unit_test(test_parse_defaults_without_keys),
		cmocka_unit_test(test_parse_errors),
		cmocka_unit_test(test_nack_burst_window),
		cmocka_unit_test(test_random_nack_rate_is_seeded),
		cmocka_unit_test(test_timeout_takes_the_adapter_timeout),
		cmocka_unit_test(test_lockup_fails_the_whole_bus_until_released),
		cmocka_unit_test(test_slow_adds_time_and_succeeds),
		cmocka_unit_test(test_reset_acts_at_its_instant),
		cmocka_unit_test(test_unplug_gives_enxio_then_power_on_state),
		cmocka_unit_test(test_who_am_i_and_stuck_use_the_model_hooks),
		cmocka_unit_test(test_fault_on_absent_chip_is_harmless),
		cmocka_unit_test(test_stall_is_taken_once_at_the_next_call),
		cmocka_unit_test(test_finish_logs_only_faults_that_began),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
