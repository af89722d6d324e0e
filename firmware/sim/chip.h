/*
 * chip.h - interface between the i2c-dev layer (i2cdev.c) and a register-level chip model.
 *
 * A model owns its register file and a register address pointer that survives between
 * transfers, as on the chip.  Time is passed in explicitly (`now`, ns on the simulator's
 * monotonic clock); models never read a clock and never call interposed functions, so unit
 * tests can #include them.
 *
 * Error rule: ack/read/write return 0 on success or a negative errno: -EREMOTEIO when the chip
 * does not acknowledge (reset window, data byte not ACKed).  A model never returns -ENXIO; that
 * is for addresses with no chip, decided by the bus.
 */
#ifndef IMUSIM_CHIP_H
#define IMUSIM_CHIP_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

struct chip;

struct chip_ops {
	const char *name;
	/* Power-on / soft reset: registers to their reset values. */
	void (*reset)(struct chip *c, int64_t now);
	/* Bring sample generation up to `now` (sets DR/OW flags, output registers). */
	void (*advance)(struct chip *c, int64_t now);
	/* Address phase: 0 if the chip ACKs its address at `now`, else -EREMOTEIO. */
	int (*ack)(struct chip *c, int64_t now);
	/* Register write: pointer := reg, then n data bytes with auto-increment (n may be 0). */
	int (*write)(struct chip *c, uint8_t reg, const uint8_t *buf, size_t n, int64_t now);
	/* Register read of n bytes from reg with auto-increment; output registers are latched
	 * at the start of the transfer, so one burst sees one sample.  Leaves c->ptr after the
	 * last byte read. */
	int (*read)(struct chip *c, uint8_t reg, uint8_t *buf, size_t n, int64_t now);
};

struct chip {
	const struct chip_ops *ops;
	uint8_t addr;  /* 7-bit bus address */
	uint8_t ptr;   /* register address pointer */
	unsigned id;   /* RNG stream id: 0 gyro, 1 accel */
};

/* Sample timing of one active run: sample k has true instant t_valid + k*period_ns. */
struct sample_clock {
	int64_t t_valid;  /* instant of sample 0 (end of the start-up time) */
	double period_ns; /* true period = nominal / (1 + ppm*1e-6) */
};

/* Number of samples produced by `now` (0 before t_valid). */
static inline uint64_t sample_clock_count(const struct sample_clock *sc, int64_t now)
{
	if (now < sc->t_valid)
		return 0;
	return (uint64_t)floor((double)(now - sc->t_valid) / sc->period_ns) + 1;
}

static inline double sample_period_ns(double odr_hz, double ppm)
{
	return 1e9 / (odr_hz * (1.0 + ppm * 1e-6));
}

#endif
