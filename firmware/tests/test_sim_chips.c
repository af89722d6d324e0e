/*
 * test_sim_chips.c - register-level behaviour of the simulated FXAS21002C and MMA8451Q.
 *
 * Includes the model sources directly (they take time as a parameter and never touch a clock).
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <string.h>

#include "noise.c"
#include "signal.c"
#include "simclock.c"
#include "truth.c"
#include "scenario.c"
#include "fxas_model.c"
#include "mma_model.c"

#define MS 1000000ll


struct rig {
	struct scenario scn;
	struct fxas g;
	struct mma a;
};

static int rig_setup(void **state)
{
	static struct rig r;
	memset(&r, 0, sizeof(r));
	scenario_defaults(&r.scn);
	sim_fxas_init(&r.g, &r.scn.gyro, r.scn.seed, 0);
	sim_mma_init(&r.a, &r.scn.accel, r.scn.seed, 0);
	*state = &r;
	return 0;
}

static uint8_t rd1(struct chip *c, uint8_t reg, int64_t now)
{
	uint8_t v = 0xEE;
	assert_int_equal(c->ops->read(c, reg, &v, 1, now), 0);
	return v;
}

static int wr1(struct chip *c, uint8_t reg, uint8_t v, int64_t now)
{
	return c->ops->write(c, reg, &v, 1, now);
}

/* FXAS: +-250 dps, given DR, active from standby at t. */
static void fxas_go(struct fxas *g, uint8_t dr, int64_t t)
{
	assert_int_equal(wr1(&g->chip, FXAS_REG_CTRL_REG0, 0x03, t), 0);
	assert_int_equal(wr1(&g->chip, FXAS_REG_CTRL_REG1, (uint8_t)(dr << 2 | 0x02), t), 0);
}

/* MMA: +-2 g, high-res, LNOISE, given DR, active at t. */
static void mma_go(struct mma *a, uint8_t dr, int64_t t)
{
	assert_int_equal(wr1(&a->chip, MMA_REG_CTRL_REG2, 0x02, t), 0);
	assert_int_equal(wr1(&a->chip, MMA_REG_CTRL_REG1, (uint8_t)(dr << 3 | 0x05), t), 0);
}

static int64_t sample_time(const struct sample_clock *sc, uint64_t k)
{
	return sc->t_valid + (int64_t)ceil((double)k * sc->period_ns);
}

static void test_who_am_i(void **state)
{
	struct rig *r = *state;
	assert_int_equal(rd1(&r->g.chip, FXAS_REG_WHO_AM_I, 0), 0xD7);
	assert_int_equal(rd1(&r->a.chip, MMA_REG_WHO_AM_I, 0), 0x1A);
	r->scn.gyro.who_am_i = 0xD6;
	sim_fxas_init(&r->g, &r->scn.gyro, 1, 0);
	assert_int_equal(rd1(&r->g.chip, FXAS_REG_WHO_AM_I, 0), 0xD6);
}

static void test_reset_values(void **state)
{
	struct rig *r = *state;
	uint8_t regs[0x40];

	assert_int_equal(r->g.chip.ops->read(&r->g.chip, 0x09, regs, 0x0D, 0), 0);
	for (int i = 0; i < 0x0D; i++) {
		int reg = 0x09 + i;
		if (reg == FXAS_REG_WHO_AM_I)
			assert_int_equal(regs[i], 0xD7);
		else if (reg == FXAS_REG_INT_SRC_FLAG)
			assert_int_equal(regs[i], FXAS_INT_BOOTEND);
		else if (reg == FXAS_REG_TEMP)
			assert_int_equal(regs[i], 25);
		else
			assert_int_equal(regs[i], 0);
	}
	assert_int_equal(rd1(&r->g.chip, 0x16, 0), 0); /* reserved */
	assert_int_equal(rd1(&r->g.chip, 0xFF, 0), 0);
	/* MMA: everything 0 except WHO_AM_I and the portrait/landscape defaults */
	assert_int_equal(r->a.chip.ops->read(&r->a.chip, 0x09, regs, 0x29, 0), 0);
	for (int i = 0; i < 0x29; i++) {
		int reg = 0x09 + i;
		uint8_t want = reg == 0x0D ? 0x1A : reg == 0x11 ? 0x80 : reg == 0x13 ? 0x44
			       : reg == 0x14 ? 0x84 : 0;
		assert_int_equal(regs[i], want);
	}
	/* configure, then soft-reset: defaults again */
	assert_int_equal(wr1(&r->a.chip, MMA_REG_XYZ_DATA_CFG, 0x01, 0), 0);
	assert_int_equal(rd1(&r->a.chip, MMA_REG_XYZ_DATA_CFG, 0), 0x01);
	assert_int_equal(wr1(&r->a.chip, MMA_REG_CTRL_REG2, 0x40, 0), 0);
	assert_int_equal(rd1(&r->a.chip, MMA_REG_XYZ_DATA_CFG, 2 * MS), 0x00);
	assert_int_equal(wr1(&r->g.chip, FXAS_REG_CTRL_REG0, 0x03, 0), 0);
	assert_int_equal(wr1(&r->g.chip, FXAS_REG_CTRL_REG1, 0x40, 0), -EREMOTEIO);
	assert_int_equal(rd1(&r->g.chip, FXAS_REG_CTRL_REG0, 2 * MS), 0x00);
}

