/*
 * noise.c - counter-based RNG (splitmix64 hashing + Box-Muller) and quantisation.
 */
#include "noise.h"

#include <math.h>

uint64_t sim_noise_mix64(uint64_t x)
{
	x += 0x9E3779B97F4A7C15ull;
	x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
	x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
	return x ^ (x >> 31);
}

uint64_t sim_noise_stream_key(uint64_t seed, unsigned chip, unsigned axis, uint64_t run)
{
	uint64_t h = sim_noise_mix64(seed);
	h = sim_noise_mix64(h ^ ((uint64_t)chip << 8 | axis));
	return sim_noise_mix64(h ^ run);
}

double sim_noise_gauss_key(uint64_t key, uint64_t index)
{
	uint64_t h = sim_noise_mix64(key ^ index);
	uint64_t h2 = sim_noise_mix64(h ^ 0xD1B54A32D192ED03ull);
	/* u1 in (0, 1], u2 in [0, 1) with 53-bit resolution */
	double u1 = (double)((h >> 11) + 1) * 0x1.0p-53;
	double u2 = (double)(h2 >> 11) * 0x1.0p-53;
	return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

double sim_noise_gauss(uint64_t seed, unsigned chip, unsigned axis, uint64_t run, uint64_t index)
{
	return sim_noise_gauss_key(sim_noise_stream_key(seed, chip, axis, run), index);
}

int32_t sim_noise_quantise(double v, double lsb, int32_t lo, int32_t hi)
{
	double q = nearbyint(v / lsb);
	if (q < lo)
		return lo;
	if (q > hi)
		return hi;
	return (int32_t)q;
}
