/* mma8451q.h - NXP MMA8451Q 3-axis accelerometer driver (14-bit, high-resolution mode; polled frames or FIFO bursts, optional interrupts).
 *
 * Error rule: int calls return 0 on success or a negative errno. Transport errnos pass through
 * unchanged; the driver adds only: -ENODEV (WHO_AM_I is not 0x1A; st->fault says what was read),
 * -EINVAL (unsupported range or ODR), -ETIMEDOUT (soft reset did not complete), -EIO (a
 * configuration register did not hold the value written; st->fault names it).
 */
#ifndef IMULOG_MMA8451Q_H
#define IMULOG_MMA8451Q_H

#include <stdbool.h>
#include <stdint.h>

#include "chip_setup.h"
#include "sensor.h"
#include "transport.h"

struct mma_config {
	uint8_t addr;          /* 0x1C or 0x1D */
	unsigned int range_g;  /* 2, 4, 8 */
	double odr_hz;         /* 800, 400, 200, 100, 50, 12.5, 6.25, 1.5625 */
	struct sensor_acq acq; /* FIFO and interrupts (zero: polled frames, no interrupts) */
};

struct mma_state {
	const struct xport *xp;
	struct mma_config cfg;
	uint8_t who_am_i;
	bool lnoise;           /* CTRL_REG1.LNOISE set (only for ranges <= 4 g) */
	double scale;          /* m/s^2 per 14-bit count */
	struct chip_reg_log log; /* configuration registers as written */
	uint8_t ctrl1;           /* CTRL_REG1 as configured (mma_check compares it) */
	struct chip_fault fault;
	/* Samples the chip produced after its turn-on time and before configure returned, none of
	 * which an acquisition gets (the discard read takes the latest; the others are overwritten);
	 * 0 with the FIFO on (they wait in the FIFO). */
	unsigned int settle_samples;
};

int mma_dr_code(double odr_hz);
int mma_fs_code(unsigned int range_g);

/* Bind to the chip and check WHO_AM_I. */
int mma_probe(struct mma_state *st, const struct xport *xp, const struct mma_config *cfg);
/* Soft reset and wait until CTRL_REG2.RST clears (≤ ~50 ms). */
int mma_reset(struct mma_state *st);
/* Standby, write and verify the configuration, activate, wait for valid data, discard one frame. */
int mma_configure(struct mma_state *st);
/* One 7-byte burst from 0x00 (STATUS + X/Y/Z), counts as 14-bit sign-extended values. */
int mma_read_frame(struct mma_state *st, struct imu_frame *f);
int mma_standby(struct mma_state *st);
/* FIFO on: one burst of F_STATUS + want samples (sensor_ops.read_fifo). */
int mma_read_fifo(struct mma_state *st, unsigned int want, struct fifo_burst *b);
/* 0 if CTRL_REG1 still reads as configured, -ESTALE if not (chip reset). */
int mma_check(struct mma_state *st);

void mma_decode_frame(const uint8_t buf[SENSOR_FRAME_LEN], struct imu_frame *f);
void mma_get_info(const struct mma_state *st, struct sensor_info *info);

extern const struct sensor_ops mma_sensor_ops;

#endif
