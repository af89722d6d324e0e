/* selftest.c - the chips' self-test (selftest.h). */
#include "selftest.h"

#include <errno.h>
#include <string.h>

#include "chips.h"
#include "fxas21002c.h"
#include "fxas21002c_regs.h"
#include "i2c_dev.h"
#include "log.h"
#include "mma8451q.h"
#include "mma8451q_regs.h"

#define SELFTEST_GYRO_RANGE_DPS 250
#define SELFTEST_ACCEL_RANGE_G 4
#define SELFTEST_POLLS_PER_PERIOD 4  /* STATUS polled 4 times per sample period */
#define SELFTEST_MAX_PERIODS 8       /* per frame wanted, before giving up (-ETIMEDOUT) */

/* FXAS21002C: pass band of the CTRL_REG1.ST deflection, dps, every axis. The datasheet limits
 * were not available: 50..80 dps brackets the one report of +8191 LSB at +-250 dps (= +64 dps,
 * NXP Community thread 391207). Unverified. */
#define FXAS_ST_LO_DPS 50.0
#define FXAS_ST_HI_DPS 80.0

/* MMA8451Q: typical CTRL_REG2.ST deflection at +-4 g in LSB (2048 LSB/g): X +181 and Y +255 (NXP
 * support); Z about +1 g: +2031 LSB from measured off/on pairs (NXP Community thread "In 2g mode,
 * what is the offset values added..."; a quoted typical +1680 is unverified). Pass band: the
 * typical value +-50 %, which holds both Z figures. */
static const double mma_st_typ_lsb[3] = { 181.0, 255.0, 2031.0 };
#define MMA_ST_TOLERANCE 0.5
#define MMA_LSB_PER_G_4G 2048.0

void selftest_fxas_spec(uint8_t addr, double odr_hz, struct selftest_spec *s)
{
	*s = (struct selftest_spec){
		.chip = "FXAS21002C", .unit = "dps", .decimals = 1, .addr = addr,
		.active_reg = FXAS_REG_CTRL_REG1,
		.standby_clear = FXAS_CTRL_REG1_ACTIVE_MASK | FXAS_CTRL_REG1_READY_MASK,
		.active_set = FXAS_CTRL_REG1_ACTIVE_MASK,
		.st_reg = FXAS_REG_CTRL_REG1, .st_mask = FXAS_CTRL_REG1_ST_MASK,
		/* Standby -> Active 60 ms (datasheet), 62 ms as Linux waits, plus one period. */
		.settle_us = 62000 + (unsigned int)(1e6 / odr_hz),
		.period_us = (unsigned int)(1e6 / odr_hz),
		.unit_per_count = fxas_sensitivity_mdps(SELFTEST_GYRO_RANGE_DPS) / 1000.0,
		.lo = { FXAS_ST_LO_DPS, FXAS_ST_LO_DPS, FXAS_ST_LO_DPS },
		.hi = { FXAS_ST_HI_DPS, FXAS_ST_HI_DPS, FXAS_ST_HI_DPS },
		.decode = fxas_decode_frame,
	};
}

void selftest_mma_spec(uint8_t addr, double odr_hz, struct selftest_spec *s)
{
	*s = (struct selftest_spec){
		.chip = "MMA8451Q", .unit = "g", .decimals = 3, .addr = addr,
		.active_reg = MMA_REG_CTRL_REG1, .standby_clear = MMA_CTRL_REG1_ACTIVE_MASK,
		.active_set = MMA_CTRL_REG1_ACTIVE_MASK,
		.st_reg = MMA_REG_CTRL_REG2, .st_mask = MMA_CTRL_REG2_ST_MASK,
		/* Turn-on time 2/ODR + 1 ms, one period more, at least 20 ms (as mma_configure). */
		.settle_us = (unsigned int)(3e6 / odr_hz) + 1000 < 20000
				     ? 20000 : (unsigned int)(3e6 / odr_hz) + 1000,
		.period_us = (unsigned int)(1e6 / odr_hz),
		.unit_per_count = 1.0 / MMA_LSB_PER_G_4G,
		.decode = mma_decode_frame,
	};
	for (int a = 0; a < 3; a++) {
		s->lo[a] = mma_st_typ_lsb[a] * (1.0 - MMA_ST_TOLERANCE) / MMA_LSB_PER_G_4G;
		s->hi[a] = mma_st_typ_lsb[a] * (1.0 + MMA_ST_TOLERANCE) / MMA_LSB_PER_G_4G;
	}
}

