/* mma8451q.c - NXP MMA8451Q driver: bring-up in datasheet order, polled frame reads. */
#include "mma8451q.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mma8451q_regs.h"

#define MMA_STANDARD_GRAVITY 9.80665
#define MMA_MIN_ACTIVE_WAIT_US 20000 /* Linux sleeps at least 20 ms after activating */

static const struct {
	double odr_hz;
	uint8_t dr;
} mma_odr_table[] = { /* CTRL_REG1.DR, Linux mma8452.c */
	{ 800.0, 0 }, { 400.0, 1 }, { 200.0, 2 }, { 100.0, 3 },
	{ 50.0, 4 },  { 12.5, 5 },  { 6.25, 6 },  { 1.5625, 7 },
};

int mma_dr_code(double odr_hz)
{
	for (size_t i = 0; i < sizeof(mma_odr_table) / sizeof(mma_odr_table[0]); i++)
		if (fabs(mma_odr_table[i].odr_hz - odr_hz) < 1e-9)
			return mma_odr_table[i].dr;
	return -EINVAL;
}

int mma_fs_code(unsigned int range_g)
{
	switch (range_g) { /* XYZ_DATA_CFG.FS, Linux mma8452.c */
	case 2: return MMA_FS_2G;
	case 4: return MMA_FS_4G;
	case 8: return MMA_FS_8G;
	default: return -EINVAL;
	}
}

/* Verified configuration write; record = log the pair for the file's descriptor. */
static int write_verify(struct mma_state *st, const char *name, uint8_t reg, uint8_t val,
			uint8_t mask, bool record)
{
	return chip_write_verify(st->xp, st->cfg.addr, name, reg, val, mask, &st->fault,
				 record ? &st->log : NULL);
}

int mma_probe(struct mma_state *st, const struct xport *xp, const struct mma_config *cfg)
{
	uint8_t id;
	int err;

	memset(st, 0, sizeof(*st));
	st->xp = xp;
	st->cfg = *cfg;
	if (mma_dr_code(cfg->odr_hz) < 0 || mma_fs_code(cfg->range_g) < 0)
		return -EINVAL;
	/* 14-bit counts: 4096 counts/g at +-2 g, 2048 at +-4 g, 1024 at +-8 g (Linux mma8452.c). */
	st->scale = MMA_STANDARD_GRAVITY / (8192.0 / cfg->range_g);
	/* LNOISE lowers noise but limits the range to +-4 g (MMA8451Q datasheet; unverified). */
	st->lnoise = cfg->range_g <= 4;

	err = xport_read_reg(xp, cfg->addr, MMA_REG_WHO_AM_I, &id);
	if (err < 0)
		return err;
	st->who_am_i = id;
	if (id != MMA_WHO_AM_I_VALUE) {
		chip_fault_set(&st->fault, "WHO_AM_I", MMA_REG_WHO_AM_I, MMA_WHO_AM_I_VALUE, id);
		return -ENODEV;
	}
	return 0;
}

int mma_reset(struct mma_state *st)
{
	/* Soft reset: CTRL_REG2.RST self-clears when the chip has rebooted. */
	return chip_soft_reset(st->xp, st->cfg.addr, MMA_REG_CTRL_REG2, MMA_CTRL_REG2_RST_MASK,
			       "CTRL_REG2.RST (soft reset)", &st->fault);
}

