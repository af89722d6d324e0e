/*
 * test_sim_clock.c - the sensor clocks (sim/sampleclock.h) and the truth file (sim/truth.c):
 * instant/count exact inverses up to k = 1e8, drift, reproducible beat, truth JSON + instants.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "noise.c"
#include "scenario.c"
#include "signal.c"
#include "simclock.c"
#include "truth.c"

#define NS 1000000000ll

#include "assert_near.h"

static struct sample_clock make_clock(int64_t t0, double odr, double ppm, double drift)
{
	struct scenario s;
	scenario_defaults(&s);
	s.gyro.odr_error_ppm = ppm;
	s.gyro.sig.odr_drift_ppm_per_hour = drift;
	struct sample_clock sc;
	sample_clock_start(&sc, t0, odr, &s.gyro);
	return sc;
}

static void check_inverse(const struct sample_clock *sc, uint64_t k)
{
	int64_t t = sample_clock_instant(sc, k);
	assert_true(t != INT64_MAX);
	assert_int_equal(sample_clock_count(sc, t), k + 1);
	assert_int_equal(sample_clock_count(sc, t - 1), k);
	assert_true(sample_clock_instant(sc, k + 1) > t);
}

static void test_inverse_exact(void **state)
{
	(void)state;
	static const double cfg[][3] = {
		/* odr, ppm, drift ppm/h */
		{ 800, 2000, 0 }, { 800, -1000, 0 }, { 800, 2000, 5 }, { 800, -1000, -500 },
		{ 12.5, 30000, 10000 }, { 1.5625, -99999, 0 }, { 400, 0, -10000 }, { 100, 7, 0.01 },
	};
	for (size_t c = 0; c < sizeof(cfg) / sizeof(cfg[0]); c++) {
		struct sample_clock sc = make_clock(123456789, cfg[c][0], cfg[c][1], cfg[c][2]);
		assert_int_equal(sample_clock_count(&sc, sc.t_valid - 1), 0);
		assert_int_equal(sample_clock_count(&sc, sc.t_valid), 1);
		assert_int_equal(sample_clock_instant(&sc, 0), sc.t_valid);
		for (uint64_t k = 0; k < 100000; k++)
			check_inverse(&sc, k);
		/* log-spread k up to 1e8 (the clock of -10000 ppm/h stops after ~100 h) */
		uint64_t x = 88172645463325252ull;
		for (int i = 0; i < 100000; i++) {
			x ^= x << 13, x ^= x >> 7, x ^= x << 17;
			double e = 5.0 + 3.0 * (double)(x >> 11) * 0x1.0p-53; /* 1e5 .. 1e8 */
			uint64_t k = (uint64_t)pow(10.0, e);
			if (sample_clock_instant(&sc, k + 1) == INT64_MAX)
				continue;
			check_inverse(&sc, k);
		}
		if (sample_clock_instant(&sc, 100000000ull) != INT64_MAX)
			check_inverse(&sc, 100000000ull - 1);
	}
}

/* No drift: the issue-#2 formula t_valid + ceil(k P), P = 1e9 / (ODR (1 + ppm 1e-6)). */
static void test_constant_rate_formula(void **state)
{
	(void)state;
	struct sample_clock sc = make_clock(1000, 800, 2000, 0);
	double p = 1e9 / (800 * 1.002);
	assert_near(sc.period_ns, p, 1e-9);
	for (uint64_t k = 0; k < 1000000; k += 331)
		assert_int_equal(sample_clock_instant(&sc, k), 1000 + (int64_t)ceil((double)k * p));
}