/* Mean of n new frames (ZYXDR set), in unit; the first `skip` new frames are dropped. */
static int average(const struct xport *xp, const struct selftest_spec *s, unsigned int skip,
		   unsigned int n, double mean[3])
{
	unsigned int poll_us = s->period_us / SELFTEST_POLLS_PER_PERIOD;
	unsigned long polls = 0, max_polls;
	double sum[3] = { 0, 0, 0 };
	unsigned int got = 0;

	max_polls = (unsigned long)(skip + n) * SELFTEST_MAX_PERIODS * SELFTEST_POLLS_PER_PERIOD;
	while (got < skip + n) {
		uint8_t buf[SENSOR_FRAME_LEN];
		struct imu_frame f;
		int err;

		if (polls++ == max_polls)
			return -ETIMEDOUT;
		err = xport_read_regs(xp, s->addr, 0x00, buf, sizeof(buf));
		if (err < 0)
			return err;
		s->decode(buf, &f);
		if (!(f.status & SENSOR_STATUS_ZYXDR_MASK)) {
			xport_delay_us(xp, poll_us ? poll_us : 1);
			continue;
		}
		if (got++ < skip)
			continue;
		for (int a = 0; a < 3; a++)
			sum[a] += f.raw[a];
	}
	for (int a = 0; a < 3; a++)
		mean[a] = sum[a] / n * s->unit_per_count;
	return 0;
}

/* Standby, the self-test bit to `on` (read back), Active, settle. */
static int switch_self_test(const struct xport *xp, const struct selftest_spec *s, bool on)
{
	uint8_t v;
	int err;

	err = xport_update_bits(xp, s->addr, s->active_reg, s->standby_clear, 0);
	if (!err)
		err = xport_update_bits(xp, s->addr, s->st_reg, s->st_mask, on ? s->st_mask : 0);
	if (!err)
		err = xport_read_reg(xp, s->addr, s->st_reg, &v);
	if (!err && !(v & s->st_mask) != !on)
		err = -EIO;
	if (err < 0 || !on)
		return err;
	err = xport_update_bits(xp, s->addr, s->active_reg, s->active_set, s->active_set);
	if (!err)
		xport_delay_us(xp, s->settle_us);
	return err;
}

int selftest_run(const struct xport *xp, const struct selftest_spec *s, unsigned int nsamples,
		 struct selftest_result *r)
{
	int err;

	memset(r, 0, sizeof(*r));
	err = average(xp, s, SELFTEST_DISCARD, nsamples, r->off);
	if (!err)
		err = switch_self_test(xp, s, true);
	if (!err)
		err = average(xp, s, SELFTEST_DISCARD, nsamples, r->on);
	/* Always: Standby with the bit clear (the error of the measurement wins). */
	{
		int e2 = switch_self_test(xp, s, false);

		if (!err)
			err = e2;
	}
	if (err < 0)
		return err;
	for (int a = 0; a < 3; a++) {
		r->deflection[a] = r->on[a] - r->off[a];
		r->pass[a] = r->deflection[a] >= s->lo[a] && r->deflection[a] <= s->hi[a];
	}
	return 0;
}

unsigned int selftest_print(FILE *f, const struct selftest_spec *s,
			    const struct selftest_result *r)
{
	unsigned int failed = 0;

	for (int a = 0; a < 3; a++) {
		fprintf(f, "%s %c: deflection %+.*f %s (pass %.3g..%.3g)%s\n", s->chip, "XYZ"[a],
			s->decimals, r->deflection[a], s->unit, s->lo[a], s->hi[a],
			r->pass[a] ? "" : " FAILED");
		failed += !r->pass[a];
	}
	return failed;
}

