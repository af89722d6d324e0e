/*
 * test_sim_fifo_core.c - the FIFO and status-flag core of the chip models (sim/fifo_core.h):
 * pop order, circular vs stop overflow, the watermark flag and the interrupt source, flush,
 * the F_STATUS byte, the samples-before-event lead, and the STATUS arrival/clearing rules.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <string.h>

#include "fifo_core.h"

/* Push samples first..first+n-1, sample k = {k, -k, 2k}, with sample index k. */
static void push_n(struct sim_fifo *f, unsigned first, unsigned n, enum sim_fifo_mode mode,
		   unsigned wmrk)
{
	for (unsigned k = first; k < first + n; k++) {
		int16_t s[3] = { (int16_t)k, (int16_t)-(int)k, (int16_t)(2 * k) };
		sim_fifo_push(f, s, mode, wmrk, k);
	}
}

/* Pop one sample and return its first value (-1 when empty). */
static int pop_x(struct sim_fifo *f)
{
	const int16_t *s = sim_fifo_front(f);
	if (!s)
		return -1;
	int x = s[0];
	assert_int_equal(s[1], -x);
	assert_int_equal(s[2], 2 * x);
	sim_fifo_pop(f);
	return x;
}

static void test_pop_order(void **state)
{
	(void)state;
	struct sim_fifo f;
	memset(&f, 0xA5, sizeof(f));
	sim_fifo_flush(&f);
	assert_null(sim_fifo_front(&f));
	push_n(&f, 10, 5, SIM_FIFO_CIRCULAR, 0);
	assert_int_equal(sim_fifo_count(&f), 5);
	for (int k = 10; k < 13; k++)
		assert_int_equal(pop_x(&f), k);
	/* the ring wraps: more than its depth through it in total */
	push_n(&f, 15, SIM_FIFO_DEPTH - 2, SIM_FIFO_CIRCULAR, 0);
	assert_int_equal(sim_fifo_count(&f), SIM_FIFO_DEPTH);
	assert_false(f.ovf);
	assert_int_equal(pop_x(&f), 13);
	assert_int_equal(pop_x(&f), 14);
	for (int k = 15; k < 15 + SIM_FIFO_DEPTH - 2; k++)
		assert_int_equal(pop_x(&f), k);
	assert_int_equal(sim_fifo_count(&f), 0);
	assert_int_equal(pop_x(&f), -1); /* pop of an empty FIFO is a no-op */
	assert_int_equal(sim_fifo_count(&f), 0);
}

static void test_circular_overflow_keeps_the_newest(void **state)
{
	(void)state;
	struct sim_fifo f;
	sim_fifo_flush(&f);
	push_n(&f, 0, SIM_FIFO_DEPTH, SIM_FIFO_CIRCULAR, 0);
	assert_false(f.ovf);
	assert_false(f.event);
	push_n(&f, SIM_FIFO_DEPTH, 5, SIM_FIFO_CIRCULAR, 0);
	assert_true(f.ovf);
	assert_true(f.event);
	assert_int_equal(f.event_sample, SIM_FIFO_DEPTH); /* the first overflowing arrival */
	assert_int_equal(sim_fifo_count(&f), SIM_FIFO_DEPTH);
	assert_int_equal(pop_x(&f), 5); /* the five oldest were dropped */
	assert_false(f.ovf);            /* a read clears F_OVF */
	for (int k = 6; k < SIM_FIFO_DEPTH + 5; k++)
		assert_int_equal(pop_x(&f), k);
}

static void test_trigger_mode_fills_as_circular(void **state)
{
	(void)state;
	struct sim_fifo f;
	sim_fifo_flush(&f);
	push_n(&f, 0, SIM_FIFO_DEPTH + 3, SIM_FIFO_TRIGGER, 0);
	assert_true(f.ovf);
	assert_int_equal(pop_x(&f), 3);
}

static void test_stop_overflow_keeps_the_oldest(void **state)
{
	(void)state;
	struct sim_fifo f;
	sim_fifo_flush(&f);
	push_n(&f, 0, SIM_FIFO_DEPTH + 7, SIM_FIFO_STOP, 0);
	assert_true(f.ovf);
	assert_true(f.event);
	assert_int_equal(f.event_sample, SIM_FIFO_DEPTH);
	assert_int_equal(sim_fifo_count(&f), SIM_FIFO_DEPTH);
	assert_int_equal(sim_fifo_status(&f, 0), 0x80 | (SIM_FIFO_DEPTH & 0x3F));
	assert_int_equal(pop_x(&f), 0);
	assert_false(f.ovf);
	/* room for one again: the next arrival is stored, at the end */
	push_n(&f, 100, 1, SIM_FIFO_STOP, 0);
	assert_false(f.ovf);
	for (int k = 1; k < SIM_FIFO_DEPTH; k++)
		assert_int_equal(pop_x(&f), k);
	assert_int_equal(pop_x(&f), 100);
}