static void test_reset_window(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip, *g = &r->g.chip;

	/* MMA: the RST write is ACKed, then the address is NACKed for ~1 ms */
	assert_int_equal(a->ops->ack(a, 10 * MS), 0);
	assert_int_equal(wr1(a, MMA_REG_CTRL_REG2, 0x40, 10 * MS), 0);
	assert_int_equal(a->ops->ack(a, 10 * MS), -EREMOTEIO);
	assert_int_equal(a->ops->ack(a, 10 * MS + MS - 1), -EREMOTEIO);
	assert_int_equal(a->ops->ack(a, 11 * MS), 0);
	assert_int_equal(rd1(a, MMA_REG_CTRL_REG2, 11 * MS) & 0x40, 0);
	/* FXAS: the RST write is not ACKed; RST reads 1 while booting, then BOOTEND */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x40, 10 * MS), -EREMOTEIO);
	assert_int_equal(g->ops->ack(g, 10 * MS), 0);
	assert_int_equal(rd1(g, FXAS_REG_INT_SRC_FLAG, 10 * MS) & FXAS_INT_BOOTEND, 0);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG1, 10 * MS + MS / 2), 0x40);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG1, 11 * MS), 0x00);
	assert_int_equal(rd1(g, FXAS_REG_INT_SRC_FLAG, 11 * MS) & FXAS_INT_BOOTEND,
			 FXAS_INT_BOOTEND);
	assert_int_equal(rd1(g, FXAS_REG_INT_SRC_FLAG, 11 * MS) & FXAS_INT_BOOTEND, 0);
	/* scenario option: the reset write ACKed */
	r->scn.gyro.reset_write_acked = true;
	sim_fxas_init(&r->g, &r->scn.gyro, 1, 0);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x40, 0), 0);
}

static void test_standby_only_config(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip, *g = &r->g.chip;

	/* MMA: config writes accepted in standby, ignored when active */
	assert_int_equal(wr1(a, MMA_REG_XYZ_DATA_CFG, 0x01, 0), 0);
	assert_int_equal(wr1(a, MMA_REG_CTRL_REG1, 0x19, 0), 0); /* 100 Hz, active */
	assert_int_equal(rd1(a, MMA_REG_SYSMOD, 0), 0x01);
	assert_int_equal(wr1(a, MMA_REG_XYZ_DATA_CFG, 0x02, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_XYZ_DATA_CFG, MS), 0x01);
	/* F_SETUP while active: only from or to F_MODE = 00 (disable first) */
	assert_int_equal(wr1(a, MMA_REG_F_SETUP, 0x40, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_F_SETUP, MS), 0x40);
	assert_int_equal(wr1(a, MMA_REG_F_SETUP, 0x80, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_F_SETUP, MS), 0x40);
	assert_int_equal(wr1(a, MMA_REG_F_SETUP, 0x00, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_F_SETUP, MS), 0x00);
	/* OFF_X, CTRL_REG2..5 are standby-only too */
	assert_int_equal(wr1(a, MMA_REG_OFF_X, 0x10, MS), 0);
	assert_int_equal(wr1(a, MMA_REG_CTRL_REG4, 0x01, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_OFF_X, MS), 0x00);
	assert_int_equal(rd1(a, MMA_REG_CTRL_REG4, MS), 0x00);
	/* CTRL_REG1 while active: only ACTIVE acts (DR change ignored) */
	assert_int_equal(wr1(a, MMA_REG_CTRL_REG1, 0x01, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_CTRL_REG1, MS), 0x19);
	assert_int_equal(wr1(a, MMA_REG_CTRL_REG1, 0x00, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_CTRL_REG1, MS), 0x18);
	assert_int_equal(rd1(a, MMA_REG_SYSMOD, MS), 0x00);
	assert_int_equal(wr1(a, MMA_REG_XYZ_DATA_CFG, 0x02, MS), 0);
	assert_int_equal(rd1(a, MMA_REG_XYZ_DATA_CFG, MS), 0x02);

	/* FXAS: CTRL_REG0 accepted in standby and ready; the rest in standby only */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x01, 0), 0); /* ready */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG0, 0x02, 0), 0);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG0, 0), 0x02);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG2, 0x0C, 0), 0);
	assert_int_equal(wr1(g, FXAS_REG_F_SETUP, 0x40, 0), 0);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG3, 0x08, 0), 0);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG2, 0), 0x00);
	assert_int_equal(rd1(g, FXAS_REG_F_SETUP, 0), 0x00);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG3, 0), 0x00);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x00, 0), 0); /* standby */
	assert_int_equal(wr1(g, FXAS_REG_RT_THS, 0x33, 0), 0);
	assert_int_equal(rd1(g, FXAS_REG_RT_THS, 0), 0x33);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x01, 0), 0); /* ready */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x0E, 0), 0); /* 100 Hz active */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG0, 0x03, MS), 0);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG3, 0x08, MS), 0);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG0, MS), 0x02);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG3, MS), 0x00);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x02, MS), 0); /* DR change ignored */
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG1, MS), 0x0E);
}

