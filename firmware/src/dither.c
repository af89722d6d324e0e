/* dither.c - the golden-ratio deadline dither (see dither.h). */
#include "dither.h"

#include <math.h>

/* (u − ½)·width, rounded to whole ns; u in [0, 1). */
static int64_t window_ns(double u, double width_ns)
{
	return llround((u - 0.5) * width_ns);
}

int64_t dither_offset_ns(uint64_t n, double width_ns)
{
	return window_ns(fmod((double)n * DITHER_GOLDEN, 1.0), width_ns);
}

void dither_walk_init(struct dither_walk *d, uint64_t seed, double step)
{
	/* xorshift64* must not start at 0; any other seed is a distinct stream */
	*d = (struct dither_walk){ .rng = seed ? seed : 0x9E3779B97F4A7C15ull, .step = step };
}

/* Uniform in [0, 1): the top 53 bits of xorshift64*. */
static double next_uniform(struct dither_walk *d)
{
	d->rng ^= d->rng >> 12;
	d->rng ^= d->rng << 25;
	d->rng ^= d->rng >> 27;
	return (double)((d->rng * 0x2545F4914F6CDD1Dull) >> 11) * 0x1.0p-53;
}

int64_t dither_walk_next_ns(struct dither_walk *d, double width_ns)
{
	double u = fmod((double)d->n * DITHER_GOLDEN, 1.0) + d->phase;

	u -= floor(u);
	d->n++;
	d->phase += d->step * (next_uniform(d) - 0.5);
	d->phase -= floor(d->phase);
	return window_ns(u, width_ns);
}

double dither_walk_max_rise(double step)
{
	return DITHER_GOLDEN + step / 2;
}