static void test_watermark_flag_and_event(void **state)
{
	(void)state;
	struct sim_fifo f;
	sim_fifo_flush(&f);
	push_n(&f, 0, 4, SIM_FIFO_CIRCULAR, 5);
	assert_false(sim_fifo_wm_flag(&f, 5));
	assert_false(f.event);
	assert_int_equal(sim_fifo_status(&f, 5), 4);
	push_n(&f, 4, 1, SIM_FIFO_CIRCULAR, 5);
	assert_true(sim_fifo_wm_flag(&f, 5));
	assert_true(f.event);
	assert_int_equal(f.event_sample, 4);
	assert_int_equal(sim_fifo_status(&f, 5), 0x40 | 5);
	/* the event latches at its first sample; acknowledging clears it, and the next arrival
	 * above the watermark raises it again */
	push_n(&f, 5, 2, SIM_FIFO_CIRCULAR, 5);
	assert_int_equal(f.event_sample, 4);
	sim_fifo_ack_event(&f);
	assert_false(f.event);
	assert_true(sim_fifo_wm_flag(&f, 5)); /* the flag itself follows the count */
	push_n(&f, 7, 1, SIM_FIFO_CIRCULAR, 5);
	assert_true(f.event);
	assert_int_equal(f.event_sample, 7);
	/* reading below the watermark clears the flag */
	for (int i = 0; i < 4; i++)
		sim_fifo_pop(&f);
	assert_int_equal(sim_fifo_count(&f), 4);
	assert_false(sim_fifo_wm_flag(&f, 5));
	/* watermark 0 = no watermark */
	assert_false(sim_fifo_wm_flag(&f, 0));
}

static void test_flush(void **state)
{
	(void)state;
	struct sim_fifo f;
	sim_fifo_flush(&f);
	push_n(&f, 0, SIM_FIFO_DEPTH + 1, SIM_FIFO_CIRCULAR, 3);
	assert_true(f.ovf);
	assert_true(f.event);
	sim_fifo_flush(&f);
	assert_int_equal(sim_fifo_count(&f), 0);
	assert_false(f.ovf);
	assert_false(f.event);
	assert_null(sim_fifo_front(&f));
	assert_int_equal(sim_fifo_status(&f, 3), 0);
	push_n(&f, 50, 1, SIM_FIFO_CIRCULAR, 3);
	assert_int_equal(pop_x(&f), 50);
}

static void test_samples_before_event(void **state)
{
	(void)state;
	struct sim_fifo f;
	sim_fifo_flush(&f);
	/* empty, no watermark: the 33rd arrival overflows, 32 come before it */
	assert_int_equal(sim_fifo_samples_before_event(&f, 0), SIM_FIFO_DEPTH);
	/* watermark 5: the 5th arrival raises it */
	assert_int_equal(sim_fifo_samples_before_event(&f, 5), 4);
	push_n(&f, 0, 4, SIM_FIFO_CIRCULAR, 5);
	assert_int_equal(sim_fifo_samples_before_event(&f, 5), 0);
	/* check the prediction against pushes, for several fill levels and watermarks */
	for (unsigned wm = 0; wm < 40; wm += 3)
		for (unsigned fill = 0; fill <= SIM_FIFO_DEPTH; fill += 5) {
			sim_fifo_flush(&f);
			push_n(&f, 0, fill, SIM_FIFO_STOP, 0);
			f.event = false;
			if (f.ovf || sim_fifo_wm_flag(&f, wm))
				continue;
			uint64_t lead = sim_fifo_samples_before_event(&f, wm);
			push_n(&f, fill, (unsigned)lead, SIM_FIFO_STOP, wm);
			assert_false(f.event);
			push_n(&f, fill + (unsigned)lead, 1, SIM_FIFO_STOP, wm);
			assert_true(f.event);
		}
}

static void test_status_arrival_and_clearing(void **state)
{
	(void)state;
	uint8_t st = sim_status_arrive(0);
	assert_int_equal(st, 0x0F); /* XDR YDR ZDR ZYXDR */
	st = sim_status_clear_axis(st, 0);
	assert_int_equal(st, 0x0E);
	/* a new sample before Y and Z were read: YOW, ZOW, ZYXOW */
	st = sim_status_arrive(st);
	assert_int_equal(st, 0xEF);
	st = sim_status_clear_axis(st, 1);
	assert_int_equal(st, 0xCD);
	st = sim_status_clear_axis(sim_status_clear_axis(st, 0), 2);
	assert_int_equal(st, 0x00); /* ZYXDR and ZYXOW clear with the last axis bit */
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_pop_order),
		cmocka_unit_test(test_circular_overflow_keeps_the_newest),
		cmocka_unit_test(test_trigger_mode_fills_as_circular),
		cmocka_unit_test(test_stop_overflow_keeps_the_oldest),
		cmocka_unit_test(test_watermark_flag_and_event),
		cmocka_unit_test(test_flush),
		cmocka_unit_test(test_samples_before_event),
		cmocka_unit_test(test_status_arrival_and_clearing),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
