/*
 * i2cdev.c - i2c-dev ioctl/read/write semantics over the simulated bus (Linux
 * Documentation/i2c/dev-interface.rst and fault-codes.rst; drivers/i2c/i2c-dev.c).
 *
 * Transfers are executed message by message, as an adapter does.  Each message starts with
 * the address phase: no chip at the address gives -ENXIO, a chip in its NACK window
 * -EREMOTEIO, and the transfer stops there (earlier messages of the same transfer have taken
 * effect on the chip, as on a real bus).  A write message [reg, data...] sets the chip's
 * register pointer and writes with auto-increment; a read message reads from the pointer.
 */
#include <errno.h>
#include <limits.h>
#include <stdbool.h>
#include <string.h>
#include <linux/i2c.h>
#include <linux/i2c-dev.h>

#include "i2cdev.h"

void sim_i2c_bus_init(struct i2cdev_bus *bus)
{
	memset(bus, 0, sizeof(*bus));
	bus->timeout_ns = 1000000000ll;
}

int sim_i2c_bus_add(struct i2cdev_bus *bus, struct chip *c)
{
	if (bus->nchips == I2CDEV_MAX_CHIPS)
		return -ENOSPC;
	bus->chips[bus->nchips++] = c;
	return 0;
}

void sim_i2c_file_init(struct i2cdev_file *f)
{
	memset(f, 0, sizeof(*f));
}

static struct chip *find_chip(struct i2cdev_bus *bus, uint16_t addr)
{
	for (unsigned i = 0; i < bus->nchips; i++)
		if (bus->chips[i]->addr == addr)
			return bus->chips[i];
	return NULL;
}

static void trace(struct i2cdev_bus *bus, int64_t now, uint16_t addr, char op, uint8_t reg,
		  const uint8_t *data, size_t len, int result)
{
	if (bus->trace)
		bus->trace(bus->trace_ctx, now, (uint8_t)addr, op, reg, data, len, result);
}

/* Address phase. */
static int address(struct i2cdev_bus *bus, uint16_t addr, bool ten, struct chip **out,
		   int64_t now)
{
	if (ten)
		return -EOPNOTSUPP; /* adapter without I2C_FUNC_10BIT_ADDR */
	struct chip *c = find_chip(bus, addr);
	if (!c)
		return -ENXIO;
	bus->last_chips |= 1u << c->id;
	int rc = c->ops->ack(c, now);
	if (rc)
		return rc;
	*out = c;
	return 0;
}

/* One message.  Returns 0 or a negative errno. */
static int do_msg(struct i2cdev_bus *bus, uint16_t addr, bool ten, bool rd, uint8_t *buf,
		  size_t len, int64_t now)
{
	struct chip *c = NULL;
	int rc = address(bus, addr, ten, &c, now);

	bus->last_bits += 10; /* (repeated) START + address byte + ACK bit */
	if (rc) {
		trace(bus, now, addr, rd ? 'R' : 'W', 0, NULL, 0, rc);
		return rc;
	}
	bus->last_bits += 9 * (uint64_t)len;
	if (rd) {
		uint8_t reg = c->ptr;
		rc = c->ops->read(c, reg, buf, len, now);
		trace(bus, now, addr, 'R', reg, buf, rc ? 0 : len, rc);
	} else if (len == 0) {
		trace(bus, now, addr, 'Q', c->ptr, NULL, 0, 0); /* quick write: ACK only */
	} else {
		rc = c->ops->write(c, buf[0], buf + 1, len - 1, now);
		trace(bus, now, addr, 'W', buf[0], buf + 1, len - 1, rc);
	}
	return rc;
}

/* Start of a transfer to addr: reset the occupancy, ask the fault hook.  0 or -errno. */
static int begin_transfer(struct i2cdev_bus *bus, uint16_t addr, bool rd, int64_t now)
{
	bus->last_bits = 0;
	bus->last_extra_ns = 0;
	bus->last_transfer = true;
	if (!bus->fault)
		return 0;
	struct chip *c = find_chip(bus, addr);
	int rc = bus->fault(bus->fault_ctx, c, now, &bus->last_extra_ns);
	if (rc) {
		if (c)
			bus->last_chips |= 1u << c->id;
		bus->last_bits = 11; /* START, address byte + (missing) ACK, STOP */
		trace(bus, now, addr, rd ? 'R' : 'W', 0, NULL, 0, rc);
	}
	return rc;
}

/* End of a transfer that reached the wire: the STOP condition. */
static long end_transfer(struct i2cdev_bus *bus, long rc)
{
	if (bus->last_bits)
		bus->last_bits++;
	return rc;
}

