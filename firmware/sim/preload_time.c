/*
 * preload_time.c - LD_PRELOAD interposition, virtual time: the interposed clocks, sleeps,
 * timerfds and waits, and the bus time and host stalls of every bus transfer.
 *
 * Virtual time (IMUSIM_VIRTUAL_TIME=1, docs/simulator.md "Virtual time"): clock_gettime,
 * gettimeofday, time, timespec_get, clock_nanosleep, nanosleep, usleep, sleep, timerfd_*,
 * read() of a timerfd, poll, ppoll, select, pselect, epoll_ctl, epoll_wait and epoll_pwait
 * are served from the virtual clock (vtime.c); in real time they pass straight to libc after
 * one test of `vt_on`.  Scripted faults (faults.c) are asked at every bus transfer; a host
 * stall is taken at the next interposed call after its time.
 *
 * No global state of its own (beyond the real-function slots of REAL()): the virtual clock,
 * its timers, the fd table and the faults are preload.c's "simulator state", reached through
 * preload_state() (preload.h, which also states the error and locking rules).  Every lock
 * taken here is released here.
 */
#undef _FORTIFY_SOURCE

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/select.h>
#include <sys/time.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "faults.h"
#include "i2cdev.h"
#include "preload.h"
#include "simclock.h"
#include "vtime.h"

/* ---- virtual time ---------------------------------------------------------------------- */
/*
 * Semantics (docs/simulator.md "Virtual time"): a sleep jumps the clock to its deadline; a
 * timed wait first checks its real fds without blocking, and if nothing is ready jumps to the
 * earlier of its deadline and the earliest expiry of the virtual timers it waits on; a wait
 * with no deadline and no armed virtual timer blocks for real.  Each bus transfer costs its
 * bus time.  A host stall due is taken at the next interposed call.
 */

typedef int (*clock_gettime_fn)(clockid_t, struct timespec *);
typedef int (*gettimeofday_fn)(struct timeval *, void *);
typedef time_t (*time_fn)(time_t *);
typedef int (*timespec_get_fn)(struct timespec *, int);
typedef int (*clock_nanosleep_fn)(clockid_t, int, const struct timespec *, struct timespec *);
typedef int (*nanosleep_fn)(const struct timespec *, struct timespec *);
typedef int (*usleep_fn)(useconds_t);
typedef unsigned (*sleep_fn)(unsigned);
typedef int (*timerfd_create_fn)(int, int);
typedef int (*timerfd_settime_fn)(int, int, const struct itimerspec *, struct itimerspec *);
typedef int (*timerfd_gettime_fn)(int, struct itimerspec *);
typedef int (*poll_fn)(struct pollfd *, nfds_t, int);
typedef int (*ppoll_fn)(struct pollfd *, nfds_t, const struct timespec *, const sigset_t *);
typedef int (*select_fn)(int, fd_set *, fd_set *, fd_set *, struct timeval *);
typedef int (*pselect_fn)(int, fd_set *, fd_set *, fd_set *, const struct timespec *,
			  const sigset_t *);
typedef int (*epoll_ctl_fn)(int, int, int, struct epoll_event *);
typedef int (*epoll_pwait_fn)(int, struct epoll_event *, int, int, const sigset_t *);


