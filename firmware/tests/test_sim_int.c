/*
 * test_sim_int.c - INT pins, FIFO flags, self-test, SYSMOD, fault hooks and the remaining
 * register rules of the simulated FXAS21002C and MMA8451Q (docs/simulator.md "Chip models").
 *
 * Includes the model sources directly; pin changes are observed through chip.int_cb.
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

struct edge {
	unsigned pin;
	int level;
	int64_t t;
};

struct rig {
	struct scenario scn;
	struct fxas g;
	struct mma a;
	struct edge e[256];
	unsigned ne;
};

static void on_edge(void *ctx, struct chip *c, unsigned pin, int level, int64_t t)
{
	struct rig *r = ctx;
	(void)c;
	if (pin == 0)
		return; /* schedule-only notification */
	assert_true(r->ne < 256);
	r->e[r->ne++] = (struct edge){ pin, level, t };
}

static void rig_init(struct rig *r)
{
	sim_fxas_init(&r->g, &r->scn.gyro, r->scn.seed, 0);
	sim_mma_init(&r->a, &r->scn.accel, r->scn.seed, 0);
	r->g.chip.int_cb = r->a.chip.int_cb = on_edge;
	r->g.chip.int_ctx = r->a.chip.int_ctx = r;
	r->ne = 0;
}

static int rig_setup(void **state)
{
	static struct rig r;
	memset(&r, 0, sizeof(r));
	scenario_defaults(&r.scn);
	rig_init(&r);
	*state = &r;
	return 0;
}

/* No noise, no bias, no gravity: outputs are exactly what the chip adds. */
static int quiet_setup(void **state)
{
	rig_setup(state);
	struct rig *r = *state;
	memset(r->scn.gyro.bias, 0, sizeof(r->scn.gyro.bias));
	memset(r->scn.gyro.white_noise, 0, sizeof(r->scn.gyro.white_noise));
	memset(r->scn.accel.bias, 0, sizeof(r->scn.accel.bias));
	memset(r->scn.accel.white_noise, 0, sizeof(r->scn.accel.white_noise));
	memset(r->scn.accel.gravity, 0, sizeof(r->scn.accel.gravity));
	rig_init(r);
	return 0;
}

static uint8_t rd1(struct chip *c, uint8_t reg, int64_t now)
{
	uint8_t v = 0xEE;
	assert_int_equal(c->ops->read(c, reg, &v, 1, now), 0);
	return v;
}

static void wr1(struct chip *c, uint8_t reg, uint8_t v, int64_t now)
{
	assert_int_equal(c->ops->write(c, reg, &v, 1, now), 0);
}

static int wr1_rc(struct chip *c, uint8_t reg, uint8_t v, int64_t now)
{
	return c->ops->write(c, reg, &v, 1, now);
}

static void burst(struct chip *c, int64_t now)
{
	uint8_t b[7];
	assert_int_equal(c->ops->read(c, 0x00, b, 7, now), 0);
}

static int16_t axis(const uint8_t *b, unsigned ax)
{
	return (int16_t)(b[2 * ax] << 8 | b[2 * ax + 1]);
}

/* ---- MMA data-ready on INT1: level until the data is read ----------------------------- */