static long do_rdwr(struct i2cdev_bus *bus, const struct i2c_rdwr_ioctl_data *d, int64_t now)
{
	if (!d)
		return -EFAULT;
	if (d->nmsgs == 0 || !d->msgs || d->nmsgs > I2C_RDWR_IOCTL_MAX_MSGS)
		return -EINVAL;
	for (unsigned i = 0; i < d->nmsgs; i++) {
		const struct i2c_msg *m = &d->msgs[i];
		if (m->len > I2CDEV_MAX_MSG_LEN)
			return -EINVAL;
		if (m->len && !m->buf)
			return -EFAULT;
		if ((m->flags & I2C_M_RD) && (m->flags & I2C_M_RECV_LEN))
			return -EOPNOTSUPP; /* no I2C_FUNC_SMBUS_READ_BLOCK_DATA */
		if (m->flags & (I2C_M_NOSTART | I2C_M_IGNORE_NAK | I2C_M_REV_DIR_ADDR |
				I2C_M_NO_RD_ACK | I2C_M_STOP))
			return -EOPNOTSUPP; /* no protocol mangling */
	}
	int rc = begin_transfer(bus, d->msgs[0].addr, d->msgs[0].flags & I2C_M_RD, now);
	if (rc)
		return rc;
	for (unsigned i = 0; i < d->nmsgs; i++) {
		struct i2c_msg *m = &d->msgs[i];
		rc = do_msg(bus, m->addr, m->flags & I2C_M_TEN, m->flags & I2C_M_RD, m->buf, m->len,
			    now);
		if (rc)
			return end_transfer(bus, rc);
	}
	return end_transfer(bus, (long)d->nmsgs);
}

static long smbus_xfer(struct i2cdev_bus *bus, struct i2cdev_file *f,
		       const struct i2c_smbus_ioctl_data *d, bool rd, int64_t now);

/* SMBus commands as i2c-core emulates them with I2C transfers. */
static long do_smbus(struct i2cdev_bus *bus, struct i2cdev_file *f,
		     const struct i2c_smbus_ioctl_data *d, int64_t now)
{
	if (!d)
		return -EFAULT;
	if (d->size != I2C_SMBUS_QUICK && d->size != I2C_SMBUS_BYTE &&
	    d->size != I2C_SMBUS_BYTE_DATA && d->size != I2C_SMBUS_WORD_DATA &&
	    d->size != I2C_SMBUS_PROC_CALL && d->size != I2C_SMBUS_BLOCK_DATA &&
	    d->size != I2C_SMBUS_I2C_BLOCK_BROKEN && d->size != I2C_SMBUS_I2C_BLOCK_DATA &&
	    d->size != I2C_SMBUS_BLOCK_PROC_CALL)
		return -EINVAL;
	if (d->read_write != I2C_SMBUS_READ && d->read_write != I2C_SMBUS_WRITE)
		return -EINVAL;
	bool rd = d->read_write == I2C_SMBUS_READ;
	if (d->size != I2C_SMBUS_QUICK && !(d->size == I2C_SMBUS_BYTE && !rd) && !d->data)
		return -EINVAL;
	if (d->size == I2C_SMBUS_BLOCK_PROC_CALL || (d->size == I2C_SMBUS_BLOCK_DATA && rd))
		return -EOPNOTSUPP; /* needs I2C_M_RECV_LEN, not offered */
	if ((d->size == I2C_SMBUS_BLOCK_DATA ||
	     (d->size == I2C_SMBUS_I2C_BLOCK_DATA) ||
	     (d->size == I2C_SMBUS_I2C_BLOCK_BROKEN && !rd)) &&
	    (d->data->block[0] == 0 || d->data->block[0] > I2C_SMBUS_BLOCK_MAX))
		return -EINVAL; /* checked before anything goes on the wire */
	int rc = begin_transfer(bus, f->addr, rd, now);
	if (rc)
		return rc;
	return end_transfer(bus, smbus_xfer(bus, f, d, rd, now));
}

