/*
 * test_sim_scenario.c - the scenario parser's key table (sim/scenario.c): every key of every
 * section lands in its member with the kind's conversion, each kind's range ends, and the
 * wording of the generic problems per key group (repeated key, missing value, wrong section,
 * unknown key).  The other parser tests (test_sim_i2cdev.c, test_sim_signal.c,
 * test_sim_faults.c) cover the per-key messages and the whole-scenario rules.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "scenario.c"

static char path[64];

static int load(struct scenario *s, const char *text, char *err, size_t errlen)
{
	snprintf(path, sizeof(path), "/tmp/test_sim_scenario.%d.ini", (int)getpid());
	FILE *fp = fopen(path, "w");
	assert_non_null(fp);
	fputs(text, fp);
	fclose(fp);
	scenario_defaults(s);
	err[0] = '\0';
	int rc = scenario_load(s, path, err, errlen);
	unlink(path);
	return rc;
}

/* The message after "FILE:" of a failing text. */
static const char *problem(const char *text)
{
	static char err[SCN_ERR_MAX];
	static struct scenario s;

	assert_int_equal(load(&s, text, err, sizeof(err)), -1);
	const char *p = strstr(err, ".ini:");
	assert_non_null(p);
	return p + 5;
}

static void test_every_key_lands_in_its_member(void **state)
{
	(void)state;
	static struct scenario s;
	char err[SCN_ERR_MAX];
	int rc = load(&s,
		      "seed = 0xFFFFFFFFFFFFFFFF\nbus = 1023\nmonotonic_start = 2.5\n"
		      "start_time = 2024-02-29T12:00:00.25Z\nbus_speed_hz = 1e6\n"
		      "[gyro]\npresent = off\naddress = 0x03\nwho_am_i = 0xFF\n"
		      "odr_error_ppm = -99999\nbias = 1 2 3\nwhite_noise = 0.5\n"
		      "temperature_c = -128\nreset_time_ms = 10000\nreset_write_acked = true\n"
		      "self_test_scale = 10\n"
		      "bias_instability = 1 2 3\nflicker_band_s = 0.5 5\nrate_random_walk = 0.25\n"
		      "rate_ramp = -1 0 1\nbias_tempco = 0.125\ntemperature_ramp_c_per_hour = -1000\n"
		      "temperature_sine = 100 60\nvibration = 1 2 3 100000\n"
		      "motion = step 1 2 3 4 5\nodr_drift_ppm_per_hour = 10000\n"
		      "[accel]\naddress = 0x77\ngravity = 0, 0, -1\n"
		      "[gpio]\nchip_name = gc1\nchip_path = /dev/gc1\nchip_label = lab\n"
		      "num_lines = 1024\nqueue_depth = 1\nirq_latency_us = 1e6\ngyro_int1 = none\n"
		      "gyro_int2 = 0\naccel_int1 = 1023\naccel_int2 = none\n"
		      "[fault]\ntype = who_am_i\nchip = accel\nat = 1e7\nduration = 0\nvalue = 0xFF\n"
		      "[fault]\ntype = lockup\nchip = bus\nduration = 1\ntimeout_ms = 60000\n"
		      "errno = EIO\n"
		      "[fault]\ntype = nack\nrate = 1\n"
		      "[fault]\ntype = slow\ndelay_ms = 0.5\n",
		      err, sizeof(err));
	assert_string_equal(err, "");
	assert_int_equal(rc, 0);
	assert_true(s.seed == UINT64_MAX);
	assert_int_equal(s.bus, 1023);
	assert_int_equal(s.vtime.monotonic_start_ns, 2500000000ll);
	assert_int_equal(s.vtime.start_time_ns, (1709208000ll * 1000000000ll) + 250000000ll);
	assert_true(s.vtime.bus_speed_hz == 1e6);

	const struct scn_chip *g = &s.gyro;
	assert_false(g->present);
	assert_int_equal(g->address, 0x03);
	assert_int_equal(g->who_am_i, 0xFF);
	assert_true(g->odr_error_ppm == -99999);
	assert_true(g->bias[0] == 1 && g->bias[1] == 2 && g->bias[2] == 3);
	assert_true(g->white_noise[0] == 0.5 && g->white_noise[2] == 0.5);
	assert_true(g->temperature_c == -128);
	assert_true(g->reset_time_ms == 10000);
	assert_true(g->reset_write_acked);
	assert_true(g->self_test_scale == 10);
	assert_true(g->sig.bias_instability[2] == 3);
	assert_true(g->sig.flicker_band_s[0] == 0.5 && g->sig.flicker_band_s[1] == 5);
	assert_true(g->sig.rate_random_walk[1] == 0.25);
	assert_true(g->sig.rate_ramp[0] == -1 && g->sig.rate_ramp[2] == 1);
	assert_true(g->sig.bias_tempco[2] == 0.125);
	assert_true(g->sig.temp_ramp_c_per_hour == -1000);
	assert_true(g->sig.temp_sine[0] == 100 && g->sig.temp_sine[1] == 60);
	assert_true(g->sig.vibration[2] == 3 && g->sig.vibration[3] == 100000);
	assert_int_equal(g->sig.motion, SCN_MOTION_STEP);
	assert_true(g->sig.motion_value[1] == 2);
	assert_true(g->sig.motion_param[0] == 4 && g->sig.motion_param[1] == 5);
	assert_true(g->sig.odr_drift_ppm_per_hour == 10000);
	/* the accel keeps its defaults except what its section set */
	assert_true(s.accel.present);
	assert_int_equal(s.accel.address, 0x77);
	assert_int_equal(s.accel.who_am_i, 0x1A);
	assert_true(s.accel.gravity[0] == 0 && s.accel.gravity[2] == -1);
	assert_true(s.accel.white_noise[1] == 99e-6);
	assert_true(s.accel.self_test_scale == 1);

	assert_string_equal(s.gpio.chip_name, "gc1");
	assert_string_equal(s.gpio.chip_path, "/dev/gc1");
	assert_string_equal(s.gpio.chip_label, "lab");
	assert_int_equal(s.gpio.num_lines, 1024);
	assert_int_equal(s.gpio.queue_depth, 1);
	assert_true(s.gpio.irq_latency_us == 1e6);
	assert_int_equal(s.gpio.line[SCN_GYRO_INT1], -1);
	assert_int_equal(s.gpio.line[SCN_GYRO_INT2], 0);
	assert_int_equal(s.gpio.line[SCN_ACCEL_INT1], 1023);
	assert_int_equal(s.gpio.line[SCN_ACCEL_INT2], -1);

	assert_int_equal(s.nfaults, 4);
	assert_int_equal(s.faults[0].type, SCN_FAULT_WHO_AM_I);
	assert_int_equal(s.faults[0].target, SCN_TARGET_ACCEL);
	assert_true(s.faults[0].at_s == 1e7);
	assert_true(s.faults[0].duration_s == 0);
	assert_int_equal(s.faults[0].who_am_i, 0xFF);
	assert_int_equal(s.faults[1].type, SCN_FAULT_LOCKUP);
	assert_int_equal(s.faults[1].target, SCN_TARGET_BUS);
	assert_true(s.faults[1].timeout_ms == 60000);
	assert_int_equal(s.faults[1].err, EIO);
	assert_true(s.faults[2].rate == 1);
	assert_true(s.faults[2].duration_s < 0); /* default: until the end */
	assert_true(s.faults[3].delay_ms == 0.5);
}

