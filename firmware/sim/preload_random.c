/*
 * preload_random.c - LD_PRELOAD interposition: deterministic getrandom() and getentropy().
 *
 * Under the preload (real or virtual time) both return bytes of one stream that is a pure
 * function of the scenario seed (`seed`, IMUSIM_SEED, `--seed`), so whatever a program draws
 * from them (imulogd's random file id) is the same on every run with the same seed, and a
 * recording stays bit-identical (docs/simulator.md "What the library interposes").
 *
 * The stream: key = sim_noise_mix64(seed XOR SIM_RANDOM_SALT); word i = sim_noise_mix64(key +
 * i), i = 0, 1, 2, ... over the process's calls in order; each call takes the next
 * ceil(n / 8) words whole and returns their first n bytes, little-endian (the rest of the last
 * word is discarded).  The word counter is in preload_state() (an atomic, so two threads get
 * disjoint words); a forked child continues from the parent's position.
 *
 * Error rule: as the libc functions: getrandom returns the byte count or -1 with errno
 * (EINVAL: an unknown flag; EFAULT: NULL buffer), at most 33554431 bytes per call as Linux;
 * getentropy returns 0, or -1 with EIO for more than 256 bytes, EFAULT for a NULL buffer.
 * Flags GRND_NONBLOCK, GRND_RANDOM and GRND_INSECURE are accepted and change nothing.
 */
#include <errno.h>
#include <stdatomic.h>
#include <stdint.h>
#include <string.h>
#include <sys/random.h>
#include <sys/types.h>

#include "noise.h"
#include "preload.h"

#ifndef GRND_INSECURE
#define GRND_INSECURE 0x0004
#endif

#define RANDOM_MAX_PER_CALL 33554431u /* Linux: INT_MAX rounded down to a page, minus 1 */

uint64_t sim_random_key(uint64_t seed)
{
	return sim_noise_mix64(seed ^ SIM_RANDOM_SALT);
}

/* Fill buf with the next n bytes of the stream. */
static void random_fill(unsigned char *buf, size_t n)
{
	struct preload_state *st = preload_state();

	sim_init_once(); /* the seed comes from the scenario and the environment */
	uint64_t words = (n + 7) / 8;
	uint64_t i = atomic_fetch_add(&st->random_next, words);
	for (size_t off = 0; off < n; off += 8, i++) {
		uint64_t w = sim_noise_mix64(st->random_key + i);
		unsigned char b[8];
		for (unsigned j = 0; j < 8; j++)
			b[j] = (unsigned char)(w >> (8 * j));
		memcpy(buf + off, b, n - off < 8 ? n - off : 8);
	}
}

API ssize_t getrandom(void *buf, size_t n, unsigned flags)
{
	if (flags & ~(unsigned)(GRND_NONBLOCK | GRND_RANDOM | GRND_INSECURE) ||
	    ((flags & GRND_INSECURE) && (flags & GRND_RANDOM))) {
		errno = EINVAL;
		return -1;
	}
	if (n > RANDOM_MAX_PER_CALL)
		n = RANDOM_MAX_PER_CALL;
	if (n && !buf) {
		errno = EFAULT;
		return -1;
	}
	random_fill(buf, n);
	return (ssize_t)n;
}

API int getentropy(void *buf, size_t n)
{
	if (n > 256) {
		errno = EIO;
		return -1;
	}
	if (n && !buf) {
		errno = EFAULT;
		return -1;
	}
	random_fill(buf, n);
	return 0;
}
