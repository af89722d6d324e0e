/* fxas21002c.c - NXP FXAS21002C driver: bring-up in datasheet order, polled frame reads. */
#include "fxas21002c.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fxas21002c_regs.h"

#define FXAS_STANDBY_ACTIVE_US 62000 /* datasheet Rev. 2.1: 60 ms; Linux fxas21002c_core.c: 62 ms */
#define FXAS_TURN_ON_US 60000.0      /* the first sample after Standby -> Active (datasheet) */

static const struct {
	double odr_hz;
	uint8_t dr;
} fxas_odr_table[] = { /* CTRL_REG1.DR, Linux fxas21002c_core.c (111 is also 12.5 Hz) */
	{ 800.0, 0 }, { 400.0, 1 }, { 200.0, 2 }, { 100.0, 3 }, { 50.0, 4 }, { 25.0, 5 }, { 12.5, 6 },
};

int fxas_dr_code(double odr_hz)
{
	for (size_t i = 0; i < sizeof(fxas_odr_table) / sizeof(fxas_odr_table[0]); i++)
		if (fabs(fxas_odr_table[i].odr_hz - odr_hz) < 1e-9)
			return fxas_odr_table[i].dr;
	return -EINVAL;
}

int fxas_fs_code(unsigned int range_dps)
{
	switch (range_dps) { /* CTRL_REG0.FS with FS_DOUBLE = 0, Linux fxas21002c_core.c */
	case 250: return FXAS_FS_250DPS;
	case 500: return FXAS_FS_500DPS;
	case 1000: return FXAS_FS_1000DPS;
	case 2000: return FXAS_FS_2000DPS;
	default: return -EINVAL;
	}
}

double fxas_sensitivity_mdps(unsigned int range_dps)
{
	switch (range_dps) { /* FS_DOUBLE = 0 (FXAS21002C datasheet Rev. 2.1, Table 35) */
	case 250: return 7.8125;
	case 500: return 15.625;
	case 1000: return 31.25;
	case 2000: return 62.5;
	default: return 0.0;
	}
}

/* Verified configuration write; record = log the pair for the file's descriptor. */
static int write_verify(struct fxas_state *st, const char *name, uint8_t reg, uint8_t val,
			uint8_t mask, bool record)
{
	return chip_write_verify(st->xp, st->cfg.addr, name, reg, val, mask, &st->fault,
				 record ? &st->log : NULL);
}

int fxas_probe(struct fxas_state *st, const struct xport *xp, const struct fxas_config *cfg)
{
	uint8_t id;
	int err;

	memset(st, 0, sizeof(*st));
	st->xp = xp;
	st->cfg = *cfg;
	if (fxas_dr_code(cfg->odr_hz) < 0 || fxas_fs_code(cfg->range_dps) < 0)
		return -EINVAL;
	/* Datasheet sensitivity: 7.8125 / 15.625 / 31.25 / 62.5 mdps per LSB for +-250 / 500 / 1000 /
	 * 2000 dps (datasheet Rev. 2.1, Table 35), stored in rad/s per count. Note 7.8125 mdps x
	 * 32768 = 256 dps: the nominal range label is rounded, the sensitivity is the exact figure,
	 * so it is used directly rather than derived from the label (250/32768 would be 2.3 % low). */
	st->scale = fxas_sensitivity_mdps(cfg->range_dps) * 1e-3 * M_PI / 180.0;

	err = xport_read_reg(xp, cfg->addr, FXAS_REG_WHO_AM_I, &id);
	if (err < 0)
		return err;
	st->who_am_i = id;
	if (id == FXAS_WHO_AM_I_ENG) {
		st->engineering_sample = true;
		return 0;
	}
	if (id != FXAS_WHO_AM_I_PROD) {
		chip_fault_set(&st->fault, "WHO_AM_I", FXAS_REG_WHO_AM_I, FXAS_WHO_AM_I_PROD, id);
		return -ENODEV;
	}
	return 0;
}

int fxas_reset(struct fxas_state *st)
{
	/* Soft reset: CTRL_REG1.RST; the chip answers again with RST = 0 after its boot. */
	return chip_soft_reset(st->xp, st->cfg.addr, FXAS_REG_CTRL_REG1, FXAS_CTRL_REG1_RST_MASK,
			       "CTRL_REG1.RST (soft reset)", &st->fault);
}