int mma_configure(struct mma_state *st)
{
	const struct sensor_acq *a = &st->cfg.acq;
	uint8_t ctrl1, ints, frame[SENSOR_FRAME_LEN];
	unsigned int wait_us;
	bool fifo;
	int err;

	st->log.n = 0;
	/* 1. Standby: configuration registers may only be changed in Standby (Linux mma8452.c). */
	err = write_verify(st, "CTRL_REG1", MMA_REG_CTRL_REG1, 0x00, 0xFF, false);
	if (err < 0)
		return err;
	/* 2. XYZ_DATA_CFG: full scale; HPF_OUT = 0 (unfiltered data for Allan analysis). */
	err = write_verify(st, "XYZ_DATA_CFG", MMA_REG_XYZ_DATA_CFG,
			   (uint8_t)(mma_fs_code(st->cfg.range_g) << MMA_XYZ_DATA_CFG_FS_SHIFT), 0xFF,
			   true);
	if (err < 0)
		return err;
	/* 3. CTRL_REG2: MODS = 10 high resolution (highest oversampling at every ODR, §2.6);
	 *    no auto-sleep, no self-test. RST self-clears and is not compared. */
	err = write_verify(st, "CTRL_REG2", MMA_REG_CTRL_REG2,
			   MMA_MODS_HIRES << MMA_CTRL_REG2_MODS_SHIFT,
			   (uint8_t)~MMA_CTRL_REG2_RST_MASK, true);
	if (err < 0)
		return err;
	/* 4. F_SETUP: FIFO off (0x00 is STATUS: ZYXDR/ZYXOW, not F_STATUS), or stop mode (F_MODE =
	 *    10: when full it keeps the oldest 32 and takes no more) with the watermark. With the
	 *    FIFO on, a burst from 0x00 is F_STATUS, X..Z, then wraps 0x06 -> 0x01 (AN4073). */
	fifo = a->fifo_watermark > 0;
	err = write_verify(st, "F_SETUP", MMA_REG_F_SETUP,
			   fifo ? (uint8_t)((2u << MMA_F_SETUP_F_MODE_SHIFT) | a->fifo_watermark) : 0x00,
			   0xFF, true);
	if (err < 0)
		return err;
	/* 5. Interrupts the acquisition mode waits on (none when polling): CTRL_REG3.IPOL
	 *    (push-pull), CTRL_REG4 enables, CTRL_REG5 routes (1 = INT1). */
	ints = (uint8_t)((a->int_fifo ? MMA_INT_FIFO_MASK : 0) | (a->int_drdy ? MMA_INT_DRDY_MASK : 0));
	if (ints) {
		err = write_verify(st, "CTRL_REG3", MMA_REG_CTRL_REG3,
				   a->int_active_high ? MMA_CTRL_REG3_IPOL_MASK : 0x00, 0xFF, true);
		if (err < 0)
			return err;
	}
	err = write_verify(st, "CTRL_REG4", MMA_REG_CTRL_REG4, ints, 0xFF, true);
	if (err < 0)
		return err;
	if (ints) {
		err = write_verify(st, "CTRL_REG5", MMA_REG_CTRL_REG5, a->int_pin == 1 ? ints : 0x00,
				   0xFF, true);
		if (err < 0)
			return err;
	}
	/* 6. CTRL_REG1 = DR | LNOISE (only for <= 4 g) | ACTIVE; F_READ = 0 for 14-bit bursts. */
	ctrl1 = (uint8_t)((mma_dr_code(st->cfg.odr_hz) << MMA_CTRL_REG1_DR_SHIFT) |
			  (st->lnoise ? MMA_CTRL_REG1_LNOISE_MASK : 0) | MMA_CTRL_REG1_ACTIVE_MASK);
	err = write_verify(st, "CTRL_REG1", MMA_REG_CTRL_REG1, ctrl1, 0xFF, true);
	if (err < 0)
		return err;
	st->ctrl1 = ctrl1;
	/* 7. Turn-on time is 2/ODR + 1 ms; add one more period of margin, and never less than the
	 *    20 ms Linux sleeps after activating. */
	wait_us = (unsigned int)(3e6 / st->cfg.odr_hz) + 1000;
	if (wait_us < MMA_MIN_ACTIVE_WAIT_US)
		wait_us = MMA_MIN_ACTIVE_WAIT_US;
	xport_delay_us(st->xp, wait_us);
	/* Samples at turn-on (2/ODR + 1 ms), then every period until the wait ends. */
	st->settle_samples = fifo ? 0 : chip_settle_count(wait_us, 2e6 / st->cfg.odr_hz + 1000.0,
						     st->cfg.odr_hz);
	/* 8. Read once and discard: the first sample may predate the configuration. With the FIFO
	 *    on, the acquisition's first drain does this (a read here would take a sample out of
	 *    the FIFO unaccounted). */
	if (fifo)
		return 0;
	return xport_read_regs(st->xp, st->cfg.addr, MMA_REG_STATUS, frame, sizeof(frame));
}

