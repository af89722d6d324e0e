/* dither.h - the deadline dither of the timer-driven loops (timer-mode polls, FIFO timer drains).
 *
 * A loop that wakes every P on the host's clock meets a chip's samples at a phase that moves
 * only at the beat of the two clocks: with a slow beat, at nearly one phase for minutes. Moving
 * the n-th deadline by dither_offset_ns(n, width) makes the wake-ups meet every phase within a
 * few dozen deadlines, whatever the beat. The offsets are (frac(n·g) − ½)·width with
 * g = (√5 − 1)/2, the golden-ratio (Weyl) sequence: the most evenly spread sequence on a circle
 * (three-distance theorem), so N consecutive offsets leave no hole wider than about 2.6/N of
 * the window. Consecutive offsets differ by +g·width or −(1 − g)·width (±1 ns of rounding), so
 * the interval between two dithered deadlines P apart is (1 − (1 − g)·w/P)·P or (1 + g·w/P)·P.
 *
 * The sequence is a pure function of n: the caller's own deadline counter is its only state, so
 * a run's deadlines are the same every run (no hidden state, no random source).
 *
 * Error rule: cannot fail.
 */
#ifndef IMULOG_DITHER_H
#define IMULOG_DITHER_H

#include <stdint.h>

/* g = (√5 − 1)/2, the step of the sequence (fraction of the window). */
#define DITHER_GOLDEN 0.6180339887498949

/* Offset of the n-th deadline, ns: round((frac(n·g) − ½)·width_ns), in [−width/2, width/2]. */
int64_t dither_offset_ns(uint64_t n, double width_ns);

/* The same sequence with a seeded random walk of its phase: the n-th offset is
 * round((frac(n·g + w_n) − ½)·width), w_0 = 0, w_{n+1} = w_n + step·(r_n − ½), r_n uniform in
 * [0, 1) from a xorshift64* generator (Marsaglia 2003; Vigna 2016) seeded by the caller.
 * A plain rotation can lock onto a chip's clock: when the deadlines' beat against the chip's
 * samples is close to a multiple of g (chips 0.79 % slow, 1.84 % fast or 4.6 % slow polled at
 * 2 × ODR), the phases stay on a lattice and leave holes for minutes. The walk breaks any such
 * lattice within a few dozen deadlines; consecutive offsets differ by +[g − step/2, g + step/2)
 * or −(1 − g ± step/2) of the window. All state is in the struct: the same seed gives the same
 * offsets. */
struct dither_walk {
	uint64_t rng;  /* xorshift64* state, never 0 */
	uint64_t n;    /* offsets drawn */
	double phase;  /* w_n mod 1 */
	double step;   /* width of the walk's steps, fraction of the window */
};

void dither_walk_init(struct dither_walk *d, uint64_t seed, double step);

/* The next offset, ns, in [−width/2, width/2]. */
int64_t dither_walk_next_ns(struct dither_walk *d, double width_ns);

/* The largest increase from one offset to the next, fraction of the window: g + step/2. */
double dither_walk_max_rise(double step);

#endif