static void test_mma_drdy_level(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip;

	wr1(a, MMA_REG_CTRL_REG4, MMA_INT_DRDY, 0);
	wr1(a, MMA_REG_CTRL_REG5, MMA_INT_DRDY, 0); /* INT1 */
	wr1(a, MMA_REG_CTRL_REG1, 0x19, 0);         /* 100 Hz, active */
	assert_int_equal(r->ne, 0);
	const struct sample_clock *sc = &r->a.sc;
	assert_int_equal(a->ops->int_level(a, 1, sc->t_valid - 1), 1);
	assert_int_equal(a->ops->next_int_change(a, 1, sc->t_valid - 1), sc->t_valid);
	assert_int_equal(a->ops->next_int_change(a, 2, sc->t_valid - 1), INT64_MAX);
	/* looked at late: the edge still carries the instant of sample 0 */
	int64_t late = sample_clock_instant(sc, 5) + 7;
	assert_int_equal(a->ops->int_level(a, 1, late), 0);
	assert_int_equal(r->ne, 1);
	assert_int_equal(r->e[0].pin, 1);
	assert_int_equal(r->e[0].level, 0);
	assert_int_equal(r->e[0].t, sc->t_valid);
	/* level: no further change while the data is not read */
	assert_int_equal(a->ops->next_int_change(a, 1, late), INT64_MAX);
	assert_int_equal(a->ops->int_level(a, 1, sample_clock_instant(sc, 50)), 0);
	assert_int_equal(r->ne, 1);
	assert_int_equal(rd1(a, MMA_REG_INT_SOURCE, late) & MMA_INT_DRDY, MMA_INT_DRDY);
	assert_int_equal(r->ne, 1); /* reading INT_SOURCE does not clear DRDY */
	/* reading the data releases the pin at the read's instant */
	int64_t tr = sample_clock_instant(sc, 50) + 100;
	burst(a, tr);
	assert_int_equal(r->ne, 2);
	assert_int_equal(r->e[1].level, 1);
	assert_int_equal(r->e[1].t, tr);
	assert_int_equal(rd1(a, MMA_REG_INT_SOURCE, tr), 0);
	assert_int_equal(a->ops->next_int_change(a, 1, tr), sample_clock_instant(sc, 51));
	/* INT2 never moved */
	for (unsigned i = 0; i < r->ne; i++)
		assert_int_equal(r->e[i].pin, 1);
	/* successive asserts are one true period apart */
	burst(a, sample_clock_instant(sc, 51));
	burst(a, sample_clock_instant(sc, 52));
	assert_int_equal(r->ne, 6);
	assert_int_equal(r->e[2].t, sample_clock_instant(sc, 51));
	assert_int_equal(r->e[4].t, sample_clock_instant(sc, 52));
	assert_in_range(r->e[4].t - r->e[2].t, (int64_t)sc->period_ns - 1,
			(int64_t)sc->period_ns + 1);
}

static void test_polarity_and_routing(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip, *g = &r->g.chip;

	/* MMA IPOL = 1: idle low (an edge at the write), asserted high; PP_OD keeps levels */
	wr1(a, MMA_REG_CTRL_REG3, MMA_CTRL3_IPOL | MMA_CTRL3_PP_OD, 10);
	assert_int_equal(r->ne, 2);
	assert_int_equal(r->e[0].level, 0);
	assert_int_equal(r->e[0].t, 10);
	assert_int_equal(a->ops->int_level(a, 2, 10), 0);
	wr1(a, MMA_REG_CTRL_REG4, MMA_INT_DRDY, 10);
	wr1(a, MMA_REG_CTRL_REG5, 0, 10); /* INT2 */
	wr1(a, MMA_REG_CTRL_REG1, 0x01, 10);
	int64_t t0 = r->a.sc.t_valid;
	assert_int_equal(a->ops->int_level(a, 2, t0), 1);
	assert_int_equal(a->ops->int_level(a, 1, t0), 0);
	assert_int_equal(r->e[r->ne - 1].pin, 2);
	assert_int_equal(r->e[r->ne - 1].t, t0);

	/* FXAS: DRDY to INT2 (INT_CFG_DRDY = 0), active-low; INT_SRC_FLAG shows it */
	r->ne = 0;
	wr1(g, FXAS_REG_CTRL_REG2, FXAS_CTRL2_INT_EN_DRDY, 0);
	wr1(g, FXAS_REG_CTRL_REG1, 0x02, 0); /* 800 Hz */
	int64_t g0 = r->g.sc.t_valid;
	assert_int_equal(g->ops->next_int_change(g, 2, 0), g0);
	assert_int_equal(g->ops->int_level(g, 2, g0 + 5), 0);
	assert_int_equal(g->ops->int_level(g, 1, g0 + 5), 1);
	assert_int_equal(rd1(g, FXAS_REG_INT_SRC_FLAG, g0 + 5) & 0x07, FXAS_INT_SRC_DRDY);
	burst(g, g0 + 6);
	assert_int_equal(g->ops->int_level(g, 2, g0 + 6), 1);
	assert_int_equal(rd1(g, FXAS_REG_INT_SRC_FLAG, g0 + 6) & 0x07, 0);
	assert_int_equal(r->ne, 2);
	assert_int_equal(r->e[0].t, g0);
	assert_int_equal(r->e[1].t, g0 + 6);
	/* EXTCTRLEN turns INT2 into an input: not driven, reads 1 */
	wr1(g, FXAS_REG_CTRL_REG1, 0x00, g0 + 10);
	wr1(g, FXAS_REG_CTRL_REG2, FXAS_CTRL2_INT_EN_DRDY | FXAS_CTRL2_IPOL, g0 + 10);
	assert_int_equal(g->ops->int_level(g, 2, g0 + 10), 0);
	wr1(g, FXAS_REG_CTRL_REG3, FXAS_CTRL3_EXTCTRLEN, g0 + 11);
	assert_int_equal(g->ops->int_level(g, 2, g0 + 11), 1);
	assert_int_equal(g->ops->next_int_change(g, 2, g0 + 11), INT64_MAX);
}

