/* test_dither.c - the deadline dither (dither.h): window, steps, coverage, the seeded walk. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "dither.h"

/* Deadline counters to start from: a run's first, and hours to days of 1.6 kHz polls. */
static const uint64_t STARTS[] = { 0, 1, 17, 1000003, 1000000000ull, 4000000000ull };
#define N_STARTS (sizeof(STARTS) / sizeof(STARTS[0]))

static void test_offsets_stay_in_their_window(void **state)
{
	static const double widths[] = { 1.0, 3.0, 625000.0, 1250000.5, 2500000.0 };

	(void)state;
	for (size_t w = 0; w < sizeof(widths) / sizeof(widths[0]); w++) {
		for (size_t s = 0; s < N_STARTS; s++) {
			for (uint64_t n = STARTS[s]; n < STARTS[s] + 20000; n++) {
				int64_t off = dither_offset_ns(n, widths[w]);

				/* [−width/2, width/2] after rounding to whole ns */
				assert_true(2 * off >= -(int64_t)widths[w] - 1);
				assert_true(2 * off <= (int64_t)widths[w] + 1);
			}
		}
	}
	assert_int_equal(dither_offset_ns(0, 1000.0), -500); /* frac(0) = 0: the window's start */
}

/* Consecutive offsets differ by +g·width or −(1 − g)·width (±1 ns), both of them occurring. */
static void test_consecutive_offsets_step_by_g(void **state)
{
	const double width = 625000.0;
	const int64_t up = 386271, down = -238729; /* g·width, −(1 − g)·width, rounded */

	(void)state;
	for (size_t s = 0; s < N_STARTS; s++) {
		unsigned int ups = 0, downs = 0;

		for (uint64_t n = STARTS[s]; n < STARTS[s] + 20000; n++) {
			int64_t d = dither_offset_ns(n + 1, width) - dither_offset_ns(n, width);

			if (d > 0) {
				assert_true(d >= up - 1 && d <= up + 1);
				ups++;
			} else {
				assert_true(d >= down - 1 && d <= down + 1);
				downs++;
			}
		}
		/* the up steps are 1 − g = 38.2 % of them */
		assert_true(ups > 7500 && ups < 7800);
		assert_int_equal(ups + downs, 20000);
	}
}

/* Any 21 consecutive offsets hit every sixteenth of the window (three-distance theorem). */
static void test_offsets_cover_the_window(void **state)
{
	const double width = 1000000.0;

	(void)state;
	for (size_t s = 0; s < N_STARTS; s++) {
		for (uint64_t n0 = STARTS[s]; n0 < STARTS[s] + 2000; n0++) {
			unsigned int seen = 0;

			for (uint64_t n = n0; n < n0 + 21; n++) {
				int64_t bin = (dither_offset_ns(n, width) + 500000) * 16 / 1000000;

				seen |= 1u << (bin > 15 ? 15 : bin);
			}
			assert_int_equal(seen, 0xFFFFu);
		}
	}
}

/* Without a walk the walking sequence is the plain one, offset for offset. */
static void test_walk_of_step_zero_is_the_plain_sequence(void **state)
{
	struct dither_walk d;

	(void)state;
	dither_walk_init(&d, 12345, 0.0);
	for (uint64_t n = 0; n < 50000; n++)
		assert_int_equal(dither_walk_next_ns(&d, 625000.0), dither_offset_ns(n, 625000.0));
}

/* In the window; consecutive offsets step by g ± step/2 or g − 1 ± step/2 of it; the largest
 * rise is dither_walk_max_rise (and it is reached). */
static void test_walk_stays_in_the_window_and_steps_by_g_and_the_walk(void **state)
{
	const double width = 625000.0, step = 0.1;
	const double rise = dither_walk_max_rise(step) * width;
	struct dither_walk d;
	int64_t prev, off, diff, max_diff = 0;

	(void)state;
	assert_true(dither_walk_max_rise(step) == DITHER_GOLDEN + 0.05);
	dither_walk_init(&d, 7, step);
	prev = dither_walk_next_ns(&d, width);
	for (int i = 0; i < 200000; i++) {
		off = dither_walk_next_ns(&d, width);
		assert_true(2 * off >= -(int64_t)width - 1 && 2 * off <= (int64_t)width + 1);
		diff = off - prev;
		if (diff > 0)
			assert_true(diff >= (DITHER_GOLDEN - step / 2) * width - 1 && diff <= rise + 1);
		else
			assert_true(diff >= (DITHER_GOLDEN - 1 - step / 2) * width - 1 &&
				    diff <= (DITHER_GOLDEN - 1 + step / 2) * width + 1);
		if (diff > max_diff)
			max_diff = diff;
		prev = off;
	}
	assert_true(max_diff > rise - 0.001 * width);
}

/* The walk is the caller's state only: the same seed, the same offsets; another seed, others. */
static void test_walk_is_determined_by_its_seed(void **state)
{
	struct dither_walk a, b, c;
	unsigned int differ = 0;

	(void)state;
	dither_walk_init(&a, 42, 0.1);
	dither_walk_init(&b, 42, 0.1);
	dither_walk_init(&c, 43, 0.1);
	for (int i = 0; i < 10000; i++) {
		int64_t x = dither_walk_next_ns(&a, 1e6);

		assert_int_equal(x, dither_walk_next_ns(&b, 1e6));
		differ += x != dither_walk_next_ns(&c, 1e6);
	}
	assert_true(differ > 9000);
	/* seed 0 (which xorshift cannot use) is a valid stream too */
	dither_walk_init(&a, 0, 0.1);
	assert_true(a.rng != 0);
	for (int i = 0; i < 1000; i++) {
		int64_t x = dither_walk_next_ns(&a, 1e6);

		assert_true(x >= -500000 && x <= 500000);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_offsets_stay_in_their_window),
		cmocka_unit_test(test_consecutive_offsets_step_by_g),
		cmocka_unit_test(test_offsets_cover_the_window),
		cmocka_unit_test(test_walk_of_step_zero_is_the_plain_sequence),
		cmocka_unit_test(test_walk_stays_in_the_window_and_steps_by_g_and_the_walk),
		cmocka_unit_test(test_walk_is_determined_by_its_seed),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
