/*
 * signal.h - the true value of every sample a chip produces (docs/simulator.md "Noise model").
 *
 * Per axis, in output units (gyro deg/s, accel g), sample k of active run `run`:
 *
 *   v_k = bias + tempco (T(t_k) - 25) + gravity                      (accel: gravity)
 *       + N sqrt(ODR) s z_k                       white noise, s = noise_scale (chip mode)
 *       + B f_k                                   flicker: sum of Gauss-Markov processes
 *       + K sqrt(1/ODR) sum_{i<k} w_i             rate random walk
 *       + R k / ODR                               rate ramp
 *       + A sin(2 pi f t_k) + motion(t_k)         vibration, non-static base
 *
 * t_k is the true instant of sample k (from the run's sample clock) relative to the chip's
 * power-on (sim_signal_set_origin); T(t) is the temperature profile.  The models quantise.
 *
 * Determinism: every random number is a counter-based deviate of (seed, chip, stream, run,
 * index) (noise.h).  The stateful terms (flicker, random walk) are stepped through every
 * intermediate sample, so a sample's value never depends on which samples were asked for
 * before it, nor when.  k must not decrease within a run (if it does, the run's state is
 * rebuilt from sample 0: still correct, only slower).  A term whose value is 0 costs nothing.
 *
 * Error rule: sim_signal_init returns 0, or -1 for a configuration the parser would reject
 * (bad flicker band); nothing else can fail.
 */
#ifndef IMUSIM_SIGNAL_H
#define IMUSIM_SIGNAL_H

#include <stdbool.h>
#include <stdint.h>

#include "sampleclock.h"
#include "scenario.h"

#define SIM_FLK_MAX 24 /* flicker components per axis (2 per decade, band/30 .. band*10) */

/* One first-order Gauss-Markov component, simulated at knots every `stride` samples and
 * linearly interpolated between them. */
struct sim_gm {
	uint64_t stride;  /* samples between knots */
	uint64_t j;       /* knot index of x0 (knot j is sample j*stride) */
	double x0, x1;    /* values at knots j and j+1 */
	double a, q;      /* knot recursion x' = a x + q w */
	uint64_t key;     /* RNG stream key of this component in this run */
};

struct sim_signal {
	struct scn_chip cfg;
	uint64_t seed;
	unsigned chip_id;
	int64_t t_origin;              /* power-on instant: t = 0 of the temperature, motion */
	/* flicker bank design: component correlation times and sigma per unit B */
	unsigned nflk;
	double flk_tau_s[SIM_FLK_MAX];
	double flk_sigma_per_b;
	bool any_flk, any_rrw, any_ramp, any_temp, any_time;
	/* the current run */
	bool in_run;
	uint64_t run;
	double run_odr;
	uint64_t last_k;               /* highest k asked for in this run */
	bool have_clock;               /* clk belongs to `run` */
	struct sample_clock clk;
	uint64_t rrw_k;                /* rrw[] holds the random walk at sample rrw_k */
	double rrw[3];
	uint64_t white_key[3], rrw_key[3]; /* RNG stream keys of this run */
	struct sim_gm flk[3][SIM_FLK_MAX];
};

/* Configure from a chip section.  chip_id selects the RNG streams (0 gyro, 1 accel). */
int sim_signal_init(struct sim_signal *s, const struct scn_chip *cfg, uint64_t seed,
		    unsigned chip_id);
/* The chip's power-on instant (ns): t = 0 of the temperature profile, vibration and motion.
 * Default 0. */
void sim_signal_set_origin(struct sim_signal *s, int64_t t0_ns);
/* The sample clock of run `run` (copied), for the true instants t_k.  Without it, samples of a
 * run are taken as t_k = origin + k / ODR. */
void sim_signal_set_clock(struct sim_signal *s, uint64_t run, const struct sample_clock *sc);

/* True value of sample k of run `run` (see above).  odr_hz: the run's nominal ODR;
 * noise_scale multiplies the white-noise term only (MMA oversampling/LNOISE factor). */
void sim_signal_value(struct sim_signal *s, uint64_t run, uint64_t k, double odr_hz,
		      double noise_scale, double out[3]);

/* Temperature (degC) at instant t_ns: T0 + ramp (t - origin) + A sin(2 pi (t - origin) / P). */
double sim_signal_temperature_c(const struct sim_signal *s, int64_t t_ns);

/* Theoretical AVAR of the flicker bank at tau (s) for B = 1, in the continuous-time limit;
 * used by the truth file and the tests to state the ripple. */
double sim_signal_flicker_avar(const struct sim_signal *s, double tau_s);

#endif
