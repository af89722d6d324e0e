/*
 * preload.h - internal interface between the two files of the LD_PRELOAD interposition layer
 * (not an API; nothing here is exported from libimusim.so):
 *
 *   preload.c       simulator state, its one-time init (sim_init, sim_shared()), the fd table,
 *                   the real-function lookup, and the i2c-dev file interposition
 *                   (open*, close, dup*, ioctl, read, write), trace and fault hooks;
 *   preload_time.c  virtual time (clocks, sleeps, timerfd_*, poll, ppoll, select, pselect,
 *                   epoll_*), and bus time / host stalls (bus_begin, bus_end).
 *   preload_random.c  deterministic getrandom, getentropy (a stream of the scenario seed).
 *
 * This header declares exactly what the two share: the real-function lookup, one struct of
 * shared state behind one accessor, preload_state(), and the bus-time hooks.  The struct is
 * defined in preload.c, the one place the library's global state is kept (plus the clock
 * source in simclock.c and the truth registry in truth.c): it is inherent to an LD_PRELOAD
 * library, which has no other place to keep it.  All of it has hidden visibility; only the
 * interposed functions (marked API) are exported.
 *
 * Error rule: an interposed function fails as the libc function it replaces does (-1 with
 * errno set, or the error number itself for clock_nanosleep); the sim_* layers below
 * (i2cdev.c, faults.c, vtime.c) return a negative errno, which the interposer turns into
 * errno.  A libc function that dlsym(RTLD_NEXT) cannot find aborts (real()).  A bad scenario
 * or environment is reported once on stderr and left in preload_state()->error; opens of the
 * bus then fail with EINVAL and sim_shared() returns NULL.
 *
 * Locking rule: sim_lock serialises the fd table's i2c-dev entries (files[], FD_I2C marks),
 * the chip models, the bus, the faults and the trace; vt_lock guards the virtual timers (the
 * timer table of vt, FD_VTIMER marks).  The order is sim_lock before vt_lock (gpio_sim.c arms
 * its timerfds with sim_lock held), so nothing that may take sim_lock (a stall check) runs
 * with vt_lock held, and no sleep or wait blocks for real with either lock held.  A function
 * that takes a lock releases it itself, in the same file.  Read without a lock: fake_map
 * (acquire loads in fd_kind(); stores are release, under the lock of the kind), the virtual
 * clock itself (atomic in vtime.c), stall_at (atomic mirror of faults.next_stall), and vt_on
 * (set once in the constructor, before main and any thread).
 */
#ifndef IMUSIM_PRELOAD_H
#define IMUSIM_PRELOAD_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <sys/types.h>

#include "faults.h"
#include "i2cdev.h"
#include "scenario.h"
#include "vtime.h"

#define API __attribute__((visibility("default")))    /* an interposed libc symbol */
#define PRELOAD_HIDDEN __attribute__((visibility("hidden")))
#define FAKE_FD_MAX 65536

/* ---- real functions (preload.c) ------------------------------------------------------- */

typedef int (*close_fn)(int);
typedef ssize_t (*read_fn)(int, void *, size_t);

/* The next definition of name (dlsym(RTLD_NEXT)), cached in *slot; aborts if there is none. */
PRELOAD_HIDDEN void *real(const char *name, void **slot);
#define REAL(type, name) \
	({ static void *slot_; (type)real(#name, &slot_); })

/* ---- the shared simulator state (defined in preload.c) -------------------------------- */

/* What an fd is: FD_I2C = our bus, FD_VTIMER = a virtual timerfd, 0 = not ours. */
enum { FD_I2C = 1, FD_VTIMER = 2 };

struct preload_state {
	pthread_mutex_t sim_lock;          /* see the locking rule above */
	char error[SCN_ERR_MAX];           /* non-empty: setup failed (message) */
	struct i2cdev_bus bus;             /* under sim_lock */
	/* Faults: scheduled at the first open of the bus (the origin of `at`); under sim_lock. */
	struct sim_faults faults;
	bool faults_started;
	_Atomic int64_t stall_at;          /* faults.next_stall, readable without sim_lock */
	_Atomic unsigned char fake_map[FAKE_FD_MAX]; /* fd -> FD_I2C, FD_VTIMER or 0 */
	/* Virtual time: on/off is decided in the constructor, before main and before any
	 * thread. */
	pthread_once_t vt_once;            /* vt_configure() */
	bool vt_on;
	struct vtime vt;                   /* its timers are guarded by vt_lock */
	pthread_mutex_t vt_lock;
	double bus_bit_ns;                 /* 1e9 / bus_speed_hz */
	/* getrandom/getentropy stream (preload_random.c): key from the seed, set by sim_init;
	 * the next word's index. */
	uint64_t random_key;
	_Atomic uint64_t random_next;
};

/* The library's one shared state (a static object of preload.c; never NULL). */
PRELOAD_HIDDEN struct preload_state *preload_state(void);

/* The one-time init of the state from the scenario and environment (sim_init). */
PRELOAD_HIDDEN void sim_init_once(void);

static inline unsigned fd_kind(int fd)
{
	return fd >= 0 && fd < FAKE_FD_MAX
		       ? atomic_load_explicit(&preload_state()->fake_map[fd], memory_order_acquire)
		       : 0;
}

/* ---- virtual time, bus time and host stalls, virtual timerfd reads (preload_time.c) --- */

/* Once: virtual time on or off from IMUSIM_VIRTUAL_TIME (the constructor and sim_init call
 * it, so vt_on is known whichever comes first): on = the clocks start at their defaults and
 * the models read the virtual clock; a bad value is reported and left in error. */
PRELOAD_HIDDEN void vt_configure(void);

/* What a bus transfer cost: its SCL clocks and the extra time of the fault hook. */
struct bus_cost {
	uint64_t bits;
	int64_t extra_ns;
};

/* Before a bus call: take a due host stall; returns the simulator time of the transfer.
 * Called without sim_lock; the caller then takes sim_lock. */
PRELOAD_HIDDEN int64_t bus_begin(void);
/* After a bus call, with sim_lock released and outside the simulator's CPU bracket: the
 * transfer's time (bits at the bus speed, plus a fault's extra) passes: virtual time advances,
 * real time is slept (the caller blocks, as with a kernel adapter driver). */
PRELOAD_HIDDEN void bus_end(struct bus_cost cost);
/* read() of an fd whose kind is FD_VTIMER. */
PRELOAD_HIDDEN ssize_t vt_timer_read(int fd, void *buf, size_t n);

/* ---- getrandom / getentropy (preload_random.c) ---------------------------------------- */

#define SIM_RANDOM_SALT 0x52414E444F4D2121ull /* "RANDOM!!" */

/* The stream key of a scenario seed: sim_noise_mix64(seed ^ SIM_RANDOM_SALT). */
PRELOAD_HIDDEN uint64_t sim_random_key(uint64_t seed);

#endif
