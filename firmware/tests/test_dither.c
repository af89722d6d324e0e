/* test_dither.c - the deadline dither (dither.h): window, steps, phase coverage. */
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

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_offsets_stay_in_their_window),
		cmocka_unit_test(test_consecutive_offsets_step_by_g),
		cmocka_unit_test(test_offsets_cover_the_window),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
