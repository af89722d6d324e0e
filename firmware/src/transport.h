/* transport.h - the register-access interface the chip drivers use.
 *
 * A transport is an ops table plus a context pointer. The real one is i2c_dev.c (Linux i2c-dev,
 * combined I2C_RDWR transfers); unit tests provide an in-process register-array fake.
 *
 * Error rule: every call returns 0 on success or a negative errno, passed up unchanged from the
 * bus (ENXIO: address not acknowledged, EREMOTEIO: NACK, EIO, ETIMEDOUT, ...). delay_us cannot fail.
 */
#ifndef IMULOG_TRANSPORT_H
#define IMULOG_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

struct xport_ops {
	/* Read len bytes starting at register reg of the 7-bit device addr, as ONE transaction
	 * (register-address write, repeated start, read). */
	int (*read_regs)(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len);
	/* Write one register: one write message [reg, val]. */
	int (*write_reg)(void *ctx, uint8_t addr, uint8_t reg, uint8_t val);
	/* Wait at least us microseconds (a fake may just account the time). */
	void (*delay_us)(void *ctx, unsigned int us);
};

struct xport {
	const struct xport_ops *ops;
	void *ctx;
};

static inline int xport_read_regs(const struct xport *xp, uint8_t addr, uint8_t reg, uint8_t *buf,
				  size_t len)
{
	return xp->ops->read_regs(xp->ctx, addr, reg, buf, len);
}

static inline int xport_read_reg(const struct xport *xp, uint8_t addr, uint8_t reg, uint8_t *val)
{
	return xp->ops->read_regs(xp->ctx, addr, reg, val, 1);
}

static inline int xport_write_reg(const struct xport *xp, uint8_t addr, uint8_t reg, uint8_t val)
{
	return xp->ops->write_reg(xp->ctx, addr, reg, val);
}

/* Read-modify-write of the bits in mask. */
static inline int xport_update_bits(const struct xport *xp, uint8_t addr, uint8_t reg, uint8_t mask,
				    uint8_t val)
{
	uint8_t v;
	int err = xport_read_reg(xp, addr, reg, &v);

	if (err < 0)
		return err;
	return xport_write_reg(xp, addr, reg, (uint8_t)((v & ~mask) | (val & mask)));
}

static inline void xport_delay_us(const struct xport *xp, unsigned int us)
{
	xp->ops->delay_us(xp->ctx, us);
}

#endif