static void real_sleep_ns(int64_t ns)
{
	struct timespec ts = vtime_ns_ts(ns);

	while (REAL(clock_nanosleep_fn, clock_nanosleep)(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR)
		;
}

/* Take the host stall due at now (if any): virtual time jumps, real time sleeps. */
static int64_t take_stall(int64_t now)
{
	struct preload_state *st = preload_state();

	pthread_mutex_lock(&st->sim_lock);
	int64_t len = sim_faults_stall_due(&st->faults, now);
	atomic_store(&st->stall_at, st->faults.next_stall);
	pthread_mutex_unlock(&st->sim_lock);
	if (len <= 0)
		return now;
	if (st->vt_on)
		return vtime_advance(&st->vt, len);
	real_sleep_ns(len);
	return simclock_now();
}

/* The virtual clock as the program sees it (a due stall is taken first). */
static inline int64_t vt_read(void)
{
	struct preload_state *st = preload_state();
	int64_t now = vtime_mono(&st->vt);

	if (__builtin_expect(now >= atomic_load_explicit(&st->stall_at, memory_order_relaxed), 0))
		now = take_stall(now);
	return now;
}

int64_t bus_begin(void)
{
	struct preload_state *st = preload_state();

	if (st->vt_on)
		return vt_read();
	int64_t now = simclock_now();
	if (now >= atomic_load_explicit(&st->stall_at, memory_order_relaxed))
		now = take_stall(now);
	return now;
}

void bus_end(struct bus_cost cost)
{
	struct preload_state *st = preload_state();

	if (st->vt_on)
		vtime_advance(&st->vt, (int64_t)((double)cost.bits * st->bus_bit_ns + 0.5) +
					       cost.extra_ns);
	else if (cost.bits || cost.extra_ns > 0)
		/* The caller blocks for the transfer (bus time, and a slow transfer's or timeout's
		 * extra), as with a kernel adapter driver that waits for the transfer's completion. */
		real_sleep_ns((int64_t)((double)cost.bits * st->bus_bit_ns + 0.5) + cost.extra_ns);
}

/* Model time in virtual mode: the virtual monotonic clock (never takes a stall itself). */
static int64_t vt_model_now(void)
{
	return vtime_mono(&preload_state()->vt);
}

static void vt_configure_now(void)
{
	struct preload_state *st = preload_state();
	const char *e = getenv("IMUSIM_VIRTUAL_TIME");

	if (!e || !*e || !strcmp(e, "0"))
		return;
	if (strcmp(e, "1")) {
		snprintf(st->error, sizeof(st->error),
			 "IMUSIM_VIRTUAL_TIME: must be 0 or 1, not %s", e);
		fprintf(stderr, "imusim: %s\n", st->error);
		return;
	}
	vtime_init(&st->vt, VTIME_DEFAULT_MONO_NS, VTIME_DEFAULT_REAL_NS);
	simclock_set_source(vt_model_now);
	st->vt_on = true;
}

void vt_configure(void)
{
	pthread_once(&preload_state()->vt_once, vt_configure_now);
}

/* Before main: virtual time on or off, and with it on the simulator set up (the scenario sets
 * the epoch before the program reads a clock). */
__attribute__((constructor)) static void vt_setup(void)
{
	vt_configure();
	if (preload_state()->vt_on)
		sim_init_once();
}

static int64_t add_sat(int64_t a, int64_t b)
{
	return b >= VTIME_NEVER - a ? VTIME_NEVER : a + b;
}

/* ---- clocks ---- */

API int clock_gettime(clockid_t clk, struct timespec *ts)
{
	struct preload_state *st = preload_state();

	if (!st->vt_on || !vtime_clock_is_virtual(clk))
		return REAL(clock_gettime_fn, clock_gettime)(clk, ts);
	int64_t now = vt_read();
	*ts = vtime_ns_ts(now + (vtime_clock_ns(&st->vt, clk) - vtime_mono(&st->vt)));
	return 0;
}

API int gettimeofday(struct timeval *restrict tv, void *restrict tz)
{
	struct preload_state *st = preload_state();

	if (!st->vt_on)
		return REAL(gettimeofday_fn, gettimeofday)(tv, tz);
	vt_read();
	int64_t t = vtime_clock_ns(&st->vt, CLOCK_REALTIME);
	tv->tv_sec = (time_t)(t / 1000000000ll);
	tv->tv_usec = (suseconds_t)(t % 1000000000ll / 1000);
	if (tz)
		memset(tz, 0, sizeof(struct timezone));
	return 0;
}

API time_t time(time_t *out)
{
	struct preload_state *st = preload_state();

	if (!st->vt_on)
		return REAL(time_fn, time)(out);
	vt_read();
	time_t t = (time_t)(vtime_clock_ns(&st->vt, CLOCK_REALTIME) / 1000000000ll);
	if (out)
		*out = t;
	return t;
}

API int timespec_get(struct timespec *ts, int base)
{
	struct preload_state *st = preload_state();

	if (!st->vt_on || base != TIME_UTC)
		return REAL(timespec_get_fn, timespec_get)(ts, base);
	vt_read();
	*ts = vtime_ns_ts(vtime_clock_ns(&st->vt, CLOCK_REALTIME));
	return base;
}

/* ---- sleeps ---- */

/* Sleep of dt ns (relative) in virtual time. */
static void vt_sleep(int64_t dt)
{
	int64_t now = vt_read();
	vtime_advance_to(&preload_state()->vt, add_sat(now, dt));
}

API int clock_nanosleep(clockid_t clk, int flags, const struct timespec *req,
			struct timespec *rem)
{
	struct preload_state *st = preload_state();

	if (!st->vt_on || !vtime_clock_is_virtual(clk))
		return REAL(clock_nanosleep_fn, clock_nanosleep)(clk, flags, req, rem);
	if (!req)
		return EFAULT;
	if (req->tv_nsec < 0 || req->tv_nsec >= 1000000000l)
		return EINVAL;
	if (flags & TIMER_ABSTIME) {
		int64_t t = (int64_t)req->tv_sec * 1000000000ll + req->tv_nsec;
		vt_read();
		vtime_advance_to(&st->vt, vtime_to_mono(&st->vt, clk, t));
		return 0;
	}
	if (req->tv_sec < 0)
		return EINVAL;
	vt_sleep(vtime_ts_ns(req));
	return 0;
}

API int nanosleep(const struct timespec *req, struct timespec *rem)
{
	if (!preload_state()->vt_on)
		return REAL(nanosleep_fn, nanosleep)(req, rem);
	if (!req) {
		errno = EFAULT;
		return -1;
	}
	if (!vtime_ts_valid(req)) {
		errno = EINVAL;
		return -1;
	}
	vt_sleep(vtime_ts_ns(req));
	return 0;
}

API int usleep(useconds_t us)
{
	if (!preload_state()->vt_on)
		return REAL(usleep_fn, usleep)(us);
	vt_sleep((int64_t)us * 1000);
	return 0;
}

API unsigned sleep(unsigned s)
{
	if (!preload_state()->vt_on)
		return REAL(sleep_fn, sleep)(s);
	vt_sleep((int64_t)s * 1000000000ll);
	return 0;
}

/* ---- timerfd ---- */

API int timerfd_create(int clk, int flags)
{
	struct preload_state *st = preload_state();

	if (!st->vt_on || !vtime_clock_is_virtual(clk))
		return REAL(timerfd_create_fn, timerfd_create)(clk, flags);
	/* A real timerfd that is never armed: a unique fd that close/poll/epoll accept. */
	int fd = REAL(timerfd_create_fn, timerfd_create)(CLOCK_MONOTONIC, flags);
	if (fd < 0)
		return -1;
	pthread_mutex_lock(&st->vt_lock);
	struct vtime_timer *t = fd < FAKE_FD_MAX ? vtime_timer_add(&st->vt, fd, clk) : NULL;
	if (t)
		atomic_store_explicit(&st->fake_map[fd], FD_VTIMER, memory_order_release);
	pthread_mutex_unlock(&st->vt_lock);
	if (!t) {
		REAL(close_fn, close)(fd);
		errno = EMFILE; /* more than VTIME_MAX_TIMERS virtual timers */
		return -1;
	}
	return fd;
}

API int timerfd_settime(int fd, int flags, const struct itimerspec *nv, struct itimerspec *old)
{
	struct preload_state *st = preload_state();

	if (fd_kind(fd) != FD_VTIMER)
		return REAL(timerfd_settime_fn, timerfd_settime)(fd, flags, nv, old);
	if (!nv) {
		errno = EFAULT;
		return -1;
	}
	/* No stall check here: gpio_sim.c arms its timerfds with sim_lock held. */
	pthread_mutex_lock(&st->vt_lock);
	struct vtime_timer *t = vtime_timer_find(&st->vt, fd);
	int rc = t ? vtime_timer_settime(&st->vt, t, flags, nv, old) : -EBADF;
	pthread_mutex_unlock(&st->vt_lock);
	if (rc < 0) {
		errno = -rc;
		return -1;
	}
	return 0;
}

API int timerfd_gettime(int fd, struct itimerspec *cur)
{
	struct preload_state *st = preload_state();

	if (fd_kind(fd) != FD_VTIMER)
		return REAL(timerfd_gettime_fn, timerfd_gettime)(fd, cur);
	if (!cur) {
		errno = EFAULT;
		return -1;
	}
	pthread_mutex_lock(&st->vt_lock);
	struct vtime_timer *t = vtime_timer_find(&st->vt, fd);
	if (t)
		vtime_timer_gettime(&st->vt, t, cur);
	pthread_mutex_unlock(&st->vt_lock);
	if (!t) {
		errno = EBADF;
		return -1;
	}
	return 0;
}

/* read() of a virtual timerfd: the expirations, blocking (= jumping to the expiry) unless
 * O_NONBLOCK; a blocking read of a disarmed timer blocks for real, as on Linux. */
ssize_t vt_timer_read(int fd, void *buf, size_t n)
{
	struct preload_state *st = preload_state();

	if (n < sizeof(uint64_t)) {
		errno = EINVAL;
		return -1;
	}
	for (;;) {
		pthread_mutex_lock(&st->vt_lock);
		struct vtime_timer *t = vtime_timer_find(&st->vt, fd);
		uint64_t k = t ? vtime_timer_consume(&st->vt, t) : 0;
		int64_t next = t ? vtime_timer_next(t) : VTIME_NEVER;
		pthread_mutex_unlock(&st->vt_lock);
		if (k) {
			memcpy(buf, &k, sizeof(k));
			return (ssize_t)sizeof(k);
		}
		int fl = fcntl(fd, F_GETFL);
		if (fl >= 0 && (fl & O_NONBLOCK)) {
			errno = EAGAIN;
			return -1;
		}
		if (!t || next == VTIME_NEVER)
			return REAL(read_fn, read)(fd, buf, n);
		vtime_advance_to(&st->vt, next);
	}
}

/* ---- waits ---- */

struct vwait {
	/* Real non-blocking check plus the virtual timers: ready count or -1 (errno); *next =
	 * earliest expiry of the waited-on virtual timers that are not ready. */
	int (*probe)(void *ctx, int64_t *next);
	/* The real wait with no timeout. */
	int (*block)(void *ctx);
	void *ctx;
};

/* timeout_ns < 0: none.  *left (may be NULL): time left of the timeout on return. */
static int vt_wait(const struct vwait *w, int64_t timeout_ns, int64_t *left)
{
	struct preload_state *st = preload_state();
	int64_t now = vt_read();
	int64_t deadline = timeout_ns < 0 ? VTIME_NEVER : add_sat(now, timeout_ns);
	int r;

	for (;;) {
		int64_t next = VTIME_NEVER;
		r = w->probe(w->ctx, &next);
		now = vtime_mono(&st->vt);
		if (r != 0 || timeout_ns == 0 || now >= deadline)
			break;
		int64_t wake = next < deadline ? next : deadline;
		if (wake == VTIME_NEVER) {
			r = w->block(w->ctx);
			break;
		}
		vtime_advance_to(&st->vt, wake);
	}
	if (left)
		*left = deadline == VTIME_NEVER ? -1 : deadline > now ? deadline - now : 0;
	return r;
}

#define VWAIT_MAX_VFDS 64

struct poll_ctx {
	struct pollfd *fds;
	nfds_t n;
	const sigset_t *mask;
	bool ppoll;
	unsigned nv;
	nfds_t vidx[VWAIT_MAX_VFDS]; /* entries that are virtual timers (fd hidden as ~fd) */
};

static int poll_real(struct poll_ctx *c, bool block)
{
	static const struct timespec zero;

	if (c->ppoll)
		return REAL(ppoll_fn, ppoll)(c->fds, c->n, block ? NULL : &zero, c->mask);
	return REAL(poll_fn, poll)(c->fds, c->n, block ? -1 : 0);
}

static int poll_probe(void *vctx, int64_t *next)
{
	struct preload_state *st = preload_state();
	struct poll_ctx *c = vctx;
	int r = poll_real(c, false);

	if (r < 0 || !c->nv)
		return r;
	pthread_mutex_lock(&st->vt_lock);
	for (unsigned k = 0; k < c->nv; k++) {
		struct pollfd *p = &c->fds[c->vidx[k]];
		struct vtime_timer *t = vtime_timer_find(&st->vt, ~p->fd);
		if (!t || !(p->events & POLLIN))
			continue;
		if (vtime_timer_pending(&st->vt, t)) {
			p->revents = POLLIN;
			r++;
		} else if (vtime_timer_next(t) < *next) {
			*next = vtime_timer_next(t);
		}
	}
	pthread_mutex_unlock(&st->vt_lock);
	return r;
}

static int poll_block(void *vctx)
{
	return poll_real(vctx, true);
}

static int vt_poll(struct pollfd *fds, nfds_t n, int64_t timeout_ns, const sigset_t *mask,
		   bool is_ppoll)
{
	struct poll_ctx c = { .fds = fds, .n = n, .mask = mask, .ppoll = is_ppoll };
	struct vwait w = { poll_probe, poll_block, &c };

	for (nfds_t i = 0; i < n && c.nv < VWAIT_MAX_VFDS; i++)
		if (fd_kind(fds[i].fd) == FD_VTIMER) {
			fds[i].fd = ~fds[i].fd; /* the real poll ignores it */
			c.vidx[c.nv++] = i;
		}
	int r = vt_wait(&w, timeout_ns, NULL);
	for (unsigned k = 0; k < c.nv; k++)
		fds[c.vidx[k]].fd = ~fds[c.vidx[k]].fd;
	return r;
}

API int poll(struct pollfd *fds, nfds_t n, int timeout)
{
	if (!preload_state()->vt_on)
		return REAL(poll_fn, poll)(fds, n, timeout);
	return vt_poll(fds, n, timeout < 0 ? -1 : (int64_t)timeout * 1000000ll, NULL, false);
}

API int __poll_chk(struct pollfd *fds, nfds_t n, int timeout, size_t fdslen);
API int __poll_chk(struct pollfd *fds, nfds_t n, int timeout, size_t fdslen)
{
	if (fdslen / sizeof(*fds) < n)
		abort(); /* what glibc's __chk_fail does */
	return poll(fds, n, timeout);
}

API int ppoll(struct pollfd *fds, nfds_t n, const struct timespec *tmo, const sigset_t *mask)
{
	if (!preload_state()->vt_on)
		return REAL(ppoll_fn, ppoll)(fds, n, tmo, mask);
	if (tmo && !vtime_ts_valid(tmo)) {
		errno = EINVAL;
		return -1;
	}
	return vt_poll(fds, n, tmo ? vtime_ts_ns(tmo) : -1, mask, true);
}

API int __ppoll_chk(struct pollfd *fds, nfds_t n, const struct timespec *tmo,
		    const sigset_t *mask, size_t fdslen);
API int __ppoll_chk(struct pollfd *fds, nfds_t n, const struct timespec *tmo,
		    const sigset_t *mask, size_t fdslen)
{
	if (fdslen / sizeof(*fds) < n)
		abort();
	return ppoll(fds, n, tmo, mask);
}

struct select_ctx {
	int nfds;
	fd_set in[3], out[3]; /* read, write, except: as given (virtual timers removed), result */
	bool have[3];
	const sigset_t *mask;
	bool pselect;
	unsigned nv;
	int vfd[VWAIT_MAX_VFDS]; /* virtual timers in the read set */
};

static int select_real(struct select_ctx *c, bool block)
{
	struct timeval tv = { 0, 0 };
	struct timespec ts = { 0, 0 };
	fd_set *set[3];

	for (int i = 0; i < 3; i++) {
		c->out[i] = c->in[i];
		set[i] = c->have[i] ? &c->out[i] : NULL;
	}
	if (c->pselect)
		return REAL(pselect_fn, pselect)(c->nfds, set[0], set[1], set[2],
						 block ? NULL : &ts, c->mask);
	return REAL(select_fn, select)(c->nfds, set[0], set[1], set[2], block ? NULL : &tv);
}

static int select_probe(void *vctx, int64_t *next)
{
	struct preload_state *st = preload_state();
	struct select_ctx *c = vctx;
	int r = select_real(c, false);

	if (r < 0 || !c->nv)
		return r;
	pthread_mutex_lock(&st->vt_lock);
	for (unsigned k = 0; k < c->nv; k++) {
		struct vtime_timer *t = vtime_timer_find(&st->vt, c->vfd[k]);
		if (!t)
			continue;
		if (vtime_timer_pending(&st->vt, t)) {
			FD_SET(c->vfd[k], &c->out[0]);
			r++;
		} else if (vtime_timer_next(t) < *next) {
			*next = vtime_timer_next(t);
		}
	}
	pthread_mutex_unlock(&st->vt_lock);
	return r;
}

static int select_block(void *vctx)
{
	return select_real(vctx, true);
}

static int vt_select(int nfds, fd_set *rd, fd_set *wr, fd_set *ex, int64_t timeout_ns,
		     const sigset_t *mask, bool is_pselect, int64_t *left)
{
	struct select_ctx c = { .nfds = nfds, .mask = mask, .pselect = is_pselect };
	fd_set *user[3] = { rd, wr, ex };
	struct vwait w = { select_probe, select_block, &c };

	for (int i = 0; i < 3; i++) {
		c.have[i] = user[i] != NULL;
		if (user[i])
			c.in[i] = *user[i];
		else
			FD_ZERO(&c.in[i]);
	}
	for (int fd = 0; rd && fd < nfds && c.nv < VWAIT_MAX_VFDS; fd++)
		if (FD_ISSET(fd, rd) && fd_kind(fd) == FD_VTIMER) {
			FD_CLR(fd, &c.in[0]);
			c.vfd[c.nv++] = fd;
		}
	int r = vt_wait(&w, timeout_ns, left);
	if (r >= 0)
		for (int i = 0; i < 3; i++)
			if (user[i])
				*user[i] = c.out[i];
	return r;
}

API int select(int nfds, fd_set *restrict rd, fd_set *restrict wr, fd_set *restrict ex,
	       struct timeval *restrict tmo)
{
	if (!preload_state()->vt_on || nfds < 0 || nfds > FD_SETSIZE)
		return REAL(select_fn, select)(nfds, rd, wr, ex, tmo);
	if (tmo && (tmo->tv_sec < 0 || tmo->tv_usec < 0 || tmo->tv_usec >= 1000000)) {
		errno = EINVAL;
		return -1;
	}
	int64_t left;
	int r = vt_select(nfds, rd, wr, ex,
			  tmo ? (int64_t)tmo->tv_sec * 1000000000ll + tmo->tv_usec * 1000ll : -1,
			  NULL, false, &left);
	if (tmo && left >= 0) { /* Linux writes back the time not slept */
		tmo->tv_sec = (time_t)(left / 1000000000ll);
		tmo->tv_usec = (suseconds_t)(left % 1000000000ll / 1000);
	}
	return r;
}

API int pselect(int nfds, fd_set *restrict rd, fd_set *restrict wr, fd_set *restrict ex,
		const struct timespec *restrict tmo, const sigset_t *restrict mask)
{
	if (!preload_state()->vt_on || nfds < 0 || nfds > FD_SETSIZE)
		return REAL(pselect_fn, pselect)(nfds, rd, wr, ex, tmo, mask);
	if (tmo && !vtime_ts_valid(tmo)) {
		errno = EINVAL;
		return -1;
	}
	return vt_select(nfds, rd, wr, ex, tmo ? vtime_ts_ns(tmo) : -1, mask, true, NULL);
}

API int epoll_ctl(int epfd, int op, int fd, struct epoll_event *ev)
{
	struct preload_state *st = preload_state();
	int r = REAL(epoll_ctl_fn, epoll_ctl)(epfd, op, fd, ev);

	if (r < 0 || fd_kind(fd) != FD_VTIMER)
		return r;
	pthread_mutex_lock(&st->vt_lock);
	struct vtime_timer *t = vtime_timer_find(&st->vt, fd);
	int rc = t ? vtime_epoll_ctl(&st->vt, epfd, op, t, ev) : 0;
	pthread_mutex_unlock(&st->vt_lock);
	if (rc < 0) {
		/* more epoll sets than VTIME_MAX_EPOLL: undo, so the two views agree */
		if (op == EPOLL_CTL_ADD)
			REAL(epoll_ctl_fn, epoll_ctl)(epfd, EPOLL_CTL_DEL, fd, NULL);
		errno = -rc;
		return -1;
	}
	return r;
}

struct epoll_ctx {
	int epfd;
	struct epoll_event *ev;
	int max;
	const sigset_t *mask;
};

static int epoll_probe(void *vctx, int64_t *next)
{
	struct preload_state *st = preload_state();
	struct epoll_ctx *c = vctx;
	int r = REAL(epoll_pwait_fn, epoll_pwait)(c->epfd, c->ev, c->max, 0, c->mask);

	if (r < 0)
		return r;
	pthread_mutex_lock(&st->vt_lock);
	r += vtime_epoll_ready(&st->vt, c->epfd, c->ev + r, c->max - r, next);
	pthread_mutex_unlock(&st->vt_lock);
	return r;
}

static int epoll_block(void *vctx)
{
	struct epoll_ctx *c = vctx;
	return REAL(epoll_pwait_fn, epoll_pwait)(c->epfd, c->ev, c->max, -1, c->mask);
}

static int vt_epoll(int epfd, struct epoll_event *ev, int max, int timeout,
		    const sigset_t *mask)
{
	struct epoll_ctx c = { epfd, ev, max, mask };
	struct vwait w = { epoll_probe, epoll_block, &c };

	if (max <= 0 || !ev) {
		errno = max <= 0 ? EINVAL : EFAULT;
		return -1;
	}
	return vt_wait(&w, timeout < 0 ? -1 : (int64_t)timeout * 1000000ll, NULL);
}

API int epoll_wait(int epfd, struct epoll_event *ev, int max, int timeout)
{
	if (!preload_state()->vt_on)
		return REAL(epoll_pwait_fn, epoll_pwait)(epfd, ev, max, timeout, NULL);
	return vt_epoll(epfd, ev, max, timeout, NULL);
}

API int epoll_pwait(int epfd, struct epoll_event *ev, int max, int timeout,
		    const sigset_t *mask)
{
	if (!preload_state()->vt_on)
		return REAL(epoll_pwait_fn, epoll_pwait)(epfd, ev, max, timeout, mask);
	return vt_epoll(epfd, ev, max, timeout, mask);
}
