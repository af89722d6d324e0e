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

#endif
