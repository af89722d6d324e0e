/*
 * gpio_sim.c - libgpiod 1.6 (v1 API) interposition: the simulated gpiochip carrying the chip
 * models' INT pins (see gpio_sim.h; docs/simulator.md "GPIO edges").
 *
 * Global state: the table of open simulated chip handles (gs_chips) and the real-function
 * slots, both here and nowhere else; the table is guarded by the simulator's one mutex
 * (sim_shared()->lock), the same one that serialises the models.
 *
 * Kernel facts followed (drivers/gpio/gpiolib-cdev.c, v1 line events; libgpiod 1.6 gpiod.h):
 * - an event is timestamped with CLOCK_MONOTONIC at the edge (here: the true instant the
 *   model changed the pin, plus the scenario's irq_latency_us);
 * - the per-request FIFO holds queue_depth events (16 in the kernel, unverified); an edge
 *   arriving when it is full is dropped, invisibly to the reader (counted in the truth file);
 * - with GPIOHANDLE_REQUEST_ACTIVE_LOW the kernel swaps the IRQ trigger and reports the edge
 *   of the logical value, so ACTIVE_LOW turns an electrical falling edge into a RISING event,
 *   exactly as it inverts gpiod_line_get_value().
 * The fd of a request is a timerfd (CLOCK_MONOTONIC, TFD_TIMER_ABSTIME), armed at the instant
 * of the first queued event or, with an empty queue, at the next instant the pin can change
 * (chip.h next_int_change); reading events first brings the model up to now.  Reading the fd
 * itself with read() yields the timerfd's 8-byte counter, not gpioevent_data: use
 * gpiod_line_event_read_fd*(), as libgpiod users do.
 *
 * Every call served here that takes the models' lock (open, close, request, release, value,
 * wait, read) is one CPU bracket of the simulator (truth.h, sim_truth_cpu_enter).
 */
#include "gpio_sim.h"

#include <dlfcn.h>
#include <errno.h>
#include <gpiod.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "simclock.h"
#include "truth.h"

#define API __attribute__((visibility("default")))

struct gs_chip;

struct gs_line {
	struct gs_chip *chip;
	unsigned offset;
	struct chip *src;            /* model whose pin drives the line; NULL = not wired */
	unsigned pin;                /* 1 or 2 */
	bool requested, events;
	int req_type, flags;
	char consumer[32];
	int fd;                      /* timerfd of an event request, else -1 */
	struct gpiod_line_event *q;  /* ring of queue_depth events */
	unsigned qhead, qcnt, qcap;
	uint64_t queued, dropped;
};

struct gs_chip {
	bool used;
	unsigned nlines;
	struct gs_line *lines;
};

static struct gs_chip gs_chips[GPIO_SIM_MAX_CHIPS];

/* ---- real libgpiod ------------------------------------------------------------------- */

static void *gs_real(const char *name)
{
	void *p = dlsym(RTLD_NEXT, name);
	if (!p)
		errno = ENOSYS; /* the program is not linked with libgpiod */
	return p;
}

