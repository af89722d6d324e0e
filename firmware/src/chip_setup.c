/* chip_setup.c - verified configuration writes and their log (see chip_setup.h). */
#include "chip_setup.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#define CHIP_RESET_POLL_TRIES 50 /* x 1 ms: the ~50 ms both chips may take to boot after RST */

void chip_fault_set(struct chip_fault *fault, const char *what, uint8_t reg, uint8_t expected,
		    uint8_t actual)
{
	*fault = (struct chip_fault){ .valid = true, .what = what, .reg = reg,
				      .expected = expected, .actual = actual };
}

int chip_write_verify(const struct xport *xp, uint8_t addr, const char *name, uint8_t reg,
		      uint8_t val, uint8_t mask, struct chip_fault *fault, struct chip_reg_log *log)
{
	uint8_t rb;
	int err;

	if (log && log->n >= SENSOR_MAX_CONFIG_REGS) {
		/* the descriptor holds 8 pairs: a ninth write would go unrecorded (a driver bug) */
		chip_fault_set(fault, "configuration log full (8 register pairs)", reg, val, 0);
		return -E2BIG;
	}
	err = xport_write_reg(xp, addr, reg, val);
	if (err < 0)
		return err;
	err = xport_read_reg(xp, addr, reg, &rb);
	if (err < 0)
		return err;
	if ((rb & mask) != (val & mask)) {
		chip_fault_set(fault, name, reg, val, rb);
		return -EIO;
	}
	if (log) {
		log->regs[log->n][0] = reg;
		log->regs[log->n][1] = val;
		log->n++;
	}
	return 0;
}

int chip_soft_reset(const struct xport *xp, uint8_t addr, uint8_t reg, uint8_t rst_mask,
		    const char *what, struct chip_fault *fault)
{
	uint8_t v;
	int err;

	/* The chip resets while the write completes and may not ACK it (Linux mma8452.c treats -EIO
	 * the same way): a transfer error here is deliberately ignored; the poll below decides. */
	err = xport_write_reg(xp, addr, reg, rst_mask);
	if (err < 0 && !sensor_err_is_transfer(err))
		return err;
	/* Wait >= 1 ms before the first access: polling right after reset can hang an FXAS21002C
	 * (a community report, sabas1080/FXAS21002C_Arduino_Library README; unverified). */
	for (int i = 0; i < CHIP_RESET_POLL_TRIES; i++) {
		xport_delay_us(xp, 1000);
		err = xport_read_reg(xp, addr, reg, &v);
		if (err < 0) {
			if (sensor_err_is_transfer(err))
				continue;
			return err;
		}
		if (!(v & rst_mask))
			return 0;
	}
	chip_fault_set(fault, what, reg, 0, rst_mask);
	return -ETIMEDOUT;
}

void chip_reg_log_export(const struct chip_reg_log *log, struct sensor_info *info)
{
	memcpy(info->config_regs, log->regs, sizeof(info->config_regs));
	info->n_config_regs = log->n;
}

unsigned int chip_settle_count(double wait_us, double turn_on_us, double odr_hz)
{
	double n = (wait_us - turn_on_us) * odr_hz / 1e6;

	return n < 0 ? 0 : (unsigned int)floor(n) + 1;
}