/* A failed bring-up or self-test step as one line on stderr; returns EXIT_SETUP. */
static int chip_error(const char *chip, uint8_t addr, const char *bus, const char *step, int err,
		      const struct chip_fault *fault)
{
	if (err == -ENXIO || err == -EREMOTEIO)
		log_msg("no %s at 0x%02X on %s: %s", chip, addr, bus, strerror(-err));
	else if (err == -ENODEV && fault && fault->valid)
		log_msg("%s at 0x%02X on %s: WHO_AM_I (reg 0x%02X) reads 0x%02X, expected 0x%02X",
			chip, addr, bus, fault->reg, fault->actual, fault->expected);
	else if (err == -EIO && !fault)
		log_msg("%s at 0x%02X on %s: %s: the self-test bit did not take", chip, addr, bus,
			step);
	else if (err == -ETIMEDOUT && !fault)
		log_msg("%s at 0x%02X on %s: %s: no new data (ZYXDR never set)", chip, addr, bus, step);
	else
		log_msg("%s at 0x%02X on %s: %s failed: %s", chip, addr, bus, step, strerror(-err));
	return EXIT_SETUP;
}

/* The measurement and its report for a chip that is up; EXIT_OK or EXIT_SETUP. */
static int measure(const struct cli_config *c, const struct xport *xp,
		   const struct selftest_spec *spec, unsigned int *failed)
{
	struct selftest_result res;
	int err = selftest_run(xp, spec, SELFTEST_SAMPLES, &res);

	if (err < 0)
		return chip_error(spec->chip, spec->addr, c->bus_path, "self-test", err, NULL);
	*failed += selftest_print(stdout, spec, &res);
	return EXIT_OK;
}

/* One chip: brought up as for a recording (chips.h), at the range its pass band is quoted at,
 * measured, left in Standby. */
static int test_chip(const struct cli_config *c, const struct xport *xp,
		     const struct chip_driver *drv, uint8_t addr, unsigned int range,
		     void (*spec_of)(uint8_t addr, double odr_hz, struct selftest_spec *s),
		     unsigned int *failed)
{
	struct chip chip = { .drv = drv, .cfg = { .addr = addr, .range = range,
						  .odr_hz = c->rate_hz } };
	struct selftest_spec spec;
	const char *step;
	int err, code;

	err = chip_bring_up(&chip, xp, &step);
	if (err < 0)
		return chip_error(drv->name, addr, c->bus_path, step, err, chip_fault(&chip));
	spec_of(addr, c->rate_hz, &spec);
	code = measure(c, xp, &spec, failed);
	(void)chip_standby(&chip);
	return code;
}

int selftest_main(const struct cli_config *c)
{
	struct i2c_dev bus;
	unsigned int failed = 0;
	char msg[512];
	int err, code = EXIT_OK;

	err = i2c_dev_open(&bus, c->bus_path);
	if (err < 0) {
		i2c_dev_describe_open_error(err, c->bus_path, msg, sizeof(msg));
		log_msg("%s", msg);
		return EXIT_SETUP;
	}
	if (c->use_gyro)
		code = test_chip(c, i2c_dev_xport(&bus), &chip_driver_fxas21002c, c->gyro_addr,
				 SELFTEST_GYRO_RANGE_DPS, selftest_fxas_spec, &failed);
	if (code == EXIT_OK && c->use_accel)
		code = test_chip(c, i2c_dev_xport(&bus), &chip_driver_mma8451q, c->accel_addr,
				 SELFTEST_ACCEL_RANGE_G, selftest_mma_spec, &failed);
	i2c_dev_close(&bus);
	if (code != EXIT_OK)
		return code;
	if (failed) {
		printf("self-test FAILED: %u %s outside the pass band\n", failed,
		       failed == 1 ? "axis" : "axes");
		return EXIT_SELFTEST_FAILED;
	}
	printf("self-test passed\n");
	return EXIT_OK;
}
