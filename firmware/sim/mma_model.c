/*
 * mma_model.c - MMA8451Q register model (sensors.md §2; docs/simulator.md).
 *
 * Modes: standby and active (SYSMOD wake; auto-sleep is not modelled).  Every register other
 * than CTRL_REG1 ignores writes while active; CTRL_REG1 then only takes its ACTIVE bit.  A
 * write of CTRL_REG2.RST acts in any mode: registers return to reset values and the chip does
 * not ACK its address for reset_time_ms (-EREMOTEIO), after which RST reads 0.  Data is valid
 * 2/ODR + 1 ms after ACTIVE is set.  Flag clearing rule as for the FXAS (fxas_model.c).
 */
#include "mma_model.h"

#include <errno.h>
#include <string.h>

#include "noise.h"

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
	m->fifo_head = m->fifo_cnt = 0;
	m->f_ovf = false;
}

void sim_mma_init(struct mma *m, const struct scn_chip *cfg, uint64_t seed, int64_t now)
{
	memset(m, 0, sizeof(*m));
	m->chip.ops = &sim_mma_ops;
	m->chip.addr = cfg->address;
	m->chip.id = 1;
	m->cfg = *cfg;
	m->seed = seed;
	m->nack_end = now;
	mma_regs_reset(m);
}

void sim_mma_sample_true(const struct mma *m, uint64_t k, double v[3])
{
	double rt = sqrt(sim_mma_odr_hz(m)) * sim_mma_noise_factor(m);
	for (unsigned a = 0; a < 3; a++) {
		double sigma = m->cfg.white_noise[a] * rt;
		double off = (double)(int8_t)m->reg[MMA_REG_OFF_X + a] * 0.002; /* 2 mg/LSB */
		v[a] = m->cfg.gravity[a] + m->cfg.bias[a] + off +
		       sigma * sim_noise_gauss(m->seed, 1, a, m->run, k);
	}
}

static void mma_make_sample(const struct mma *m, uint64_t k, int16_t out[3])
{
	double v[3];
	double lsb = sim_mma_lsb_g(m);

	sim_mma_sample_true(m, k, v);
	for (unsigned a = 0; a < 3; a++) {
		int32_t q = sim_noise_quantise(v[a], lsb, -8192, 8191);
		out[a] = (int16_t)(uint16_t)((uint32_t)q << 2);
	}
}

static void mma_fifo_push(struct mma *m, const int16_t s[3])
{
	if (m->fifo_cnt == MMA_FIFO_DEPTH) {
		m->f_ovf = true;
		if (mma_fmode(m) != 1) /* stop (and trigger, not modelled): keep the old ones */
			return;
		m->fifo_head = (m->fifo_head + 1) % MMA_FIFO_DEPTH;
		m->fifo_cnt--;
	}
	memcpy(m->fifo[(m->fifo_head + m->fifo_cnt) % MMA_FIFO_DEPTH], s, 3 * sizeof(int16_t));
	m->fifo_cnt++;
}

static void mma_advance(struct chip *c, int64_t now)
{
	struct mma *m = to_mma(c);

	if (!m->active)
		return;
	uint64_t n = sample_clock_count(&m->sc, now);
	if (n <= m->ngen)
		return;
	uint64_t fresh = n - m->ngen;
	if (mma_fmode(m)) {
		uint64_t first = fresh > MMA_FIFO_DEPTH ? n - MMA_FIFO_DEPTH : m->ngen;
		if (fresh > MMA_FIFO_DEPTH && m->fifo_cnt)
			m->f_ovf = true;
		for (uint64_t k = first; k < n; k++) {
			int16_t s[3];
			mma_make_sample(m, k, s);
			mma_fifo_push(m, s);
		}
	}
	mma_make_sample(m, n - 1, m->out);
	uint8_t st = m->status;
	uint8_t ow = (uint8_t)(fresh > 1 ? 0x07 : (st & 0x07));
	st |= (uint8_t)(ow << 4) | 0x07;
	st = (uint8_t)((st & 0x77) | 0x08 | ((st & 0x70) ? 0x80 : 0));
	m->status = st;
	m->ngen = n;
}

static void mma_clear_axis(struct mma *m, unsigned axis)
{
	uint8_t st = (uint8_t)(m->status & ~((1u << axis) | (0x10u << axis)));
	st &= 0x77;
	if (st & 0x07)
		st |= 0x08;
	if (st & 0x70)
		st |= 0x80;
	m->status = st;
}