static void test_read_only_registers(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip, *g = &r->g.chip;
	const uint8_t ro_g[] = { 0x00, 0x07, 0x08, 0x0A, 0x0B, 0x0C, 0x0F, 0x12, 0x16, 0x30 };
	const uint8_t ro_a[] = { 0x00, 0x0B, 0x0C, 0x0D, 0x10, 0x16, 0x1E, 0x22, 0x07, 0x40 };

	for (size_t i = 0; i < sizeof(ro_g); i++) {
		uint8_t before = rd1(g, ro_g[i], 0);
		assert_int_equal(wr1(g, ro_g[i], 0x5A, 0), 0);
		if (ro_g[i] != FXAS_REG_INT_SRC_FLAG) /* BOOTEND clears on read */
			assert_int_equal(rd1(g, ro_g[i], 0), before);
		assert_int_not_equal(rd1(g, ro_g[i], 0), 0x5A);
	}
	for (size_t i = 0; i < sizeof(ro_a); i++) {
		uint8_t before = rd1(a, ro_a[i], 0);
		assert_int_equal(wr1(a, ro_a[i], 0x5A, 0), 0);
		assert_int_equal(rd1(a, ro_a[i], 0), before);
	}
}

static void test_fxas_auto_increment(void **state)
{
	struct rig *r = *state;
	struct fxas *g = &r->g;
	uint8_t b[9];

	fxas_go(g, 3, 0);
	int64_t t = sample_time(&g->sc, 0);
	assert_int_equal(g->chip.ops->read(&g->chip, 0x00, b, 8, t), 0);
	assert_int_equal(b[0], 0x0F);
	assert_int_equal(b[7], 0x00); /* wrapped to STATUS, now cleared by the MSB reads */
	assert_int_equal(g->chip.ptr, 0x01);
	/* WRAPTOONE needs standby/ready */
	assert_int_equal(wr1(&g->chip, FXAS_REG_CTRL_REG1, 0x0C, t), 0);
	assert_int_equal(wr1(&g->chip, FXAS_REG_CTRL_REG3, FXAS_CTRL3_WRAPTOONE, t), 0);
	fxas_go(g, 3, t);
	t = sample_time(&g->sc, 0);
	assert_int_equal(g->chip.ops->read(&g->chip, 0x01, b, 8, t), 0);
	assert_memory_equal(b + 6, b, 2); /* wrapped to OUT_X_MSB */
	assert_int_equal(g->chip.ptr, 0x03);
	/* ordinary registers increment linearly */
	assert_int_equal(g->chip.ops->read(&g->chip, 0x0C, b, 2, t), 0);
	assert_int_equal(b[0], 0xD7);
	assert_int_equal(b[1], 0x03);
}

