/*
 * vtime.c - the virtual clock and virtual timerfds (see vtime.h).
 */
#include "vtime.h"

#include <errno.h>
#include <string.h>

#define NS 1000000000ll
#define TAI_MINUS_UTC_NS (37ll * NS)

void vtime_init(struct vtime *v, int64_t mono_ns, int64_t real_ns)
{
	memset(v, 0, sizeof(*v));
	atomic_store(&v->mono, mono_ns);
	v->real_offset = real_ns - mono_ns;
	for (unsigned i = 0; i < VTIME_MAX_TIMERS; i++)
		v->timers[i].fd = -1;
}

bool vtime_clock_is_virtual(clockid_t clk)
{
	switch (clk) {
	case CLOCK_MONOTONIC:
	case CLOCK_MONOTONIC_RAW:
	case CLOCK_MONOTONIC_COARSE:
	case CLOCK_BOOTTIME:
	case CLOCK_BOOTTIME_ALARM:
	case CLOCK_REALTIME:
	case CLOCK_REALTIME_COARSE:
	case CLOCK_REALTIME_ALARM:
	case CLOCK_TAI:
		return true;
	default:
		return false;
	}
}

static int64_t clock_offset(const struct vtime *v, clockid_t clk)
{
	switch (clk) {
	case CLOCK_REALTIME:
	case CLOCK_REALTIME_COARSE:
	case CLOCK_REALTIME_ALARM:
		return v->real_offset;
	case CLOCK_TAI:
		return v->real_offset + TAI_MINUS_UTC_NS;
	default:
		return 0;
	}
}

int64_t vtime_clock_ns(const struct vtime *v, clockid_t clk)
{
	return vtime_mono(v) + clock_offset(v, clk);
}

int64_t vtime_to_mono(const struct vtime *v, clockid_t clk, int64_t t_ns)
{
	return t_ns - clock_offset(v, clk);
}

int64_t vtime_advance(struct vtime *v, int64_t dt_ns)
{
	if (dt_ns <= 0)
		return vtime_mono(v);
	return atomic_fetch_add_explicit(&v->mono, dt_ns, memory_order_relaxed) + dt_ns;
}

int64_t vtime_advance_to(struct vtime *v, int64_t t_ns)
{
	int64_t cur = vtime_mono(v);

	while (t_ns > cur) {
		if (atomic_compare_exchange_weak_explicit(&v->mono, &cur, t_ns, memory_order_relaxed,
							  memory_order_relaxed))
			return t_ns;
	}
	return cur;
}

/* ---- timers ---- */

struct vtime_timer *vtime_timer_add(struct vtime *v, int fd, clockid_t clk)
{
	for (unsigned i = 0; i < VTIME_MAX_TIMERS; i++) {
		struct vtime_timer *t = &v->timers[i];
		if (t->fd < 0) {
			memset(t, 0, sizeof(*t));
			t->fd = fd;
			t->clock = clk;
			t->expiry = VTIME_NEVER;
			v->ntimers++;
			return t;
		}
	}
	return NULL;
}

struct vtime_timer *vtime_timer_find(struct vtime *v, int fd)
{
	if (!v->ntimers)
		return NULL;
	for (unsigned i = 0; i < VTIME_MAX_TIMERS; i++)
		if (v->timers[i].fd == fd && fd >= 0)
			return &v->timers[i];
	return NULL;
}

static void drop_membership(struct vtime_timer *t, unsigned k)
{
	t->ep[k] = t->ep[--t->nep];
}

void vtime_forget_fd(struct vtime *v, int fd)
{
	if (!v->ntimers || fd < 0)
		return;
	for (unsigned i = 0; i < VTIME_MAX_TIMERS; i++) {
		struct vtime_timer *t = &v->timers[i];
		if (t->fd < 0)
			continue;
		if (t->fd == fd) {
			t->fd = -1;
			v->ntimers--;
			continue;
		}
		for (unsigned k = 0; k < t->nep;)
			if (t->ep[k].epfd == fd)
				drop_membership(t, k);
			else
				k++;
	}
}

bool vtime_ts_valid(const struct timespec *ts)
{
	return ts->tv_sec >= 0 && ts->tv_nsec >= 0 && ts->tv_nsec < NS;
}

int64_t vtime_ts_ns(const struct timespec *ts)
{
	if (ts->tv_sec >= (time_t)(VTIME_NEVER / NS - 1))
		return VTIME_NEVER;
	return (int64_t)ts->tv_sec * NS + ts->tv_nsec;
}

