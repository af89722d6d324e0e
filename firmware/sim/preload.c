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
 * Virtual time, bus time and host stalls are in preload_time.c; what the two files share is
 * declared in preload.h (with the library's error and locking rules).  Scripted faults
 * (faults.c) are asked at every bus transfer.
 *
 * The library's global state is all in this file, in the "simulator state" block below (plus
 * the clock source in simclock.c and the truth registry in truth.c): it is inherent to an
 * LD_PRELOAD library, which has no other place to keep it.  What preload_time.c shares of it
 * is one struct preload_state behind preload_state() (preload.h).
 */
#undef _FORTIFY_SOURCE

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "faults.h"
#include "fxas_model.h"
#include "gpio_sim.h"
#include "i2cdev.h"
#include "mma_model.h"
#include "preload.h"
#include "scenario.h"
#include "simclock.h"
#include "truth.h"
#include "vtime.h"


/* ---- real functions ------------------------------------------------------------------- */

typedef int (*open_fn)(const char *, int, ...);
typedef int (*openat_fn)(int, const char *, int, ...);
typedef int (*open2_fn)(const char *, int);
typedef int (*openat2_fn)(int, const char *, int);
typedef int (*ioctl_fn)(int, unsigned long, ...);
typedef ssize_t (*write_fn)(int, const void *, size_t);
typedef int (*dup_fn)(int);
typedef int (*dup2_fn)(int, int);
typedef int (*dup3_fn)(int, int, int);

void *real(const char *name, void **slot)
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

/* ---- simulator state ------------------------------------------------------------------ */
/* `state` is shared with preload_time.c through preload_state() (preload.h, which states the
 * locking rule); the rest is this file's own. */

static struct preload_state state = {
	.sim_lock = PTHREAD_MUTEX_INITIALIZER,
	.faults = { .next_event = FAULTS_NEVER, .next_stall = FAULTS_NEVER },
	.stall_at = FAULTS_NEVER,
	.vt_once = PTHREAD_ONCE_INIT,
	.vt_lock = PTHREAD_MUTEX_INITIALIZER,
	.bus_bit_ns = 2500.0,
};
static pthread_once_t sim_once = PTHREAD_ONCE_INIT;
static struct scenario scn;
static struct fxas gyro;
static struct mma accel;
static int trace_fd = -1;
static char bus_path[32];
static struct sim_shared shared; /* what gpio_sim.c sees of the above (sim_shared()) */
static struct i2cdev_file files[FAKE_FD_MAX]; /* the i2c-dev file state of each FD_I2C fd */

struct preload_state *preload_state(void)
{
	return &state;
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
	state.faults.adapter_timeout_ns = state.bus.timeout_ns;
	return sim_faults_transfer(&state.faults, c, now, extra_ns);
}

