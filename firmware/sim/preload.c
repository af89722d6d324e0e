/*
 * preload.c - LD_PRELOAD interposition: makes /dev/i2c-N exist for an unmodified program.
 *
 * open/open64/openat/openat64/__open_2/__open64_2/__openat_2/__openat64_2 of the configured
 * bus path (/dev/i2c-N, N from the scenario, IMUSIM_BUS, default 1) return a real kernel fd
 * opened on /dev/null, recorded in a table fd -> i2c-dev file state; any other /dev/i2c-M gives
 * ENOENT, as if absent.  ioctl/read/write/close/dup* on a recorded fd go to the simulated bus
 * (i2cdev.c); every other call passes to the next definition found with dlsym(RTLD_NEXT).
 * One mutex serialises the table, the models and the trace.
 *
 * Virtual time (IMUSIM_VIRTUAL_TIME=1, docs/simulator.md "Virtual time"): clock_gettime,
 * gettimeofday, time, timespec_get, clock_nanosleep, nanosleep, usleep, sleep, timerfd_*,
 * read() of a timerfd, poll, ppoll, select, pselect, epoll_ctl, epoll_wait and epoll_pwait
 * are served from the virtual clock (vtime.c); in real time they pass straight to libc after
 * one test of `vt_on`.  Scripted faults (faults.c) are asked at every bus transfer; a host
 * stall is taken at the next interposed call after its time.
 *
 * The library's global state is all in this file, in the "simulator state" block below (plus
 * the clock source in simclock.c and the truth registry in truth.c): it is inherent to an
 * LD_PRELOAD library, which has no other place to keep it.
 */
#undef _FORTIFY_SOURCE

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/ioctl.h>
#include <sys/select.h>
#include <sys/time.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "faults.h"
#include "fxas_model.h"
#include "gpio_sim.h"
#include "i2cdev.h"
#include "mma_model.h"
#include "scenario.h"
#include "simclock.h"
#include "truth.h"
#include "vtime.h"

#define API __attribute__((visibility("default")))
#define FAKE_FD_MAX 65536

/* ---- real functions ------------------------------------------------------------------- */

typedef int (*open_fn)(const char *, int, ...);
typedef int (*openat_fn)(int, const char *, int, ...);
typedef int (*open2_fn)(const char *, int);
typedef int (*openat2_fn)(int, const char *, int);
typedef int (*close_fn)(int);
typedef int (*ioctl_fn)(int, unsigned long, ...);
typedef ssize_t (*read_fn)(int, void *, size_t);
typedef ssize_t (*write_fn)(int, const void *, size_t);
typedef int (*dup_fn)(int);
typedef int (*dup2_fn)(int, int);
typedef int (*dup3_fn)(int, int, int);

