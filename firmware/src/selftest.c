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
#include "selftest_json.h"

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
		.chip = "FXAS21002C", .unit = "dps", .range = SELFTEST_GYRO_RANGE_DPS,
		.decimals = 1, .addr = addr,
		.id_reg = FXAS_REG_WHO_AM_I, .id_expected = FXAS_WHO_AM_I_PROD,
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
		.chip = "MMA8451Q", .unit = "g", .range = SELFTEST_ACCEL_RANGE_G, .decimals = 3,
		.addr = addr, .id_reg = MMA_REG_WHO_AM_I, .id_expected = MMA_WHO_AM_I_VALUE,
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

const char *selftest_status_name(enum selftest_status st)
{
	static const char *const names[] = { "passed", "failed", "absent", "wrong_who_am_i",
					     "error" };

	return (unsigned int)st < sizeof(names) / sizeof(names[0]) ? names[st] : "?";
}

void selftest_chip_error(struct selftest_chip *ch, const char *bus, const char *step, int err,
			 const struct chip_fault *fault)
{
	const char *chip = ch->spec.chip;
	unsigned int addr = ch->spec.addr;
	char *m = ch->error;
	size_t n = sizeof(ch->error);

	ch->status = SELFTEST_ERROR;
	if (err == -ENXIO || err == -EREMOTEIO) {
		ch->status = SELFTEST_ABSENT;
		snprintf(m, n, "no %s at 0x%02X on %s: %s", chip, addr, bus, strerror(-err));
	} else if (err == -ENODEV && fault && fault->valid) {
		ch->status = SELFTEST_WRONG_ID;
		ch->id_read = true;
		ch->id = fault->actual;
		snprintf(m, n, "%s at 0x%02X on %s: WHO_AM_I (reg 0x%02X) reads 0x%02X, expected "
			 "0x%02X", chip, addr, bus, fault->reg, fault->actual, fault->expected);
	} else if (err == -EIO && !fault) {
		snprintf(m, n, "%s at 0x%02X on %s: %s: the self-test bit did not take", chip, addr,
			 bus, step);
	} else if (err == -ETIMEDOUT && !fault) {
		snprintf(m, n, "%s at 0x%02X on %s: %s: no new data (ZYXDR never set)", chip, addr,
			 bus, step);
	} else {
		snprintf(m, n, "%s at 0x%02X on %s: %s failed: %s", chip, addr, bus, step,
			 strerror(-err));
	}
}

/* One chip: brought up as for a recording (chips.h), at the range its pass band is quoted at,
 * WHO_AM_I read for the report, measured, left in Standby. */
static void test_chip(const struct cli_config *c, const struct xport *xp,
		      const struct chip_driver *drv, const char *sensor, uint8_t addr,
		      void (*spec_of)(uint8_t addr, double odr_hz, struct selftest_spec *s),
		      struct selftest_chip *ch)
{
	struct chip chip = { .drv = drv, .cfg = { .addr = addr, .odr_hz = c->rate_hz } };
	unsigned int failed = 0;
	const char *step;
	int err;

	memset(ch, 0, sizeof(*ch));
	ch->sensor = sensor;
	spec_of(addr, c->rate_hz, &ch->spec);
	chip.cfg.range = ch->spec.range;
	err = chip_bring_up(&chip, xp, &step);
	if (err < 0) {
		selftest_chip_error(ch, c->bus_path, step, err, chip_fault(&chip));
		log_msg("%s", ch->error);
		return;
	}
	err = xport_read_reg(xp, addr, ch->spec.id_reg, &ch->id);
	ch->id_read = err == 0;
	if (!err)
		err = selftest_run(xp, &ch->spec, SELFTEST_SAMPLES, &ch->res);
	if (err < 0) {
		selftest_chip_error(ch, c->bus_path, ch->id_read ? "self-test" : "WHO_AM_I read",
				    err, NULL);
		log_msg("%s", ch->error);
	} else {
		for (int a = 0; a < 3; a++)
			failed += !ch->res.pass[a];
		ch->status = failed ? SELFTEST_FAILED : SELFTEST_PASSED;
	}
	(void)chip_standby(&chip);
}

/* The text report: each measured chip's axes, then the verdict unless a chip could not be
 * measured (its reason is already on stderr). */
static void print_text(const struct selftest_chip *chips, size_t n, bool all_measured)
{
	unsigned int failed = 0;

	for (size_t i = 0; i < n; i++)
		if (chips[i].status == SELFTEST_PASSED || chips[i].status == SELFTEST_FAILED)
			failed += selftest_print(stdout, &chips[i].spec, &chips[i].res);
	if (!all_measured)
		return;
	if (failed)
		printf("self-test FAILED: %u %s outside the pass band\n", failed,
		       failed == 1 ? "axis" : "axes");
	else
		printf("self-test passed\n");
}

int selftest_main(const struct cli_config *c)
{
	struct selftest_chip chips[2];
	struct i2c_dev bus;
	bool all_measured = true, any_failed = false;
	size_t n = 0;
	char msg[512];
	int err;

	err = i2c_dev_open(&bus, c->bus_path);
	if (err < 0) {
		i2c_dev_describe_open_error(err, c->bus_path, msg, sizeof(msg));
		log_msg("%s", msg);
		if (c->json)
			(void)selftest_json_print(stdout, c->bus_path, msg, NULL, 0);
		return EXIT_SETUP;
	}
	if (c->use_gyro)
		test_chip(c, i2c_dev_xport(&bus), &chip_driver_fxas21002c, "gyro", c->gyro_addr,
			  selftest_fxas_spec, &chips[n++]);
	if (c->use_accel)
		test_chip(c, i2c_dev_xport(&bus), &chip_driver_mma8451q, "accel", c->accel_addr,
			  selftest_mma_spec, &chips[n++]);
	i2c_dev_close(&bus);
	for (size_t i = 0; i < n; i++) {
		all_measured &= chips[i].status == SELFTEST_PASSED ||
				chips[i].status == SELFTEST_FAILED;
		any_failed |= chips[i].status == SELFTEST_FAILED;
	}
	if (!c->json)
		print_text(chips, n, all_measured);
	else if (selftest_json_print(stdout, c->bus_path, NULL, chips, n) < 0) {
		log_msg("cannot write the self-test report to stdout");
		return EXIT_INTERNAL;
	}
	if (!all_measured)
		return EXIT_SETUP;
	return any_failed ? EXIT_SELFTEST_FAILED : EXIT_OK;
}