static void test_range_ends(void **state)
{
	(void)state;
	/* open ends are excluded, closed ends included */
	assert_string_equal(problem("[gyro]\nodr_error_ppm = 100000\n"),
			    "2: odr_error_ppm: odr_error_ppm must be within +-100000");
	assert_string_equal(problem("[gyro]\nodr_error_ppm = -100000\n"),
			    "2: odr_error_ppm: odr_error_ppm must be within +-100000");
	assert_string_equal(problem("[fault]\ntype = nack\nrate = 0\n"),
			    "3: rate: rate must be a probability in (0, 1]");
	assert_string_equal(problem("[accel]\nself_test_scale = 10.5\n"),
			    "2: self_test_scale: self_test_scale must be within 0..10");
	assert_string_equal(problem("[gyro]\ntemperature_c = 127.5\n"),
			    "2: temperature_c: temperature_c must be within -128..127");
	/* integers: below the minimum, above the maximum, not a number */
	assert_string_equal(problem("[accel]\naddress = 2\n"),
			    "2: address: address must be a 7-bit address 0x03..0x77");
	assert_string_equal(problem("[accel]\naddress = 0x78\n"),
			    "2: address: address must be a 7-bit address 0x03..0x77");
	assert_string_equal(problem("[accel]\naddress = -1\n"),
			    "2: address: expected an integer (decimal or 0x hex)");
	assert_string_equal(problem("seed = 18446744073709551616\n"),
			    "1: seed: seed must be an unsigned integer");
	assert_string_equal(problem("[gpio]\nnum_lines = 0\n"), "2: num_lines must be 1..1024");
	/* "none" only where the table allows it */
	assert_string_equal(problem("[gpio]\nqueue_depth = none\n"),
			    "2: queue_depth must be 1..1024");
	/* triples: count and sign */
	assert_string_equal(problem("[gyro]\nwhite_noise = 1 2\n"),
			    "2: white_noise: expected 1 or 3 numbers (units/sqrt(Hz))");
	assert_string_equal(problem("[gyro]\nwhite_noise = 1 -2 3\n"),
			    "2: white_noise: white_noise must not be negative");
	assert_string_equal(problem("[gyro]\nbias = 1\n"), "2: bias: expected 3 numbers (x y z)");
	assert_string_equal(problem("[gyro]\nrate_random_walk = -1\n"),
			    "2: rate_random_walk: must not be negative");
	/* strings and enums */
	assert_string_equal(problem("[gpio]\nchip_label = 0123456789012345678901234567890123\n"),
			    "2: value too long");
	assert_string_equal(problem("[gpio]\nchip_path = dev/x\n"),
			    "2: chip_path must be an absolute path");
	assert_string_equal(problem("[fault]\ntype = nack\nerrno = EAGAIN\n"),
			    "3: errno: errno must be ETIMEDOUT or EIO");
	assert_string_equal(problem("[gyro]\npresent = maybe\n"),
			    "2: present: present must be yes or no");
}

