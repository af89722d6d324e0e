/* sensor.h - what every chip driver offers to the acquisition loop and the recorder.
 *
 * Error rule: sensor_ops calls return 0 on success or a negative errno (the transport's errno,
 * unchanged).
 */
#ifndef IMULOG_SENSOR_H
#define IMULOG_SENSOR_H

#include <errno.h>
#include <stdbool.h>
#include <stdint.h>

enum sensor_kind {
	SENSOR_KIND_GYRO = 1,  /* angular rate */
	SENSOR_KIND_ACCEL = 2, /* specific force */
};

/* STATUS (0x00) bits, identical on the FXAS21002C (DR_STATUS alias) and the MMA8451Q. */
#define SENSOR_STATUS_ZYXOW_MASK 0x80 /* a sample was overwritten before it was read */
#define SENSOR_STATUS_ZYXDR_MASK 0x08 /* new X/Y/Z data */

/* Length of the coherent STATUS + X/Y/Z burst read from register 0x00. */
#define SENSOR_FRAME_LEN 7

/* Both chips' FIFO: 32 samples; with it on, 0x00 reads F_STATUS. */
#define SENSOR_FIFO_DEPTH 32
#define SENSOR_F_STATUS_OVF_MASK  0x80 /* a sample arrived while the FIFO was full */
#define SENSOR_F_STATUS_WMKF_MASK 0x40 /* count >= watermark */
#define SENSOR_F_STATUS_CNT_MASK  0x3F /* samples stored, 0..32 */

/* How a chip delivers its samples: set in the driver's config before configure. */
struct sensor_acq {
	uint8_t fifo_watermark; /* 0: FIFO off (STATUS + XYZ frames); 1..31: FIFO in stop mode */
	bool int_drdy;          /* data-ready interrupt on int_pin */
	bool int_fifo;          /* FIFO watermark/overflow interrupt on int_pin */
	uint8_t int_pin;        /* 1 (INT1) or 2 (INT2) */
	bool int_active_high;   /* IPOL = 1; else active-low (the chips' reset value) */
};

/* One FIFO burst: F_STATUS and the samples decoded from it. */
struct fifo_burst {
	uint8_t f_status;
	unsigned int count;     /* F_CNT: samples stored when the burst started */
	bool overflow;          /* F_OVF */
	unsigned int n;         /* samples decoded: min(count, samples asked for) */
	int16_t raw[SENSOR_FIFO_DEPTH][3];
};

/* One decoded STATUS + XYZ burst: raw counts, sign-extended and right-aligned. */
struct imu_frame {
	uint8_t status;
	int16_t raw[3];
};

/* Self-description of a configured chip (fills the file's sensor descriptor). */
#define SENSOR_MAX_CONFIG_REGS 8
struct sensor_info {
	const char *chip;       /* "FXAS21002C" */
	enum sensor_kind kind;
	uint8_t who_am_i;
	uint8_t raw_bits;
	double odr_hz;
	double full_scale;      /* in unit */
	double scale;           /* unit per count */
	const char *unit;       /* "rad/s", "m/s^2" */
	char range_label[16];   /* "250dps", "2g" */
	const char *oversampling;
	bool has_temp;
	double temp_scale;      /* degC per count */
	uint8_t config_regs[SENSOR_MAX_CONFIG_REGS][2]; /* (register, value) in write order */
	unsigned int n_config_regs;
};

/* Run-time access used by the acquisition loop; drv is the driver's state struct. */
struct sensor_ops {
	/* ONE burst of 7 bytes from 0x00: STATUS + X/Y/Z. */
	int (*read_frame)(void *drv, struct imu_frame *f);
	/* Temperature counts, or NULL if the chip has no temperature output. */
	int (*read_temp)(void *drv, int16_t *raw);
	/* FIFO on: ONE burst of 1 + 6·want bytes from 0x00 (F_STATUS, then want samples through the
	 * 0x06 -> 0x01 wrap); keeps the min(F_CNT, want) valid ones. want is 1..32. */
	int (*read_fifo)(void *drv, unsigned int want, struct fifo_burst *b);
	/* 0 if the chip still holds its configuration (CTRL_REG1 read back), -ESTALE if it lost it
	 * (a reset or a power cycle), or the transport's errno. */
	int (*check)(void *drv);
};

/* Detail of a failed bring-up step, for the caller's error message. */
struct chip_fault {
	bool valid;
	const char *what;   /* "WHO_AM_I", "CTRL_REG0", ... */
	uint8_t reg;
	uint8_t expected;
	uint8_t actual;
};

/* Decode a FIFO burst buf = F_STATUS, then `want` 6-byte samples, with the chip's xyz decoder. */
static inline void sensor_fifo_decode(const uint8_t *buf, unsigned int want,
				      void (*xyz)(const uint8_t buf[6], int16_t raw[3]),
				      struct fifo_burst *b)
{
	b->f_status = buf[0];
	b->count = buf[0] & SENSOR_F_STATUS_CNT_MASK;
	b->overflow = (buf[0] & SENSOR_F_STATUS_OVF_MASK) != 0;
	b->n = b->count < want ? b->count : want;
	for (unsigned int i = 0; i < b->n; i++)
		xyz(buf + 1 + 6 * i, b->raw[i]);
}

/* The errnos that mean "this transfer failed" (Linux Documentation/i2c/fault-codes.rst): retry,
 * count, carry on. */
static inline bool sensor_err_is_transfer(int err)
{
	return err == -ENXIO || err == -EREMOTEIO || err == -EIO || err == -ETIMEDOUT;
}

#endif
