/*
 * test_sim_signal.c - the simulated signal (sim/signal.c): determinism, independence from the
 * read pattern, zero-cost defaults, temperature coupling, deterministic terms, flicker design.
 * Statistical (Allan) checks of the noise terms are in tests/test_sim_noise.py.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>
#include <unistd.h>

#include "noise.c"
#include "scenario.c"
#include "signal.c"

#define NS 1000000000ll

#include "assert_near.h"

/* A scene with every term on (gyro units). */
static void full_scene(struct scn_chip *c)
{
	struct scenario s;
	scenario_defaults(&s);
	*c = s.gyro;
	struct scn_signal *g = &c->sig;
	for (int a = 0; a < 3; a++) {
		g->bias_instability[a] = 0.002 * (a + 1);
		g->rate_random_walk[a] = 0.001;
		g->rate_ramp[a] = 1e-4;
		g->bias_tempco[a] = 0.01;
		g->vibration[a] = 0.05;
	}
	g->vibration[3] = 37.0;
	g->temp_ramp_c_per_hour = 6.0;
	g->temp_sine[0] = 1.5;
	g->temp_sine[1] = 600.0;
	g->motion = SCN_MOTION_ROCKING;
	g->motion_value[2] = 2.0;
	g->motion_param[0] = 4.0;
}

static struct sim_signal sa, sb, sc3; /* large: keep them off the stack */

static void test_same_seed_same_values(void **state)
{
	(void)state;
	struct scn_chip c;
	full_scene(&c);
	assert_int_equal(sim_signal_init(&sa, &c, 42, 0), 0);
	assert_int_equal(sim_signal_init(&sb, &c, 42, 0), 0);
	assert_int_equal(sim_signal_init(&sc3, &c, 43, 0), 0);
	unsigned differ = 0;
	for (uint64_t k = 0; k < 20000; k++) {
		double va[3], vb[3], vc[3];
		sim_signal_value(&sa, 1, k, 800, 1.0, va);
		sim_signal_value(&sb, 1, k, 800, 1.0, vb);
		sim_signal_value(&sc3, 1, k, 800, 1.0, vc);
		assert_memory_equal(va, vb, sizeof(va));
		for (int a = 0; a < 3; a++)
			differ += va[a] != vc[a];
	}
	assert_int_equal(differ, 3 * 20000);
	/* another chip id or run: other streams */
	double v1[3], v2[3];
	assert_int_equal(sim_signal_init(&sb, &c, 42, 1), 0);
	sim_signal_value(&sb, 1, 5, 800, 1.0, v1);
	sim_signal_value(&sa, 2, 5, 800, 1.0, v2);
	assert_true(v1[0] != v2[0]);
	assert_int_equal(sim_signal_init(&sa, &c, 42, 0), 0);
	sim_signal_value(&sa, 1, 5, 800, 1.0, v2);
	assert_true(v1[0] != v2[0]);
}

static void test_read_pattern_independent(void **state)
{
	(void)state;
	struct scn_chip c;
	full_scene(&c);
	sim_signal_init(&sa, &c, 7, 0);
	sim_signal_init(&sb, &c, 7, 0);
	sim_signal_init(&sc3, &c, 7, 0);
	static double every[70001][3];
	for (uint64_t k = 0; k <= 70000; k++)
		sim_signal_value(&sa, 3, k, 800, 1.0, every[k]);
	for (uint64_t k = 0; k <= 70000; k += 7) {
		double v[3];
		sim_signal_value(&sb, 3, k, 800, 1.0, v);
		assert_memory_equal(v, every[k], sizeof(v));
	}
	/* irregular gaps, repeats, and one step back (rebuilds the run) */
	uint64_t k = 0, x = 12345;
	while (k <= 70000) {
		double v[3];
		sim_signal_value(&sc3, 3, k, 800, 1.0, v);
		assert_memory_equal(v, every[k], sizeof(v));
		sim_signal_value(&sc3, 3, k, 800, 1.0, v); /* the same sample twice */
		assert_memory_equal(v, every[k], sizeof(v));
		x = x * 6364136223846793005ull + 1442695040888963407ull;
		k += (x >> 33) % 3000;
	}
	double v[3];
	sim_signal_value(&sc3, 3, 17, 800, 1.0, v);
	assert_memory_equal(v, every[17], sizeof(v));
}

