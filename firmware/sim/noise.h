/*
 * noise.h - counter-based deterministic noise and output quantisation.
 *
 * A sample's noise is a pure function of (seed, chip, axis, run, index), so it does not depend
 * on when or how often the sample is read, and the same seed gives the same values.
 */
#ifndef IMUSIM_NOISE_H
#define IMUSIM_NOISE_H

#include <stdint.h>

/* splitmix64 finaliser (Steele, Lea, Flood 2014). */
uint64_t sim_noise_mix64(uint64_t x);

/* Standard normal deviate (Box-Muller, cosine branch) for one sample/axis. */
double sim_noise_gauss(uint64_t seed, unsigned chip, unsigned axis, uint64_t run, uint64_t index);

/* The same deviate in two steps, for a caller that draws many indices of one stream:
 * sim_noise_gauss(seed, chip, axis, run, i) == sim_noise_gauss_key(sim_noise_stream_key(seed,
 * chip, axis, run), i).  axis is an 8-bit stream number (signal.c allocates them). */
uint64_t sim_noise_stream_key(uint64_t seed, unsigned chip, unsigned axis, uint64_t run);
double sim_noise_gauss_key(uint64_t key, uint64_t index);

/* Round v/lsb to the nearest integer and saturate to [lo, hi]. */
int32_t sim_noise_quantise(double v, double lsb, int32_t lo, int32_t hi);

#endif