/* ---- FIFO flags and the FIFO interrupt --------------------------------------------------- */

static void test_mma_fifo_interrupt(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip;
	const struct sample_clock *sc = &r->a.sc;
	uint8_t b[6 * 32];

	wr1(a, MMA_REG_F_SETUP, 0x40 | 10, 0); /* circular, watermark 10 */
	wr1(a, MMA_REG_CTRL_REG4, MMA_INT_FIFO, 0);
	wr1(a, MMA_REG_CTRL_REG5, MMA_INT_FIFO, 0); /* INT1 */
	wr1(a, MMA_REG_CTRL_REG1, 0x01, 0);           /* 800 Hz */
	assert_int_equal(a->ops->next_int_change(a, 1, 0), sample_clock_instant(sc, 9));
	assert_int_equal(a->ops->int_level(a, 1, sample_clock_instant(sc, 20)), 0);
	assert_int_equal(r->ne, 1);
	assert_int_equal(r->e[0].t, sample_clock_instant(sc, 9));
	assert_int_equal(rd1(a, MMA_REG_INT_SOURCE, sample_clock_instant(sc, 20)), 0x41);
	/* reading F_STATUS clears SRC_FIFO (pin released), F_WMRK_FLAG stays while it holds */
	int64_t t = sample_clock_instant(sc, 20) + 1;
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 0x40 | 21);
	assert_int_equal(r->ne, 2);
	assert_int_equal(r->e[1].t, t);
	assert_int_equal(rd1(a, MMA_REG_INT_SOURCE, t) & MMA_INT_FIFO, 0);
	/* ... so the next sample raises it again */
	assert_int_equal(a->ops->next_int_change(a, 1, t), sample_clock_instant(sc, 21));
	assert_int_equal(a->ops->int_level(a, 1, sample_clock_instant(sc, 21)), 0);
	/* overflow: F_OVF holds until a sample is read out */
	t = sample_clock_instant(sc, 40);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 0xC0 | 32);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 0xC0 | 32);
	assert_int_equal(a->ops->read(a, 0x01, b, 6, t), 0);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 0x40 | 31);
	/* drain below the watermark: after the F_STATUS read no new FIFO interrupt */
	assert_int_equal(a->ops->read(a, 0x01, b, 6 * 25, t), 0);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 6);
	assert_int_equal(a->ops->int_level(a, 1, t), 1);
	assert_int_equal(a->ops->next_int_change(a, 1, t), sample_clock_instant(sc, 44));
	/* F_MODE = 00 (allowed while active) empties the FIFO and clears the flags */
	wr1(a, MMA_REG_F_SETUP, 0x00, t);
	wr1(a, MMA_REG_F_SETUP, 0x40, t);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 0);
}