static void test_mma_auto_increment(void **state)
{
	struct rig *r = *state;
	struct mma *a = &r->a;
	uint8_t b[8], f[4];

	mma_go(a, 3, 0);
	int64_t t = sample_time(&a->sc, 0);
	assert_int_equal(a->chip.ops->read(&a->chip, 0x00, b, 8, t), 0);
	assert_int_equal(b[0], 0x0F);
	assert_int_equal(b[7], 0x00); /* 0x06 -> 0x00 */
	/* F_READ: 0x00, X_MSB, Y_MSB, Z_MSB, then back to 0x00 */
	assert_int_equal(wr1(&a->chip, MMA_REG_CTRL_REG1, 0x18, t), 0);
	assert_int_equal(wr1(&a->chip, MMA_REG_CTRL_REG1, 0x1F, t), 0);
	t = sample_time(&a->sc, 0);
	assert_int_equal(a->chip.ops->read(&a->chip, 0x00, f, 4, t), 0);
	assert_int_equal(f[0], 0x0F);
	double v[3];
	sim_mma_sample_true(a, 0, v);
	for (int ax = 0; ax < 3; ax++) {
		int32_t q = sim_noise_quantise(v[ax], sim_mma_lsb_g(a), -8192, 8191);
		assert_int_equal(f[1 + ax], (uint8_t)((uint16_t)(q * 4) >> 8));
	}
	assert_int_equal(a->chip.ptr, 0x00);
	assert_int_equal(a->chip.ops->read(&a->chip, MMA_REG_OFF_Z, b, 2, t), 0);
	assert_int_equal(b[1], 0x1A); /* 0x31 -> 0x0D */
}

static void test_dr_ow_set_clear(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip;
	uint8_t b[7];

	fxas_go(&r->g, 3, 0);
	int64_t t0 = sample_time(&r->g.sc, 0);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, t0 - 1), 0x00);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, t0), 0x0F);
	assert_int_equal(rd1(g, FXAS_REG_STATUS, t0), 0x0F); /* alias when F_MODE = 0 */
	/* reading X MSB only clears XDR; ZYXDR stays until all MSBs are read */
	(void)rd1(g, 0x01, t0);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, t0), 0x0E);
	assert_int_equal(g->ops->read(g, 0x00, b, 7, t0), 0);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, t0), 0x00);
	/* next sample unread, one more arrives: overwrite */
	int64_t t2 = sample_time(&r->g.sc, 2);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, sample_time(&r->g.sc, 1)), 0x0F);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, t2), 0xFF);
	assert_int_equal(g->ops->read(g, 0x00, b, 7, t2), 0);
	assert_int_equal(b[0], 0xFF);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, t2), 0x00); /* OW cleared with DR */
	/* two samples between looks also counts as an overwrite */
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, sample_time(&r->g.sc, 4)), 0xFF);

	/* MMA, same rule */
	struct chip *a = &r->a.chip;
	mma_go(&r->a, 3, 0);
	int64_t m0 = sample_time(&r->a.sc, 0);
	assert_int_equal(rd1(a, MMA_REG_STATUS, m0 - 1), 0x00);
	assert_int_equal(rd1(a, MMA_REG_STATUS, m0), 0x0F);
	assert_int_equal(a->ops->read(a, 0x00, b, 7, m0), 0);
	assert_int_equal(rd1(a, MMA_REG_STATUS, m0), 0x00);
	assert_int_equal(rd1(a, MMA_REG_STATUS, sample_time(&r->a.sc, 1)), 0x0F);
	assert_int_equal(rd1(a, MMA_REG_STATUS, sample_time(&r->a.sc, 2)), 0xFF);
	assert_int_equal(rd1(a, MMA_REG_INT_SOURCE, sample_time(&r->a.sc, 2)) & 1, 1);
}

static void test_coherent_burst(void **state)
{
	struct rig *r = *state;
	struct fxas *g = &r->g;
	uint8_t b[7], lsb[1];
	double v[3];

	fxas_go(g, 0, 0); /* 800 Hz */
	for (uint64_t k = 0; k < 50; k += 7) {
		int64_t t = sample_time(&g->sc, k) + 1000;
		assert_int_equal(g->chip.ops->read(&g->chip, 0x00, b, 7, t), 0);
		sim_fxas_sample_true(g, k, v);
		for (int ax = 0; ax < 3; ax++) {
			int16_t want = (int16_t)sim_noise_quantise(v[ax], sim_fxas_lsb_dps(g), -32768,
								   32767);
			assert_int_equal((int16_t)(b[1 + 2 * ax] << 8 | b[2 + 2 * ax]), want);
		}
	}
	/* MMA: a burst read is one sample even if the next arrives meanwhile; output registers
	 * then hold the newest sample */
	struct mma *a = &r->a;
	mma_go(a, 0, 0);
	int64_t t = sample_time(&a->sc, 3);
	assert_int_equal(a->chip.ops->read(&a->chip, 0x00, b, 7, t), 0);
	sim_mma_sample_true(a, 3, v);
	int16_t want = (int16_t)(sim_noise_quantise(v[2], sim_mma_lsb_g(a), -8192, 8191) * 4);
	assert_int_equal((int16_t)(b[5] << 8 | b[6]), want);
	assert_int_equal(a->chip.ops->read(&a->chip, 0x06, lsb, 1, sample_time(&a->sc, 4)), 0);
	sim_mma_sample_true(a, 4, v);
	want = (int16_t)(sim_noise_quantise(v[2], sim_mma_lsb_g(a), -8192, 8191) * 4);
	assert_int_equal(lsb[0], (uint8_t)want);
}

