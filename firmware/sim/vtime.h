/*
 * vtime.h - virtual time: one global virtual clock and virtual timerfds (docs/simulator.md
 * "Virtual time").  No interposition, no real clock: preload.c maps the interposed libc calls
 * onto these functions, and unit tests can #include vtime.c.
 *
 * The clock is CLOCK_MONOTONIC in ns; every other virtual clock is derived from it:
 * MONOTONIC_RAW, MONOTONIC_COARSE and BOOTTIME are equal to it (nothing is ever suspended),
 * REALTIME and REALTIME_COARSE are it plus a constant offset (the virtual clock is never
 * stepped), TAI is REALTIME + 37 s.  The clock only moves forward, and only when told to
 * (a sleep, a timed wait, the bus time of a transfer, a host stall).
 *
 * A virtual timer is the state of one timerfd: next expiry on the monotonic scale, interval,
 * expirations not yet read, and the epoll sets it was added to.
 *
 * Error rule: functions returning int return 0 (or a count) on success and a negative errno on
 * failure; functions returning a pointer return NULL when the object is absent or the table is
 * full.  The clock value is atomic; the timer table is not locked here (the caller serialises).
 */
#ifndef IMUSIM_VTIME_H
#define IMUSIM_VTIME_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <time.h>
#include <sys/epoll.h>
#include <sys/timerfd.h>

#define VTIME_MAX_TIMERS 32 /* timerfds open at once */
#define VTIME_MAX_EPOLL 4   /* epoll sets one timerfd can be in */
#define VTIME_NEVER INT64_MAX

#define VTIME_DEFAULT_MONO_NS (1000ll * 1000000000ll)       /* 1000 s after "boot" */
#define VTIME_DEFAULT_REAL_NS (1767225600ll * 1000000000ll) /* 2026-01-01T00:00:00Z */

struct vtime_epoll {
	int epfd;
	struct epoll_event ev; /* events and data as given to epoll_ctl */
};

struct vtime_timer {
	int fd;                /* -1: free slot */
	clockid_t clock;       /* as given to timerfd_create */
	int64_t expiry;        /* next expiry, monotonic ns; VTIME_NEVER when disarmed */
	int64_t interval;      /* ns; 0 = one-shot */
	uint64_t ticks;        /* expirations not yet read */
	struct vtime_epoll ep[VTIME_MAX_EPOLL];
	unsigned nep;
};

struct vtime {
	_Atomic int64_t mono;  /* CLOCK_MONOTONIC now, ns */
	int64_t real_offset;   /* CLOCK_REALTIME - CLOCK_MONOTONIC, ns */
	struct vtime_timer timers[VTIME_MAX_TIMERS];
	unsigned ntimers;      /* slots in use */
};

/* Start the clock: CLOCK_MONOTONIC = mono_ns, CLOCK_REALTIME = real_ns, no timers. */
void vtime_init(struct vtime *v, int64_t mono_ns, int64_t real_ns);

/* Is clk one of the virtual clocks (CPU-time and other clocks stay real)? */
bool vtime_clock_is_virtual(clockid_t clk);

static inline int64_t vtime_mono(const struct vtime *v)
{
	return atomic_load_explicit(&v->mono, memory_order_relaxed);
}

/* Now on clock clk (must be virtual), ns. */
int64_t vtime_clock_ns(const struct vtime *v, clockid_t clk);
/* Convert an absolute time on clock clk to the monotonic scale. */
int64_t vtime_to_mono(const struct vtime *v, clockid_t clk, int64_t t_ns);

/* Move the clock forward by dt (>= 0), or to t if t is later than now.  Return the new now. */
int64_t vtime_advance(struct vtime *v, int64_t dt_ns);
int64_t vtime_advance_to(struct vtime *v, int64_t t_ns);

/* ---- timers (the caller serialises these) ---- */

/* Register fd as a new disarmed timer on clk; NULL when the table is full. */
struct vtime_timer *vtime_timer_add(struct vtime *v, int fd, clockid_t clk);
struct vtime_timer *vtime_timer_find(struct vtime *v, int fd);
/* Forget fd: as a timer, and as an epoll set other timers were added to. */
void vtime_forget_fd(struct vtime *v, int fd);

/* timerfd_settime/timerfd_gettime semantics; flags: TFD_TIMER_ABSTIME. -EINVAL on a bad
 * itimerspec. */
int vtime_timer_settime(struct vtime *v, struct vtime_timer *t, int flags,
			const struct itimerspec *nv, struct itimerspec *old);
void vtime_timer_gettime(struct vtime *v, struct vtime_timer *t, struct itimerspec *cur);

/* Count the expirations up to now; returns the expirations not yet read (0 = not readable). */
uint64_t vtime_timer_pending(struct vtime *v, struct vtime_timer *t);
/* read(): return and clear the expirations not yet read (0 if none). */
uint64_t vtime_timer_consume(struct vtime *v, struct vtime_timer *t);
/* Next instant at which t becomes (more) readable; VTIME_NEVER if disarmed. */
static inline int64_t vtime_timer_next(const struct vtime_timer *t)
{
	return t->expiry;
}

/* epoll_ctl bookkeeping of a timer (the caller also makes the real epoll_ctl call, which keeps
 * its error semantics).  -ENOSPC when the timer is in VTIME_MAX_EPOLL sets already. */
int vtime_epoll_ctl(struct vtime *v, int epfd, int op, struct vtime_timer *t,
		    const struct epoll_event *ev);
/* Ready events of the timers in epoll set epfd, up to max; *next: earliest expiry of the
 * timers in the set that are not ready (VTIME_NEVER if none). */
int vtime_epoll_ready(struct vtime *v, int epfd, struct epoll_event *out, int max, int64_t *next);

/* ns <-> timespec helpers; a timespec is valid when 0 <= tv_nsec < 1e9 and tv_sec >= 0. */
bool vtime_ts_valid(const struct timespec *ts);
int64_t vtime_ts_ns(const struct timespec *ts); /* saturates at VTIME_NEVER */
struct timespec vtime_ns_ts(int64_t ns);

#endif
