/* test_tsfit.c - the online sample-clock fit: exact lines at 3 h scale, bracket noise, the
 * sliding window, the outlier gate and the ±10 % period guard. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <stdlib.h>

#include "assert_near.h"
#include "tsfit.h"

/* 800 Hz nominal; the "chip" runs 2000 ppm fast or slow in these tests. */
#define NOMINAL_NS 1250000.0
/* 3 h at 800 Hz: k ≈ 8.6e6; the monotonic clock of a host up for ~3 h: t ≈ 1e13 ns. */
#define K_BIG 8640000LL
#define T_BIG 10000000000000LL
/* tsfit.c gates observations once it holds this many (TSFIT_GATE_MIN, private to tsfit.c). */
#define GATE_MIN 16

/* xorshift64 (Marsaglia 2003): a seeded, portable generator; uniform in [0, 1). */
static double xs_uniform(uint64_t *s)
{
	*s ^= *s << 13;
	*s ^= *s >> 7;
	*s ^= *s << 17;
	return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

/* The true instant of sample k on a line of integer period p_ns through (K_BIG, T_BIG). */
static int64_t line_at(int64_t k, int64_t p_ns)
{
	return T_BIG + (k - K_BIG) * p_ns;
}

/* tsfit_index_at is the highest k with tsfit_at(k) <= t. */
static void assert_index_brackets(const struct tsfit *f, int64_t t)
{
	int64_t k = tsfit_index_at(f, t);

	assert_true(tsfit_at(f, k) <= t);
	assert_true(tsfit_at(f, k + 1) > t);
}

static void test_empty_and_one_observation(void **state)
{
	struct tsfit f;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	assert_true(tsfit_empty(&f));
	assert_near(f.period_ns, NOMINAL_NS, 0);
	assert_true(tsfit_add(&f, K_BIG, T_BIG));
	assert_false(tsfit_empty(&f));
	/* One observation: the line passes through it at the nominal period. */
	assert_int_equal(tsfit_at(&f, K_BIG), T_BIG);
	assert_int_equal(tsfit_at(&f, K_BIG + 1), T_BIG + 1250000);
	assert_int_equal(tsfit_at(&f, K_BIG - 8), T_BIG - 8 * 1250000);
	assert_int_equal(tsfit_index_at(&f, T_BIG), K_BIG);
	assert_int_equal(tsfit_index_at(&f, T_BIG - 1), K_BIG - 1);
	assert_int_equal(tsfit_index_at(&f, T_BIG + 1249999), K_BIG);
	assert_int_equal(tsfit_index_at(&f, T_BIG + 1250000), K_BIG + 1);
}

static void test_same_k_keeps_period(void **state)
{
	struct tsfit f;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	assert_true(tsfit_add(&f, 100, 1000000));
	assert_true(tsfit_add(&f, 100, 1000100));
	/* No spread in k: no slope to fit; the line goes through their mean. */
	assert_near(f.period_ns, NOMINAL_NS, 0);
	assert_int_equal(tsfit_at(&f, 100), 1000050);
	assert_int_equal(tsfit_at(&f, 101), 1000050 + 1250000);
}

/* Exact observations of a 2000 ppm slow clock at 3 h scale: the fit is the line itself, and
 * tsfit_at / tsfit_index_at round-trip to the nanosecond. */
static void test_exact_line_large_values(void **state)
{
	const int64_t p = 1252500; /* 1250000 · 1.002 */
	struct tsfit f;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	for (int64_t k = K_BIG; k < K_BIG + TSFIT_WINDOW; k++)
		assert_true(tsfit_add(&f, k, line_at(k, p)));
	assert_int_equal(f.n, TSFIT_WINDOW);
	assert_int_equal(f.rejected, 0);
	assert_near(f.period_ns, (double)p, 1e-6);
	assert_near(f.rms_ns, 0, 1e-3);
	/* Inside the window, and extrapolated 10 s (8000 samples) either way. */
	for (int64_t k = K_BIG - 8000; k < K_BIG + TSFIT_WINDOW + 8000; k += 7) {
		int64_t t = line_at(k, p);

		assert_int_equal(tsfit_at(&f, k), t);
		assert_int_equal(tsfit_index_at(&f, t), k);
		assert_int_equal(tsfit_index_at(&f, t - 1), k - 1);
		assert_int_equal(tsfit_index_at(&f, t + p - 1), k);
	}
}

/* A fractional period (exact observations rounded to the ns): the model stays within 1 ns of
 * the true line and tsfit_index_at brackets every instant. */
static void test_fractional_period_round_trip(void **state)
{
	const double p = 1247500.3; /* 2000 ppm fast, not an integer */
	struct tsfit f;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	for (int64_t k = K_BIG; k < K_BIG + TSFIT_WINDOW; k++)
		assert_true(tsfit_add(&f, k, T_BIG + llround(p * (double)(k - K_BIG))));
	assert_near(f.period_ns, p, 1e-4);
	for (int64_t k = K_BIG - 1000; k < K_BIG + TSFIT_WINDOW + 1000; k += 3) {
		int64_t t = T_BIG + llround(p * (double)(k - K_BIG));

		assert_near(tsfit_at(&f, k), t, 1);
		assert_index_brackets(&f, t);
		assert_index_brackets(&f, t + 623750);
		assert_int_equal(tsfit_index_at(&f, tsfit_at(&f, k)), k);
	}
}

/* Timer-drain observations: each stamp is the bracket's middle, off the true instant by a uniform
 * error in [-P/2, P/2). Over the window the errors average out: the fitted instants are far closer
 * to the truth than any single observation can be trusted to be. */
static void test_bracket_noise_averages_out(void **state)
{
	const int64_t p = 1252500;
	const int n_obs = 4 * TSFIT_WINDOW;
	uint64_t seed = 0x9E3779B97F4A7C15ULL;
	double worst_obs = 0, worst_fit = 0;
	struct tsfit f;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	for (int i = 0; i < n_obs; i++) {
		int64_t k = K_BIG + i;
		double e = (xs_uniform(&seed) - 0.5) * (double)p;

		assert_true(tsfit_add(&f, k, line_at(k, p) + llround(e)));
		if (fabs(e) > worst_obs)
			worst_obs = fabs(e);
	}
	assert_int_equal(f.rejected, 0);
	assert_int_equal(f.n, TSFIT_WINDOW);
	assert_true(worst_obs > 0.45 * (double)p); /* the noise did span the bracket */
	/* Uniform noise of width P has RMS P/sqrt(12). */
	assert_near(f.rms_ns, (double)p / sqrt(12.0), 0.1 * (double)p);
	/* Slope: standard error sigma·sqrt(12/N³) ≈ 2.4e-4·P; allow 4 standard errors. */
	assert_near(f.period_ns, (double)p, 1e-3 * (double)p);
	for (int64_t k = K_BIG + n_obs - TSFIT_WINDOW; k < K_BIG + n_obs; k++) {
		double d = fabs((double)(tsfit_at(&f, k) - line_at(k, p)));

		if (d > worst_fit)
			worst_fit = d;
	}
	/* Intercept standard error sigma/sqrt(N) ≈ 0.018·P; the window's ends add the slope's. */
	assert_true(worst_fit < 0.05 * (double)p);
	assert_true(worst_fit < worst_obs / 10);
}

/* The window holds the last TSFIT_WINDOW observations: after a change of the chip's clock, the
 * old observations leave the window and the fit is the new line exactly. */
static void test_window_slides(void **state)
{
	const int64_t p1 = 1250000, p2 = 1250100; /* +80 ppm, e.g. a temperature step */
	const int64_t k_turn = K_BIG + TSFIT_WINDOW;
	const int64_t t_turn = line_at(k_turn, p1);
	struct tsfit f;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	for (int64_t k = K_BIG; k < k_turn; k++)
		assert_true(tsfit_add(&f, k, line_at(k, p1)));
	assert_near(f.period_ns, (double)p1, 1e-6);
	/* Half the window on the new line: a period between the two. */
	for (int64_t k = k_turn; k < k_turn + TSFIT_WINDOW / 2; k++)
		assert_true(tsfit_add(&f, k, t_turn + (k - k_turn) * p2));
	assert_int_equal(f.n, TSFIT_WINDOW);
	assert_true(f.period_ns > (double)p1 + 1 && f.period_ns < (double)p2 - 1);
	assert_true(f.rms_ns > 1);
	/* The rest: now every observation held is on the new line. */
	for (int64_t k = k_turn + TSFIT_WINDOW / 2; k < k_turn + TSFIT_WINDOW; k++)
		assert_true(tsfit_add(&f, k, t_turn + (k - k_turn) * p2));
	assert_int_equal(f.n, TSFIT_WINDOW);
	assert_int_equal(f.rejected, 0);
	assert_near(f.period_ns, (double)p2, 1e-6);
	assert_near(f.rms_ns, 0, 1e-3);
	assert_true(f.k_ref >= k_turn && f.k_ref < k_turn + TSFIT_WINDOW);
	for (int64_t k = k_turn; k < k_turn + 2 * TSFIT_WINDOW; k++)
		assert_int_equal(tsfit_at(&f, k), t_turn + (k - k_turn) * p2);
	/* The old line no longer counts: its samples are placed on the new one. */
	assert_int_equal(tsfit_at(&f, K_BIG), t_turn - (k_turn - K_BIG) * p2);
}

static void fill_exact(struct tsfit *f, int n, int64_t p)
{
	tsfit_reset(f, NOMINAL_NS);
	for (int64_t k = K_BIG; k < K_BIG + n; k++)
		assert_true(tsfit_add(f, k, line_at(k, p)));
}

/* A late stamp (the daemon was not scheduled) is rejected once GATE_MIN observations are held;
 * before that there is no fit to judge it by. */
static void test_outlier_gate(void **state)
{
	const int64_t p = 1250000;
	const int64_t k = K_BIG + GATE_MIN;
	struct tsfit f;

	(void)state;
	/* GATE_MIN - 1 observations: an outlier still goes in. */
	fill_exact(&f, GATE_MIN - 1, p);
	assert_true(tsfit_add(&f, K_BIG + GATE_MIN - 1, line_at(K_BIG + GATE_MIN - 1, p) + 10 * p));
	assert_int_equal(f.rejected, 0);
	assert_int_equal(f.n, GATE_MIN);

	/* GATE_MIN exact observations (RMS 0): the gate is P/2. */
	fill_exact(&f, GATE_MIN, p);
	assert_false(tsfit_add(&f, k, line_at(k, p) + 10 * p)); /* 12.5 ms late */
	assert_false(tsfit_add(&f, k, line_at(k, p) - 2 * p));  /* early */
	assert_false(tsfit_add(&f, k, line_at(k, p) + p / 2 + 1000));
	assert_int_equal(f.rejected, 3);
	assert_int_equal(f.n, GATE_MIN); /* nothing was added */
	assert_near(f.period_ns, (double)p, 1e-6);
	assert_int_equal(tsfit_at(&f, k), line_at(k, p)); /* the fit did not move */
	/* Within the gate: taken. */
	assert_true(tsfit_add(&f, k, line_at(k, p) + p / 4));
	assert_int_equal(f.n, GATE_MIN + 1);
	assert_int_equal(f.rejected, 3);
	assert_true(f.rms_ns > 0);
	/* A stalled observation later on: rejected, the next good one taken. */
	assert_false(tsfit_add(&f, k + 10, line_at(k + 10, p) + 30 * p));
	assert_true(tsfit_add(&f, k + 11, line_at(k + 11, p)));
	assert_int_equal(f.rejected, 4);
}

/* A fitted period more than 10 % off nominal is not a chip clock: the last good period stays. */
/* The fit computed from scratch over the last `n` observations (two-pass centred least squares,
 * the definition the running sums must reproduce). */
static void reference_fit(const int64_t *k, const int64_t *t, unsigned int n, double nominal,
			  double *period, double *at_last)
{
	double mk = 0, mt = 0, skk = 0, skt = 0;

	for (unsigned int i = 0; i < n; i++) {
		mk += (double)(k[i] - k[n - 1]);
		mt += (double)(t[i] - t[n - 1]);
	}
	mk /= n;
	mt /= n;
	for (unsigned int i = 0; i < n; i++) {
		double dk = (double)(k[i] - k[n - 1]) - mk, dt = (double)(t[i] - t[n - 1]) - mt;

		skk += dk * dk;
		skt += dk * dt;
	}
	*period = skt / skk;
	(void)nominal;
	*at_last = mt + *period * (0.0 - mk); /* t at k[n-1], relative to t[n-1] */
}

/* 20 000 noisy bracket observations at 3 h scale (k ≈ 8.6e6, t ≈ 1e13 ns), the window sliding
 * and the base moving many times: period and modelled instants equal a from-scratch fit. */
static void test_running_sums_equal_a_fit_from_scratch(void **state)
{
	enum { N_OBS = 20000 };
	static int64_t ks[N_OBS], ts[N_OBS];
	struct tsfit f;
	uint64_t seed = 0x9E3779B97F4A7C15ull;

	(void)state;
	tsfit_reset(&f, NOMINAL_NS);
	for (int i = 0; i < N_OBS; i++) {
		ks[i] = K_BIG + 5LL * i + (int64_t)(xs_uniform(&seed) * 3.0);
		ts[i] = T_BIG + (int64_t)llround((double)(ks[i] - K_BIG) * 1252500.0 +
						 xs_uniform(&seed) * 1250000.0);
		assert_true(tsfit_add(&f, ks[i], ts[i]));
		if (i % 997 == 0 || i == N_OBS - 1) {
			unsigned int n = i + 1 < TSFIT_WINDOW ? (unsigned int)i + 1 : TSFIT_WINDOW;
			double p, at;

			if (n < 2)
				continue;
			reference_fit(ks + i + 1 - n, ts + i + 1 - n, n, NOMINAL_NS, &p, &at);
			assert_near(f.period_ns, p, 1e-9 * p);
			assert_true(llabs(tsfit_at(&f, ks[i]) - (ts[i] + llround(at))) <= 1);
		}
	}
}

static void test_period_guard(void **state)
{
	struct tsfit f;

	(void)state;
	/* 20 % slow from the start: the nominal period is kept. */
	tsfit_reset(&f, NOMINAL_NS);
	assert_true(tsfit_add(&f, 0, 0));
	assert_true(tsfit_add(&f, 1, 1500000));
	assert_near(f.period_ns, NOMINAL_NS, 0);
	/* 15 % fast: kept nominal too. */
	tsfit_reset(&f, NOMINAL_NS);
	for (int64_t k = 0; k < 8; k++)
		assert_true(tsfit_add(&f, k, k * 1062500));
	assert_near(f.period_ns, NOMINAL_NS, 0);
	/* 9 % slow is a (bad) chip clock: fitted. */
	tsfit_reset(&f, NOMINAL_NS);
	for (int64_t k = 0; k < 8; k++)
		assert_true(tsfit_add(&f, k, k * 1362500));
	assert_near(f.period_ns, 1362500, 1e-6);
	/* Then observations that pull the slope past +10 %: the last good period is kept. */
	assert_true(tsfit_add(&f, 8, 8 * 1362500 + 2000000));
	assert_true(tsfit_add(&f, 9, 9 * 1362500 + 4000000));
	assert_near(f.period_ns, 1362500, 1e-6);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_empty_and_one_observation),
		cmocka_unit_test(test_same_k_keeps_period),
		cmocka_unit_test(test_exact_line_large_values),
		cmocka_unit_test(test_fractional_period_round_trip),
		cmocka_unit_test(test_bracket_noise_averages_out),
		cmocka_unit_test(test_window_slides),
		cmocka_unit_test(test_outlier_gate),
		cmocka_unit_test(test_period_guard),
		cmocka_unit_test(test_running_sums_equal_a_fit_from_scratch),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