static void test_mma_fifo_fast_read_and_trigger(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip;
	static struct mma twin;
	uint8_t b[3 * 4], w[7];

	/* F_READ with the FIFO on: 3 MSBs per sample, 0x05 wraps to 0x01 */
	sim_mma_init(&twin, &r->scn.accel, r->scn.seed, 0);
	wr1(a, MMA_REG_F_SETUP, 0x80, 0); /* stop mode */
	wr1(a, MMA_REG_CTRL_REG1, 0x1B, 0); /* 100 Hz, F_READ, active */
	wr1(&twin.chip, MMA_REG_CTRL_REG1, 0x19, 0);
	int64_t t = sample_clock_instant(&r->a.sc, 3);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 4);
	assert_int_equal(a->ops->read(a, 0x01, b, sizeof(b), t), 0);
	assert_int_equal(a->ptr, 0x01);
	assert_int_equal(rd1(a, MMA_REG_STATUS, t), 0);
	for (uint64_t k = 0; k < 4; k++) { /* the twin, FIFO off, read at each sample */
		assert_int_equal(twin.chip.ops->read(&twin.chip, 0, w, 7,
						     sample_clock_instant(&twin.sc, k)), 0);
		assert_int_equal(b[3 * k], w[1]);
		assert_int_equal(b[3 * k + 1], w[3]);
		assert_int_equal(b[3 * k + 2], w[5]);
	}
	/* trigger mode without a trigger source behaves as circular: count stays 32, F_OVF */
	wr1(a, MMA_REG_CTRL_REG1, 0x00, t);
	wr1(a, MMA_REG_F_SETUP, 0xC0, t);
	wr1(a, MMA_REG_CTRL_REG1, 0x01, t);
	assert_int_equal(rd1(a, MMA_REG_STATUS, sample_clock_instant(&r->a.sc, 40)), 0x80 | 32);
}

static void test_fxas_fifo_event(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip;
	const struct sample_clock *sc = &r->g.sc;
	uint8_t b[6];

	wr1(g, FXAS_REG_F_SETUP, 0x40 | 8, 0); /* circular, watermark 8 */
	wr1(g, FXAS_REG_CTRL_REG2, FXAS_CTRL2_INT_EN_FIFO | FXAS_CTRL2_INT_CFG_FIFO, 0);
	wr1(g, FXAS_REG_CTRL_REG1, 0x02, 0);
	assert_int_equal(g->ops->next_int_change(g, 1, 0), sample_clock_instant(sc, 7));
	int64_t t = sample_clock_instant(sc, 12);
	assert_int_equal(rd1(g, FXAS_REG_F_EVENT, t), 0x20 | 5); /* FE_TIME = 12 - 7 */
	assert_int_equal(rd1(g, FXAS_REG_INT_SRC_FLAG, t) & FXAS_INT_SRC_FIFO, FXAS_INT_SRC_FIFO);
	assert_int_equal(r->ne, 1);
	assert_int_equal(r->e[0].t, sample_clock_instant(sc, 7));
	/* STATUS is F_STATUS with the FIFO on; reading it clears F_EVENT and the pin */
	assert_int_equal(rd1(g, FXAS_REG_STATUS, t), 0x40 | 13);
	assert_int_equal(rd1(g, FXAS_REG_F_EVENT, t), 0);
	assert_int_equal(g->ops->int_level(g, 1, t), 1);
	/* FE_TIME saturates at 31 */
	assert_int_equal(rd1(g, FXAS_REG_F_EVENT, sample_clock_instant(sc, 60)), 0x20 | 31);
	assert_int_equal(rd1(g, FXAS_REG_F_STATUS, sample_clock_instant(sc, 60)), 0xC0 | 32);
	/* F_OVF stays across F_STATUS reads until a sample is read out (Z LSB pops) */
	t = sample_clock_instant(sc, 60);
	assert_int_equal(rd1(g, FXAS_REG_F_STATUS, t), 0xC0 | 32);
	assert_int_equal(g->ops->read(g, 0x01, b, 6, t), 0);
	assert_int_equal(rd1(g, FXAS_REG_F_STATUS, t), 0x40 | 31);
}

/* ---- self-test, offsets, TEMP, SYSMOD, oversampling ------------------------------------ */

