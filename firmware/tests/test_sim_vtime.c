/*
 * test_sim_vtime.c - the virtual clock and virtual timerfds (sim/vtime.c), without
 * interposition: clocks and their offsets, advancing, timer expirations, epoll bookkeeping.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>

#include "vtime.c"

#define S 1000000000ll
#define MS 1000000ll

static struct itimerspec its(int64_t value, int64_t interval)
{
	return (struct itimerspec){ .it_value = vtime_ns_ts(value),
				    .it_interval = vtime_ns_ts(interval) };
}

static void test_clocks_start_at_the_epoch(void **state)
{
	struct vtime v;
	(void)state;

	vtime_init(&v, VTIME_DEFAULT_MONO_NS, VTIME_DEFAULT_REAL_NS);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_MONOTONIC), 1000 * S);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_MONOTONIC_RAW), 1000 * S);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_BOOTTIME), 1000 * S);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_REALTIME), 1767225600ll * S);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_REALTIME_COARSE), 1767225600ll * S);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_TAI), (1767225600ll + 37) * S);
	assert_true(vtime_clock_is_virtual(CLOCK_MONOTONIC_COARSE));
	assert_false(vtime_clock_is_virtual(CLOCK_PROCESS_CPUTIME_ID));
	assert_false(vtime_clock_is_virtual(CLOCK_THREAD_CPUTIME_ID));
	/* every clock moves with the monotonic one */
	vtime_advance(&v, 1500 * MS);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_MONOTONIC), 1001500 * MS);
	assert_int_equal(vtime_clock_ns(&v, CLOCK_REALTIME), 1767225601500ll * MS);
	assert_int_equal(vtime_to_mono(&v, CLOCK_REALTIME, 1767225602ll * S), 1002 * S);
}

static void test_clock_only_moves_forward(void **state)
{
	struct vtime v;
	(void)state;

	vtime_init(&v, 10 * S, 0);
	assert_int_equal(vtime_advance(&v, -5), 10 * S);
	assert_int_equal(vtime_advance_to(&v, 9 * S), 10 * S);
	assert_int_equal(vtime_advance_to(&v, 12 * S), 12 * S);
	assert_int_equal(vtime_advance(&v, 7), 12 * S + 7);
	assert_int_equal(vtime_mono(&v), 12 * S + 7);
}

static void test_one_shot_and_periodic_timers(void **state)
{
	struct vtime v;
	struct itimerspec cur, nv;
	(void)state;

	vtime_init(&v, 100 * S, 0);
	struct vtime_timer *t = vtime_timer_add(&v, 7, CLOCK_MONOTONIC);
	assert_non_null(t);
	assert_ptr_equal(vtime_timer_find(&v, 7), t);
	assert_null(vtime_timer_find(&v, 8));
	assert_int_equal(vtime_timer_next(t), VTIME_NEVER); /* created disarmed */

	nv = its(5 * MS, 0);
	assert_int_equal(vtime_timer_settime(&v, t, 0, &nv, NULL), 0);
	assert_int_equal(vtime_timer_next(t), 100 * S + 5 * MS);
	vtime_advance(&v, 4 * MS);
	assert_int_equal(vtime_timer_pending(&v, t), 0);
	vtime_timer_gettime(&v, t, &cur);
	assert_int_equal(vtime_ts_ns(&cur.it_value), 1 * MS);
	vtime_advance(&v, 10 * MS);
	assert_int_equal(vtime_timer_consume(&v, t), 1);  /* one-shot: one expiration */
	assert_int_equal(vtime_timer_consume(&v, t), 0);  /* read clears */
	assert_int_equal(vtime_timer_next(t), VTIME_NEVER);

	/* periodic, absolute first expiry: expirations accumulate while nobody reads */
	nv = its(vtime_mono(&v) + 2 * MS, 3 * MS);
	assert_int_equal(vtime_timer_settime(&v, t, TFD_TIMER_ABSTIME, &nv, NULL), 0);
	vtime_advance(&v, 2 * MS + 3 * MS * 4); /* expiries at +2, +5, +8, +11, +14 */
	assert_int_equal(vtime_timer_consume(&v, t), 5);
	vtime_timer_gettime(&v, t, &cur);
	assert_int_equal(vtime_ts_ns(&cur.it_value), 3 * MS);
	assert_int_equal(vtime_ts_ns(&cur.it_interval), 3 * MS);

	/* re-arming discards unread expirations; a zero value disarms */
	vtime_advance(&v, 3 * MS);
	nv = its(0, 0);
	assert_int_equal(vtime_timer_settime(&v, t, 0, &nv, &cur), 0);
	assert_int_equal(vtime_ts_ns(&cur.it_interval), 3 * MS);
	assert_int_equal(vtime_timer_pending(&v, t), 0);
	assert_int_equal(vtime_timer_next(t), VTIME_NEVER);

	/* invalid */
	nv = its(1, 0);
	nv.it_value.tv_nsec = 1000000000l;
	assert_int_equal(vtime_timer_settime(&v, t, 0, &nv, NULL), -EINVAL);
	nv = its(1, 0);
	assert_int_equal(vtime_timer_settime(&v, t, 0x100, &nv, NULL), -EINVAL);
}