static uint8_t mma_f_status(const struct mma *m)
{
	unsigned wmrk = m->reg[MMA_REG_F_SETUP] & 0x3F;
	uint8_t v = (uint8_t)m->fifo_cnt;
	if (m->f_ovf)
		v |= 0x80;
	if (wmrk && m->fifo_cnt >= wmrk)
		v |= 0x40;
	return v;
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

static bool mma_reg_writable(uint8_t a)
{
	switch (a) {
	case MMA_REG_F_SETUP: case MMA_REG_TRIG_CFG: case MMA_REG_XYZ_DATA_CFG:
	case MMA_REG_HP_FILTER: case 0x11: case 0x12: case 0x13: case 0x14: case 0x15:
	case 0x17: case 0x18: case 0x1D: case 0x1F: case 0x20: case 0x21:
	case 0x23: case 0x24: case 0x25: case 0x26: case 0x27: case 0x28: case 0x29:
	case 0x2A: case 0x2B: case 0x2C: case 0x2D: case 0x2E: case 0x2F: case 0x30: case 0x31:
		return true;
	default:
		return false;
	}
}

static int mma_read(struct chip *c, uint8_t reg, uint8_t *buf, size_t n, int64_t now)
{
	struct mma *m = to_mma(c);
	int16_t latch[3];
	uint8_t a = reg;

	mma_advance(c, now);
	bool fifo = mma_fmode(m) != 0;
	bool fast = m->reg[MMA_REG_CTRL_REG1] & MMA_CTRL1_F_READ;
	memcpy(latch, fifo && m->fifo_cnt ? m->fifo[m->fifo_head] : m->out, sizeof(latch));
	for (size_t i = 0; i < n; i++) {
		uint8_t v;
		if (a == MMA_REG_STATUS) {
			v = fifo ? mma_f_status(m) : m->status;
			if (fifo)
				m->f_ovf = false; /* reading F_STATUS clears F_OVF */
		} else if (a >= 0x01 && a <= 0x06) {
			unsigned axis = (unsigned)(a - 1) / 2;
			uint16_t w = (uint16_t)latch[axis];
			v = (a & 1) ? (uint8_t)(w >> 8) : (uint8_t)w;
			if (a & 1)
				mma_clear_axis(m, axis);
			/* a FIFO sample is consumed by its last byte in the read order */
			bool last = fast ? a == 0x05 : a == 0x06;
			if (fifo && last && m->fifo_cnt) {
				m->fifo_head = (m->fifo_head + 1) % MMA_FIFO_DEPTH;
				m->fifo_cnt--;
				if (m->fifo_cnt)
					memcpy(latch, m->fifo[m->fifo_head], sizeof(latch));
			}
		} else if (a == MMA_REG_SYSMOD) {
			v = m->active ? 0x01 : 0x00;
		} else if (a == MMA_REG_INT_SOURCE) {
			v = (uint8_t)(((m->status & 0x08) ? 0x01 : 0) |
				      ((fifo && (m->f_ovf || ((m->reg[MMA_REG_F_SETUP] & 0x3F) &&
							     m->fifo_cnt >= (m->reg[MMA_REG_F_SETUP] & 0x3Fu))))
					       ? 0x40 : 0));
		} else if (a == MMA_REG_WHO_AM_I) {
			v = m->cfg.who_am_i;
		} else if (a < MMA_NREGS && mma_reg_writable(a)) {
			v = m->reg[a];
		} else {
			v = 0; /* reserved, or a source register of an unmodelled function */
		}
		buf[i] = v;
		a = mma_next(m, a);
	}
	c->ptr = a;
	return 0;
}

static int mma_write(struct chip *c, uint8_t reg, const uint8_t *buf, size_t n, int64_t now)
{
	struct mma *m = to_mma(c);
	uint8_t a = reg;

	mma_advance(c, now);
	for (size_t i = 0; i < n; i++) {
		uint8_t v = buf[i];
		if (a == MMA_REG_CTRL_REG2 && (v & MMA_CTRL2_RST)) {
			mma_regs_reset(m);
			m->nack_end = now + (int64_t)(m->cfg.reset_time_ms * 1e6);
			c->ptr = 0;
			return 0;
		}
		if (a == MMA_REG_CTRL_REG1) {
			bool was = m->active;
			if (was)
				v = (uint8_t)((m->reg[a] & ~MMA_CTRL1_ACTIVE) | (v & MMA_CTRL1_ACTIVE));
			m->reg[a] = v;
			m->active = v & MMA_CTRL1_ACTIVE;
			if (m->active && !was) {
				double odr = sim_mma_odr_hz(m);
				m->run++;
				m->ngen = 0;
				m->status = 0;
				m->fifo_head = m->fifo_cnt = 0;
				m->f_ovf = false;
				m->sc.t_valid = now + (int64_t)(2e9 / odr) + 1000000;
				m->sc.period_ns = sample_period_ns(odr, m->cfg.odr_error_ppm);
			}
		} else if (!m->active && mma_reg_writable(a)) {
			if (a == MMA_REG_XYZ_DATA_CFG)
				v &= 0x13;
			else if (a == MMA_REG_CTRL_REG2)
				v &= 0x9F & ~MMA_CTRL2_RST;
			m->reg[a] = v;
		}
		a = mma_next(m, a);
	}
	c->ptr = a;
	return 0;
}

static void mma_reset_op(struct chip *c, int64_t now)
{
	struct mma *m = to_mma(c);
	struct scn_chip cfg = m->cfg;
	uint64_t seed = m->seed, run = m->run;

	sim_mma_init(m, &cfg, seed, now);
	m->run = run;
}

const struct chip_ops sim_mma_ops = {
	.name = "MMA8451Q",
	.reset = mma_reset_op,
	.advance = mma_advance,
	.ack = mma_ack,
	.write = mma_write,
	.read = mma_read,
};