static void test_self_test(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip, *a = &r->a.chip;
	uint8_t b[7];

	/* FXAS: +8191 LSB at +-250 dps, the same deg/s (half the LSB) at +-500 dps */
	wr1(g, FXAS_REG_CTRL_REG0, 0x03, 0);
	wr1(g, FXAS_REG_CTRL_REG1, FXAS_CTRL1_ST | 0x02, 0);
	int64_t t = r->g.sc.t_valid;
	assert_int_equal(g->ops->read(g, 0, b, 7, t), 0);
	for (unsigned ax = 0; ax < 3; ax++)
		assert_int_equal(axis(b + 1, ax), 8191);
	wr1(g, FXAS_REG_CTRL_REG1, 0x00, t);
	wr1(g, FXAS_REG_CTRL_REG0, 0x02, t);
	wr1(g, FXAS_REG_CTRL_REG1, FXAS_CTRL1_ST | 0x02, t);
	/* ST is kept by a CTRL_REG1 write while active */
	wr1(g, FXAS_REG_CTRL_REG1, 0x02, t);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG1, t) & FXAS_CTRL1_ST, FXAS_CTRL1_ST);
	assert_int_equal(g->ops->read(g, 0, b, 7, r->g.sc.t_valid), 0);
	for (unsigned ax = 0; ax < 3; ax++)
		assert_in_range(axis(b + 1, ax), 4095, 4096);

	/* MMA: X/Y/Z +181/+255/+2031 LSB at +-4 g; x2 at +-2 g; x1/2 at +-8 g */
	static const int want4[3] = { 181, 255, 2031 };
	int64_t m = 0;
	for (unsigned fs = 0; fs < 3; fs++) {
		wr1(a, MMA_REG_CTRL_REG1, 0x00, m);
		wr1(a, MMA_REG_XYZ_DATA_CFG, (uint8_t)fs, m);
		wr1(a, MMA_REG_CTRL_REG2, MMA_CTRL2_ST, m);
		wr1(a, MMA_REG_CTRL_REG1, 0x01, m);
		m = r->a.sc.t_valid;
		assert_int_equal(a->ops->read(a, 0, b, 7, m), 0);
		for (unsigned ax = 0; ax < 3; ax++) {
			double want = want4[ax] * 2.0 / (double)(1u << fs);
			assert_true(fabs((axis(b + 1, ax) >> 2) - want) <= 0.5);
		}
	}
	/* off again: zero */
	wr1(a, MMA_REG_CTRL_REG1, 0x00, m);
	wr1(a, MMA_REG_CTRL_REG2, 0x00, m);
	wr1(a, MMA_REG_CTRL_REG1, 0x01, m);
	assert_int_equal(a->ops->read(a, 0, b, 7, r->a.sc.t_valid), 0);
	assert_int_equal(axis(b + 1, 2), 0);
}

static void test_offsets_temp_sysmod(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip, *a = &r->a.chip;
	uint8_t b[7];

	/* OFF_X/Y/Z, 2 mg/LSB, signed */
	wr1(a, MMA_REG_OFF_X, 10, 0);
	wr1(a, MMA_REG_OFF_X + 1, (uint8_t)-10, 0);
	assert_int_equal(rd1(a, MMA_REG_SYSMOD, 0), 0x00);
	wr1(a, MMA_REG_CTRL_REG1, 0x01, 0);
	assert_int_equal(rd1(a, MMA_REG_SYSMOD, 0), 0x01);
	assert_int_equal(a->ops->read(a, 0, b, 7, r->a.sc.t_valid), 0);
	assert_int_equal(axis(b + 1, 0) >> 2, 82);  /* 20 mg * 4096 */
	assert_int_equal(axis(b + 1, 1) >> 2, -82);
	wr1(a, MMA_REG_CTRL_REG1, 0x00, r->a.sc.t_valid);
	assert_int_equal(rd1(a, MMA_REG_SYSMOD, r->a.sc.t_valid), 0x00);
	/* TEMP: s8, any mode */
	assert_int_equal((int8_t)rd1(g, FXAS_REG_TEMP, 0), 25);
	r->scn.gyro.temperature_c = -7.6;
	rig_init(r);
	assert_int_equal((int8_t)rd1(g, FXAS_REG_TEMP, 0), -8);
	wr1(g, FXAS_REG_CTRL_REG1, 0x02, 0);
	assert_int_equal((int8_t)rd1(g, FXAS_REG_TEMP, 100 * MS), -8);
}