static void test_realtime_timer_uses_the_realtime_scale(void **state)
{
	struct vtime v;
	struct itimerspec nv;
	(void)state;

	vtime_init(&v, 1000 * S, 1767225600ll * S);
	struct vtime_timer *t = vtime_timer_add(&v, 3, CLOCK_REALTIME);
	nv = its(1767225601ll * S, 0); /* one second after the realtime epoch */
	assert_int_equal(vtime_timer_settime(&v, t, TFD_TIMER_ABSTIME, &nv, NULL), 0);
	assert_int_equal(vtime_timer_next(t), 1001 * S);
}

static void test_table_full_and_forget(void **state)
{
	struct vtime v;
	(void)state;

	vtime_init(&v, 0, 0);
	for (int i = 0; i < VTIME_MAX_TIMERS; i++)
		assert_non_null(vtime_timer_add(&v, 100 + i, CLOCK_MONOTONIC));
	assert_null(vtime_timer_add(&v, 99, CLOCK_MONOTONIC));
	vtime_forget_fd(&v, 105);
	assert_null(vtime_timer_find(&v, 105));
	assert_int_equal(v.ntimers, VTIME_MAX_TIMERS - 1);
	assert_non_null(vtime_timer_add(&v, 99, CLOCK_MONOTONIC));
}

static void test_epoll_bookkeeping(void **state)
{
	struct vtime v;
	struct epoll_event ev = { .events = EPOLLIN, .data.u64 = 42 }, out[4];
	struct itimerspec nv = its(10 * MS, 0);
	int64_t next;
	(void)state;

	vtime_init(&v, 0, 0);
	struct vtime_timer *a = vtime_timer_add(&v, 5, CLOCK_MONOTONIC);
	struct vtime_timer *b = vtime_timer_add(&v, 6, CLOCK_MONOTONIC);
	assert_int_equal(vtime_epoll_ctl(&v, 9, EPOLL_CTL_ADD, a, &ev), 0);
	assert_int_equal(vtime_epoll_ctl(&v, 9, EPOLL_CTL_ADD, a, &ev), -EEXIST);
	assert_int_equal(vtime_epoll_ctl(&v, 9, EPOLL_CTL_MOD, b, &ev), -ENOENT);
	assert_int_equal(vtime_epoll_ctl(&v, 9, EPOLL_CTL_DEL, b, NULL), -ENOENT);
	ev.data.u64 = 43;
	assert_int_equal(vtime_epoll_ctl(&v, 9, EPOLL_CTL_ADD, b, &ev), 0);
	assert_int_equal(vtime_epoll_ctl(&v, 11, EPOLL_CTL_ADD, b, &ev), 0);

	/* nothing armed: nothing ready, no wake-up */
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 4, &next), 0);
	assert_int_equal(next, VTIME_NEVER);
	vtime_timer_settime(&v, a, 0, &nv, NULL);
	nv = its(4 * MS, 0);
	vtime_timer_settime(&v, b, 0, &nv, NULL);
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 4, &next), 0);
	assert_int_equal(next, 4 * MS); /* the earliest of the set */
	vtime_advance_to(&v, next);
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 4, &next), 1);
	assert_int_equal(out[0].data.u64, 43);
	assert_int_equal(out[0].events, EPOLLIN);
	assert_int_equal(next, 10 * MS);
	/* level-triggered: still ready until read; max bounds the output */
	vtime_advance_to(&v, 10 * MS);
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 1, &next), 1);
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 4, &next), 2);
	/* the other set sees only b; closing epoll fd 11 forgets the membership */
	assert_int_equal(vtime_epoll_ready(&v, 11, out, 4, &next), 1);
	vtime_forget_fd(&v, 11);
	assert_int_equal(vtime_epoll_ready(&v, 11, out, 4, &next), 0);
	assert_int_equal(vtime_epoll_ctl(&v, 9, EPOLL_CTL_DEL, a, NULL), 0);
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 4, &next), 1);
	/* closing a timer takes it out of every set */
	vtime_forget_fd(&v, 6);
	assert_int_equal(vtime_epoll_ready(&v, 9, out, 4, &next), 0);
}

static void test_timespec_helpers(void **state)
{
	struct timespec ts = { 1, 5 };
	(void)state;

	assert_true(vtime_ts_valid(&ts));
	assert_int_equal(vtime_ts_ns(&ts), S + 5);
	ts.tv_nsec = -1;
	assert_false(vtime_ts_valid(&ts));
	ts = (struct timespec){ -1, 0 };
	assert_false(vtime_ts_valid(&ts));
	ts = (struct timespec){ (time_t)1 << 62, 0 };
	assert_int_equal(vtime_ts_ns(&ts), VTIME_NEVER);
	ts = vtime_ns_ts(2 * S + 3);
	assert_int_equal(ts.tv_sec, 2);
	assert_int_equal(ts.tv_nsec, 3);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_clocks_start_at_the_epoch),
		cmocka_unit_test(test_clock_only_moves_forward),
		cmocka_unit_test(test_one_shot_and_periodic_timers),
		cmocka_unit_test(test_realtime_timer_uses_the_realtime_scale),
		cmocka_unit_test(test_table_full_and_forget),
		cmocka_unit_test(test_epoll_bookkeeping),
		cmocka_unit_test(test_timespec_helpers),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
