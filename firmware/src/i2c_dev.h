/* i2c_dev.h - the Linux i2c-dev transport (/dev/i2c-N, I2C_RDWR combined transfers).
 *
 * Error rule: int calls return 0 on success or a negative errno taken unchanged from open(2) or
 * ioctl(2). i2c_dev_open() returns -EOPNOTSUPP if the adapter lacks I2C_FUNC_I2C (plain I2C
 * transfers, needed for I2C_RDWR), and -ENOTTY if the file is not an I2C adapter.
 */
#ifndef IMULOG_I2C_DEV_H
#define IMULOG_I2C_DEV_H

#include <stddef.h>

#include "transport.h"

struct i2c_dev {
	int fd;
	struct xport xp;
};

/* Open the adapter at path and check I2C_FUNCS. On failure d->fd is -1. */
int i2c_dev_open(struct i2c_dev *d, const char *path);

/* The transport that goes through this adapter (valid while d is open). */
const struct xport *i2c_dev_xport(struct i2c_dev *d);

void i2c_dev_close(struct i2c_dev *d);

/* One-line, user-facing description of an i2c_dev_open() failure, with a hint where one helps
 * (ENOENT: i2c-dev not loaded; EACCES: the i2c group). Writes at most n bytes to buf. */
void i2c_dev_describe_open_error(int err, const char *path, char *buf, size_t n);

#endif
