/*
 * simclock.c - time source for the models (real CLOCK_MONOTONIC unless replaced).
 */
#include "simclock.h"

#include <dlfcn.h>
#include <stdatomic.h>
#include <time.h>

typedef int (*clock_gettime_fn)(clockid_t, struct timespec *);

static _Atomic(simclock_fn) source;

int64_t simclock_real_monotonic(void)
{
	static _Atomic(clock_gettime_fn) real;
	clock_gettime_fn fn = atomic_load(&real);
	struct timespec ts;

	if (!fn) {
		fn = (clock_gettime_fn)dlsym(RTLD_NEXT, "clock_gettime");
		if (!fn)
			fn = clock_gettime;
		atomic_store(&real, fn);
	}
	fn(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000ll + ts.tv_nsec;
}

int64_t simclock_now(void)
{
	simclock_fn fn = atomic_load(&source);
	return fn ? fn() : simclock_real_monotonic();
}

void simclock_set_source(simclock_fn fn)
{
	atomic_store(&source, fn);
}
