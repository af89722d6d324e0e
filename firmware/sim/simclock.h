/*
 * simclock.h - the simulator's notion of "now" (ns).
 *
 * Every transaction reads the time through one function pointer.  Its default is the REAL
 * CLOCK_MONOTONIC, through the libc clock_gettime found with dlsym(RTLD_NEXT), so that the
 * library's own interposed clock_gettime does not loop back.  In virtual time preload.c sets
 * the source to the virtual monotonic clock (vtime.h) before any model is created.
 */
#ifndef IMUSIM_SIMCLOCK_H
#define IMUSIM_SIMCLOCK_H

#include <stdint.h>

typedef int64_t (*simclock_fn)(void);

/* Current simulator time in ns. */
int64_t simclock_now(void);
/* Replace the time source (NULL restores the real monotonic clock). */
void simclock_set_source(simclock_fn fn);
/* The real CLOCK_MONOTONIC in ns. */
int64_t simclock_real_monotonic(void);

#endif
