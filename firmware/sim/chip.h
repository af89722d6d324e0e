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
 * is for addresses with no chip, decided by the bus.  The other ops cannot fail.
 *
 * INT pins.  A model computes the electrical level of its INT1/INT2 pins (after IPOL; an
 * open-drain output that is not driven reads 1 through the board's pull-up, so with a pull-up
 * PP_OD never changes the level).  Both chips' sources used here are level sources: a pin,
 * once asserted, stays asserted until bus traffic clears the source.  Whenever a pin's level
 * changes the model calls c->int_cb (if set) with the true instant of the change: the instant
 * of the sample that raised the source, or the `now` of the transaction that cleared it.  The
 * calls come in time order per pin, because models only move forward in time.
 */
#ifndef IMUSIM_CHIP_H
#define IMUSIM_CHIP_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sampleclock.h"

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
	/* Fault hooks: WHO_AM_I reads `value` (-1 = the configured one again); stuck = output
	 * registers and FIFO repeat the last produced sample while new samples still set DR. */
	void (*set_who_am_i)(struct chip *c, int value);
	void (*set_stuck)(struct chip *c, bool stuck);
	/* Electrical level 0/1 of INT`pin` (1 or 2) at `now` (advances the model to now). */
	int (*int_level)(struct chip *c, unsigned pin, int64_t now);
	/* Earliest instant > now at which the pin may change without bus traffic, INT64_MAX if
	 * none (advances the model to now). */
	int64_t (*next_int_change)(struct chip *c, unsigned pin, int64_t now);
};

/* Pin-change notification: level is the new electrical level, t its true instant (ns);
 * pin 0 (level -1) = only the schedule changed, see chip_int_resched(). */
typedef void (*chip_int_fn)(void *ctx, struct chip *c, unsigned pin, int level, int64_t t);

struct chip {
	const struct chip_ops *ops;
	uint8_t addr;  /* 7-bit bus address */
	uint8_t ptr;   /* register address pointer */
	unsigned id;   /* RNG stream id: 0 gyro, 1 accel */
	int int_pin[2];        /* current electrical level of INT1, INT2 */
	chip_int_fn int_cb;    /* set by gpio_sim.c; NULL = nobody listens */
	void *int_ctx;
};

/* Record the level of INT`pin` computed by the model at instant t; notifies on a change. */
static inline void chip_int_set(struct chip *c, unsigned pin, int level, int64_t t)
{
	if (c->int_pin[pin - 1] == level)
		return;
	c->int_pin[pin - 1] = level;
	if (c->int_cb)
		c->int_cb(c->int_ctx, c, pin, level, t);
}

/* After a register write: the instants at which the pins may change next may have moved
 * (a source enabled, a run started); listeners re-ask next_int_change (pin 0, level -1). */
static inline void chip_int_resched(struct chip *c, int64_t t)
{
	if (c->int_cb)
		c->int_cb(c->int_ctx, c, 0, -1, t);
}

/* Electrical level of an INT output: IPOL = 1 active-high, 0 active-low (reset default). */
static inline int chip_int_electrical(bool asserted, bool ipol)
{
	return asserted == ipol ? 1 : 0;
}

/* ---- what a model keeps across a power cycle (the chip_ops `reset`) -------------------- */

/* The fault hooks' state and the run counter: they model the fault and the RNG stream, not
 * the chip, so a reset keeps them. */
struct chip_hooks {
	uint64_t run;      /* active-run counter (RNG stream) */
	int who_override;  /* WHO_AM_I value of the set_who_am_i hook, -1 = the configured one */
	bool stuck;        /* set_stuck: outputs and FIFO repeat the last produced sample */
};

static inline void chip_hooks_init(struct chip_hooks *h)
{
	h->run = 0;
	h->who_override = -1;
	h->stuck = false;
}

/* WHO_AM_I as read: the override, else the configured value. */
static inline uint8_t chip_hooks_who_am_i(const struct chip_hooks *h, uint8_t configured)
{
	return h->who_override >= 0 ? (uint8_t)h->who_override : configured;
}

/* The set_who_am_i hook: value < 0 restores the configured one. */
static inline void chip_hooks_set_who_am_i(struct chip_hooks *h, int value)
{
	h->who_override = value < 0 ? -1 : (value & 0xFF);
}

/* Saved over a power cycle: the hooks, the scene's time origin (ns) and the pins' levels and
 * listener (the pins then go back to idle through the model's own pin sync). */
struct chip_power_keep {
	struct chip_hooks hooks;
	int64_t origin_ns;
	int int_pin[2];
	chip_int_fn int_cb;
	void *int_ctx;
};

static inline void chip_power_save(struct chip_power_keep *k, const struct chip *c,
				   const struct chip_hooks *h, int64_t origin_ns)
{
	k->hooks = *h;
	k->origin_ns = origin_ns;
	k->int_pin[0] = c->int_pin[0];
	k->int_pin[1] = c->int_pin[1];
	k->int_cb = c->int_cb;
	k->int_ctx = c->int_ctx;
}

/* After the model's init: hooks, pin levels and listener back (the origin is the caller's). */
static inline void chip_power_restore(const struct chip_power_keep *k, struct chip *c,
				      struct chip_hooks *h)
{
	*h = k->hooks;
	c->int_pin[0] = k->int_pin[0];
	c->int_pin[1] = k->int_pin[1];
	c->int_cb = k->int_cb;
	c->int_ctx = k->int_ctx;
}

#endif
