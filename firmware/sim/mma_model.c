/*
 * mma_model.c - MMA8451Q register model (MMA8451Q datasheet Rev. 10.3, AN4073; NXP ISSDK
 * mma845x.h; Linux mma8452.c; docs/simulator.md).
 *
 * Modes: standby and active (SYSMOD wake; auto-sleep is not modelled).  Every register other
 * than CTRL_REG1 and F_SETUP ignores writes while active; CTRL_REG1 then only takes its ACTIVE
 * bit, F_SETUP only a change to or from F_MODE = 00 (the datasheet's "disable first" rule,
 * unverified).  A write of CTRL_REG2.RST acts in any mode: registers return to reset values
 * and the chip does not ACK its address for reset_time_ms (-EREMOTEIO), after which RST reads
 * 0.  Data is valid 2/ODR + 1 ms after ACTIVE is set.  Flag clearing and lazy sample
 * production as for the FXAS (fxas_model.c).
 */
#include "mma_model.h"

#include <errno.h>
#include <string.h>

#include "noise.h"
#include "truth.h"

static const double mma_odr_table[8] = { 800, 400, 200, 100, 50, 12.5, 6.25, 1.5625 };

/* Oversampling ratio per MODS (normal, low-noise low-power, high-res, low-power) and DR. */
static const unsigned mma_osr[4][8] = {
	{ 2, 4, 4, 4, 4, 16, 32, 128 },
	{ 2, 4, 4, 4, 4, 4, 8, 32 },
	{ 2, 4, 8, 16, 32, 128, 256, 1024 },
	{ 2, 2, 2, 2, 2, 2, 4, 16 },
};

static struct mma *to_mma(struct chip *c)
{
	return (struct mma *)c;
}

static unsigned mma_dr(const struct mma *m)
{
	return (m->reg[MMA_REG_CTRL_REG1] & MMA_CTRL1_DR_MASK) >> MMA_CTRL1_DR_SHIFT;
}

double sim_mma_odr_hz(const struct mma *m)
{
	return mma_odr_table[mma_dr(m)];
}

double sim_mma_lsb_g(const struct mma *m)
{
	unsigned fs = m->reg[MMA_REG_XYZ_DATA_CFG] & 3;
	if (fs == 3)
		fs = 2; /* reserved code: treated as +-8 g */
	return 1.0 / (double)(4096u >> fs);
}

double sim_mma_noise_factor(const struct mma *m)
{
	unsigned mods = m->reg[MMA_REG_CTRL_REG2] & MMA_CTRL2_MODS_MASK;
	unsigned dr = mma_dr(m);
	/* white noise averages down as 1/sqrt(oversampling ratio) */
	double f = sqrt((double)mma_osr[2][dr] / (double)mma_osr[mods][dr]);
	if (!(m->reg[MMA_REG_CTRL_REG1] & MMA_CTRL1_LNOISE))
		f *= MMA_NO_LNOISE_FACTOR;
	return f;
}

static unsigned mma_fmode(const struct mma *m)
{
	return m->reg[MMA_REG_F_SETUP] >> 6;
}

static unsigned mma_wmrk(const struct mma *m)
{
	return m->reg[MMA_REG_F_SETUP] & 0x3F;
}

static void mma_regs_reset(struct mma *m)
{
	memset(m->reg, 0, sizeof(m->reg));
	m->reg[MMA_REG_PL_CFG] = 0x80;
	m->reg[MMA_REG_PL_BF_ZCOMP] = 0x44;
	m->reg[MMA_REG_PL_THS] = 0x84;
	m->active = false;
	m->status = 0;
	memset(m->out, 0, sizeof(m->out));
	m->ngen = 0;
	sim_fifo_flush(&m->fifo);
}

/* Pin levels from the sources, enables (CTRL_REG4), routing (CTRL_REG5) and IPOL. */
static void mma_int_sync(struct mma *m, int64_t t)
{
	uint8_t en = m->reg[MMA_REG_CTRL_REG4], route = m->reg[MMA_REG_CTRL_REG5];
	bool a[2] = { false, false };

	if ((en & MMA_INT_DRDY) && (m->status & 0x08))
		a[(route & MMA_INT_DRDY) ? 0 : 1] = true;
	if ((en & MMA_INT_FIFO) && m->fifo.event)
		a[(route & MMA_INT_FIFO) ? 0 : 1] = true;
	bool ipol = m->reg[MMA_REG_CTRL_REG3] & MMA_CTRL3_IPOL;
	chip_int_set(&m->chip, 1, chip_int_electrical(a[0], ipol), t);
	chip_int_set(&m->chip, 2, chip_int_electrical(a[1], ipol), t);
}