static void test_mods_noise_factor(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip;

	/* at 800 Hz every mode oversamples x2: only LNOISE matters */
	for (uint8_t mods = 0; mods < 4; mods++) {
		wr1(a, MMA_REG_CTRL_REG2, mods, 0);
		wr1(a, MMA_REG_CTRL_REG1, MMA_CTRL1_LNOISE, 0);
		assert_true(fabs(sim_mma_noise_factor(&r->a) - 1.0) < 1e-12);
		wr1(a, MMA_REG_CTRL_REG1, 0x00, 0);
		assert_true(fabs(sim_mma_noise_factor(&r->a) - 126.0 / 99.0) < 1e-12);
	}
	/* 50 Hz (DR 100): high-res OSR 32, low-power 2, normal and LNLP 4 */
	static const double want[4] = { 2.8284271247461903, 2.8284271247461903, 1.0, 4.0 };
	for (uint8_t mods = 0; mods < 4; mods++) {
		wr1(a, MMA_REG_CTRL_REG2, mods, 0);
		wr1(a, MMA_REG_CTRL_REG1, 0x20 | MMA_CTRL1_LNOISE, 0);
		assert_true(fabs(sim_mma_noise_factor(&r->a) - want[mods]) < 1e-12);
	}
}

/* ---- fault hooks and power-cycle reset ------------------------------------------------- */

static void test_fault_hooks(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip, *a = &r->a.chip;
	uint8_t b1[7], b2[7];

	g->ops->set_who_am_i(g, 0xD6);
	a->ops->set_who_am_i(a, 0x2A);
	assert_int_equal(rd1(g, FXAS_REG_WHO_AM_I, 0), 0xD6);
	assert_int_equal(rd1(a, MMA_REG_WHO_AM_I, 0), 0x2A);
	g->ops->reset(g, 0); /* the fault outlives a chip reset */
	assert_int_equal(rd1(g, FXAS_REG_WHO_AM_I, 0), 0xD6);
	g->ops->set_who_am_i(g, -1);
	a->ops->set_who_am_i(a, -1);
	assert_int_equal(rd1(g, FXAS_REG_WHO_AM_I, 0), 0xD7);
	assert_int_equal(rd1(a, MMA_REG_WHO_AM_I, 0), 0x1A);

	/* stuck: DR keeps coming, the data repeats the last produced sample */
	wr1(g, FXAS_REG_CTRL_REG1, 0x02, 0);
	const struct sample_clock *sc = &r->g.sc;
	assert_int_equal(g->ops->read(g, 0, b1, 7, sample_clock_instant(sc, 3)), 0);
	g->ops->set_stuck(g, true);
	for (uint64_t k = 4; k < 10; k++) {
		assert_int_equal(g->ops->read(g, 0, b2, 7, sample_clock_instant(sc, k)), 0);
		assert_int_equal(b2[0], 0x0F);
		assert_memory_equal(b1 + 1, b2 + 1, 6);
	}
	g->ops->set_stuck(g, false);
	assert_int_equal(g->ops->read(g, 0, b2, 7, sample_clock_instant(sc, 10)), 0);
	assert_memory_not_equal(b1 + 1, b2 + 1, 6);
	/* stuck FIFO: every stored sample is the same */
	uint8_t f[6 * 4];
	wr1(a, MMA_REG_F_SETUP, 0x80, 0);
	wr1(a, MMA_REG_CTRL_REG1, 0x01, 0);
	(void)rd1(a, MMA_REG_STATUS, r->a.sc.t_valid);
	a->ops->set_stuck(a, true);
	assert_int_equal(a->ops->read(a, 0x01, f, sizeof(f), sample_clock_instant(&r->a.sc, 3)),
			 0);
	for (unsigned k = 1; k < 4; k++)
		assert_memory_equal(f, f + 6 * k, 6);
}