static void test_startup_window(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip, *a = &r->a.chip;

	/* FXAS standby -> active: 60 ms */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x0E, 100 * MS), 0);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, 159 * MS), 0x00);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, 160 * MS), 0x0F);
	/* ready -> active: 7 ms */
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x0D, 200 * MS), 0);
	assert_int_equal(wr1(g, FXAS_REG_CTRL_REG1, 0x0E, 300 * MS), 0);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, 306 * MS), 0x00);
	assert_int_equal(rd1(g, FXAS_REG_DR_STATUS, 307 * MS), 0x0F);
	/* MMA at 100 Hz: 2/ODR + 1 ms = 21 ms; output registers stay 0 before */
	assert_int_equal(wr1(a, MMA_REG_CTRL_REG1, 0x19, 100 * MS), 0);
	uint8_t b[7];
	assert_int_equal(a->ops->read(a, 0, b, 7, 121 * MS - 1), 0);
	assert_int_equal(b[0], 0);
	assert_int_equal(b[5], 0);
	assert_int_equal(rd1(a, MMA_REG_STATUS, 121 * MS), 0x0F);
}

static uint64_t count_samples(struct chip *c, int64_t from, int64_t to, int64_t step)
{
	uint64_t n = 0;
	uint8_t b[7];

	for (int64_t t = from; t <= to; t += step) {
		assert_int_equal(c->ops->read(c, 0, b, 7, t), 0);
		if (b[0] & 0x08)
			n++;
		if (b[0] & 0x80)
			n++; /* at 2x ODR polling at most one sample is lost per look */
	}
	return n;
}

static void test_odr_error(void **state)
{
	struct rig *r = *state;

	/* gyro +2000 ppm at 200 Hz over 100 s: 20040 samples; accel -1000 ppm: 19980 */
	fxas_go(&r->g, 2, 0);
	mma_go(&r->a, 2, 0);
	int64_t t0 = 100 * MS;
	(void)count_samples(&r->g.chip, t0, t0, 1); /* discard what start-up left */
	(void)count_samples(&r->a.chip, t0, t0, 1);
	uint64_t ng = count_samples(&r->g.chip, t0 + 2500000, t0 + 100000 * MS, 2500000);
	uint64_t na = count_samples(&r->a.chip, t0 + 2500000, t0 + 100000 * MS, 2500000);
	assert_in_range(ng, 20039, 20041);
	assert_in_range(na, 19979, 19981);
	/* exact count from the sample clock */
	assert_int_equal(sample_clock_count(&r->g.sc, r->g.sc.t_valid + 1000000 * MS - 1),
			 200400);
}

static void test_rng_determinism(void **state)
{
	struct rig *r = *state;
	static struct fxas g2, g3;
	uint8_t b1[7], b2[7], b3[7];

	sim_fxas_init(&g2, &r->scn.gyro, r->scn.seed, 0);
	sim_fxas_init(&g3, &r->scn.gyro, r->scn.seed + 1, 0);
	fxas_go(&r->g, 0, 0);
	fxas_go(&g2, 0, 0);
	fxas_go(&g3, 0, 0);
	int differ = 0;
	for (uint64_t k = 0; k < 100; k++) {
		/* different read instants within the sample, and an extra read on one model */
		int64_t t = sample_time(&r->g.sc, k);
		assert_int_equal(r->g.chip.ops->read(&r->g.chip, 0, b1, 7, t), 0);
		assert_int_equal(g2.chip.ops->read(&g2.chip, 0, b2, 7, t + 1000000), 0);
		assert_int_equal(g2.chip.ops->read(&g2.chip, 1, b2 + 1, 6, t + 1100000), 0);
		assert_int_equal(g3.chip.ops->read(&g3.chip, 0, b3, 7, t), 0);
		assert_memory_equal(b1 + 1, b2 + 1, 6);
		if (memcmp(b1 + 1, b3 + 1, 6))
			differ++;
	}
	assert_true(differ > 90);
	/* the generator itself */
	assert_true(sim_noise_gauss(1, 0, 0, 1, 5) == sim_noise_gauss(1, 0, 0, 1, 5));
	assert_true(sim_noise_gauss(1, 0, 0, 1, 5) != sim_noise_gauss(2, 0, 0, 1, 5));
	assert_true(sim_noise_gauss(1, 0, 0, 1, 5) != sim_noise_gauss(1, 0, 1, 1, 5));
	assert_true(sim_noise_gauss(1, 0, 0, 1, 5) != sim_noise_gauss(1, 1, 0, 1, 5));
}