/* Drift: the rate error grows linearly; instants match the exact quadratic phase. */
static void test_drift(void **state)
{
	(void)state;
	const double odr = 800, ppm = 150, drift = 40; /* ppm per hour */
	struct sample_clock sc = make_clock(0, odr, ppm, drift);
	for (int h = 0; h <= 3; h++) {
		int64_t t = (int64_t)h * 3600 * NS;
		uint64_t k = sample_clock_count(&sc, t);
		int64_t t1 = sample_clock_instant(&sc, k + 80000), t0 = sample_clock_instant(&sc, k);
		/* mean period over 100 s around hour h -> rate error in ppm */
		double rate = 80000.0 / ((double)(t1 - t0) * 1e-9);
		double got_ppm = (rate / odr - 1.0) * 1e6;
		double want = ppm + drift * ((double)t0 * 1e-9 + 50.0) / 3600.0;
		assert_near(got_ppm, want, 0.02);
	}
	/* against the forward phase: phase(t) = f0 t + a t^2 (t ns since t_valid) reaches k at
	 * instant(k) and not 1 ns before (1 ns of phase = 8e-7 samples >> the 1e-9 rounding) */
	for (uint64_t k = 1; k < 9000000; k += 123457) {
		double f0 = odr * (1 + ppm * 1e-6) * 1e-9;
		double a = 0.5 * odr * 1e-9 * 1e-6 * drift / 3.6e12;
		double t = (double)(sample_clock_instant(&sc, k) - sc.t_valid);
		assert_true(f0 * t + a * t * t >= (double)k - 1e-8);
		assert_true(f0 * (t - 1) + a * (t - 1) * (t - 1) < (double)k + 1e-8);
	}
	/* a negative drift that stops the oscillator: the count saturates */
	struct sample_clock stop = make_clock(0, 100, 0, -10000); /* rate 0 after 100 h */
	uint64_t nmax = sample_clock_count(&stop, 200ll * 3600 * NS);
	assert_int_equal(nmax, sample_clock_count(&stop, INT64_MAX - 1));
	assert_true(sample_clock_instant(&stop, nmax - 1) != INT64_MAX);
	assert_int_equal(sample_clock_instant(&stop, nmax), INT64_MAX);
	assert_true(nmax > 100 * 3600 * 100 / 2 - 10 && nmax < 100 * 3600 * 100 / 2 + 10);
}

/* Host timer at the nominal period vs the sensor clock: a reproducible beat. */
static void test_beat_reproducible(void **state)
{
	(void)state;
	struct sample_clock sc = make_clock(3 * NS + 17, 800, 2000, 20);
	const int64_t tick = 1250000; /* 800 Hz host timer */
	unsigned doubles = 0, zeros = 0;
	uint64_t prev = 0, first = 0;
	for (int pass = 0; pass < 2; pass++) {
		unsigned d = 0, z = 0;
		uint64_t h = 1469598103934665603ull;
		prev = 0;
		for (int64_t t = 3 * NS + 100; t < 3 * NS + 600 * NS; t += tick) {
			uint64_t n = sample_clock_count(&sc, t);
			uint64_t inc = n - prev;
			d += inc == 2;
			z += inc == 0;
			h = (h ^ inc) * 1099511628211ull;
			prev = n;
		}
		if (pass == 0) {
			doubles = d;
			zeros = z;
			first = h;
		} else {
			assert_int_equal(h, first);
			assert_int_equal(d, doubles);
			assert_int_equal(z, zeros);
		}
	}
	/* 600 s at +2000..+2003 ppm: about 960 extra samples, i.e. ticks that saw two */
	assert_in_range(doubles, 955, 970);
	assert_int_equal(zeros, 0);
	assert_int_equal(prev, sample_clock_count(&sc, 3 * NS + 100 + (480000 - 1) * tick));
}

static char *slurp(const char *path, size_t *len)
{
	FILE *f = fopen(path, "rb");
	assert_non_null(f);
	fseek(f, 0, SEEK_END);
	long n = ftell(f);
	fseek(f, 0, SEEK_SET);
	char *b = malloc((size_t)n + 1);
	assert_non_null(b);
	assert_int_equal(fread(b, 1, (size_t)n, f), (size_t)n);
	b[n] = '\0';
	fclose(f);
	*len = (size_t)n;
	return b;
}

