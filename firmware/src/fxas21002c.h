/* fxas21002c.h - NXP FXAS21002C 3-axis gyroscope driver (polled frames or FIFO bursts, optional interrupts).
 *
 * Error rule: int calls return 0 on success or a negative errno. Transport errnos pass through
 * unchanged; the driver adds only: -ENODEV (WHO_AM_I is not an FXAS21002C; st->fault says what was
 * read), -EINVAL (unsupported range or ODR), -ETIMEDOUT (soft reset did not complete), -EIO (a
 * configuration register did not hold the value written; st->fault names it).
 */
#ifndef IMULOG_FXAS21002C_H
#define IMULOG_FXAS21002C_H

#include <stdbool.h>
#include <stdint.h>

#include "chip_setup.h"
#include "sensor.h"
#include "transport.h"

struct fxas_config {
	uint8_t addr;          /* 0x20 or 0x21 */
	unsigned int range_dps; /* 250, 500, 1000, 2000 */
	double odr_hz;         /* 800, 400, 200, 100, 50, 25, 12.5 */
	struct sensor_acq acq; /* FIFO and interrupts (zero: polled frames, no interrupts) */
};

struct fxas_state {
	const struct xport *xp;
	struct fxas_config cfg;
	uint8_t who_am_i;
	bool engineering_sample; /* WHO_AM_I 0xD6 */
	double scale;            /* rad/s per count */
	struct chip_reg_log log; /* configuration registers as written */
	uint8_t ctrl1;           /* CTRL_REG1 as configured (fxas_check compares it) */
	struct chip_fault fault;
	/* Samples the chip produced after its turn-on time and before configure returned, none of
	 * which an acquisition gets (the discard read takes the latest; the others are overwritten);
	 * 0 with the FIFO on (they wait in the FIFO). */
	unsigned int settle_samples;
};

/* Register codes; -EINVAL if unsupported. */
int fxas_dr_code(double odr_hz);
int fxas_fs_code(unsigned int range_dps);
/* Datasheet sensitivity in mdps per count (7.8125 at +-250 dps ... 62.5 at +-2000), 0 if unknown. */
double fxas_sensitivity_mdps(unsigned int range_dps);

/* Bind to the chip and check WHO_AM_I (0xD7, or 0xD6 with st->engineering_sample set). */
int fxas_probe(struct fxas_state *st, const struct xport *xp, const struct fxas_config *cfg);
/* Soft reset and wait until the chip answers with CTRL_REG1.RST = 0 (≤ ~50 ms). */
int fxas_reset(struct fxas_state *st);
/* Standby, write and verify the configuration, activate, wait for valid data, discard one frame. */
int fxas_configure(struct fxas_state *st);
/* One 7-byte burst from 0x00 (STATUS + X/Y/Z). */
int fxas_read_frame(struct fxas_state *st, struct imu_frame *f);
/* FIFO on: one burst of F_STATUS + want samples (sensor_ops.read_fifo). */
int fxas_read_fifo(struct fxas_state *st, unsigned int want, struct fifo_burst *b);
/* 0 if CTRL_REG1 still holds the configured DR and ACTIVE, -ESTALE if not (chip reset). */
int fxas_check(struct fxas_state *st);
/* TEMP register, s8 sign-extended, 1 degC per count. */
int fxas_read_temp(struct fxas_state *st, int16_t *raw);
/* CTRL_REG1 = 0 (Standby). */
int fxas_standby(struct fxas_state *st);

void fxas_decode_frame(const uint8_t buf[SENSOR_FRAME_LEN], struct imu_frame *f);
void fxas_get_info(const struct fxas_state *st, struct sensor_info *info);

extern const struct sensor_ops fxas_sensor_ops;

#endif