/* X/Y/Z: 14-bit left-justified s16 big-endian; / 4 right-aligns and sign-extends (0x8000 ->
 * -8192, 0x7FFC -> 8191), Linux mma8452.c. Division by 4 of a multiple of 4 is exact and avoids
 * implementation-defined right shifts of negatives. */
static void mma_decode_xyz(const uint8_t buf[6], int16_t raw[3])
{
	for (int i = 0; i < 3; i++) {
		int16_t v = (int16_t)(uint16_t)((buf[2 * i] << 8) | (buf[2 * i + 1] & 0xFC));
		raw[i] = (int16_t)(v / 4);
	}
}

void mma_decode_frame(const uint8_t buf[SENSOR_FRAME_LEN], struct imu_frame *f)
{
	f->status = buf[0];
	mma_decode_xyz(buf + 1, f->raw);
}

int mma_read_fifo(struct mma_state *st, unsigned int want, struct fifo_burst *b)
{
	uint8_t buf[1 + 6 * SENSOR_FIFO_DEPTH];
	int err;

	if (want < 1 || want > SENSOR_FIFO_DEPTH)
		return -EINVAL;
	err = xport_read_regs(st->xp, st->cfg.addr, MMA_REG_STATUS, buf, 1 + 6 * (size_t)want);
	if (err < 0)
		return err;
	sensor_fifo_decode(buf, want, mma_decode_xyz, b);
	return 0;
}

int mma_check(struct mma_state *st)
{
	uint8_t v;
	int err = xport_read_reg(st->xp, st->cfg.addr, MMA_REG_CTRL_REG1, &v);

	if (err < 0)
		return err;
	return v == st->ctrl1 ? 0 : -ESTALE;
}

int mma_read_frame(struct mma_state *st, struct imu_frame *f)
{
	uint8_t buf[SENSOR_FRAME_LEN];
	int err = xport_read_regs(st->xp, st->cfg.addr, MMA_REG_STATUS, buf, sizeof(buf));

	if (err < 0)
		return err;
	mma_decode_frame(buf, f);
	return 0;
}

int mma_standby(struct mma_state *st)
{
	return xport_write_reg(st->xp, st->cfg.addr, MMA_REG_CTRL_REG1, 0x00);
}

void mma_get_info(const struct mma_state *st, struct sensor_info *info)
{
	memset(info, 0, sizeof(*info));
	info->chip = "MMA8451Q";
	info->kind = SENSOR_KIND_ACCEL;
	info->who_am_i = st->who_am_i;
	info->raw_bits = 14;
	info->odr_hz = st->cfg.odr_hz;
	info->full_scale = st->cfg.range_g * MMA_STANDARD_GRAVITY;
	info->scale = st->scale;
	info->unit = "m/s^2";
	snprintf(info->range_label, sizeof(info->range_label), "%ug", st->cfg.range_g);
	info->oversampling = st->lnoise ? "high-res+lnoise" : "high-res";
	info->has_temp = false;
	info->temp_scale = 0.0;
	chip_reg_log_export(&st->log, info);
}

static int mma_ops_read_frame(void *drv, struct imu_frame *f)
{
	return mma_read_frame(drv, f);
}

static int mma_ops_read_fifo(void *drv, unsigned int want, struct fifo_burst *b)
{
	return mma_read_fifo(drv, want, b);
}

static int mma_ops_check(void *drv)
{
	return mma_check(drv);
}

const struct sensor_ops mma_sensor_ops = {
	.read_frame = mma_ops_read_frame,
	.read_temp = NULL,
	.read_fifo = mma_ops_read_fifo,
	.check = mma_ops_check,
};