void sim_mma_init(struct mma *m, const struct scn_chip *cfg, uint64_t seed, int64_t now)
{
	memset(m, 0, sizeof(*m));
	m->chip.ops = &sim_mma_ops;
	m->chip.addr = cfg->address;
	m->chip.id = 1;
	m->chip.int_pin[0] = m->chip.int_pin[1] = 1; /* active-low, not asserted */
	m->cfg = *cfg;
	m->seed = seed;
	m->nack_end = now;
	chip_hooks_init(&m->hooks);
	mma_regs_reset(m);
	(void)sim_signal_init(&m->sig, cfg, seed, 1); /* cfg was validated by the parser */
	sim_signal_set_origin(&m->sig, now);
}

void sim_mma_sample_true(struct mma *m, uint64_t k, double v[3])
{
	/* gravity is part of the signal; the mode factor scales the white noise only */
	sim_signal_value(&m->sig, m->hooks.run, k, sim_mma_odr_hz(m), sim_mma_noise_factor(m), v);
}

/* What the chip adds on top of the signal: OFF_X/Y/Z (2 mg/LSB, unverified) and the
 * self-test deflection (CTRL_REG2.ST) times the scene's self_test_scale. */
static void mma_add_deflection(const struct mma *m, double v[3])
{
	static const double st[3] = { MMA_ST_X_G, MMA_ST_Y_G, MMA_ST_Z_G };
	bool on = m->reg[MMA_REG_CTRL_REG2] & MMA_CTRL2_ST;

	for (unsigned a = 0; a < 3; a++)
		v[a] += (double)(int8_t)m->reg[MMA_REG_OFF_X + a] * 0.002 + (on ? st[a] * m->cfg.self_test_scale : 0.0);
}

static void mma_make_sample(struct mma *m, uint64_t k, int16_t out[3])
{
	double v[3];
	double lsb = sim_mma_lsb_g(m);

	sim_mma_sample_true(m, k, v);
	mma_add_deflection(m, v);
	for (unsigned a = 0; a < 3; a++) {
		int32_t q = sim_noise_quantise(v[a], lsb, -8192, 8191);
		out[a] = (int16_t)(uint16_t)((uint32_t)q << 2);
	}
}

/* Arrival of sample k: flags, and the FIFO (whose entry repeats the last sample if stuck).
 * Trigger mode has no trigger source here, so it fills as circular mode. */
static void mma_arrive(struct mma *m, uint64_t k, bool fifo)
{
	m->status = sim_status_arrive(m->status);
	if (fifo) {
		int16_t s[3];
		if (m->hooks.stuck)
			memcpy(s, m->out, sizeof(s));
		else
			mma_make_sample(m, k, s);
		sim_fifo_push(&m->fifo, s, (enum sim_fifo_mode)mma_fmode(m), mma_wmrk(m), k);
		memcpy(m->out, s, sizeof(s));
	}
}

static void mma_advance(struct chip *c, int64_t now)
{
	struct mma *m = to_mma(c);

	if (!m->active)
		return;
	uint64_t n = sample_clock_count(&m->sc, now);
	if (n <= m->ngen)
		return;
	bool fifo = mma_fmode(m) != 0;
	uint64_t k0 = m->ngen;
	for (uint64_t k = k0; k < n; k++) {
		if (k - k0 == MMA_FIFO_DEPTH + 2 && n - k > MMA_FIFO_DEPTH)
			k = n - MMA_FIFO_DEPTH; /* flags saturated; only the last 32 can matter */
		mma_arrive(m, k, fifo);
		mma_int_sync(m, sample_clock_instant(&m->sc, k));
	}
	if (!fifo && !m->hooks.stuck)
		mma_make_sample(m, n - 1, m->out);
	m->ngen = n;
}

static void mma_clear_axis(struct mma *m, unsigned axis)
{
	m->status = sim_status_clear_axis(m->status, axis);
}

static uint8_t mma_f_status(const struct mma *m)
{
	return sim_fifo_status(&m->fifo, mma_wmrk(m));
}

static int mma_ack(struct chip *c, int64_t now)
{
	return now < to_mma(c)->nack_end ? -EREMOTEIO : 0;
}

static uint8_t mma_next(const struct mma *m, uint8_t a)
{
	bool fast = m->reg[MMA_REG_CTRL_REG1] & MMA_CTRL1_F_READ;
	uint8_t wrap = mma_fmode(m) ? 0x01 : 0x00;

	if (fast) {
		switch (a) {
		case 0x01: return 0x03;
		case 0x03: return 0x05;
		case 0x05: return wrap;
		default: break;
		}
	}
	if (a == 0x06)
		return wrap;
	if (a == MMA_REG_OFF_Z)
		return MMA_REG_WHO_AM_I;
	return (uint8_t)(a + 1);
}