static void test_quantise_saturate(void **state)
{
	struct rig *r = *state;
	uint8_t b[7];

	assert_int_equal(sim_noise_quantise(3.4 * 0.0078125, 0.0078125, -32768, 32767), 3);
	assert_int_equal(sim_noise_quantise(-3.6 * 0.0078125, 0.0078125, -32768, 32767), -4);
	assert_int_equal(sim_noise_quantise(1e9, 1.0, -8192, 8191), 8191);
	assert_int_equal(sim_noise_quantise(-1e9, 1.0, -8192, 8191), -8192);

	/* gyro: bias +300/-300/+100 dps at +-250 dps saturates X and Y, Z within range */
	r->scn.gyro.bias[0] = 300;
	r->scn.gyro.bias[1] = -300;
	r->scn.gyro.bias[2] = 100;
	memset(r->scn.gyro.white_noise, 0, sizeof(r->scn.gyro.white_noise));
	sim_fxas_init(&r->g, &r->scn.gyro, 1, 0);
	fxas_go(&r->g, 3, 0);
	assert_int_equal(r->g.chip.ops->read(&r->g.chip, 0, b, 7, sample_time(&r->g.sc, 0)), 0);
	assert_int_equal((int16_t)(b[1] << 8 | b[2]), 32767);
	assert_int_equal((int16_t)(b[3] << 8 | b[4]), -32768);
	assert_int_equal((int16_t)(b[5] << 8 | b[6]), 12800); /* 100 / 7.8125e-3 */
	/* accel: 14-bit left-justified, +-2 g: 4096 counts/g, saturates at 8191 */
	r->scn.accel.gravity[0] = 3.0;
	r->scn.accel.gravity[1] = -0.5;
	r->scn.accel.gravity[2] = 1.0;
	memset(r->scn.accel.bias, 0, sizeof(r->scn.accel.bias));
	memset(r->scn.accel.white_noise, 0, sizeof(r->scn.accel.white_noise));
	sim_mma_init(&r->a, &r->scn.accel, 1, 0);
	mma_go(&r->a, 3, 0);
	assert_int_equal(r->a.chip.ops->read(&r->a.chip, 0, b, 7, sample_time(&r->a.sc, 0)), 0);
	assert_int_equal((int16_t)(b[1] << 8 | b[2]), 8191 * 4);
	assert_int_equal((int16_t)(b[3] << 8 | b[4]) >> 2, -2048);
	assert_int_equal((int16_t)(b[5] << 8 | b[6]) >> 2, 4096);
	assert_int_equal(b[6] & 3, 0);
}

/* self_test_scale multiplies the self-test deflection: quiet chips, zero bias and gravity, the
 * self-test bit set; sample 0 is scale x the model's deflection. */