#define REAL_CALL(ret_fail, name, ...)                                    \
	do {                                                              \
		__typeof__(&name) fn_ = (__typeof__(&name))gs_real(#name); \
		if (!fn_)                                                 \
			return ret_fail;                                  \
		return fn_(__VA_ARGS__);                                  \
	} while (0)

/* ---- helpers ------------------------------------------------------------------------- */

/* The shared state: preload.c's accessor (a unit test defines its own stand-in). */
static const struct sim_shared *gs_shared(void)
{
	return sim_shared();
}

static struct gs_chip *my_chip(struct gpiod_chip *p)
{
	for (unsigned i = 0; i < GPIO_SIM_MAX_CHIPS; i++)
		if ((void *)p == (void *)&gs_chips[i] && gs_chips[i].used)
			return &gs_chips[i];
	return NULL;
}

static struct gs_line *my_line(struct gpiod_line *p)
{
	for (unsigned i = 0; i < GPIO_SIM_MAX_CHIPS; i++) {
		struct gs_chip *c = &gs_chips[i];
		if (!c->used || !p)
			continue;
		uintptr_t a = (uintptr_t)p, lo = (uintptr_t)c->lines;
		if (a >= lo && a < lo + c->nlines * sizeof(struct gs_line) &&
		    (a - lo) % sizeof(struct gs_line) == 0)
			return (struct gs_line *)p;
	}
	return NULL;
}

static struct gs_line *line_by_fd(int fd)
{
	for (unsigned i = 0; i < GPIO_SIM_MAX_CHIPS; i++)
		for (unsigned j = 0; gs_chips[i].used && j < gs_chips[i].nlines; j++)
			if (gs_chips[i].lines[j].events && gs_chips[i].lines[j].fd == fd)
				return &gs_chips[i].lines[j];
	return NULL;
}

static int64_t latency_ns(void)
{
	return (int64_t)(gs_shared()->scn->gpio.irq_latency_us * 1e3);
}

static struct timespec ns_ts(int64_t t)
{
	struct timespec ts = { (time_t)(t / 1000000000), (long)(t % 1000000000) };
	return ts;
}

/* Arm the request's timerfd at absolute monotonic instant t (INT64_MAX: disarm).  Re-arming
 * resets the expiration count, so the fd is readable exactly when this instant has passed. */
static void gs_arm(struct gs_line *l, int64_t t)
{
	struct itimerspec its;

	memset(&its, 0, sizeof(its));
	if (t != INT64_MAX)
		its.it_value = ns_ts(t < 1 ? 1 : t);
	(void)timerfd_settime(l->fd, TFD_TIMER_ABSTIME, &its, NULL);
}

static bool active_low(const struct gs_line *l)
{
	return l->flags & GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
}

/* A pin change of the model reaches the line's queue (lock held). */
static void gs_push(struct gs_line *l, int level, int64_t t)
{
	int logical = active_low(l) ? !level : level;
	int type = logical ? GPIOD_LINE_EVENT_RISING_EDGE : GPIOD_LINE_EVENT_FALLING_EDGE;

	if ((type == GPIOD_LINE_EVENT_RISING_EDGE &&
	     l->req_type == GPIOD_LINE_REQUEST_EVENT_FALLING_EDGE) ||
	    (type == GPIOD_LINE_EVENT_FALLING_EDGE &&
	     l->req_type == GPIOD_LINE_REQUEST_EVENT_RISING_EDGE)) {
		/* An edge the request does not report (the release of the pin by a data read, at
		 * the end of the model's transfer): with nothing queued, the fd must still wake at
		 * the next edge, whose instant this change has just made known. */
		if (!l->qcnt && l->src) {
			int64_t tn = l->src->ops->next_int_change(l->src, l->pin, t);
			gs_arm(l, tn == INT64_MAX ? INT64_MAX : tn + latency_ns());
		}
		return;
	}
	if (l->qcnt == l->qcap) {
		l->dropped++; /* the kernel FIFO is full: the new edge is lost */
		return;
	}
	struct gpiod_line_event *e = &l->q[(l->qhead + l->qcnt) % l->qcap];
	e->ts = ns_ts(t + latency_ns());
	e->event_type = type;
	l->qcnt++;
	l->queued++;
	if (l->qcnt == 1)
		gs_arm(l, t + latency_ns());
}

static void gs_int_cb(void *ctx, struct chip *c, unsigned pin, int level, int64_t t)
{
	(void)ctx;
	for (unsigned i = 0; i < GPIO_SIM_MAX_CHIPS; i++)
		for (unsigned j = 0; gs_chips[i].used && j < gs_chips[i].nlines; j++) {
			struct gs_line *l = &gs_chips[i].lines[j];
			if (!l->events || l->src != c)
				continue;
			if (pin == 0 && !l->qcnt) { /* schedule changed: re-arm at the next change */
				int64_t tn = c->ops->next_int_change(c, l->pin, t);
				gs_arm(l, tn == INT64_MAX ? INT64_MAX : tn + latency_ns());
			} else if (l->pin == pin) {
				gs_push(l, level, t);
			}
		}
}

static int64_t ev_ns(const struct gpiod_line_event *e)
{
	return (int64_t)e->ts.tv_sec * 1000000000ll + e->ts.tv_nsec;
}

/* Bring the model up to now (queueing its edges), then re-arm the fd (lock held). */
static void gs_sync(struct gs_line *l, int64_t now)
{
	if (!l->events)
		return;
	if (l->src)
		(void)l->src->ops->int_level(l->src, l->pin, now);
	if (l->qcnt) {
		gs_arm(l, ev_ns(&l->q[l->qhead]));
		return;
	}
	int64_t t = l->src ? l->src->ops->next_int_change(l->src, l->pin, now) : INT64_MAX;
	gs_arm(l, t == INT64_MAX ? INT64_MAX : t + latency_ns());
}

static bool gs_ready(const struct gs_line *l, int64_t now)
{
	return l->qcnt && ev_ns(&l->q[l->qhead]) <= now;
}

static unsigned gs_pop(struct gs_line *l, int64_t now, struct gpiod_line_event *out, unsigned n)
{
	unsigned k = 0;
	while (k < n && gs_ready(l, now)) {
		out[k++] = l->q[l->qhead];
		l->qhead = (l->qhead + 1) % l->qcap;
		l->qcnt--;
	}
	return k;
}

static void gs_lock(void)
{
	pthread_mutex_lock(gs_shared()->lock);
}

static void gs_unlock(void)
{
	pthread_mutex_unlock(gs_shared()->lock);
}

/* Wait until one of the lines has an event (1), the timeout passes (0) or an error (-1).
 * ready[] receives the lines with events. */
static int gs_wait_lines(struct gs_line **ls, unsigned n, const struct timespec *timeout,
			 struct gs_line **ready, unsigned *nready)
{
	struct pollfd pfd[GPIOD_LINE_BULK_MAX_LINES];
	int64_t deadline = INT64_MAX;

	if (timeout)
		deadline = simclock_now() + (int64_t)timeout->tv_sec * 1000000000ll +
			   timeout->tv_nsec;
	for (;;) {
		unsigned k = 0;
		gs_lock();
		int64_t now = simclock_now();
		for (unsigned i = 0; i < n; i++) {
			gs_sync(ls[i], now);
			if (gs_ready(ls[i], now) && ready)
				ready[k++] = ls[i];
			else if (gs_ready(ls[i], now))
				k++;
			pfd[i].fd = ls[i]->fd;
			pfd[i].events = POLLIN | POLLPRI;
			pfd[i].revents = 0;
		}
		gs_unlock();
		if (k) {
			if (nready)
				*nready = k;
			return 1;
		}
		struct timespec rem, *remp = NULL;
		if (deadline != INT64_MAX) {
			if (now >= deadline)
				return 0;
			rem = ns_ts(deadline - now);
			remp = &rem;
		}
		if (ppoll(pfd, n, remp, NULL) < 0)
			return -1;
	}
}

static int gs_wait(struct gs_line **ls, unsigned n, const struct timespec *timeout,
		   struct gs_line **ready, unsigned *nready)
{
	sim_truth_cpu_enter();
	int r = gs_wait_lines(ls, n, timeout, ready, nready);
	sim_truth_cpu_leave();
	return r;
}

/* Block until the line has an event, then take up to n. */
static int gs_read_events(struct gs_line *l, struct gpiod_line_event *ev, unsigned n)
{
	if (!l->events) {
		errno = EPERM;
		return -1;
	}
	for (;;) {
		int r = gs_wait(&l, 1, NULL, NULL, NULL);
		if (r < 0)
			return -1;
		gs_lock();
		unsigned k = gs_pop(l, simclock_now(), ev, n);
		gs_sync(l, simclock_now());
		gs_unlock();
		if (k)
			return (int)k;
	}
}

static int gs_read(struct gs_line *l, struct gpiod_line_event *ev, unsigned n)
{
	sim_truth_cpu_enter();
	int r = gs_read_events(l, ev, n);
	sim_truth_cpu_leave();
	return r;
}

/* ---- chips --------------------------------------------------------------------------- */

static void gs_wire(const struct sim_shared *sh, struct gs_line *l)
{
	static const unsigned pin_of[SCN_NPINS] = { 1, 2, 1, 2 };
	for (unsigned p = 0; p < SCN_NPINS; p++) {
		if (sh->scn->gpio.line[p] != (int)l->offset)
			continue;
		l->src = p < SCN_ACCEL_INT1 ? sh->gyro : sh->accel;
		l->pin = pin_of[p];
	}
}

static struct gpiod_chip *gs_open_chip(void)
{
	const struct sim_shared *sh = gs_shared();
	struct gs_chip *c = NULL;

	gs_lock();
	for (unsigned i = 0; i < GPIO_SIM_MAX_CHIPS && !c; i++)
		if (!gs_chips[i].used)
			c = &gs_chips[i];
	if (!c) {
		gs_unlock();
		errno = EMFILE;
		return NULL;
	}
	c->nlines = sh->scn->gpio.num_lines;
	c->lines = calloc(c->nlines, sizeof(*c->lines));
	if (!c->lines) {
		gs_unlock();
		errno = ENOMEM;
		return NULL;
	}
	for (unsigned j = 0; j < c->nlines; j++) {
		c->lines[j].chip = c;
		c->lines[j].offset = j;
		c->lines[j].fd = -1;
		gs_wire(sh, &c->lines[j]);
		if ((int)j == sh->scn->gpio.held_line) { /* another program's request */
			c->lines[j].requested = true;
			snprintf(c->lines[j].consumer, sizeof(c->lines[j].consumer), "other");
		}
	}
	c->used = true;
	gs_unlock();
	return (struct gpiod_chip *)(void *)c;
}

static struct gpiod_chip *gs_open(void)
{
	sim_truth_cpu_enter();
	struct gpiod_chip *c = gs_open_chip();
	sim_truth_cpu_leave();
	return c;
}

/* 1 if descr names the simulated chip as kind: 'p' path, 'n' name, 'l' label, '#' number. */
static int gs_matches(const char *descr, char kind)
{
	const struct sim_shared *sh = gs_shared();
	if (!sh || !descr)
		return 0;
	const struct scn_gpio *g = &sh->scn->gpio;
	switch (kind) {
	case 'p': return !strcmp(descr, g->chip_path);
	case 'n': return !strcmp(descr, g->chip_name);
	case 'l': return !strcmp(descr, g->chip_label);
	default: {
		char name[48];
		char *end;
		unsigned long v = strtoul(descr, &end, 10);
		if (!*descr || *end)
			return 0;
		snprintf(name, sizeof(name), "gpiochip%lu", v);
		return !strcmp(name, g->chip_name);
	}
	}
}


API struct gpiod_chip *gpiod_chip_open(const char *path)
{
	if (gs_matches(path, 'p'))
		return gs_open();
	REAL_CALL(NULL, gpiod_chip_open, path);
}

API struct gpiod_chip *gpiod_chip_open_by_name(const char *name)
{
	if (gs_matches(name, 'n'))
		return gs_open();
	REAL_CALL(NULL, gpiod_chip_open_by_name, name);
}

API struct gpiod_chip *gpiod_chip_open_by_number(unsigned int num)
{
	char d[24];
	snprintf(d, sizeof(d), "%u", num);
	if (gs_matches(d, '#'))
		return gs_open();
	REAL_CALL(NULL, gpiod_chip_open_by_number, num);
}

API struct gpiod_chip *gpiod_chip_open_by_label(const char *label)
{
	if (gs_matches(label, 'l'))
		return gs_open();
	REAL_CALL(NULL, gpiod_chip_open_by_label, label);
}

API struct gpiod_chip *gpiod_chip_open_lookup(const char *descr)
{
	if (gs_matches(descr, 'n') || gs_matches(descr, 'p') || gs_matches(descr, 'l') ||
	    gs_matches(descr, '#'))
		return gs_open();
	REAL_CALL(NULL, gpiod_chip_open_lookup, descr);
}

static void gs_release(struct gs_line *l);

API void gpiod_chip_close(struct gpiod_chip *chip)
{
	struct gs_chip *c = my_chip(chip);
	if (!c) {
		void (*fn)(struct gpiod_chip *) = (void (*)(struct gpiod_chip *))gs_real(
			"gpiod_chip_close");
		if (fn)
			fn(chip);
		return;
	}
	sim_truth_cpu_enter();
	gs_lock();
	for (unsigned j = 0; j < c->nlines; j++)
		gs_release(&c->lines[j]);
	free(c->lines);
	c->lines = NULL;
	c->used = false;
	gs_unlock();
	sim_truth_cpu_leave();
}


API const char *gpiod_chip_name(struct gpiod_chip *chip)
{
	if (my_chip(chip))
		return gs_shared()->scn->gpio.chip_name;
	REAL_CALL(NULL, gpiod_chip_name, chip);
}

API const char *gpiod_chip_label(struct gpiod_chip *chip)
{
	if (my_chip(chip))
		return gs_shared()->scn->gpio.chip_label;
	REAL_CALL(NULL, gpiod_chip_label, chip);
}

API unsigned int gpiod_chip_num_lines(struct gpiod_chip *chip)
{
	struct gs_chip *c = my_chip(chip);
	if (c)
		return c->nlines;
	REAL_CALL(0, gpiod_chip_num_lines, chip);
}

API struct gpiod_line *gpiod_chip_get_line(struct gpiod_chip *chip, unsigned int offset)
{
	struct gs_chip *c = my_chip(chip);
	if (!c)
		REAL_CALL(NULL,
			  gpiod_chip_get_line, chip, offset);
	if (offset >= c->nlines) {
		errno = EINVAL;
		return NULL;
	}
	return (struct gpiod_line *)(void *)&c->lines[offset];
}

/* ---- lines --------------------------------------------------------------------------- */

API unsigned int gpiod_line_offset(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (l)
		return l->offset;
	REAL_CALL(0, gpiod_line_offset, line);
}

API struct gpiod_chip *gpiod_line_get_chip(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (l)
		return (struct gpiod_chip *)(void *)l->chip;
	REAL_CALL(NULL, gpiod_line_get_chip, line);
}

API const char *gpiod_line_consumer(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (l)
		return l->requested ? l->consumer : NULL;
	REAL_CALL(NULL, gpiod_line_consumer, line);
}

API bool gpiod_line_is_requested(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (l)
		return l->requested;
	REAL_CALL(false, gpiod_line_is_requested, line);
}

/* libgpiod 1.6 core.c validation, then the request (lock taken here). */
static int gs_request_line(struct gs_line *l, const struct gpiod_line_request_config *cfg)
{
	const int bias = GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE |
			 GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN |
			 GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
	int t = cfg ? cfg->request_type : 0;
	bool ev = t == GPIOD_LINE_REQUEST_EVENT_RISING_EDGE ||
		  t == GPIOD_LINE_REQUEST_EVENT_FALLING_EDGE ||
		  t == GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES;

	if (!cfg || (!ev && t != GPIOD_LINE_REQUEST_DIRECTION_AS_IS &&
		     t != GPIOD_LINE_REQUEST_DIRECTION_INPUT &&
		     t != GPIOD_LINE_REQUEST_DIRECTION_OUTPUT) ||
	    (cfg->flags & (GPIOD_LINE_REQUEST_FLAG_OPEN_DRAIN |
			   GPIOD_LINE_REQUEST_FLAG_OPEN_SOURCE)) ||
	    __builtin_popcount((unsigned)(cfg->flags & bias)) > 1) {
		errno = EINVAL; /* open drain/source are output-only flags */
		return -1;
	}
	if (t == GPIOD_LINE_REQUEST_DIRECTION_OUTPUT) {
		errno = EPERM; /* the simulated lines are inputs driven by the chips */
		return -1;
	}
	gs_lock();
	if (l->requested) {
		gs_unlock();
		errno = EBUSY;
		return -1;
	}
	if (ev) {
		unsigned cap = gs_shared()->scn->gpio.queue_depth;
		l->q = calloc(cap, sizeof(*l->q));
		l->fd = l->q ? timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC) : -1;
		if (l->fd < 0) {
			int e = l->q ? errno : ENOMEM;
			free(l->q);
			l->q = NULL;
			gs_unlock();
			errno = e;
			return -1;
		}
		l->qcap = cap;
		l->qhead = l->qcnt = 0;
		l->queued = l->dropped = 0;
		if (l->src) {
			l->src->int_cb = gs_int_cb;
			l->src->int_ctx = NULL;
		}
	}
	l->requested = true;
	l->events = ev;
	l->req_type = t;
	l->flags = cfg->flags;
	snprintf(l->consumer, sizeof(l->consumer), "%s", cfg->consumer ? cfg->consumer : "?");
	if (ev) {
		int64_t now = simclock_now();
		if (l->src) /* edges before the request are not reported */
			(void)l->src->ops->int_level(l->src, l->pin, now);
		gs_sync(l, now);
	}
	gs_unlock();
	return 0;
}