/* CTRL_REG2 for the configured interrupts: sources enabled, routed to the INT pin, IPOL. */
static uint8_t fxas_ctrl2(const struct sensor_acq *a)
{
	uint8_t v = 0;

	if (a->int_fifo)
		v |= FXAS_CTRL_REG2_INT_EN_FIFO_MASK | (a->int_pin == 1 ? FXAS_CTRL_REG2_INT_CFG_FIFO_MASK : 0);
	if (a->int_drdy)
		v |= FXAS_CTRL_REG2_INT_EN_DRDY_MASK | (a->int_pin == 1 ? FXAS_CTRL_REG2_INT_CFG_DRDY_MASK : 0);
	if ((a->int_fifo || a->int_drdy) && a->int_active_high)
		v |= FXAS_CTRL_REG2_IPOL_MASK;
	return v; /* PP_OD = 0: push-pull */
}

int fxas_configure(struct fxas_state *st)
{
	const uint8_t addr = st->cfg.addr;
	uint8_t ctrl0, ctrl1, frame[SENSOR_FRAME_LEN];
	bool fifo;
	int err;

	st->log.n = 0;
	/* 1. Standby: register writes are only safe in Standby (NXP ISSDK fxas21002.h). */
	err = write_verify(st, "CTRL_REG1", FXAS_REG_CTRL_REG1, 0x00, 0xFF & ~FXAS_CTRL_REG1_RST_MASK,
			   false);
	if (err < 0)
		return err;
	/* 2. CTRL_REG0: full scale; BW = 00 (0.32 x ODR, the only value legal at every ODR);
	 *    HPF_EN = 0 (a high-pass filter would remove the bias drift Allan analysis measures). */
	ctrl0 = (uint8_t)(fxas_fs_code(st->cfg.range_dps) << FXAS_CTRL_REG0_FS_SHIFT);
	err = write_verify(st, "CTRL_REG0", FXAS_REG_CTRL_REG0, ctrl0, 0xFF, true);
	if (err < 0)
		return err;
	/* 3. CTRL_REG3: WRAPTOONE = 0 without the FIFO (a 7-byte burst from 0x00 is STATUS + X/Y/Z);
	 *    WRAPTOONE = 1 with it, so a burst from 0x00 runs F_STATUS, X..Z, then wraps 0x06 -> 0x01
	 *    through the next FIFO samples (datasheet §1.8; NXP ISSDK FIFO example). FS_DOUBLE = 0
	 *    (ranges as in the table); EXTCTRLEN = 0. */
	fifo = st->cfg.acq.fifo_watermark > 0;
	err = write_verify(st, "CTRL_REG3", FXAS_REG_CTRL_REG3,
			   fifo ? FXAS_CTRL_REG3_WRAPTOONE_MASK : 0x00, 0xFF, true);
	if (err < 0)
		return err;
	/* 4. F_SETUP: FIFO off (STATUS aliases DR_STATUS: ZYXDR/ZYXOW), or stop mode (F_MODE = 10:
	 *    when full it keeps the oldest 32 and takes no more, so what it holds stays contiguous
	 *    with the previous drain) with the watermark. */
	err = write_verify(st, "F_SETUP", FXAS_REG_F_SETUP,
			   fifo ? (uint8_t)((2u << FXAS_F_SETUP_F_MODE_SHIFT) | st->cfg.acq.fifo_watermark)
				: 0x00,
			   0xFF, true);
	if (err < 0)
		return err;
	/* 5. CTRL_REG2: the interrupts the acquisition mode waits on (none when polling). */
	err = write_verify(st, "CTRL_REG2", FXAS_REG_CTRL_REG2, fxas_ctrl2(&st->cfg.acq), 0xFF, true);
	if (err < 0)
		return err;
	/* 6. CTRL_REG1 = DR | ACTIVE: start measuring (READY is a status-like bit; not compared). */
	ctrl1 = (uint8_t)((fxas_dr_code(st->cfg.odr_hz) << FXAS_CTRL_REG1_DR_SHIFT) |
			  FXAS_CTRL_REG1_ACTIVE_MASK);
	err = write_verify(st, "CTRL_REG1", FXAS_REG_CTRL_REG1, ctrl1,
			   FXAS_CTRL_REG1_ST_MASK | FXAS_CTRL_REG1_DR_MASK | FXAS_CTRL_REG1_ACTIVE_MASK,
			   true);
	if (err < 0)
		return err;
	st->ctrl1 = ctrl1;
	/* 7. Standby -> Active takes 60 ms (datasheet); wait 62 ms (Linux) + one sample period so
	 *    the first sample is complete. */
	xport_delay_us(st->xp, FXAS_STANDBY_ACTIVE_US + (unsigned int)(1e6 / st->cfg.odr_hz));
	/* The first sample comes 60 ms after Active (datasheet), then one every period. */
	st->settle_samples = fifo ? 0 : chip_settle_count(FXAS_STANDBY_ACTIVE_US +
						     (unsigned int)(1e6 / st->cfg.odr_hz),
						     FXAS_TURN_ON_US, st->cfg.odr_hz);
	/* 8. Data produced before the transition finished is not valid: read once, discard. With
	 *    the FIFO on, the acquisition's first drain does this (a read here would take a sample
	 *    out of the FIFO unaccounted). */
	if (fifo)
		return 0;
	return xport_read_regs(st->xp, addr, FXAS_REG_STATUS, frame, sizeof(frame));
}