struct timespec vtime_ns_ts(int64_t ns)
{
	if (ns < 0)
		ns = 0;
	return (struct timespec){ .tv_sec = (time_t)(ns / NS), .tv_nsec = (long)(ns % NS) };
}

/* Count expirations up to now. */
static void timer_update(struct vtime_timer *t, int64_t now)
{
	if (t->expiry == VTIME_NEVER || now < t->expiry)
		return;
	if (t->interval) {
		uint64_t n = (uint64_t)((now - t->expiry) / t->interval) + 1;
		t->ticks += n;
		t->expiry += (int64_t)n * t->interval;
	} else {
		t->ticks++;
		t->expiry = VTIME_NEVER;
	}
}

void vtime_timer_gettime(struct vtime *v, struct vtime_timer *t, struct itimerspec *cur)
{
	int64_t now = vtime_mono(v);

	timer_update(t, now);
	cur->it_interval = vtime_ns_ts(t->interval);
	cur->it_value = t->expiry == VTIME_NEVER ? vtime_ns_ts(0) : vtime_ns_ts(t->expiry - now);
}

int vtime_timer_settime(struct vtime *v, struct vtime_timer *t, int flags,
			const struct itimerspec *nv, struct itimerspec *old)
{
	int64_t now = vtime_mono(v);

	if (!vtime_ts_valid(&nv->it_value) || !vtime_ts_valid(&nv->it_interval))
		return -EINVAL;
	if (flags & ~(TFD_TIMER_ABSTIME | TFD_TIMER_CANCEL_ON_SET))
		return -EINVAL;
	if (old)
		vtime_timer_gettime(v, t, old);
	int64_t value = vtime_ts_ns(&nv->it_value);
	t->interval = vtime_ts_ns(&nv->it_interval);
	t->ticks = 0; /* re-arming discards expirations not read, as the kernel does */
	if (value == 0) {
		t->expiry = VTIME_NEVER;
	} else if (flags & TFD_TIMER_ABSTIME) {
		t->expiry = vtime_to_mono(v, t->clock, value);
	} else {
		t->expiry = value >= VTIME_NEVER - now ? VTIME_NEVER : now + value;
	}
	if (t->interval == VTIME_NEVER)
		t->interval = 0;
	return 0;
}

uint64_t vtime_timer_pending(struct vtime *v, struct vtime_timer *t)
{
	timer_update(t, vtime_mono(v));
	return t->ticks;
}

uint64_t vtime_timer_consume(struct vtime *v, struct vtime_timer *t)
{
	uint64_t n = vtime_timer_pending(v, t);
	t->ticks = 0;
	return n;
}

int vtime_epoll_ctl(struct vtime *v, int epfd, int op, struct vtime_timer *t,
		    const struct epoll_event *ev)
{
	unsigned k;

	(void)v;
	for (k = 0; k < t->nep; k++)
		if (t->ep[k].epfd == epfd)
			break;
	switch (op) {
	case EPOLL_CTL_ADD:
		if (k < t->nep)
			return -EEXIST;
		if (t->nep == VTIME_MAX_EPOLL)
			return -ENOSPC;
		t->ep[t->nep].epfd = epfd;
		t->ep[t->nep].ev = *ev;
		t->nep++;
		return 0;
	case EPOLL_CTL_MOD:
		if (k == t->nep)
			return -ENOENT;
		t->ep[k].ev = *ev;
		return 0;
	case EPOLL_CTL_DEL:
		if (k == t->nep)
			return -ENOENT;
		drop_membership(t, k);
		return 0;
	default:
		return -EINVAL;
	}
}

int vtime_epoll_ready(struct vtime *v, int epfd, struct epoll_event *out, int max, int64_t *next)
{
	int n = 0;

	*next = VTIME_NEVER;
	if (!v->ntimers)
		return 0;
	for (unsigned i = 0; i < VTIME_MAX_TIMERS; i++) {
		struct vtime_timer *t = &v->timers[i];
		if (t->fd < 0)
			continue;
		for (unsigned k = 0; k < t->nep; k++) {
			if (t->ep[k].epfd != epfd || !(t->ep[k].ev.events & EPOLLIN))
				continue;
			if (vtime_timer_pending(v, t)) {
				if (n < max) {
					out[n].events = EPOLLIN;
					out[n].data = t->ep[k].ev.data;
					n++;
				}
			} else if (t->expiry < *next) {
				*next = t->expiry;
			}
		}
	}
	return n;
}