/* Defaults: bias + white noise only, exactly the issue-#2 formula (recordings unchanged). */
static void test_defaults_are_bias_plus_white(void **state)
{
	(void)state;
	struct scenario s;
	scenario_defaults(&s);
	sim_signal_init(&sa, &s.gyro, 9, 0);
	assert_false(sa.any_flk || sa.any_rrw || sa.any_ramp || sa.any_temp || sa.any_time);
	for (uint64_t k = 0; k < 1000; k += 3) {
		double v[3];
		sim_signal_value(&sa, 2, k, 200, 1.0, v);
		for (unsigned a = 0; a < 3; a++) {
			double want = s.gyro.bias[a] + s.gyro.white_noise[a] * sqrt(200.0) *
							     sim_noise_gauss(9, 0, a, 2, k);
			assert_true(v[a] == want);
		}
	}
	/* accel: gravity is part of the signal; noise_scale scales the white noise only */
	s.accel.sig.bias_instability[0] = 1e-4;
	sim_signal_init(&sa, &s.accel, 9, 1);
	sim_signal_init(&sb, &s.accel, 9, 1);
	double v1[3], v2[3];
	sim_signal_value(&sa, 1, 100, 800, 1.0, v1);
	sim_signal_value(&sb, 1, 100, 800, 2.0, v2);
	for (unsigned a = 0; a < 3; a++) {
		double z = s.accel.white_noise[a] * sqrt(800.0) * sim_noise_gauss(9, 1, a, 1, 100);
		assert_near(v2[a] - v1[a], z, 1e-15);
	}
	assert_near(v1[2], 1.0 + s.accel.bias[2] +
					   s.accel.white_noise[2] * sqrt(800.0) *
						   sim_noise_gauss(9, 1, 2, 1, 100), 1e-15);
}

/* The bias follows the temperature the TEMP register reports, at each sample's true instant. */
static void test_temperature_coupling(void **state)
{
	(void)state;
	struct scenario s;
	scenario_defaults(&s);
	struct scn_chip c = s.gyro;
	memset(c.white_noise, 0, sizeof(c.white_noise));
	c.temperature_c = 20.0;
	c.sig.temp_ramp_c_per_hour = 12.0;
	c.sig.temp_sine[0] = 2.0;
	c.sig.temp_sine[1] = 900.0;
	c.sig.bias_tempco[0] = 0.01;
	c.sig.bias_tempco[1] = -0.02;
	sim_signal_init(&sa, &c, 1, 0);
	int64_t origin = 5 * NS;
	sim_signal_set_origin(&sa, origin);
	assert_near(sim_signal_temperature_c(&sa, origin), 20.0, 1e-12);
	/* +1 h: ramp +12 degC, sine back at 0 (3600 s = 4 periods) */
	assert_near(sim_signal_temperature_c(&sa, origin + 3600 * NS), 32.0, 1e-9);
	assert_near(sim_signal_temperature_c(&sa, origin + 225 * NS),
			    20.0 + 12.0 * 225 / 3600 + 2.0, 1e-9);

	struct sample_clock clk;
	sample_clock_start(&clk, origin + 1800 * NS, 100.0, &c);
	sim_signal_set_clock(&sa, 1, &clk);
	for (uint64_t k = 0; k < 400000; k += 997) {
		double v[3];
		sim_signal_value(&sa, 1, k, 100.0, 1.0, v);
		double T = sim_signal_temperature_c(&sa, sample_clock_instant(&clk, k));
		assert_near(v[0], c.bias[0] + 0.01 * (T - 25.0), 1e-12);
		assert_near(v[1], c.bias[1] - 0.02 * (T - 25.0), 1e-12);
		assert_near(v[2], c.bias[2], 0.0);
	}
	/* and the coupling is really there: about -5 .. +3 degC off 25 over the run */
	double v0[3], v1[3];
	sim_signal_init(&sb, &c, 1, 0);
	sim_signal_set_origin(&sb, origin);
	sim_signal_value(&sb, 1, 0, 100.0, 1.0, v0);
	sim_signal_value(&sb, 1, 360000, 100.0, 1.0, v1); /* +1 h of samples */
	assert_near(v1[0] - v0[0], 0.01 * 12.0, 2e-3);
}

