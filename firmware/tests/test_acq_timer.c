/* test_acq_timer.c - the timer mode's poll schedule (acq_timer.h): dithered deadlines stay in
 * their window, the longest interval is the stated one, the polls meet every phase of the
 * chip's sample period within a few dozen polls whatever the chip's clock error. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdlib.h>

#include <cmocka.h>

#include "acq_timer.h"

#define START_NS 1000000000000LL /* an arbitrary CLOCK_MONOTONIC start */
static const double RATES_HZ[] = { 12.5, 200.0, 400.0, 800.0 };
#define N_RATES (sizeof(RATES_HZ) / sizeof(RATES_HZ[0]))

static void test_deadlines_stay_within_half_a_poll_period_of_the_grid(void **state)
{
	(void)state;
	for (size_t r = 0; r < N_RATES; r++) {
		struct acq_timer_clock c;

		acq_timer_clock_init(&c, START_NS, RATES_HZ[r]);
		assert_int_equal(c.period_ns, llround(0.5e9 / RATES_HZ[r]));
		for (int64_t n = 1; n <= 100000; n++) {
			int64_t t = acq_timer_clock_next(&c), grid = START_NS + n * c.period_ns;

			assert_true(2 * (t - grid) >= -c.period_ns - 1);
			assert_true(2 * (t - grid) <= c.period_ns + 1);
		}
	}
}

/* Consecutive deadlines are at most acq_timer_max_poll_gap_ns apart (and that long does occur),
 * at least (g − walk/2) poll periods, and the longest is shorter than a sample period: on time,
 * no sample can come and go between two polls. */
static void test_the_longest_interval_is_the_stated_one_and_under_a_sample_period(void **state)
{
	(void)state;
	assert_int_equal(acq_timer_max_poll_gap_ns(625000), 625000 + 417522 + 2);
	for (size_t r = 0; r < N_RATES; r++) {
		struct acq_timer_clock c;
		int64_t prev, t, gap, longest = 0, shortest = INT64_MAX, max_gap;

		acq_timer_clock_init(&c, START_NS, RATES_HZ[r]);
		max_gap = acq_timer_max_poll_gap_ns(c.period_ns);
		assert_true(max_gap < 2 * c.period_ns);
		prev = acq_timer_clock_next(&c);
		for (int n = 0; n < 100000; n++) {
			t = acq_timer_clock_next(&c);
			gap = t - prev;
			longest = gap > longest ? gap : longest;
			shortest = gap < shortest ? gap : shortest;
			prev = t;
		}
		assert_true(longest <= max_gap);
		assert_true(longest > max_gap - c.period_ns / 1000);
		assert_true(shortest >= (DITHER_GOLDEN - ACQ_TIMER_DITHER_WALK / 2) * c.period_ns - 2);
	}
}

/* The first poll after which every sixteenth of a chip's sample period (chip_period_ns, phases
 * counted from START_NS) has seen a poll, counting from the clock's next deadline; 0 if not
 * within max_polls. */
static int polls_to_cover(struct acq_timer_clock c, double chip_period_ns, int max_polls)
{
	unsigned int seen = 0;

	for (int n = 1; n <= max_polls; n++) {
		double ph = fmod((double)(acq_timer_clock_next(&c) - START_NS), chip_period_ns);

		seen |= 1u << (unsigned int)(ph * 16.0 / chip_period_ns);
		if (seen == 0xFFFFu)
			return n;
	}
	return 0;
}

/* Chips 5 % slow to 5 % fast in steps of 100 ppm, and the beats of the test scenes (−35, +60,
 * 150, ±2000, −4200 ppm): within 200 polls (0.125 s at 800 Hz, 0.5 s at 200 Hz) every phase of
 * the sample period is met, at the start and 10^6 polls on (measured in 10 ppm steps: 40 polls
 * on average, 171 at worst). Among them are the chips a plain golden-ratio dither locks onto
 * (near −0.79 %, +1.84 %, −4.64 %: its phases stay on a lattice with holes, up to 44882 polls
 * to cover); the walk breaks that lattice. */
static void test_polls_meet_every_phase_whatever_the_beat(void **state)
{
	static const double scene_ppm[] = { -35, 60, 150, 2000, -2000, -4200, 0 };
	const size_t n_scene = sizeof(scene_ppm) / sizeof(scene_ppm[0]);

	(void)state;
	for (size_t r = 1; r < N_RATES; r++) {
		struct acq_timer_clock fresh, later;

		acq_timer_clock_init(&fresh, START_NS, RATES_HZ[r]);
		later = fresh;
		for (int n = 0; n < 1000000; n++)
			(void)acq_timer_clock_next(&later);
		for (int i = -500; i <= 500 + (int)n_scene; i++) {
			double ppm = i <= 500 ? 100.0 * i : scene_ppm[i - 501];
			double chip_period = 1e9 / RATES_HZ[r] * (1 + ppm * 1e-6);
			int a = polls_to_cover(fresh, chip_period, 200);
			int b = polls_to_cover(later, chip_period, 200);

			if (a == 0 || b == 0)
				fail_msg("%g Hz, chip %+g ppm: phases not covered in 200 polls", RATES_HZ[r], ppm);
		}
	}
}

/* After a stall the schedule restarts from now: the next deadline within half a poll period
 * of now + one period, whatever the clock's position in its sequence. */
static void test_resync_restarts_the_grid_from_now(void **state)
{
	struct acq_timer_clock c, d;
	const int64_t now = START_NS + 123456789;

	(void)state;
	acq_timer_clock_init(&c, START_NS, 800);
	acq_timer_clock_init(&d, START_NS, 800);
	for (int n = 0; n < 77; n++)
		assert_int_equal(acq_timer_clock_next(&c), acq_timer_clock_next(&d)); /* seeded */
	acq_timer_clock_resync(&c, now);
	for (int64_t n = 1; n < 1000; n++) {
		int64_t t = acq_timer_clock_next(&c), grid = now + n * c.period_ns;

		assert_true(2 * llabs(t - grid) <= c.period_ns + 1);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_deadlines_stay_within_half_a_poll_period_of_the_grid),
		cmocka_unit_test(test_the_longest_interval_is_the_stated_one_and_under_a_sample_period),
		cmocka_unit_test(test_polls_meet_every_phase_whatever_the_beat),
		cmocka_unit_test(test_resync_restarts_the_grid_from_now),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
