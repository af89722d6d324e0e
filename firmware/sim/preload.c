/*
 * preload.c - LD_PRELOAD interposition: makes /dev/i2c-N exist for an unmodified program.
 *
 * open/open64/openat/openat64/__open_2/__open64_2/__openat_2/__openat64_2 of the configured
 * bus path (/dev/i2c-N, N from the scenario, IMUSIM_BUS, default 1) return a real kernel fd
 * opened on /dev/null, recorded in a table fd -> i2c-dev file state; any other /dev/i2c-M gives
 * ENOENT, as if absent.  ioctl/read/write/close/dup* on a recorded fd go to the simulated bus
 * (i2cdev.c); every other call passes to the next definition found with dlsym(RTLD_NEXT).
 * One mutex serialises the table, the models and the trace.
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

#include "fxas_model.h"
#include "i2cdev.h"
#include "mma_model.h"
#include "scenario.h"
#include "simclock.h"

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

static _Atomic unsigned char fake_map[FAKE_FD_MAX];
static struct i2cdev_file files[FAKE_FD_MAX];

static bool is_fake(int fd)
{
	return fd >= 0 && fd < FAKE_FD_MAX &&
	       atomic_load_explicit(&fake_map[fd], memory_order_acquire);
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

static void sim_init(void)
{
	const char *path = getenv("IMUSIM_SCENARIO");
	const char *e;
	int64_t now = simclock_now();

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
	sim_i2c_bus_init(&bus);
	if (scn.gyro.present) {
		sim_fxas_init(&gyro, &scn.gyro, scn.seed, now);
		sim_i2c_bus_add(&bus, &gyro.chip);
	}
	if (scn.accel.present) {
		sim_mma_init(&accel, &scn.accel, scn.seed, now);
		sim_i2c_bus_add(&bus, &accel.chip);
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
	sim_i2c_file_init(&files[fd]);
	atomic_store_explicit(&fake_map[fd], 1, memory_order_release);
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
	if (is_fake(fd)) {
		pthread_mutex_lock(&sim_lock);
		atomic_store_explicit(&fake_map[fd], 0, memory_order_release);
		pthread_mutex_unlock(&sim_lock);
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
	pthread_mutex_lock(&sim_lock);
	long r = sim_i2c_ioctl(&bus, &files[fd], req, arg, simclock_now());
	pthread_mutex_unlock(&sim_lock);
	if (r < 0) {
		errno = (int)-r;
		return -1;
	}
	return (int)r;
}

API ssize_t read(int fd, void *buf, size_t n)
{
	if (!is_fake(fd))
		return REAL(read_fn, read)(fd, buf, n);
	pthread_mutex_lock(&sim_lock);
	ssize_t r = sim_i2c_read(&bus, &files[fd], buf, n, simclock_now());
	pthread_mutex_unlock(&sim_lock);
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
	pthread_mutex_lock(&sim_lock);
	ssize_t r = sim_i2c_write(&bus, &files[fd], buf, n, simclock_now());
	pthread_mutex_unlock(&sim_lock);
	if (r < 0) {
		errno = (int)-r;
		return -1;
	}
	return r;
}