static void test_deterministic_terms(void **state)
{
	(void)state;
	struct scenario s;
	scenario_defaults(&s);
	struct scn_chip c = s.gyro;
	memset(c.white_noise, 0, sizeof(c.white_noise));
	memset(c.bias, 0, sizeof(c.bias));
	c.sig.rate_ramp[1] = 0.5;
	c.sig.vibration[0] = 0.3;
	c.sig.vibration[3] = 5.0;
	c.sig.motion = SCN_MOTION_STEP;
	c.sig.motion_value[2] = 10.0;
	c.sig.motion_param[0] = 1.0;
	c.sig.motion_param[1] = 2.0;
	sim_signal_init(&sa, &c, 1, 0);
	for (uint64_t k = 0; k < 300; k++) {
		double v[3], t = (double)k / 100.0;
		sim_signal_value(&sa, 1, k, 100.0, 1.0, v);
		assert_near(v[0], 0.3 * sin(2 * M_PI * 5.0 * t), 1e-9);
		assert_near(v[1], 0.5 * t, 1e-12);
		assert_near(v[2], (t >= 1.0 && t < 2.0) ? 10.0 : 0.0, 0.0);
	}
	c.sig.motion = SCN_MOTION_CONSTANT;
	c.sig.motion_value[2] = 3.0;
	sim_signal_init(&sa, &c, 1, 0);
	double v[3];
	sim_signal_value(&sa, 1, 250, 100.0, 1.0, v);
	assert_near(v[2], 3.0, 0.0);
	c.sig.motion = SCN_MOTION_ROCKING;
	c.sig.motion_param[0] = 4.0;
	sim_signal_init(&sa, &c, 1, 0);
	sim_signal_value(&sa, 1, 100, 100.0, 1.0, v); /* t = 1 s = a quarter period */
	assert_near(v[2], 3.0, 1e-12);
}

/* The flicker bank's theoretical ADEV is 0.664 B within +-1.5 % over its band (docs). */
static void test_flicker_design_flat(void **state)
{
	(void)state;
	static const double bands[][2] = { { 1, 2000 }, { 0.1, 100 }, { 3, 3000 }, { 10, 100 } };
	struct scenario s;
	scenario_defaults(&s);
	for (size_t b = 0; b < sizeof(bands) / sizeof(bands[0]); b++) {
		struct scn_chip c = s.gyro;
		c.sig.bias_instability[0] = 1.0;
		c.sig.flicker_band_s[0] = bands[b][0];
		c.sig.flicker_band_s[1] = bands[b][1];
		assert_int_equal(sim_signal_init(&sa, &c, 1, 0), 0);
		assert_true(sa.nflk >= 6 && sa.nflk <= SIM_FLK_MAX);
		for (int i = 0; i <= 100; i++) {
			double tau = bands[b][0] * pow(bands[b][1] / bands[b][0], i / 100.0);
			double ratio = sqrt(sim_signal_flicker_avar(&sa, tau) / two_ln2_over_pi);
			assert_true(ratio > 0.985 && ratio < 1.015);
		}
		/* outside the band it falls away (it is not flicker at all tau) */
		assert_true(sqrt(sim_signal_flicker_avar(&sa, bands[b][1] * 1000) /
				 two_ln2_over_pi) < 0.5);
	}
	/* a band wider than the component budget is refused */
	struct scn_chip c = s.gyro;
	c.sig.bias_instability[0] = 1.0;
	c.sig.flicker_band_s[0] = 1e-3;
	c.sig.flicker_band_s[1] = 1e5;
	assert_int_equal(sim_signal_init(&sa, &c, 1, 0), 0);
	c.sig.flicker_band_s[1] = 1e-3;
	assert_int_equal(sim_signal_init(&sa, &c, 1, 0), -1);
}