static void sim_setup(void)
{
	const char *path = getenv("IMUSIM_SCENARIO");
	const char *e;
	int64_t now;

	vt_configure(); /* normally done already by the constructor */
	scenario_defaults(&scn);
	if (path && *path && scenario_load(&scn, path, state.error, sizeof(state.error)))
		goto bad;
	e = getenv("IMUSIM_SEED");
	if (e && *e && scenario_parse_seed(e, &scn.seed)) {
		snprintf(state.error, sizeof(state.error), "IMUSIM_SEED: not an unsigned integer: %s", e);
		goto bad;
	}
	e = getenv("IMUSIM_BUS");
	if (e && *e && scenario_parse_bus(e, &scn.bus)) {
		snprintf(state.error, sizeof(state.error), "IMUSIM_BUS: not a bus number: %s", e);
		goto bad;
	}
	snprintf(bus_path, sizeof(bus_path), "/dev/i2c-%d", scn.bus);
	if (state.vt_on)
		vtime_init(&state.vt, scn.vtime.monotonic_start_ns, scn.vtime.start_time_ns);
	state.bus_bit_ns = 1e9 / scn.vtime.bus_speed_hz;
	now = simclock_now();
	sim_truth_set_scenario(&scn);
	sim_i2c_bus_init(&state.bus);
	state.bus.fault = fault_hook;
	shared = (struct sim_shared){ .lock = &state.sim_lock, .scn = &scn };
	if (scn.gyro.present) {
		sim_fxas_init(&gyro, &scn.gyro, scn.seed, now);
		sim_i2c_bus_add(&state.bus, &gyro.chip);
		shared.gyro = &gyro.chip;
	}
	if (scn.accel.present) {
		sim_mma_init(&accel, &scn.accel, scn.seed, now);
		sim_i2c_bus_add(&state.bus, &accel.chip);
		shared.accel = &accel.chip;
	}
	e = getenv("IMUSIM_TRACE");
	if (e && *e) {
		trace_fd = REAL(open_fn, open)(e, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
		if (trace_fd < 0) {
			snprintf(state.error, sizeof(state.error), "IMUSIM_TRACE: cannot open %s: %s", e,
				 strerror(errno));
			goto bad;
		}
		state.bus.trace = trace_cb;
	}
	return;
bad:
	fprintf(stderr, "imusim: %s\n", state.error);
}

/* The simulator from the scenario and the environment; the getrandom stream from the seed
 * even when the setup failed (then the seed as far as it was read). */
static void sim_init(void)
{
	sim_truth_cpu_enter();
	sim_setup();
	state.random_key = sim_random_key(scn.seed);
	sim_truth_cpu_leave();
}

/* Set the simulator up once (sim_init), on first use; also called by the virtual-time
 * constructor in preload_time.c, as the scenario sets the epoch. */
void sim_init_once(void)
{
	pthread_once(&sim_once, sim_init);
}

const struct sim_shared *sim_shared(void)
{
	sim_init_once();
	return state.error[0] ? NULL : &shared;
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
	sim_init_once();
	if (state.error[0])
		return -2;
	return strcmp(path, bus_path) ? -1 : 1;
}

static void faults_at_exit(void)
{
	sim_truth_cpu_enter();
	pthread_mutex_lock(&state.sim_lock);
	sim_faults_finish(&state.faults, simclock_now());
	pthread_mutex_unlock(&state.sim_lock);
	sim_truth_cpu_leave();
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
	pthread_mutex_lock(&state.sim_lock);
	if (!state.faults_started) {
		/* The origin of the faults' `at`: the first open of the bus. */
		state.faults_started = true;
		sim_faults_init(&state.faults, &scn, simclock_now(), scn.gyro.present ? &gyro.chip : NULL,
				scn.accel.present ? &accel.chip : NULL);
		if (scn.nfaults)
			atexit(faults_at_exit); /* runs before the truth file's destructor */
		atomic_store(&state.stall_at, state.faults.next_stall);
	}
	sim_i2c_file_init(&files[fd]);
	atomic_store_explicit(&state.fake_map[fd], FD_I2C, memory_order_release);
	pthread_mutex_unlock(&state.sim_lock);
	return fd;
}

/* Returns -2 when the path is not ours (caller passes it on), else the open() result. */
static int maybe_fake(const char *path, int flags)
{
	int fd;

	switch (classify(path)) {
	case 1:
		sim_truth_cpu_enter();
		fd = fake_open(flags);
		sim_truth_cpu_leave();
		return fd;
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

/* Every bus call (ioctl, read, write of a bus fd) is one CPU bracket of the simulator
 * (truth.h), from bus_begin() to bus_unlock(); the transfer's time (bus_end) is outside it: in
 * real time the caller sleeps for it, as a kernel I2C adapter driver blocks the caller until
 * the transfer completes, and that wait is the program's cost, not the simulator's. */

/* End of a bus call that returned ok or not (sim_lock held by the caller, released here):
 * the transfer counted in the truth record, the mirror of the next stall, and what the
 * transfer cost, for bus_end() to let pass without the lock. */
static struct bus_cost bus_unlock(bool ok)
{
	struct bus_cost cost = { state.bus.last_bits, state.bus.last_extra_ns };

	if (state.bus.last_transfer)
		sim_truth_transfer(state.bus.last_chips, ok);
	if (state.faults_started)
		atomic_store(&state.stall_at, state.faults.next_stall);
	pthread_mutex_unlock(&state.sim_lock);
	return cost;
}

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
		pthread_mutex_lock(&state.sim_lock);
		atomic_store_explicit(&state.fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&state.sim_lock);
	} else if (state.vt_on && (kind == FD_VTIMER || state.vt.ntimers)) {
		/* a virtual timer, or an epoll set virtual timers are in */
		pthread_mutex_lock(&state.vt_lock);
		vtime_forget_fd(&state.vt, fd);
		if (kind == FD_VTIMER)
			atomic_store_explicit(&state.fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&state.vt_lock);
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
	pthread_mutex_lock(&state.sim_lock);
	files[newfd] = files[oldfd];
	atomic_store_explicit(&state.fake_map[newfd], 1, memory_order_release);
	pthread_mutex_unlock(&state.sim_lock);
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
		pthread_mutex_lock(&state.sim_lock);
		atomic_store_explicit(&state.fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&state.sim_lock);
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
	sim_truth_cpu_enter();
	int64_t now = bus_begin();
	pthread_mutex_lock(&state.sim_lock);
	long r = sim_i2c_ioctl(&state.bus, &files[fd], req, arg, now);
	struct bus_cost cost = bus_unlock(r >= 0);
	sim_truth_cpu_leave();
	bus_end(cost);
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
	sim_truth_cpu_enter();
	int64_t now = bus_begin();
	pthread_mutex_lock(&state.sim_lock);
	ssize_t r = sim_i2c_read(&state.bus, &files[fd], buf, n, now);
	struct bus_cost cost = bus_unlock(r >= 0);
	sim_truth_cpu_leave();
	bus_end(cost);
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
	sim_truth_cpu_enter();
	int64_t now = bus_begin();
	pthread_mutex_lock(&state.sim_lock);
	ssize_t r = sim_i2c_write(&state.bus, &files[fd], buf, n, now);
	struct bus_cost cost = bus_unlock(r >= 0);
	sim_truth_cpu_leave();
	bus_end(cost);
	if (r < 0) {
		errno = (int)-r;
		return -1;
	}
	return r;
}
