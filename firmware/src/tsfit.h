/* tsfit.h - an online model of one chip's sample instants: t(k) = t_ref + P·(k − k_ref), fitted
 * by least squares to the last TSFIT_WINDOW observations (k, t) of "sample k happened at t".
 *
 * Neither chip stamps its samples, and its oscillator differs from the nominal ODR by up to a few
 * thousand ppm and drifts with temperature; the daemon observes instants of known samples
 * (a watermark edge is the instant of a known sample; a timer drain brackets the last sample
 * before it) and reconstructs every sample's instant from the fit. Fitted in centred
 * coordinates from int64 differences, so 3 h at 800 Hz (k ≈ 8.6e6, t ≈ 1e13 ns) loses nothing
 * to float precision. An observation far off the current fit (a late stamp after a scheduling
 * stall) is rejected once the fit is established.
 *
 * Cost: O(1) per observation. The fit is made from running sums of the observations'
 * differences from a base observation (int64 sums of dk and dt; double sums of dk², dk·dt and
 * dt², whose terms are exact below 2^53), updated as observations enter and leave the window;
 * the base moves to the newest observation and the sums are recomputed every TSFIT_WINDOW
 * observations, so the differences stay within about one window's span and the rounding of
 * removed terms cannot accumulate.
 *
 * Error rule: cannot fail.
 */
#ifndef IMULOG_TSFIT_H
#define IMULOG_TSFIT_H

#include <stdbool.h>
#include <stdint.h>

#define TSFIT_WINDOW 256

struct tsfit {
	double nominal_period_ns;
	int64_t k[TSFIT_WINDOW];
	int64_t t[TSFIT_WINDOW];
	unsigned int n, head;     /* observations held, index of the oldest */
	/* Running sums over the window of dk = k − base_k, dt = t − base_t. */
	int64_t base_k, base_t;
	int64_t s_k, s_t;
	double s_kk, s_kt, s_tt;
	unsigned int since_rebase; /* observations added since the base moved */
	/* The fit. */
	int64_t k_ref, t_ref;     /* centroid (rounded) of the observations */
	double dt_ref;            /* t at k_ref minus t_ref, ns (the centroid's fraction) */
	double period_ns;         /* fitted P */
	double rms_ns;            /* residual RMS */
	unsigned int rejected;    /* observations rejected as outliers */
};

void tsfit_reset(struct tsfit *f, double nominal_period_ns);
/* Add "sample k happened at t_ns"; returns false if it was rejected as an outlier. */
bool tsfit_add(struct tsfit *f, int64_t k, int64_t t_ns);
/* The modelled instant of sample k (the nominal period until two observations exist). */
int64_t tsfit_at(const struct tsfit *f, int64_t k);
/* The highest k with tsfit_at(k) <= t_ns. */
int64_t tsfit_index_at(const struct tsfit *f, int64_t t_ns);
static inline bool tsfit_empty(const struct tsfit *f)
{
	return f->n == 0;
}

#endif
