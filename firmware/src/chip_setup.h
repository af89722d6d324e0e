/* chip_setup.h - bring-up bookkeeping shared by the chip drivers: verified configuration
 * writes, the log of (register, value) pairs that goes into the recording's sensor descriptor,
 * and the detail of a failed step for the caller's error message.
 *
 * Error rule: int calls return 0 on success or a negative errno: the transport's, unchanged, or
 * -EIO when a register read back does not hold the value written (the fault then names it).
 */
#ifndef IMULOG_CHIP_SETUP_H
#define IMULOG_CHIP_SETUP_H

#include <stdbool.h>
#include <stdint.h>

#include "sensor.h"
#include "transport.h"

/* Configuration registers as written at start-up, in write order (format.md §1.1). */
struct chip_reg_log {
	uint8_t regs[SENSOR_MAX_CONFIG_REGS][2];
	unsigned int n;
};

/* Record what a failed bring-up step saw. */
void chip_fault_set(struct chip_fault *fault, const char *what, uint8_t reg, uint8_t expected,
		    uint8_t actual);

/* Write reg := val on the chip at addr, read it back and check that the bits in mask held.
 * On success the pair is appended to log (when log is not NULL). A full log (8 pairs, the
 * descriptor's room) is an error before anything is written: -E2BIG, with the fault set. */
int chip_write_verify(const struct xport *xp, uint8_t addr, const char *name, uint8_t reg,
		      uint8_t val, uint8_t mask, struct chip_fault *fault, struct chip_reg_log *log);

/* Soft reset: write rst_mask to reg (a NACK of that write is expected: the chip resets while it
 * completes), then poll reg every 1 ms, tolerating NACKs while the chip boots, until the bit
 * reads 0: -ETIMEDOUT after ~50 ms with the fault naming what. */
int chip_soft_reset(const struct xport *xp, uint8_t addr, uint8_t reg, uint8_t rst_mask,
		    const char *what, struct chip_fault *fault);

/* Copy the log into the descriptor fields of info. */
void chip_reg_log_export(const struct chip_reg_log *log, struct sensor_info *info);
/* Samples a chip produces within wait_us of going Active when its first sample comes turn_on_us
 * after it and then one every 1/odr_hz: 0 if the wait ends first. */
unsigned int chip_settle_count(double wait_us, double turn_on_us, double odr_hz);

#endif