static void *real(const char *name, void **slot)
{
	void *p = atomic_load((_Atomic(void *) *)slot);
	if (!p) {
		p = dlsym(RTLD_NEXT, name);
		if (!p) {
			static const char msg[] = "imusim: dlsym failed for a libc function\n";
			/* syscall-level write; our write() is not yet resolvable */
			(void)!fwrite(msg, 1, sizeof(msg) - 1, stderr);
			abort();
		}
		atomic_store((_Atomic(void *) *)slot, p);
	}
	return p;
}
#define REAL(type, name) \
	({ static void *slot_; (type)real(#name, &slot_); })

/* ---- simulator state ------------------------------------------------------------------ */

static pthread_mutex_t sim_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_once_t sim_once = PTHREAD_ONCE_INIT;
static struct scenario scn;
static char sim_error[SCN_ERR_MAX];
static struct fxas gyro;
static struct mma accel;
static struct i2cdev_bus bus;
static int trace_fd = -1;
static char bus_path[32];
static struct sim_shared shared; /* what gpio_sim.c sees of the above (sim_shared()) */

/* What an fd is: FD_I2C = our bus, FD_VTIMER = a virtual timerfd, 0 = not ours. */
enum { FD_I2C = 1, FD_VTIMER = 2 };
static _Atomic unsigned char fake_map[FAKE_FD_MAX];
static struct i2cdev_file files[FAKE_FD_MAX];

/* Virtual time: on/off is decided in the constructor, before main and before any thread. */
static bool vt_on;
static struct vtime vt;                 /* its timers are guarded by vt_lock */
static pthread_mutex_t vt_lock = PTHREAD_MUTEX_INITIALIZER;
static double bus_bit_ns = 2500.0;      /* 1e9 / bus_speed_hz */

/* Faults: scheduled at the first open of the bus (the origin of `at`); under sim_lock. */
static struct sim_faults faults = { .next_event = FAULTS_NEVER, .next_stall = FAULTS_NEVER };
static bool faults_started;
/* Mirror of faults.next_stall readable without sim_lock (the clock path checks it). */
static _Atomic int64_t stall_at = FAULTS_NEVER;

static unsigned fd_kind(int fd)
{
	return fd >= 0 && fd < FAKE_FD_MAX
		       ? atomic_load_explicit(&fake_map[fd], memory_order_acquire)
		       : 0;
}

static bool is_fake(int fd)
{
	return fd_kind(fd) == FD_I2C;
}

static void trace_cb(void *ctx, int64_t now, uint8_t addr, char op, uint8_t reg,
		     const uint8_t *data, size_t len, int result)
{
	char line[128 + 3 * 64];
	int n;

	(void)ctx;
	n = snprintf(line, sizeof(line), "%lld.%09lld 0x%02X %c reg=0x%02X len=%zu rc=%s",
		     (long long)(now / 1000000000), (long long)(now % 1000000000), addr, op, reg,
		     len, result == 0 ? "ok" : result == -ENXIO ? "ENXIO"
				  : result == -EREMOTEIO ? "EREMOTEIO" : "error");
	if (len && data) {
		n += snprintf(line + n, sizeof(line) - (size_t)n, " data=");
		for (size_t i = 0; i < len && i < 64; i++)
			n += snprintf(line + n, sizeof(line) - (size_t)n, "%02X", data[i]);
		if (len > 64)
			n += snprintf(line + n, sizeof(line) - (size_t)n, "...");
	}
	line[n++] = '\n';
	(void)!REAL(write_fn, write)(trace_fd, line, (size_t)n);
}

/* Fault hook of the bus (called under sim_lock, at the start of every transfer). */
static int fault_hook(void *ctx, struct chip *c, int64_t now, int64_t *extra_ns)
{
	(void)ctx;
	faults.adapter_timeout_ns = bus.timeout_ns;
	return sim_faults_transfer(&faults, c, now, extra_ns);
}

/* Model time in virtual mode: the virtual monotonic clock (never takes a stall itself). */
static int64_t vt_model_now(void)
{
	return vtime_mono(&vt);
}

static void sim_init(void)
{
	const char *path = getenv("IMUSIM_SCENARIO");
	const char *e;
	int64_t now;

	scenario_defaults(&scn);
	if (path && *path && scenario_load(&scn, path, sim_error, sizeof(sim_error)))
		goto bad;
	e = getenv("IMUSIM_SEED");
	if (e && *e && scenario_parse_seed(e, &scn.seed)) {
		snprintf(sim_error, sizeof(sim_error), "IMUSIM_SEED: not an unsigned integer: %s", e);
		goto bad;
	}
	e = getenv("IMUSIM_BUS");
	if (e && *e && scenario_parse_bus(e, &scn.bus)) {
		snprintf(sim_error, sizeof(sim_error), "IMUSIM_BUS: not a bus number: %s", e);
		goto bad;
	}
	snprintf(bus_path, sizeof(bus_path), "/dev/i2c-%d", scn.bus);
	if (vt_on) {
		vtime_init(&vt, scn.vtime.monotonic_start_ns, scn.vtime.start_time_ns);
		bus_bit_ns = 1e9 / scn.vtime.bus_speed_hz;
	}
	now = simclock_now();
	sim_truth_set_scenario(&scn);
	sim_i2c_bus_init(&bus);
	bus.fault = fault_hook;
	shared = (struct sim_shared){ .lock = &sim_lock, .scn = &scn };
	if (scn.gyro.present) {
		sim_fxas_init(&gyro, &scn.gyro, scn.seed, now);
		sim_i2c_bus_add(&bus, &gyro.chip);
		shared.gyro = &gyro.chip;
	}
	if (scn.accel.present) {
		sim_mma_init(&accel, &scn.accel, scn.seed, now);
		sim_i2c_bus_add(&bus, &accel.chip);
		shared.accel = &accel.chip;
	}
	e = getenv("IMUSIM_TRACE");
	if (e && *e) {
		trace_fd = REAL(open_fn, open)(e, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
		if (trace_fd < 0) {
			snprintf(sim_error, sizeof(sim_error), "IMUSIM_TRACE: cannot open %s: %s", e,
				 strerror(errno));
			goto bad;
		}
		bus.trace = trace_cb;
	}
	return;
bad:
	fprintf(stderr, "imusim: %s\n", sim_error);
}

const struct sim_shared *sim_shared(void)
{
	pthread_once(&sim_once, sim_init);
	return sim_error[0] ? NULL : &shared;
}

/* Classify a path: 1 = our bus, 0 = not i2c-dev, -1 = another /dev/i2c-N (absent). */
static int classify(const char *path)
{
	static const char prefix[] = "/dev/i2c-";

	if (!path || strncmp(path, prefix, sizeof(prefix) - 1))
		return 0;
	const char *p = path + sizeof(prefix) - 1;
	if (!*p)
		return 0;
	for (const char *q = p; *q; q++)
		if (*q < '0' || *q > '9')
			return 0;
	pthread_once(&sim_once, sim_init);
	if (sim_error[0])
		return -2;
	return strcmp(path, bus_path) ? -1 : 1;
}

static void faults_at_exit(void)
{
	pthread_mutex_lock(&sim_lock);
	sim_faults_finish(&faults, simclock_now());
	pthread_mutex_unlock(&sim_lock);
}

static int fake_open(int flags)
{
	int fd = REAL(open_fn, open)("/dev/null", O_RDWR | (flags & O_CLOEXEC));
	if (fd < 0)
		return -1;
	if (fd >= FAKE_FD_MAX) {
		REAL(close_fn, close)(fd);
		errno = EMFILE;
		return -1;
	}
	pthread_mutex_lock(&sim_lock);
	if (!faults_started) {
		/* The origin of the faults' `at`: the first open of the bus. */
		faults_started = true;
		sim_faults_init(&faults, &scn, simclock_now(), scn.gyro.present ? &gyro.chip : NULL,
				scn.accel.present ? &accel.chip : NULL);
		if (scn.nfaults)
			atexit(faults_at_exit); /* runs before the truth file's destructor */
		atomic_store(&stall_at, faults.next_stall);
	}
	sim_i2c_file_init(&files[fd]);
	atomic_store_explicit(&fake_map[fd], FD_I2C, memory_order_release);
	pthread_mutex_unlock(&sim_lock);
	return fd;
}

/* Returns -2 when the path is not ours (caller passes it on), else the open() result. */
static int maybe_fake(const char *path, int flags)
{
	switch (classify(path)) {
	case 1:
		return fake_open(flags);
	case -1:
		errno = ENOENT;
		return -1;
	case -2:
		errno = EINVAL; /* bad scenario/environment: message already on stderr */
		return -1;
	default:
		return -2;
	}
}

static mode_t open_mode(int flags, va_list ap)
{
	if (flags & (O_CREAT | __O_TMPFILE))
		return (mode_t)va_arg(ap, int);
	return 0;
}

/* ---- bus time and host stalls (defined with the time functions below) ----------------- */

static int64_t bus_begin(void);
static void bus_end(void);
static ssize_t vt_timer_read(int fd, void *buf, size_t n);

/* ---- interposed functions ------------------------------------------------------------- */

API int open(const char *path, int flags, ...);
API int open64(const char *path, int flags, ...);
API int openat(int dirfd, const char *path, int flags, ...);
API int openat64(int dirfd, const char *path, int flags, ...);
API int __open_2(const char *path, int flags);
API int __open64_2(const char *path, int flags);
API int __openat_2(int dirfd, const char *path, int flags);
API int __openat64_2(int dirfd, const char *path, int flags);

#define OPEN_BODY(realname, ...)                                   \
	do {                                                       \
		int r_ = maybe_fake(path, flags);                  \
		if (r_ != -2)                                      \
			return r_;                                 \
		return REAL(open_fn, realname)(__VA_ARGS__);       \
	} while (0)

API int open(const char *path, int flags, ...)
{
	va_list ap;
	va_start(ap, flags);
	mode_t mode = open_mode(flags, ap);
	va_end(ap);
	OPEN_BODY(open, path, flags, mode);
}

API int open64(const char *path, int flags, ...)
{
	va_list ap;
	va_start(ap, flags);
	mode_t mode = open_mode(flags, ap);
	va_end(ap);
	OPEN_BODY(open64, path, flags, mode);
}

API int openat(int dirfd, const char *path, int flags, ...)
{
	va_list ap;
	va_start(ap, flags);
	mode_t mode = open_mode(flags, ap);
	va_end(ap);
	if (path[0] == '/') {
		int r = maybe_fake(path, flags);
		if (r != -2)
			return r;
	}
	return REAL(openat_fn, openat)(dirfd, path, flags, mode);
}

API int openat64(int dirfd, const char *path, int flags, ...)
{
	va_list ap;
	va_start(ap, flags);
	mode_t mode = open_mode(flags, ap);
	va_end(ap);
	if (path[0] == '/') {
		int r = maybe_fake(path, flags);
		if (r != -2)
			return r;
	}
	return REAL(openat_fn, openat64)(dirfd, path, flags, mode);
}

API int __open_2(const char *path, int flags)
{
	int r = maybe_fake(path, flags);
	return r != -2 ? r : REAL(open2_fn, __open_2)(path, flags);
}

API int __open64_2(const char *path, int flags)
{
	int r = maybe_fake(path, flags);
	return r != -2 ? r : REAL(open2_fn, __open64_2)(path, flags);
}

API int __openat_2(int dirfd, const char *path, int flags)
{
	int r = path && path[0] == '/' ? maybe_fake(path, flags) : -2;
	return r != -2 ? r : REAL(openat2_fn, __openat_2)(dirfd, path, flags);
}

API int __openat64_2(int dirfd, const char *path, int flags)
{
	int r = path && path[0] == '/' ? maybe_fake(path, flags) : -2;
	return r != -2 ? r : REAL(openat2_fn, __openat64_2)(dirfd, path, flags);
}

API int close(int fd)
{
	unsigned kind = fd_kind(fd);

	if (kind == FD_I2C) {
		pthread_mutex_lock(&sim_lock);
		atomic_store_explicit(&fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&sim_lock);
	} else if (vt_on && (kind == FD_VTIMER || vt.ntimers)) {
		/* a virtual timer, or an epoll set virtual timers are in */
		pthread_mutex_lock(&vt_lock);
		vtime_forget_fd(&vt, fd);
		if (kind == FD_VTIMER)
			atomic_store_explicit(&fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&vt_lock);
	}
	return REAL(close_fn, close)(fd);
}

static int copy_fake(int oldfd, int newfd)
{
	if (newfd < 0 || !is_fake(oldfd) || oldfd == newfd)
		return newfd;
	if (newfd >= FAKE_FD_MAX) {
		REAL(close_fn, close)(newfd);
		errno = EMFILE;
		return -1;
	}
	pthread_mutex_lock(&sim_lock);
	files[newfd] = files[oldfd];
	atomic_store_explicit(&fake_map[newfd], 1, memory_order_release);
	pthread_mutex_unlock(&sim_lock);
	return newfd;
}

API int dup(int fd);
API int dup2(int fd, int fd2);
API int dup3(int fd, int fd2, int flags);

API int dup(int fd)
{
	return copy_fake(fd, REAL(dup_fn, dup)(fd));
}

static void forget(int fd)
{
	if (is_fake(fd)) {
		pthread_mutex_lock(&sim_lock);
		atomic_store_explicit(&fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&sim_lock);
	}
}

API int dup2(int fd, int fd2)
{
	int r = REAL(dup2_fn, dup2)(fd, fd2);
	if (r >= 0 && fd != fd2)
		forget(fd2);
	return copy_fake(fd, r);
}

API int dup3(int fd, int fd2, int flags)
{
	int r = REAL(dup3_fn, dup3)(fd, fd2, flags);
	if (r >= 0)
		forget(fd2);
	return copy_fake(fd, r);
}

API int ioctl(int fd, unsigned long req, ...)
{
	va_list ap;
	va_start(ap, req);
	unsigned long arg = va_arg(ap, unsigned long);
	va_end(ap);

	if (!is_fake(fd))
		return REAL(ioctl_fn, ioctl)(fd, req, arg);
	int64_t now = bus_begin();
	pthread_mutex_lock(&sim_lock);
	long r = sim_i2c_ioctl(&bus, &files[fd], req, arg, now);
	bus_end();
	if (r < 0) {
		errno = (int)-r;
		return -1;
	}
	return (int)r;
}

API ssize_t read(int fd, void *buf, size_t n)
{
	unsigned kind = fd_kind(fd);
	if (!kind)
		return REAL(read_fn, read)(fd, buf, n);
	if (kind == FD_VTIMER)
		return vt_timer_read(fd, buf, n);
	int64_t now = bus_begin();
	pthread_mutex_lock(&sim_lock);
	ssize_t r = sim_i2c_read(&bus, &files[fd], buf, n, now);
	bus_end();
	if (r < 0) {
		errno = (int)-r;
		return -1;
	}
	return r;
}

API ssize_t write(int fd, const void *buf, size_t n)
{
	if (!is_fake(fd))
		return REAL(write_fn, write)(fd, buf, n);
	int64_t now = bus_begin();
	pthread_mutex_lock(&sim_lock);
	ssize_t r = sim_i2c_write(&bus, &files[fd], buf, n, now);
	bus_end();
	if (r < 0) {
		errno = (int)-r;
		return -1;
	}
	return r;
}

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
	pthread_mutex_lock(&sim_lock);
	int64_t len = sim_faults_stall_due(&faults, now);
	atomic_store(&stall_at, faults.next_stall);
	pthread_mutex_unlock(&sim_lock);
	if (len <= 0)
		return now;
	if (vt_on)
		return vtime_advance(&vt, len);
	real_sleep_ns(len);
	return simclock_now();
}

/* The virtual clock as the program sees it (a due stall is taken first). */
static inline int64_t vt_read(void)
{
	int64_t now = vtime_mono(&vt);

	if (__builtin_expect(now >= atomic_load_explicit(&stall_at, memory_order_relaxed), 0))
		now = take_stall(now);
	return now;
}

static int64_t bus_begin(void)
{
	if (vt_on)
		return vt_read();
	int64_t now = simclock_now();
	if (now >= atomic_load_explicit(&stall_at, memory_order_relaxed))
		now = take_stall(now);
	return now;
}

/* After a bus call (sim_lock held; released here): the transfer's time passes. */
static void bus_end(void)
{
	uint64_t bits = bus.last_bits;
	int64_t extra = bus.last_extra_ns;

	if (faults_started)
		atomic_store(&stall_at, faults.next_stall);
	pthread_mutex_unlock(&sim_lock);
	if (vt_on)
		vtime_advance(&vt, (int64_t)((double)bits * bus_bit_ns + 0.5) + extra);
	else if (extra > 0)
		real_sleep_ns(extra); /* slow transfer / timeout: the ioctl really takes longer */
}

__attribute__((constructor)) static void vt_setup(void)
{
	const char *e = getenv("IMUSIM_VIRTUAL_TIME");

	if (!e || !*e || !strcmp(e, "0"))
		return;
	if (strcmp(e, "1")) {
		snprintf(sim_error, sizeof(sim_error), "IMUSIM_VIRTUAL_TIME: must be 0 or 1, not %s",
			 e);
		fprintf(stderr, "imusim: %s\n", sim_error);
		return;
	}
	vtime_init(&vt, VTIME_DEFAULT_MONO_NS, VTIME_DEFAULT_REAL_NS);
	simclock_set_source(vt_model_now);
	vt_on = true;
	pthread_once(&sim_once, sim_init); /* the scenario sets the epoch */
}

static int64_t add_sat(int64_t a, int64_t b)
{
	return b >= VTIME_NEVER - a ? VTIME_NEVER : a + b;
}

/* ---- clocks ---- */

API int clock_gettime(clockid_t clk, struct timespec *ts)
{
	if (!vt_on || !vtime_clock_is_virtual(clk))
		return REAL(clock_gettime_fn, clock_gettime)(clk, ts);
	int64_t now = vt_read();
	*ts = vtime_ns_ts(now + (vtime_clock_ns(&vt, clk) - vtime_mono(&vt)));
	return 0;
}

API int gettimeofday(struct timeval *restrict tv, void *restrict tz)
{
	if (!vt_on)
		return REAL(gettimeofday_fn, gettimeofday)(tv, tz);
	vt_read();
	int64_t t = vtime_clock_ns(&vt, CLOCK_REALTIME);
	tv->tv_sec = (time_t)(t / 1000000000ll);
	tv->tv_usec = (suseconds_t)(t % 1000000000ll / 1000);
	if (tz)
		memset(tz, 0, sizeof(struct timezone));
	return 0;
}

API time_t time(time_t *out)
{
	if (!vt_on)
		return REAL(time_fn, time)(out);
	vt_read();
	time_t t = (time_t)(vtime_clock_ns(&vt, CLOCK_REALTIME) / 1000000000ll);
	if (out)
		*out = t;
	return t;
}

API int timespec_get(struct timespec *ts, int base)
{
	if (!vt_on || base != TIME_UTC)
		return REAL(timespec_get_fn, timespec_get)(ts, base);
	vt_read();
	*ts = vtime_ns_ts(vtime_clock_ns(&vt, CLOCK_REALTIME));
	return base;
}

/* ---- sleeps ---- */

/* Sleep of dt ns (relative) in virtual time. */
static void vt_sleep(int64_t dt)
{
	int64_t now = vt_read();
	vtime_advance_to(&vt, add_sat(now, dt));
}

API int clock_nanosleep(clockid_t clk, int flags, const struct timespec *req,
			struct timespec *rem)
{
	if (!vt_on || !vtime_clock_is_virtual(clk))
		return REAL(clock_nanosleep_fn, clock_nanosleep)(clk, flags, req, rem);
	if (!req)
		return EFAULT;
	if (req->tv_nsec < 0 || req->tv_nsec >= 1000000000l)
		return EINVAL;
	if (flags & TIMER_ABSTIME) {
		int64_t t = (int64_t)req->tv_sec * 1000000000ll + req->tv_nsec;
		vt_read();
		vtime_advance_to(&vt, vtime_to_mono(&vt, clk, t));
		return 0;
	}
	if (req->tv_sec < 0)
		return EINVAL;
	vt_sleep(vtime_ts_ns(req));
	return 0;
}

API int nanosleep(const struct timespec *req, struct timespec *rem)
{
	if (!vt_on)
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
	if (!vt_on)
		return REAL(usleep_fn, usleep)(us);
	vt_sleep((int64_t)us * 1000);
	return 0;
}

API unsigned sleep(unsigned s)
{
	if (!vt_on)
		return REAL(sleep_fn, sleep)(s);
	vt_sleep((int64_t)s * 1000000000ll);
	return 0;
}

/* ---- timerfd ---- */

API int timerfd_create(int clk, int flags)
{
	if (!vt_on || !vtime_clock_is_virtual(clk))
		return REAL(timerfd_create_fn, timerfd_create)(clk, flags);
	/* A real timerfd that is never armed: a unique fd that close/poll/epoll accept. */
	int fd = REAL(timerfd_create_fn, timerfd_create)(CLOCK_MONOTONIC, flags);
	if (fd < 0)
		return -1;
	pthread_mutex_lock(&vt_lock);
	struct vtime_timer *t = fd < FAKE_FD_MAX ? vtime_timer_add(&vt, fd, clk) : NULL;
	if (t)
		atomic_store_explicit(&fake_map[fd], FD_VTIMER, memory_order_release);
	pthread_mutex_unlock(&vt_lock);
	if (!t) {
		REAL(close_fn, close)(fd);
		errno = EMFILE; /* more than VTIME_MAX_TIMERS virtual timers */
		return -1;
	}
	return fd;
}

API int timerfd_settime(int fd, int flags, const struct itimerspec *nv, struct itimerspec *old)
{
	if (fd_kind(fd) != FD_VTIMER)
		return REAL(timerfd_settime_fn, timerfd_settime)(fd, flags, nv, old);
	if (!nv) {
		errno = EFAULT;
		return -1;
	}
	/* No stall check here: gpio_sim.c arms its timerfds with sim_lock held. */
	pthread_mutex_lock(&vt_lock);
	struct vtime_timer *t = vtime_timer_find(&vt, fd);
	int rc = t ? vtime_timer_settime(&vt, t, flags, nv, old) : -EBADF;
	pthread_mutex_unlock(&vt_lock);
	if (rc < 0) {
		errno = -rc;
		return -1;
	}
	return 0;
}

API int timerfd_gettime(int fd, struct itimerspec *cur)
{
	if (fd_kind(fd) != FD_VTIMER)
		return REAL(timerfd_gettime_fn, timerfd_gettime)(fd, cur);
	if (!cur) {
		errno = EFAULT;
		return -1;
	}
	pthread_mutex_lock(&vt_lock);
	struct vtime_timer *t = vtime_timer_find(&vt, fd);
	if (t)
		vtime_timer_gettime(&vt, t, cur);
	pthread_mutex_unlock(&vt_lock);
	if (!t) {
		errno = EBADF;
		return -1;
	}
	return 0;
}

/* read() of a virtual timerfd: the expirations, blocking (= jumping to the expiry) unless
 * O_NONBLOCK; a blocking read of a disarmed timer blocks for real, as on Linux. */
static ssize_t vt_timer_read(int fd, void *buf, size_t n)
{
	if (n < sizeof(uint64_t)) {
		errno = EINVAL;
		return -1;
	}
	for (;;) {
		pthread_mutex_lock(&vt_lock);
		struct vtime_timer *t = vtime_timer_find(&vt, fd);
		uint64_t k = t ? vtime_timer_consume(&vt, t) : 0;
		int64_t next = t ? vtime_timer_next(t) : VTIME_NEVER;
		pthread_mutex_unlock(&vt_lock);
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
		vtime_advance_to(&vt, next);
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
	int64_t now = vt_read();
	int64_t deadline = timeout_ns < 0 ? VTIME_NEVER : add_sat(now, timeout_ns);
	int r;

	for (;;) {
		int64_t next = VTIME_NEVER;
		r = w->probe(w->ctx, &next);
		now = vtime_mono(&vt);
		if (r != 0 || timeout_ns == 0 || now >= deadline)
			break;
		int64_t wake = next < deadline ? next : deadline;
		if (wake == VTIME_NEVER) {
			r = w->block(w->ctx);
			break;
		}
		vtime_advance_to(&vt, wake);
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
	struct poll_ctx *c = vctx;
	int r = poll_real(c, false);

	if (r < 0 || !c->nv)
		return r;
	pthread_mutex_lock(&vt_lock);
	for (unsigned k = 0; k < c->nv; k++) {
		struct pollfd *p = &c->fds[c->vidx[k]];
		struct vtime_timer *t = vtime_timer_find(&vt, ~p->fd);
		if (!t || !(p->events & POLLIN))
			continue;
		if (vtime_timer_pending(&vt, t)) {
			p->revents = POLLIN;
			r++;
		} else if (vtime_timer_next(t) < *next) {
			*next = vtime_timer_next(t);
		}
	}
	pthread_mutex_unlock(&vt_lock);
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
	if (!vt_on)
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
	if (!vt_on)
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
	struct select_ctx *c = vctx;
	int r = select_real(c, false);

	if (r < 0 || !c->nv)
		return r;
	pthread_mutex_lock(&vt_lock);
	for (unsigned k = 0; k < c->nv; k++) {
		struct vtime_timer *t = vtime_timer_find(&vt, c->vfd[k]);
		if (!t)
			continue;
		if (vtime_timer_pending(&vt, t)) {
			FD_SET(c->vfd[k], &c->out[0]);
			r++;
		} else if (vtime_timer_next(t) < *next) {
			*next = vtime_timer_next(t);
		}
	}
	pthread_mutex_unlock(&vt_lock);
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
	if (!vt_on || nfds < 0 || nfds > FD_SETSIZE)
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
	if (!vt_on || nfds < 0 || nfds > FD_SETSIZE)
		return REAL(pselect_fn, pselect)(nfds, rd, wr, ex, tmo, mask);
	if (tmo && !vtime_ts_valid(tmo)) {
		errno = EINVAL;
		return -1;
	}
	return vt_select(nfds, rd, wr, ex, tmo ? vtime_ts_ns(tmo) : -1, mask, true, NULL);
}

API int epoll_ctl(int epfd, int op, int fd, struct epoll_event *ev)
{
	int r = REAL(epoll_ctl_fn, epoll_ctl)(epfd, op, fd, ev);

	if (r < 0 || fd_kind(fd) != FD_VTIMER)
		return r;
	pthread_mutex_lock(&vt_lock);
	struct vtime_timer *t = vtime_timer_find(&vt, fd);
	int rc = t ? vtime_epoll_ctl(&vt, epfd, op, t, ev) : 0;
	pthread_mutex_unlock(&vt_lock);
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
	struct epoll_ctx *c = vctx;
	int r = REAL(epoll_pwait_fn, epoll_pwait)(c->epfd, c->ev, c->max, 0, c->mask);

	if (r < 0)
		return r;
	pthread_mutex_lock(&vt_lock);
	r += vtime_epoll_ready(&vt, c->epfd, c->ev + r, c->max - r, next);
	pthread_mutex_unlock(&vt_lock);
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
	if (!vt_on)
		return REAL(epoll_pwait_fn, epoll_pwait)(epfd, ev, max, timeout, NULL);
	return vt_epoll(epfd, ev, max, timeout, NULL);
}

API int epoll_pwait(int epfd, struct epoll_event *ev, int max, int timeout,
		    const sigset_t *mask)
{
	if (!vt_on)
		return REAL(epoll_pwait_fn, epoll_pwait)(epfd, ev, max, timeout, mask);
	return vt_epoll(epfd, ev, max, timeout, mask);
}