/* Writable bits of each register (0 = read-only or reserved). */
static uint8_t mma_write_mask(uint8_t a)
{
	switch (a) {
	case MMA_REG_F_SETUP: return 0xFF;
	case MMA_REG_TRIG_CFG: return 0x3C;
	case MMA_REG_XYZ_DATA_CFG: return 0x13;
	case MMA_REG_HP_FILTER: return 0x33;
	case 0x11: case 0x12: case 0x13: case 0x14: case 0x15:
	case 0x17: case 0x18: case 0x1D: case 0x1F: case 0x20: case 0x21:
	case 0x23: case 0x24: case 0x25: case 0x26: case 0x27: case 0x28: case 0x29:
		return 0xFF; /* embedded-function configuration: stored, not acted on */
	case MMA_REG_CTRL_REG1: return 0xFF;
	case MMA_REG_CTRL_REG2: return 0x9F; /* RST acts, never stored */
	case MMA_REG_CTRL_REG3: return 0xFB;
	case MMA_REG_CTRL_REG4: case MMA_REG_CTRL_REG5: return 0xFD;
	case 0x2F: case 0x30: case 0x31: return 0xFF;
	default: return 0;
	}
}

static int mma_read(struct chip *c, uint8_t reg, uint8_t *buf, size_t n, int64_t now)
{
	struct mma *m = to_mma(c);
	int16_t latch[3];
	uint8_t a = reg;
	bool popped = false;

	mma_advance(c, now);
	bool fifo = mma_fmode(m) != 0;
	bool fast = m->reg[MMA_REG_CTRL_REG1] & MMA_CTRL1_F_READ;
	const int16_t *front = fifo ? sim_fifo_front(&m->fifo) : NULL;
	memcpy(latch, front ? front : m->out, sizeof(latch));
	for (size_t i = 0; i < n; i++) {
		uint8_t v;
		if (a == MMA_REG_STATUS) {
			v = fifo ? mma_f_status(m) : m->status;
			if (fifo)
				sim_fifo_ack_event(&m->fifo); /* reading F_STATUS clears SRC_FIFO */
		} else if (a >= 0x01 && a <= 0x06) {
			unsigned axis = (unsigned)(a - 1) / 2;
			uint16_t w = (uint16_t)latch[axis];
			v = (a & 1) ? (uint8_t)(w >> 8) : (uint8_t)w;
			if (a & 1)
				mma_clear_axis(m, axis);
			/* a FIFO sample is consumed by its last byte in the read order */
			bool last = fast ? a == 0x05 : a == 0x06;
			if (fifo && last && sim_fifo_count(&m->fifo)) {
				sim_fifo_pop(&m->fifo);
				popped = true;
				if ((front = sim_fifo_front(&m->fifo)))
					memcpy(latch, front, sizeof(latch));
			}
		} else if (a == MMA_REG_SYSMOD) {
			v = m->active ? 0x01 : 0x00; /* wake / standby; FGERR, FGT not modelled */
		} else if (a == MMA_REG_INT_SOURCE) {
			v = (uint8_t)(((m->status & 0x08) ? MMA_INT_DRDY : 0) |
				      (m->fifo.event ? MMA_INT_FIFO : 0));
		} else if (a == MMA_REG_WHO_AM_I) {
			v = chip_hooks_who_am_i(&m->hooks, m->cfg.who_am_i);
		} else if (a < MMA_NREGS && mma_write_mask(a)) {
			v = m->reg[a];
		} else {
			v = 0; /* reserved, or a source register of an unmodelled function */
		}
		buf[i] = v;
		a = mma_next(m, a);
	}
	c->ptr = a;
	mma_int_sync(m, now);
	/* samples taken out of the FIFO move the instant the watermark is next reached,
	 * whether or not a pin changed: listeners re-ask next_int_change */
	if (popped)
		chip_int_resched(c, now);
	return 0;
}

static void mma_end_run(struct mma *m, int64_t now)
{
	sim_truth_run_end(m->chip.id, now);
}