static void test_truth_file(void **state)
{
	(void)state;
	char dir[] = "/tmp/test_sim_truth_XXXXXX";
	assert_non_null(mkdtemp(dir));
	char path[256], ipath[300];
	snprintf(path, sizeof(path), "%s/rec.truth.json", dir);

	struct scenario s;
	scenario_defaults(&s);
	s.seed = 77;
	s.gyro.sig.bias_instability[0] = 0.004;
	s.gyro.sig.odr_drift_ppm_per_hour = 12;
	sim_truth_clear();
	sim_truth_set_scenario(&s);
	struct sample_clock g1, g2, a1;
	sample_clock_start(&g1, 1 * NS, 800, &s.gyro);
	sample_clock_start(&g2, 5 * NS, 200, &s.gyro);
	sample_clock_start(&a1, 2 * NS, 100, &s.accel);
	sim_truth_run_begin(0, &g1);
	sim_truth_run_end(0, 2 * NS);      /* 1 s at 800 Hz + 2000 ppm */
	sim_truth_run_begin(0, &g2);       /* open at write: ends at `now` */
	sim_truth_run_begin(1, &a1);
	sim_truth_run_end(1, 3 * NS);
	sim_truth_fault("gyro", "nack", 4 * NS, 4 * NS + 500, "rate=0.1 \"burst\"");
	sim_truth_note("daemon", "imulogd");
	sim_truth_transfer(1u << 0, true);
	sim_truth_transfer(1u << 0, false);
	sim_truth_transfer(1u << 0 | 1u << 1, true);
	sim_truth_transfer(0, false); /* an absent address: the bus only */
	assert_int_equal(sim_truth_write(path, 6 * NS), 0);

	size_t len;
	char *j = slurp(path, &len);
	uint64_t n1 = sample_clock_count(&g1, 2 * NS), n2 = sample_clock_count(&g2, 6 * NS);
	uint64_t na = sample_clock_count(&a1, 3 * NS);
	assert_true(n1 > 800 && n2 > 190 && na > 90);
	char want[128];
	assert_non_null(strstr(j, "\"seed\": 77"));
	assert_non_null(strstr(j, "\"bias_instability_dps\": [0.0040000000000000001, 0, 0]"));
	assert_non_null(strstr(j, "\"bias_instability_rad_s\": [6.9813170079773186e-05, 0, 0]"));
	assert_non_null(strstr(j, "\"white_noise_m_s2_per_sqrt_hz\""));
	assert_non_null(strstr(j, "\"odr_drift_ppm_per_hour\": 12"));
	assert_non_null(strstr(j, "\"tau_c_s\""));
	snprintf(want, sizeof(want), "\"samples\": %llu, \"first_sample\": 0",
		 (unsigned long long)n1);
	assert_non_null(strstr(j, want));
	snprintf(want, sizeof(want), "\"samples\": %llu, \"first_sample\": %llu",
		 (unsigned long long)n2, (unsigned long long)n1);
	assert_non_null(strstr(j, want));
	assert_non_null(strstr(j, "\"ended_by\": \"exit\""));
	assert_non_null(strstr(j, "\"instants_file\": \"rec.truth.json.gyro.instants\""));
	assert_non_null(strstr(j, "\"type\": \"nack\", \"t_start_ns\": 4000000000, "
				  "\"t_end_ns\": 4000000500, \"detail\": \"rate=0.1 \\\"burst\\\"\""));
	assert_non_null(strstr(j, "\"daemon\": \"imulogd\""));
	snprintf(want, sizeof(want), "\"samples\": %llu,\n      \"transfers\": 3,\n"
		 "      \"transfers_ok\": 2,\n", (unsigned long long)(n1 + n2));
	assert_non_null(strstr(j, want));
	snprintf(want, sizeof(want), "\"samples\": %llu,\n      \"transfers\": 1,\n"
		 "      \"transfers_ok\": 1,\n", (unsigned long long)na);
	assert_non_null(strstr(j, want));
	assert_non_null(strstr(j, "\"bus\": {\"transfers\": 4}\n  },\n  \"faults\""));
	free(j);

	/* the instants: .npy int64, one per produced sample, run after run */
	snprintf(ipath, sizeof(ipath), "%s.gyro.instants", path);
	char *b = slurp(ipath, &len);
	assert_memory_equal(b, "\x93NUMPY\x01\x00", 8);
	size_t hlen = (size_t)(unsigned char)b[8] | (size_t)(unsigned char)b[9] << 8;
	assert_int_equal((10 + hlen) % 64, 0);
	assert_non_null(strstr(b + 10, "'descr': '<i8'"));
	assert_int_equal(len, 10 + hlen + 8 * (n1 + n2));
	const char *data = b + 10 + hlen;
	for (uint64_t i = 0; i < n1 + n2; i++) {
		int64_t t;
		memcpy(&t, data + 8 * i, 8);
		int64_t want_t = i < n1 ? sample_clock_instant(&g1, i)
				       : sample_clock_instant(&g2, i - n1);
		assert_int_equal(t, want_t);
	}
	free(b);
	snprintf(ipath, sizeof(ipath), "%s.accel.instants", path);
	b = slurp(ipath, &len);
	free(b);
	unlink(ipath);
	snprintf(ipath, sizeof(ipath), "%s.gyro.instants", path);
	unlink(ipath);
	unlink(path);
	rmdir(dir);
	/* an unwritable place fails with errno, and leaves nothing behind */
	assert_int_equal(sim_truth_write("/nonexistent-dir/x.json", 0), -1);
	sim_truth_clear();
	/* counting transfers alone does not make a process write a truth file */
	assert_int_equal(T.bus_transfers, 0);
	sim_truth_transfer(1u << 1, true);
	assert_false(T.used);
	sim_truth_clear();
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_inverse_exact),
		cmocka_unit_test(test_constant_rate_formula),
		cmocka_unit_test(test_drift),
		cmocka_unit_test(test_beat_reproducible),
		cmocka_unit_test(test_truth_file),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