/* X/Y/Z as s16 big-endian (MSB at the lower address), Linux fxas21002c_core.c. */
static void fxas_decode_xyz(const uint8_t buf[6], int16_t raw[3])
{
	for (int i = 0; i < 3; i++)
		raw[i] = (int16_t)(uint16_t)((buf[2 * i] << 8) | buf[2 * i + 1]);
}

void fxas_decode_frame(const uint8_t buf[SENSOR_FRAME_LEN], struct imu_frame *f)
{
	f->status = buf[0];
	fxas_decode_xyz(buf + 1, f->raw);
}

int fxas_read_fifo(struct fxas_state *st, unsigned int want, struct fifo_burst *b)
{
	uint8_t buf[1 + 6 * SENSOR_FIFO_DEPTH];
	int err;

	if (want < 1 || want > SENSOR_FIFO_DEPTH)
		return -EINVAL;
	err = xport_read_regs(st->xp, st->cfg.addr, FXAS_REG_STATUS, buf, 1 + 6 * (size_t)want);
	if (err < 0)
		return err;
	sensor_fifo_decode(buf, want, fxas_decode_xyz, b);
	return 0;
}

int fxas_check(struct fxas_state *st)
{
	uint8_t v;
	int err = xport_read_reg(st->xp, st->cfg.addr, FXAS_REG_CTRL_REG1, &v);
	const uint8_t mask = FXAS_CTRL_REG1_DR_MASK | FXAS_CTRL_REG1_ACTIVE_MASK;

	if (err < 0)
		return err;
	return (v & mask) == (st->ctrl1 & mask) ? 0 : -ESTALE;
}

int fxas_read_frame(struct fxas_state *st, struct imu_frame *f)
{
	uint8_t buf[SENSOR_FRAME_LEN];
	int err = xport_read_regs(st->xp, st->cfg.addr, FXAS_REG_STATUS, buf, sizeof(buf));

	if (err < 0)
		return err;
	fxas_decode_frame(buf, f);
	return 0;
}

int fxas_read_temp(struct fxas_state *st, int16_t *raw)
{
	uint8_t v;
	int err = xport_read_reg(st->xp, st->cfg.addr, FXAS_REG_TEMP, &v);

	if (err < 0)
		return err;
	*raw = (int8_t)v; /* 8-bit two's complement, NXP ISSDK fxas21002.h */
	return 0;
}

int fxas_standby(struct fxas_state *st)
{
	return xport_write_reg(st->xp, st->cfg.addr, FXAS_REG_CTRL_REG1, 0x00);
}

void fxas_get_info(const struct fxas_state *st, struct sensor_info *info)
{
	memset(info, 0, sizeof(*info));
	info->chip = "FXAS21002C";
	info->kind = SENSOR_KIND_GYRO;
	info->who_am_i = st->who_am_i;
	info->raw_bits = 16;
	info->odr_hz = st->cfg.odr_hz;
	info->full_scale = st->cfg.range_dps * M_PI / 180.0;
	info->scale = st->scale;
	info->unit = "rad/s";
	snprintf(info->range_label, sizeof(info->range_label), "%udps", st->cfg.range_dps);
	info->oversampling = "none";
	info->has_temp = true;
	info->temp_scale = 1.0;
	chip_reg_log_export(&st->log, info);
}

static int fxas_ops_read_frame(void *drv, struct imu_frame *f)
{
	return fxas_read_frame(drv, f);
}

static int fxas_ops_read_temp(void *drv, int16_t *raw)
{
	return fxas_read_temp(drv, raw);
}

static int fxas_ops_read_fifo(void *drv, unsigned int want, struct fifo_burst *b)
{
	return fxas_read_fifo(drv, want, b);
}

static int fxas_ops_check(void *drv)
{
	return fxas_check(drv);
}

const struct sensor_ops fxas_sensor_ops = {
	.read_frame = fxas_ops_read_frame,
	.read_temp = fxas_ops_read_temp,
	.read_fifo = fxas_ops_read_fifo,
	.check = fxas_ops_check,
};