static int gs_request(struct gs_line *l, const struct gpiod_line_request_config *cfg)
{
	sim_truth_cpu_enter();
	int r = gs_request_line(l, cfg);
	sim_truth_cpu_leave();
	return r;
}

static void gs_release(struct gs_line *l)
{
	if (!l->requested)
		return;
	if (l->events) {
		char key[64], val[64];
		snprintf(key, sizeof(key), "gpio.%s.line%u", gs_shared()->scn->gpio.chip_name,
			 l->offset);
		snprintf(val, sizeof(val), "queued=%llu dropped=%llu",
			 (unsigned long long)l->queued, (unsigned long long)l->dropped);
		sim_truth_note(key, val);
		close(l->fd);
		free(l->q);
		l->q = NULL;
		l->fd = -1;
	}
	l->requested = l->events = false;
}


API int gpiod_line_request(struct gpiod_line *line,
			   const struct gpiod_line_request_config *config, int default_val)
{
	struct gs_line *l = my_line(line);
	if (l)
		return gs_request(l, config);
	REAL_CALL(-1, gpiod_line_request, line, config, default_val);
}

#define REQ_EV(fname, type)                                                              \
	API int fname(struct gpiod_line *line, const char *consumer)                      \
	{                                                                                 \
		struct gs_line *l = my_line(line);                                        \
		struct gpiod_line_request_config c = { consumer, type, 0 };               \
		if (l)                                                                    \
			return gs_request(l, &c);                                         \
		REAL_CALL(-1, fname, line, consumer);                          \
	}                                                                                 \
	API int fname##_flags(struct gpiod_line *line, const char *consumer, int flags)   \
	{                                                                                 \
		struct gs_line *l = my_line(line);                                        \
		struct gpiod_line_request_config c = { consumer, type, flags };           \
		if (l)                                                                    \
			return gs_request(l, &c);                                         \
		REAL_CALL(-1, fname##_flags, line, consumer, flags);          \
	}

REQ_EV(gpiod_line_request_rising_edge_events, GPIOD_LINE_REQUEST_EVENT_RISING_EDGE)
REQ_EV(gpiod_line_request_falling_edge_events, GPIOD_LINE_REQUEST_EVENT_FALLING_EDGE)
REQ_EV(gpiod_line_request_both_edges_events, GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES)
REQ_EV(gpiod_line_request_input, GPIOD_LINE_REQUEST_DIRECTION_INPUT)

API void gpiod_line_release(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (!l) {
		void (*fn)(struct gpiod_line *) = (void (*)(struct gpiod_line *))gs_real(
			"gpiod_line_release");
		if (fn)
			fn(line);
		return;
	}
	sim_truth_cpu_enter();
	gs_lock();
	gs_release(l);
	gs_unlock();
	sim_truth_cpu_leave();
}

API int gpiod_line_get_value(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (!l)
		REAL_CALL(-1, gpiod_line_get_value, line);
	if (!l->requested) {
		errno = EPERM;
		return -1;
	}
	sim_truth_cpu_enter();
	gs_lock();
	int64_t now = simclock_now();
	int v = l->src ? l->src->ops->int_level(l->src, l->pin, now) : 0;
	gs_sync(l, now);
	gs_unlock();
	sim_truth_cpu_leave();
	return active_low(l) ? !v : v;
}

/* ---- events -------------------------------------------------------------------------- */

API int gpiod_line_event_wait(struct gpiod_line *line, const struct timespec *timeout)
{
	struct gs_line *l = my_line(line);
	if (!l)
		REAL_CALL(-1,
			  gpiod_line_event_wait, line, timeout);
	if (!l->events) {
		errno = EPERM;
		return -1;
	}
	return gs_wait(&l, 1, timeout, NULL, NULL);
}

API int gpiod_line_event_wait_bulk(struct gpiod_line_bulk *bulk, const struct timespec *timeout,
				   struct gpiod_line_bulk *event_bulk)
{
	struct gs_line *ls[GPIOD_LINE_BULK_MAX_LINES], *ready[GPIOD_LINE_BULK_MAX_LINES];
	unsigned mine = 0, n = bulk ? bulk->num_lines : 0, nready = 0;

	for (unsigned i = 0; i < n && i < GPIOD_LINE_BULK_MAX_LINES; i++)
		if ((ls[mine] = my_line(bulk->lines[i])) != NULL)
			mine++;
	if (!mine)
		REAL_CALL(-1,
			  gpiod_line_event_wait_bulk, bulk, timeout, event_bulk);
	if (mine != n) {
		errno = EINVAL; /* simulated and real lines cannot be waited on together */
		return -1;
	}
	for (unsigned i = 0; i < n; i++)
		if (!ls[i]->events) {
			errno = EPERM;
			return -1;
		}
	int r = gs_wait(ls, n, timeout, ready, &nready);
	if (r == 1 && event_bulk) {
		event_bulk->num_lines = 0;
		for (unsigned i = 0; i < nready; i++)
			event_bulk->lines[event_bulk->num_lines++] = (struct gpiod_line *)(void *)
									   ready[i];
	}
	return r;
}

API int gpiod_line_event_read(struct gpiod_line *line, struct gpiod_line_event *event)
{
	struct gs_line *l = my_line(line);
	if (!l)
		REAL_CALL(-1,
			  gpiod_line_event_read, line, event);
	return gs_read(l, event, 1) < 0 ? -1 : 0;
}

API int gpiod_line_event_read_multiple(struct gpiod_line *line, struct gpiod_line_event *events,
				       unsigned int num_events)
{
	struct gs_line *l = my_line(line);
	if (!l)
		REAL_CALL(-1,
			  gpiod_line_event_read_multiple, line, events, num_events);
	/* libgpiod reads at most 16 kernel events per call */
	return gs_read(l, events, num_events > 16 ? 16 : num_events);
}

API int gpiod_line_event_get_fd(struct gpiod_line *line)
{
	struct gs_line *l = my_line(line);
	if (!l)
		REAL_CALL(-1, gpiod_line_event_get_fd, line);
	if (!l->events) {
		errno = EPERM;
		return -1;
	}
	return l->fd;
}

static struct gs_line *gs_fd_line(int fd)
{
	if (!gs_shared() || fd < 0)
		return NULL;
	gs_lock();
	struct gs_line *l = line_by_fd(fd);
	gs_unlock();
	return l;
}

API int gpiod_line_event_read_fd(int fd, struct gpiod_line_event *event)
{
	struct gs_line *l = gs_fd_line(fd);
	if (!l)
		REAL_CALL(-1, gpiod_line_event_read_fd,
			  fd, event);
	return gs_read(l, event, 1) < 0 ? -1 : 0;
}

API int gpiod_line_event_read_fd_multiple(int fd, struct gpiod_line_event *events,
					  unsigned int num_events)
{
	struct gs_line *l = gs_fd_line(fd);
	if (!l)
		REAL_CALL(-1,
			  gpiod_line_event_read_fd_multiple, fd, events, num_events);
	return gs_read(l, events, num_events > 16 ? 16 : num_events);
}
