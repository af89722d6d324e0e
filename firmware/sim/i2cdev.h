/*
 * i2cdev.h - the Linux i2c-dev character-device semantics (drivers/i2c/i2c-dev.c) over a
 * simulated bus of chip models.  No interposition and no clock: callers pass `now`.
 *
 * Error rule: every call returns a non-negative result or a negative errno, exactly the value
 * the kernel ioctl/read/write would put in errno.  Absent address: -ENXIO.  A chip that does
 * not ACK (reset window): -EREMOTEIO, as the Raspberry Pi's i2c-bcm2835 reports a NACK.
 * Scripted faults (faults.c, through the `fault` hook) add -EREMOTEIO, -ETIMEDOUT, -EIO and
 * -ENXIO (unplugged chip).
 *
 * Bus occupancy.  Every call leaves in bus->last_bits the SCL clocks the transfer took on the
 * wire: per message 1 (START or repeated START) + 9 (address byte + ACK) + 9 per data byte,
 * plus 1 for the STOP; a message whose address is not ACKed costs 1 + 9 and ends the
 * transfer.  bus->last_extra_ns is the extra time the fault hook added (slow transfers,
 * timeouts).  Calls that fail before reaching the wire (EINVAL ...) cost 0.
 *
 * Transfers.  bus->last_transfer tells whether the last call was a transfer that reached the
 * adapter (an I2C_RDWR or I2C_SMBUS ioctl, a read or a write past the argument checks,
 * successful or not; a fault that fails it still counts), and bus->last_chips which chips it
 * addressed: bit c->id for every chip on the bus at the address of one of its messages,
 * whether it ACKed or not (for a transfer failed by the fault hook: the chip at its first
 * address).
 */
#ifndef IMUSIM_I2CDEV_H
#define IMUSIM_I2CDEV_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>
#include <linux/i2c.h>

#include "chip.h"

#define I2CDEV_MAX_CHIPS 4
#define I2CDEV_MAX_MSG_LEN 8192 /* i2c-dev's per-message and read()/write() limit */

/* Functionality reported by I2C_FUNCS: plain I2C plus the SMBus commands i2c-core emulates. */
#define I2CDEV_FUNCS (I2C_FUNC_I2C | I2C_FUNC_SMBUS_EMUL)

/* Called once per chip-level transaction (for IMUSIM_TRACE). */
typedef void (*i2cdev_trace_fn)(void *ctx, int64_t now, uint8_t addr, char op, uint8_t reg,
				const uint8_t *data, size_t len, int result);

/* Called once at the start of every transfer (ioctl I2C_RDWR/I2C_SMBUS, read, write) with
 * the chip at the first message's address (NULL if none) and the transfer's start time.
 * Returns 0, or the negative errno with which the transfer fails before any message reaches
 * a chip; *extra_ns: time the transfer takes beyond its bits. */
typedef int (*i2cdev_fault_fn)(void *ctx, struct chip *c, int64_t now, int64_t *extra_ns);

struct i2cdev_bus {
	struct chip *chips[I2CDEV_MAX_CHIPS];
	unsigned nchips;
	i2cdev_trace_fn trace;
	void *trace_ctx;
	i2cdev_fault_fn fault;  /* NULL: no faults */
	void *fault_ctx;
	int64_t timeout_ns;     /* adapter timeout: I2C_TIMEOUT (10 ms units); default 1 s (HZ) */
	uint64_t last_bits;     /* SCL clocks of the last call (see above) */
	int64_t last_extra_ns;  /* extra time of the last call (fault hook) */
	bool last_transfer;     /* the last call was a transfer (see above) */
	unsigned last_chips;    /* the chips it addressed: bit chip->id */
};

/* Per-open-file state (the kernel's i2c_client of the fd). */
struct i2cdev_file {
	uint16_t addr;  /* I2C_SLAVE address for read()/write()/I2C_SMBUS */
	bool tenbit;
	bool pec;
};

void sim_i2c_bus_init(struct i2cdev_bus *bus);
int sim_i2c_bus_add(struct i2cdev_bus *bus, struct chip *c);
void sim_i2c_file_init(struct i2cdev_file *f);

/* ioctl(fd, req, arg) on an i2c-dev fd; arg is the ioctl's third argument. */
long sim_i2c_ioctl(struct i2cdev_bus *bus, struct i2cdev_file *f, unsigned long req,
		  unsigned long arg, int64_t now);
ssize_t sim_i2c_read(struct i2cdev_bus *bus, struct i2cdev_file *f, void *buf, size_t n,
		    int64_t now);
ssize_t sim_i2c_write(struct i2cdev_bus *bus, struct i2cdev_file *f, const void *buf, size_t n,
		     int64_t now);

#endif