static void test_generic_wording_per_group(void **state)
{
	(void)state;
	/* core keys */
	assert_string_equal(problem("[gyro]\nbias = 1 2 3\n[gyro]\nbias = 1 2 3\n"),
			    "4: key 'bias' repeated in the [gyro]");
	assert_string_equal(problem("seed =\n"), "1: missing value for 'seed'");
	assert_string_equal(problem("present = yes\n"),
			    "1: key 'present' is not allowed in the global section");
	assert_string_equal(problem("[gyro]\ngravity = 0 0 1\n"),
			    "2: key 'gravity' is not allowed in the [gyro]");
	assert_string_equal(problem("[gyro]\nstart_time = 2026-01-01T00:00:00Z\n"),
			    "2: unknown key 'start_time'");
	/* noise model */
	assert_string_equal(problem("[accel]\nrate_ramp = 1\nrate_ramp = 2\n"),
			    "3: rate_ramp: repeated in this section");
	assert_string_equal(problem("[accel]\nvibration =\n"), "2: vibration: missing value");
	assert_string_equal(problem("bias_instability = 1\n"),
			    "1: unknown key 'bias_instability'");
	/* virtual time */
	assert_string_equal(problem("bus_speed_hz = 1e6\nbus_speed_hz = 1e6\n"),
			    "2: bus_speed_hz: key 'bus_speed_hz' repeated in the global section");
	assert_string_equal(problem("bus_speed_hz =\n"), "1: bus_speed_hz: missing value");
	/* [gpio]: no key prefix */
	assert_string_equal(problem("[gpio]\nnum_lines = 8\n[gpio]\nnum_lines = 9\n"),
			    "4: key 'num_lines' repeated in the [gpio] section");
	assert_string_equal(problem("[gpio]\ngyro_int1 =\n"), "2: missing value");
	assert_string_equal(problem("[gpio]\nseed = 1\n"),
			    "2: unknown key 'seed' in the [gpio] section");
	/* [fault]: a repeat is per section */
	assert_string_equal(problem("[fault]\ntype = nack\nat = 1\nat = 2\n"),
			    "4: at: key 'at' repeated in the [fault] section");
	assert_string_equal(problem("[fault]\ntype = nack\nat =\n"), "3: at: missing value");
	assert_string_equal(problem("[fault]\ntype = nack\nbias = 1 2 3\n"),
			    "3: bias: unknown key 'bias' in a [fault] section");
	static struct scenario s;
	char err[SCN_ERR_MAX];
	assert_int_equal(load(&s, "[fault]\ntype = nack\nat = 1\n[fault]\ntype = nack\nat = 2\n",
			      err, sizeof(err)), 0);
	assert_true(s.faults[1].at_s == 2);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_every_key_lands_in_its_member),
		cmocka_unit_test(test_range_ends),
		cmocka_unit_test(test_generic_wording_per_group),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