static void test_self_test_scale(void **state)
{
	struct rig *r = *state;
	static const double scales[] = { 0.0, 0.5, 2.0 };
	uint8_t b[7];

	memset(r->scn.gyro.bias, 0, sizeof(r->scn.gyro.bias));
	memset(r->scn.gyro.white_noise, 0, sizeof(r->scn.gyro.white_noise));
	memset(r->scn.accel.bias, 0, sizeof(r->scn.accel.bias));
	memset(r->scn.accel.white_noise, 0, sizeof(r->scn.accel.white_noise));
	memset(r->scn.accel.gravity, 0, sizeof(r->scn.accel.gravity));
	for (unsigned i = 0; i < 3; i++) {
		r->scn.gyro.self_test_scale = scales[i];
		r->scn.accel.self_test_scale = scales[i];
		sim_fxas_init(&r->g, &r->scn.gyro, 1, 0);
		sim_mma_init(&r->a, &r->scn.accel, 1, 0);
		/* FXAS +-250 dps, 200 Hz, CTRL_REG1.ST with ACTIVE: 8191 LSB x scale */
		assert_int_equal(wr1(&r->g.chip, FXAS_REG_CTRL_REG0, 0x03, 0), 0);
		assert_int_equal(wr1(&r->g.chip, FXAS_REG_CTRL_REG1, (uint8_t)(2 << 2 | 0x22), 0), 0);
		assert_int_equal(r->g.chip.ops->read(&r->g.chip, 0, b, 7, sample_time(&r->g.sc, 0)),
				 0);
		for (unsigned ax = 0; ax < 3; ax++)
			assert_int_equal((int16_t)(b[1 + 2 * ax] << 8 | b[2 + 2 * ax]),
					 (int)lround(8191 * scales[i]));
		/* MMA +-2 g (twice the +-4 g counts), CTRL_REG2.ST: X 181, Y 255, Z 2031 x 2 x scale */
		assert_int_equal(wr1(&r->a.chip, MMA_REG_CTRL_REG2, 0x82, 0), 0);
		assert_int_equal(wr1(&r->a.chip, MMA_REG_CTRL_REG1, (uint8_t)(3 << 3 | 0x05), 0), 0);
		assert_int_equal(r->a.chip.ops->read(&r->a.chip, 0, b, 7, sample_time(&r->a.sc, 0)),
				 0);
		assert_int_equal((int16_t)(b[1] << 8 | b[2]) >> 2, (int)lround(362 * scales[i]));
		assert_int_equal((int16_t)(b[3] << 8 | b[4]) >> 2, (int)lround(510 * scales[i]));
		assert_int_equal((int16_t)(b[5] << 8 | b[6]) >> 2, (int)lround(4062 * scales[i]));
	}
}

/* Sample standard deviation per axis of n consecutive samples read through the registers. */
static void measured_sigma(struct chip *c, const struct sample_clock *sc, uint64_t k0,
			   int shift, double lsb, unsigned n, double sigma[3])
{
	double s[3] = { 0 }, s2[3] = { 0 };
	uint8_t b[7];

	for (unsigned k = 0; k < n; k++) {
		assert_int_equal(c->ops->read(c, 0, b, 7, sample_time(sc, k0 + k)), 0);
		assert_int_equal(b[0] & 0x88, 0x08); /* one fresh sample per read */
		for (unsigned ax = 0; ax < 3; ax++) {
			double v = (double)((int16_t)(b[1 + 2 * ax] << 8 | b[2 + 2 * ax]) >> shift) *
				   lsb;
			s[ax] += v;
			s2[ax] += v * v;
		}
	}
	for (unsigned ax = 0; ax < 3; ax++) {
		double mean = s[ax] / n;
		sigma[ax] = sqrt((s2[ax] - n * mean * mean) / (n - 1));
	}
}

static void test_white_noise_sigma(void **state)
{
	struct rig *r = *state;
	const unsigned n = 20000;
	double got[3];

	/* gyro at 200 Hz: sigma = 0.025 * sqrt(200) = 0.3536 dps (45 LSB at FS 11); the
	 * estimate's relative standard error is 1/sqrt(2n) = 0.5 %, so +-3 % is a 6-sigma bound
	 * (quantisation adds LSB^2/12, negligible here) */
	fxas_go(&r->g, 2, 0);
	double want = 0.025 * sqrt(200.0);
	measured_sigma(&r->g.chip, &r->g.sc, 0, 0, sim_fxas_lsb_dps(&r->g), n, got);
	for (unsigned ax = 0; ax < 3; ax++)
		assert_true(fabs(got[ax] / want - 1.0) < 0.03);
	/* accel at 800 Hz, high-res + LNOISE: 99e-6 * sqrt(800) = 2.8 mg (11.5 LSB) */
	mma_go(&r->a, 0, 0);
	want = 99e-6 * sqrt(800.0);
	measured_sigma(&r->a.chip, &r->a.sc, 0, 2, sim_mma_lsb_g(&r->a), n, got);
	for (unsigned ax = 0; ax < 3; ax++)
		assert_true(fabs(got[ax] / want - 1.0) < 0.03);
	/* normal mode without LNOISE at 200 Hz: factor sqrt(8/4) * 126/99 */
	int64_t t = sample_time(&r->a.sc, n) + 1;
	assert_int_equal(wr1(&r->a.chip, MMA_REG_CTRL_REG1, 0x00, t), 0);
	assert_int_equal(wr1(&r->a.chip, MMA_REG_CTRL_REG2, 0x00, t), 0);
	assert_int_equal(wr1(&r->a.chip, MMA_REG_CTRL_REG1, 0x11, t), 0);
	assert_true(fabs(sim_mma_noise_factor(&r->a) - sqrt(2.0) * 126.0 / 99.0) < 1e-12);
	want = 99e-6 * sqrt(200.0) * sim_mma_noise_factor(&r->a);
	measured_sigma(&r->a.chip, &r->a.sc, 0, 2, sim_mma_lsb_g(&r->a), n, got);
	for (unsigned ax = 0; ax < 3; ax++)
		assert_true(fabs(got[ax] / want - 1.0) < 0.03);
	/* a wrong sigma must fail: twice the density is far outside the bound */
	assert_false(fabs(got[0] / (2 * want) - 1.0) < 0.03);
}