/* The messages of an SMBus command (arguments checked by do_smbus). */
static long smbus_xfer(struct i2cdev_bus *bus, struct i2cdev_file *f,
		       const struct i2c_smbus_ioctl_data *d, bool rd, int64_t now)
{
	union i2c_smbus_data *data = d->data;
	uint8_t cmd = d->command;
	uint8_t b[I2C_SMBUS_BLOCK_MAX + 2];
	int rc;

	switch (d->size) {
	case I2C_SMBUS_QUICK:
		return do_msg(bus, f->addr, f->tenbit, rd, NULL, 0, now);
	case I2C_SMBUS_BYTE:
		if (rd)
			return do_msg(bus, f->addr, f->tenbit, true, &data->byte, 1, now);
		return do_msg(bus, f->addr, f->tenbit, false, &cmd, 1, now);
	case I2C_SMBUS_BYTE_DATA:
		b[0] = cmd;
		if (!rd) {
			b[1] = data->byte;
			return do_msg(bus, f->addr, f->tenbit, false, b, 2, now);
		}
		rc = do_msg(bus, f->addr, f->tenbit, false, b, 1, now);
		return rc ? rc : do_msg(bus, f->addr, f->tenbit, true, &data->byte, 1, now);
	case I2C_SMBUS_WORD_DATA:
	case I2C_SMBUS_PROC_CALL:
		b[0] = cmd;
		if (!rd || d->size == I2C_SMBUS_PROC_CALL) {
			b[1] = (uint8_t)(data->word & 0xFF); /* SMBus words are little-endian */
			b[2] = (uint8_t)(data->word >> 8);
			rc = do_msg(bus, f->addr, f->tenbit, false, b, 3, now);
			if (rc || d->size == I2C_SMBUS_WORD_DATA)
				return rc;
		} else {
			rc = do_msg(bus, f->addr, f->tenbit, false, b, 1, now);
			if (rc)
				return rc;
		}
		rc = do_msg(bus, f->addr, f->tenbit, true, b, 2, now);
		if (!rc)
			data->word = (uint16_t)(b[0] | b[1] << 8);
		return rc;
	case I2C_SMBUS_BLOCK_DATA:
		if (rd)
			return -EOPNOTSUPP; /* needs I2C_M_RECV_LEN, not offered */
		if (data->block[0] == 0 || data->block[0] > I2C_SMBUS_BLOCK_MAX)
			return -EINVAL;
		b[0] = cmd;
		memcpy(b + 1, data->block, (size_t)data->block[0] + 1); /* count, then data */
		return do_msg(bus, f->addr, f->tenbit, false, b, (size_t)data->block[0] + 2, now);
	case I2C_SMBUS_I2C_BLOCK_BROKEN:
	case I2C_SMBUS_I2C_BLOCK_DATA: {
		size_t len = data->block[0];
		if (rd && d->size == I2C_SMBUS_I2C_BLOCK_BROKEN)
			len = I2C_SMBUS_BLOCK_MAX;
		if (len == 0 || len > I2C_SMBUS_BLOCK_MAX)
			return -EINVAL;
		b[0] = cmd;
		if (!rd) {
			memcpy(b + 1, data->block + 1, len);
			return do_msg(bus, f->addr, f->tenbit, false, b, len + 1, now);
		}
		rc = do_msg(bus, f->addr, f->tenbit, false, b, 1, now);
		if (rc)
			return rc;
		rc = do_msg(bus, f->addr, f->tenbit, true, data->block + 1, len, now);
		if (!rc)
			data->block[0] = (uint8_t)len;
		return rc;
	}
	default: /* I2C_SMBUS_BLOCK_PROC_CALL */
		return -EOPNOTSUPP;
	}
}

long sim_i2c_ioctl(struct i2cdev_bus *bus, struct i2cdev_file *f, unsigned long req,
		  unsigned long arg, int64_t now)
{
	bus->last_bits = 0;
	bus->last_extra_ns = 0;
	bus->last_transfer = false;
	bus->last_chips = 0;
	switch (req) {
	case I2C_SLAVE:
	case I2C_SLAVE_FORCE:
		/* No kernel driver is ever bound to a simulated chip, so no EBUSY. */
		if (arg > (f->tenbit ? 0x3FFul : 0x7Ful))
			return -EINVAL;
		f->addr = (uint16_t)arg;
		return 0;
	case I2C_TENBIT:
		f->tenbit = arg != 0;
		return 0;
	case I2C_PEC:
		f->pec = arg != 0;
		return 0;
	case I2C_FUNCS: {
		unsigned long *p = (unsigned long *)arg;
		if (!p)
			return -EFAULT;
		*p = I2CDEV_FUNCS;
		return 0;
	}
	case I2C_RDWR:
		return do_rdwr(bus, (const struct i2c_rdwr_ioctl_data *)arg, now);
	case I2C_SMBUS:
		return do_smbus(bus, f, (const struct i2c_smbus_ioctl_data *)arg, now);
	case I2C_RETRIES:
		return 0;
	case I2C_TIMEOUT:
		if (arg > INT_MAX)
			return -EINVAL;
		bus->timeout_ns = (int64_t)arg * 10000000ll; /* units of 10 ms */
		return 0;
	default:
		return -ENOTTY;
	}
}

ssize_t sim_i2c_read(struct i2cdev_bus *bus, struct i2cdev_file *f, void *buf, size_t n,
		    int64_t now)
{
	bus->last_chips = 0;
	if (n > I2CDEV_MAX_MSG_LEN)
		n = I2CDEV_MAX_MSG_LEN;
	int rc = begin_transfer(bus, f->addr, true, now);
	if (rc)
		return rc;
	rc = do_msg(bus, f->addr, f->tenbit, true, buf, n, now);
	return end_transfer(bus, rc ? rc : (ssize_t)n);
}

ssize_t sim_i2c_write(struct i2cdev_bus *bus, struct i2cdev_file *f, const void *buf, size_t n,
		     int64_t now)
{
	uint8_t tmp[I2CDEV_MAX_MSG_LEN];

	bus->last_chips = 0;
	if (n > I2CDEV_MAX_MSG_LEN)
		n = I2CDEV_MAX_MSG_LEN;
	memcpy(tmp, buf, n);
	int rc = begin_transfer(bus, f->addr, false, now);
	if (rc)
		return rc;
	rc = do_msg(bus, f->addr, f->tenbit, false, tmp, n, now);
	return end_transfer(bus, rc ? rc : (ssize_t)n);
}