/* The rate random walk is the running sum of its increments, starting at 0 in each run. */
static void test_rrw_is_a_walk(void **state)
{
	(void)state;
	struct scenario s;
	scenario_defaults(&s);
	struct scn_chip c = s.gyro;
	memset(c.white_noise, 0, sizeof(c.white_noise));
	memset(c.bias, 0, sizeof(c.bias));
	c.sig.rate_random_walk[1] = 0.2;
	sim_signal_init(&sa, &c, 3, 0);
	double sum = 0.0, v[3];
	for (uint64_t k = 0; k < 1000; k++) {
		sim_signal_value(&sa, 4, k, 50.0, 1.0, v);
		assert_near(v[1], sum, 1e-12);
		assert_near(v[0], 0.0, 0.0);
		sum += 0.2 * sqrt(1.0 / 50.0) * sim_noise_gauss(3, 0, STREAM_RRW(1), 4, k);
	}
	sim_signal_value(&sa, 5, 0, 50.0, 1.0, v);
	assert_near(v[1], 0.0, 0.0);
}

static void test_scenario_keys(void **state)
{
	(void)state;
	static const char *const good =
		"[gyro]\nbias_instability = 0.001 0.002 0.003\nflicker_band_s = 2 4000\n"
		"rate_random_walk = 1e-4\nrate_ramp = 0 0 1e-5\nbias_tempco = 0.01\n"
		"temperature_c = 30\ntemperature_ramp_c_per_hour = -2\ntemperature_sine = 1 600\n"
		"vibration = 0.1 0 0 50\nmotion = step 0 0 5 10 20\nodr_drift_ppm_per_hour = 3\n"
		"[accel]\ntemperature_c = 28\nbias_tempco = 1e-4 0 0\nmotion = rocking 0.1 0 0 2\n";
	char path[] = "/tmp/test_sim_signal_XXXXXX";
	char err[SCN_ERR_MAX];
	int fd = mkstemp(path);
	assert_true(fd >= 0);
	FILE *f = fdopen(fd, "w");
	fputs(good, f);
	fclose(f);
	struct scenario s;
	scenario_defaults(&s);
	assert_int_equal(scenario_load(&s, path, err, sizeof(err)), 0);
	assert_near(s.gyro.sig.bias_instability[2], 0.003, 0);
	assert_near(s.gyro.sig.flicker_band_s[1], 4000, 0);
	assert_near(s.gyro.sig.rate_random_walk[2], 1e-4, 0);
	assert_near(s.gyro.sig.temp_sine[1], 600, 0);
	assert_int_equal(s.gyro.sig.motion, SCN_MOTION_STEP);
	assert_near(s.gyro.sig.motion_param[1], 20, 0);
	assert_near(s.gyro.sig.odr_drift_ppm_per_hour, 3, 0);
	assert_near(s.accel.temperature_c, 28, 0);
	assert_int_equal(s.accel.sig.motion, SCN_MOTION_ROCKING);
	/* defaults: everything off, band 1 .. 2000 s */
	assert_near(s.accel.sig.bias_instability[0], 0, 0);
	assert_near(s.accel.sig.flicker_band_s[0], 1, 0);

	static const char *const bad[] = {
		"[gyro]\nbias_instability = -1\n", "[gyro]\nflicker_band_s = 10 20\n",
		"[gyro]\nmotion = wobble 1 2 3\n", "[gyro]\nmotion = step 0 0 1 5 2\n",
		"[gyro]\nvibration = 1 2 3\n", "[gyro]\nodr_drift_ppm_per_hour = 1e6\n",
		"[gyro]\nrate_ramp = 1\nrate_ramp = 2\n", "bias_tempco = 1\n",
	};
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		f = fopen(path, "w");
		fputs(bad[i], f);
		fclose(f);
		scenario_defaults(&s);
		assert_int_equal(scenario_load(&s, path, err, sizeof(err)), -1);
		assert_non_null(strstr(err, path));
	}
	unlink(path);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_same_seed_same_values),
		cmocka_unit_test(test_read_pattern_independent),
		cmocka_unit_test(test_defaults_are_bias_plus_white),
		cmocka_unit_test(test_temperature_coupling),
		cmocka_unit_test(test_deterministic_terms),
		cmocka_unit_test(test_flicker_design_flat),
		cmocka_unit_test(test_rrw_is_a_walk),
		cmocka_unit_test(test_scenario_keys),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