static void test_fifo_basic(void **state)
{
	struct rig *r = *state;
	struct mma *a = &r->a;
	uint8_t b[6 * 32];

	assert_int_equal(wr1(&a->chip, MMA_REG_F_SETUP, 0x40 | 20, 0), 0); /* circular, wmrk 20 */
	mma_go(a, 0, 0);
	assert_int_equal(rd1(&a->chip, MMA_REG_STATUS, sample_time(&a->sc, 9)), 10);
	assert_int_equal(rd1(&a->chip, MMA_REG_STATUS, sample_time(&a->sc, 19)), 0x40 | 20);
	assert_int_equal(rd1(&a->chip, MMA_REG_STATUS, sample_time(&a->sc, 39)), 0xC0 | 32);
	/* drain 32 samples in one read from 0x01: 0x06 wraps to 0x01 in FIFO mode */
	int64_t t = sample_time(&a->sc, 39) + 1;
	assert_int_equal(a->chip.ops->read(&a->chip, 0x01, b, sizeof(b), t), 0);
	assert_int_equal(rd1(&a->chip, MMA_REG_STATUS, t), 0);
	/* the first drained sample is sample 8 (oldest kept of 0..39) */
	double v[3];
	sim_mma_sample_true(a, 8, v);
	int16_t want = (int16_t)(sim_noise_quantise(v[0], sim_mma_lsb_g(a), -8192, 8191) * 4);
	assert_int_equal((int16_t)(b[0] << 8 | b[1]), want);
	sim_mma_sample_true(a, 39, v);
	want = (int16_t)(sim_noise_quantise(v[2], sim_mma_lsb_g(a), -8192, 8191) * 4);
	assert_int_equal((int16_t)(b[186 + 4] << 8 | b[186 + 5]), want);

	/* FXAS stop mode: keeps the first 32, F_OVF; FE_TIME counts periods since the event */
	struct fxas *g = &r->g;
	assert_int_equal(wr1(&g->chip, FXAS_REG_F_SETUP, 0x80 | 16, 0), 0);
	fxas_go(g, 0, 0);
	assert_int_equal(rd1(&g->chip, FXAS_REG_F_EVENT, sample_time(&g->sc, 14)), 0);
	assert_int_equal(rd1(&g->chip, FXAS_REG_F_EVENT, sample_time(&g->sc, 15)), 0x20);
	assert_int_equal(rd1(&g->chip, FXAS_REG_F_EVENT, sample_time(&g->sc, 18)), 0x23);
	assert_int_equal(rd1(&g->chip, FXAS_REG_STATUS, sample_time(&g->sc, 40)), 0xC0 | 32);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_who_am_i, rig_setup),
		cmocka_unit_test_setup(test_reset_values, rig_setup),
		cmocka_unit_test_setup(test_reset_window, rig_setup),
		cmocka_unit_test_setup(test_standby_only_config, rig_setup),
		cmocka_unit_test_setup(test_read_only_registers, rig_setup),
		cmocka_unit_test_setup(test_fxas_auto_increment, rig_setup),
		cmocka_unit_test_setup(test_mma_auto_increment, rig_setup),
		cmocka_unit_test_setup(test_dr_ow_set_clear, rig_setup),
		cmocka_unit_test_setup(test_coherent_burst, rig_setup),
		cmocka_unit_test_setup(test_startup_window, rig_setup),
		cmocka_unit_test_setup(test_odr_error, rig_setup),
		cmocka_unit_test_setup(test_rng_determinism, rig_setup),
		cmocka_unit_test_setup(test_quantise_saturate, rig_setup),
		cmocka_unit_test_setup(test_white_noise_sigma, rig_setup),
		cmocka_unit_test_setup(test_self_test_scale, rig_setup),
		cmocka_unit_test_setup(test_fifo_basic, rig_setup),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