static void test_power_cycle_reset(void **state)
{
	struct rig *r = *state;
	struct chip *a = &r->a.chip;

	wr1(a, MMA_REG_CTRL_REG4, MMA_INT_DRDY, 0);
	wr1(a, MMA_REG_CTRL_REG5, MMA_INT_DRDY, 0);
	wr1(a, MMA_REG_XYZ_DATA_CFG, 0x02, 0);
	wr1(a, MMA_REG_CTRL_REG1, 0x01, 0);
	int64_t t = r->a.sc.t_valid + 5;
	assert_int_equal(a->ops->int_level(a, 1, t), 0);
	a->ops->reset(a, t + 1);
	assert_int_equal(rd1(a, MMA_REG_XYZ_DATA_CFG, t + 1), 0);
	assert_int_equal(rd1(a, MMA_REG_SYSMOD, t + 1), 0);
	assert_int_equal(rd1(a, MMA_REG_PL_CFG, t + 1), 0x80);
	assert_int_equal(a->ops->int_level(a, 1, t + 1), 1);
	assert_int_equal(r->e[r->ne - 1].t, t + 1);
	assert_int_equal(a->ops->next_int_change(a, 1, t + 1), INT64_MAX);
	/* soft reset releases the pins too */
	wr1(a, MMA_REG_CTRL_REG4, MMA_INT_DRDY, t + 2);
	wr1(a, MMA_REG_CTRL_REG5, MMA_INT_DRDY, t + 2);
	wr1(a, MMA_REG_CTRL_REG1, 0x01, t + 2);
	assert_int_equal(a->ops->int_level(a, 1, r->a.sc.t_valid), 0);
	wr1(a, MMA_REG_CTRL_REG2, MMA_CTRL2_RST, r->a.sc.t_valid + 1);
	assert_int_equal(r->e[r->ne - 1].level, 1);
	assert_int_equal(r->e[r->ne - 1].t, r->a.sc.t_valid + 1);
}

static void test_fxas_registers(void **state)
{
	struct rig *r = *state;
	struct chip *g = &r->g.chip;

	/* RT_* reset 0; RT_SRC is read-only; RT_CFG keeps its 4 bits */
	for (uint8_t reg = FXAS_REG_RT_CFG; reg <= FXAS_REG_RT_COUNT; reg++)
		assert_int_equal(rd1(g, reg, 0), 0);
	wr1(g, FXAS_REG_RT_CFG, 0xFF, 0);
	wr1(g, FXAS_REG_RT_SRC, 0xFF, 0);
	wr1(g, FXAS_REG_RT_COUNT, 0x42, 0);
	assert_int_equal(rd1(g, FXAS_REG_RT_CFG, 0), 0x0F);
	assert_int_equal(rd1(g, FXAS_REG_RT_SRC, 0), 0);
	assert_int_equal(rd1(g, FXAS_REG_RT_COUNT, 0), 0x42);
	/* a burst write with auto-increment: CTRL_REG2 and CTRL_REG3 in one message */
	uint8_t two[2] = { 0xFF, 0xFF };
	assert_int_equal(g->ops->write(g, FXAS_REG_CTRL_REG2, two, 2, 0), 0);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG2, 0), 0xFF);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG3, 0), 0x0D);
	/* writes during the boot after RST are ignored */
	assert_int_equal(wr1_rc(g, FXAS_REG_CTRL_REG1, 0x40, MS), -EREMOTEIO);
	wr1(g, FXAS_REG_CTRL_REG0, 0x03, MS + 1);
	assert_int_equal(rd1(g, FXAS_REG_CTRL_REG0, 3 * MS), 0x00);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_mma_drdy_level, rig_setup),
		cmocka_unit_test_setup(test_polarity_and_routing, rig_setup),
		cmocka_unit_test_setup(test_mma_fifo_interrupt, rig_setup),
		cmocka_unit_test_setup(test_mma_fifo_fast_read_and_trigger, rig_setup),
		cmocka_unit_test_setup(test_fxas_fifo_event, rig_setup),
		cmocka_unit_test_setup(test_self_test, quiet_setup),
		cmocka_unit_test_setup(test_offsets_temp_sysmod, quiet_setup),
		cmocka_unit_test_setup(test_mods_noise_factor, rig_setup),
		cmocka_unit_test_setup(test_fault_hooks, rig_setup),
		cmocka_unit_test_setup(test_power_cycle_reset, rig_setup),
		cmocka_unit_test_setup(test_fxas_registers, rig_setup),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
