/*
 * sampleclock.h - a sensor's own oscillator: the true instant of every sample of an active run.
 *
 * Each chip runs from its own clock, independent of the host clock.  Its rate, relative to the
 * nominal ODR, is off by odr_error_ppm at the start of a run (sample 0) and drifts linearly by
 * odr_drift_ppm_per_hour from there (a warm-up drift; it restarts at every activation):
 *
 *   rate(t) = ODR * (1 + 1e-6 * (ppm + drift * t))           t = time since t_valid
 *   phase(t) = integral of rate = t / P0 + c2 * t^2           P0 = 1 / (ODR (1 + ppm 1e-6))
 *
 * Sample k happens when phase(t) reaches k; its true instant is the first integer ns at or
 * after that (closed form, the stable root of the quadratic), and sample_clock_count() is its
 * exact inverse: count(now) = number of k with instant(k) <= now, so
 *   count(instant(k)) == k + 1 and count(instant(k) - 1) == k   for every k.
 * Both are O(1), pure functions of the clock parameters and their arguments, so the beat of a
 * host timer against a sensor clock is reproducible.  With a negative drift the oscillator
 * would stop after (1e6 + ppm) / |drift| hours (> 99 h with the parser's limits); samples
 * past that never happen (instant INT64_MAX, the count saturates).
 *
 * Header-only (static inline) so the models and the unit tests need no extra object.  Error
 * rule: nothing here can fail.
 */
#ifndef IMUSIM_SAMPLECLOCK_H
#define IMUSIM_SAMPLECLOCK_H

#include <math.h>
#include <stdint.h>

#include "scenario.h"

struct sample_clock {
	int64_t t_valid;        /* true instant of sample 0 (end of the start-up time), ns */
	double odr_hz;          /* nominal ODR */
	double ppm;             /* rate error at sample 0 (+ = fast) */
	double drift_ppm_per_hour;
	double period_ns;       /* true period at sample 0: P0 = 1e9 / (ODR (1 + ppm 1e-6)) */
	double c2;              /* samples per ns^2 (quadratic phase term); 0 = constant rate */
};

static inline double sample_period_ns(double odr_hz, double ppm)
{
	return 1e9 / (odr_hz * (1.0 + ppm * 1e-6));
}

/* Start a run: sample 0 is at t_valid, the rate is the nominal odr_hz with cfg's error/drift. */
static inline void sample_clock_start(struct sample_clock *sc, int64_t t_valid, double odr_hz,
				      const struct scn_chip *cfg)
{
	sc->t_valid = t_valid;
	sc->odr_hz = odr_hz;
	sc->ppm = cfg->odr_error_ppm;
	sc->drift_ppm_per_hour = cfg->sig.odr_drift_ppm_per_hour;
	sc->period_ns = sample_period_ns(odr_hz, sc->ppm);
	/* d(rate)/dt = ODR * 1e-6 * drift / 3600 s, in samples/ns^2; phase term = half of it */
	sc->c2 = 0.5 * odr_hz * 1e-9 * 1e-6 * (sc->drift_ppm_per_hour / 3.6e12);
}

/* Real solution t (ns since t_valid) of phase(t) = k; +inf if the clock never gets there. */
static inline double sample_clock_offset_ns(const struct sample_clock *sc, uint64_t k)
{
	double kd = (double)k;
	if (sc->c2 == 0.0)
		return kd * sc->period_ns;
	double r0 = 1.0 / sc->period_ns;
	double disc = r0 * r0 + 4.0 * sc->c2 * kd;
	if (disc <= 0.0)
		return INFINITY;
	/* stable form of (-r0 + sqrt(disc)) / (2 c2) */
	return 2.0 * kd / (r0 + sqrt(disc));
}

/* True instant of sample k (ns); INT64_MAX if the clock never gets there. */
static inline int64_t sample_clock_instant(const struct sample_clock *sc, uint64_t k)
{
	double t = ceil(sample_clock_offset_ns(sc, k));
	if (!(t < 9.0e18 - (double)sc->t_valid))
		return INT64_MAX;
	return sc->t_valid + (int64_t)t;
}

/* Number of samples produced by `now`: #{k : sample_clock_instant(k) <= now}. */
static inline uint64_t sample_clock_count(const struct sample_clock *sc, int64_t now)
{
	if (now < sc->t_valid)
		return 0;
	double t = (double)(now - sc->t_valid);
	double r0 = 1.0 / sc->period_ns;
	if (sc->c2 < 0.0 && t > -r0 / (2.0 * sc->c2))
		t = -r0 / (2.0 * sc->c2); /* the phase stops growing where the rate reaches 0 */
	double phase = sc->c2 == 0.0 ? t / sc->period_ns : t * (r0 + sc->c2 * t);
	uint64_t n = phase < 0.0 ? 1 : (uint64_t)floor(phase) + 1;
	/* the estimate is within one of the answer; make it exact against the instants */
	while (n > 0 && sample_clock_instant(sc, n - 1) > now)
		n--;
	while (sample_clock_instant(sc, n) <= now && sample_clock_instant(sc, n) != INT64_MAX)
		n++;
	return n;
}

#endif