static void mma_write_ctrl1(struct mma *m, uint8_t v, int64_t now)
{
	bool was = m->active;
	if (was)
		v = (uint8_t)((m->reg[MMA_REG_CTRL_REG1] & ~MMA_CTRL1_ACTIVE) |
			      (v & MMA_CTRL1_ACTIVE));
	m->reg[MMA_REG_CTRL_REG1] = v;
	m->active = v & MMA_CTRL1_ACTIVE;
	if (m->active && !was) {
		double odr = sim_mma_odr_hz(m);
		m->hooks.run++;
		m->ngen = 0;
		m->status = 0;
		sim_fifo_flush(&m->fifo); /* flushed on standby -> active */
		sample_clock_start(&m->sc, now + (int64_t)(2e9 / odr) + 1000000, odr, &m->cfg);
		sim_signal_set_clock(&m->sig, m->hooks.run, &m->sc);
		sim_truth_run_begin(m->chip.id, &m->sc);
	} else if (!m->active && was) {
		mma_end_run(m, now);
	}
}

static int mma_write(struct chip *c, uint8_t reg, const uint8_t *buf, size_t n, int64_t now)
{
	struct mma *m = to_mma(c);
	uint8_t a = reg;

	mma_advance(c, now);
	for (size_t i = 0; i < n; i++) {
		uint8_t v = buf[i];
		if (a == MMA_REG_CTRL_REG2 && (v & MMA_CTRL2_RST)) {
			if (m->active)
				mma_end_run(m, now);
			mma_regs_reset(m);
			m->nack_end = now + (int64_t)(m->cfg.reset_time_ms * 1e6);
			c->ptr = 0;
			mma_int_sync(m, now);
			chip_int_resched(c, now);
			return 0;
		}
		if (a == MMA_REG_CTRL_REG1) {
			mma_write_ctrl1(m, v, now);
		} else if (a == MMA_REG_F_SETUP) {
			/* active: F_MODE may only go to 00 or come from 00 (unverified) */
			if (!m->active || !(v >> 6) || !mma_fmode(m)) {
				m->reg[a] = v;
				if (!(v >> 6))
					sim_fifo_flush(&m->fifo); /* F_MODE = 00 resets F_OVF, F_CNT */
			}
		} else if (!m->active && mma_write_mask(a)) {
			m->reg[a] = v & mma_write_mask(a);
		}
		a = mma_next(m, a);
	}
	c->ptr = a;
	mma_int_sync(m, now);
	chip_int_resched(c, now);
	return 0;
}

static void mma_reset_op(struct chip *c, int64_t now)
{
	struct mma *m = to_mma(c);
	struct scn_chip cfg = m->cfg;
	struct chip_power_keep keep;

	if (m->active)
		mma_end_run(m, now);
	/* the scene's time zero survives a power cycle */
	chip_power_save(&keep, c, &m->hooks, m->sig.t_origin);
	sim_mma_init(m, &cfg, m->seed, now);
	chip_power_restore(&keep, c, &m->hooks);
	sim_signal_set_origin(&m->sig, keep.origin_ns);
	mma_int_sync(m, now);
	chip_int_resched(c, now);
}

static void mma_set_who_am_i(struct chip *c, int value)
{
	chip_hooks_set_who_am_i(&to_mma(c)->hooks, value);
}

static void mma_set_stuck(struct chip *c, bool stuck)
{
	to_mma(c)->hooks.stuck = stuck;
}

static int mma_int_level(struct chip *c, unsigned pin, int64_t now)
{
	mma_advance(c, now);
	return c->int_pin[pin == 2 ? 1 : 0];
}

static int64_t mma_next_int_change(struct chip *c, unsigned pin, int64_t now)
{
	struct mma *m = to_mma(c);
	uint8_t en = m->reg[MMA_REG_CTRL_REG4], route = m->reg[MMA_REG_CTRL_REG5];

	mma_advance(c, now);
	if (!m->active)
		return INT64_MAX;
	bool to1 = pin != 2;
	bool drdy = (en & MMA_INT_DRDY) && !!(route & MMA_INT_DRDY) == to1;
	bool fifo = (en & MMA_INT_FIFO) && !!(route & MMA_INT_FIFO) == to1 && mma_fmode(m);
	if ((drdy && (m->status & 0x08)) || (fifo && m->fifo.event))
		return INT64_MAX; /* asserted: only bus traffic releases it */
	if (!drdy && !fifo)
		return INT64_MAX;
	uint64_t k = m->ngen;
	if (!drdy) /* FIFO only: the sample that raises SRC_FIFO */
		k += sim_fifo_samples_before_event(&m->fifo, mma_wmrk(m));
	return sample_clock_instant(&m->sc, k);
}

const struct chip_ops sim_mma_ops = {
	.name = "MMA8451Q",
	.reset = mma_reset_op,
	.advance = mma_advance,
	.ack = mma_ack,
	.write = mma_write,
	.read = mma_read,
	.set_who_am_i = mma_set_who_am_i,
	.set_stuck = mma_set_stuck,
	.int_level = mma_int_level,
	.next_int_change = mma_next_int_change,
};
