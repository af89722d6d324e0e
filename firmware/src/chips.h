/* chips.h - the chip-driver table and the one bring-up sequence (probe, reset, configure, info)
 * that main and the run-time recovery share.
 *
 * A struct chip is one configured chip: its driver's entry, its configuration, the driver's
 * state. Drivers are added by one table entry; nothing outside chips.c names a driver's
 * functions.
 *
 * Error rule: int calls return 0 or a negative errno (the driver's, unchanged); on failure the
 * chip's fault (chip_fault()) and the failed step's name say what went wrong.
 */
#ifndef IMULOG_CHIPS_H
#define IMULOG_CHIPS_H

#include <stdbool.h>
#include <stdint.h>

#include "fxas21002c.h"
#include "mma8451q.h"
#include "sensor.h"
#include "transport.h"

/* What every driver takes: address, full-scale range (dps or g), ODR, FIFO and interrupts. */
struct chip_config {
	uint8_t addr;
	unsigned int range;
	double odr_hz;
	struct sensor_acq acq;
};

struct chip_driver {
	const char *name;        /* "FXAS21002C" */
	enum sensor_kind kind;
	int (*probe)(void *st, const struct xport *xp, const struct chip_config *c);
	int (*reset)(void *st);
	int (*configure)(void *st);
	int (*standby)(void *st);
	void (*get_info)(const void *st, struct sensor_info *info);
	const struct chip_fault *(*fault)(const void *st);
	/* A warning about the part found at probe (e.g. an engineering sample), or NULL. */
	const char *(*probe_warning)(const void *st);
	unsigned int (*settle_samples)(const void *st); /* NULL: 0 */
	const struct sensor_ops *ops;
};

extern const struct chip_driver chip_driver_fxas21002c;
extern const struct chip_driver chip_driver_mma8451q;

struct chip {
	const struct chip_driver *drv;
	struct chip_config cfg;
	union {
		struct fxas_state fxas;
		struct mma_state mma;
	} st;
};

static inline void *chip_state(struct chip *c)
{
	return &c->st;
}

static inline const struct chip_fault *chip_fault(const struct chip *c)
{
	return c->drv->fault(&c->st);
}

/* Probe (WHO_AM_I), soft reset, configure (verified writes, activate, wait for valid data).
 * *step names the step that failed: "probe", "soft reset", "configuration". */
int chip_bring_up(struct chip *c, const struct xport *xp, const char **step);
/* Samples produced during the last bring-up's wait after turn-on that no acquisition reads
 * (the driver's settle_samples; 0 with the FIFO on): a re-initialised chip's loss. */
static inline unsigned int chip_settle_samples(const struct chip *c)
{
	return c->drv->settle_samples ? c->drv->settle_samples(&c->st) : 0;
}

/* Fill a descriptor's sensor_info from the configured chip. */
void chip_get_info(const struct chip *c, struct sensor_info *info);

/* Best effort: Standby (the chip stops measuring). */
int chip_standby(struct chip *c);

#endif
