/* timeutil.h - monotonic/realtime clock helpers (header-only).
 *
 * Error rule: functions that can fail return 0 on success or a negative errno; the clock readers
 * cannot fail for the clocks used here (CLOCK_MONOTONIC, CLOCK_REALTIME are always present).
 */
#ifndef IMULOG_TIMEUTIL_H
#define IMULOG_TIMEUTIL_H

#include <errno.h>
#include <stdint.h>
#include <time.h>

#define NS_PER_SEC 1000000000LL
#define NS_PER_MS  1000000LL
#define NS_PER_US  1000LL

static inline int64_t ts_to_ns(struct timespec ts)
{
	return (int64_t)ts.tv_sec * NS_PER_SEC + ts.tv_nsec;
}

static inline struct timespec ns_to_ts(int64_t ns)
{
	struct timespec ts = { .tv_sec = (time_t)(ns / NS_PER_SEC), .tv_nsec = (long)(ns % NS_PER_SEC) };
	if (ts.tv_nsec < 0) {
		ts.tv_nsec += NS_PER_SEC;
		ts.tv_sec -= 1;
	}
	return ts;
}

static inline int64_t time_mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts_to_ns(ts);
}

static inline int64_t time_real_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return ts_to_ns(ts);
}

/* Sleep until the absolute CLOCK_MONOTONIC time t_ns (restarts after EINTR). 0 or -errno. */
static inline int time_sleep_until_mono(int64_t t_ns)
{
	struct timespec ts = ns_to_ts(t_ns);
	int r;
	do
		r = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
	while (r == EINTR);
	return -r;
}

/* Sleep for a relative duration (CLOCK_MONOTONIC). */
static inline void time_sleep_ns(int64_t ns)
{
	if (ns > 0)
		(void)time_sleep_until_mono(time_mono_ns() + ns);
}

#endif
