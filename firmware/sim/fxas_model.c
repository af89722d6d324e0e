/*
 * fxas_model.c - FXAS21002C register model (sensors.md §1; docs/simulator.md).
 *
 * Modes: standby (READY=0, ACTIVE=0), ready (READY=1), active (ACTIVE=1).  Configuration
 * registers accept writes in standby and ready only; in active they are ignored, and a write
 * to CTRL_REG1 keeps its DR and ST fields (only RST, ACTIVE and READY act).  Data is valid
 * FXAS_*_TO_ACTIVE_NS after ACTIVE is set; sample k then has instant t_valid + k*T_true.
 *
 * Flag clearing rule: a sample's arrival sets XDR, YDR, ZDR and ZYXDR; an axis whose DR bit
 * was still set (or any axis, when more than one sample arrived since the last look) gets
 * its OW bit and ZYXOW.  Reading OUT_x_MSB clears xDR and xOW; ZYXDR and ZYXOW are the OR of
 * the remaining per-axis bits, so they clear once all three MSBs have been read.
 */
#include "fxas_model.h"

#include <errno.h>
#include <string.h>

#include "noise.h"

static const double fxas_odr_table[8] = { 800, 400, 200, 100, 50, 25, 12.5, 12.5 };

static struct fxas *to_fxas(struct chip *c)
{
	return (struct fxas *)c;
}

double sim_fxas_odr_hz(const struct fxas *f)
{
	return fxas_odr_table[(f->reg[FXAS_REG_CTRL_REG1] & FXAS_CTRL1_DR_MASK) >>
			      FXAS_CTRL1_DR_SHIFT];
}

double sim_fxas_lsb_dps(const struct fxas *f)
{
	/* Datasheet sensitivities: FS 00 = 62.5 mdps/LSB ("+-2000 dps") ... FS 11 = 7.8125
	 * mdps/LSB ("+-250 dps"); FS_DOUBLE doubles them.  So the true full scale is
	 * 32768 LSB = 2048 ... 256 dps, slightly above the nominal range. */
	double lsb = 0.0625 / (double)(1u << (f->reg[FXAS_REG_CTRL_REG0] & 3));
	if (f->reg[FXAS_REG_CTRL_REG3] & FXAS_CTRL3_FS_DOUBLE)
		lsb *= 2.0;
	return lsb;
}

static unsigned fxas_fmode(const struct fxas *f)
{
	return f->reg[FXAS_REG_F_SETUP] >> 6;
}

static void fxas_regs_reset(struct fxas *f)
{
	memset(f->reg, 0, sizeof(f->reg));
	f->mode = FXAS_STANDBY;
	f->dr_status = 0;
	memset(f->out, 0, sizeof(f->out));
	f->fifo_head = f->fifo_cnt = 0;
	f->f_ovf = f->f_event = false;
	f->fifo_pop_axis = 0;
	f->ngen = 0;
}

void sim_fxas_init(struct fxas *f, const struct scn_chip *cfg, uint64_t seed, int64_t now)
{
	memset(f, 0, sizeof(*f));
	f->chip.ops = &sim_fxas_ops;
	f->chip.addr = cfg->address;
	f->chip.id = 0;
	f->cfg = *cfg;
	f->seed = seed;
	fxas_regs_reset(f);
	f->bootend = true;
	(void)now;
}

void sim_fxas_sample_true(const struct fxas *f, uint64_t k, double v[3])
{
	double rt = sqrt(sim_fxas_odr_hz(f));
	for (unsigned a = 0; a < 3; a++) {
		double sigma = f->cfg.white_noise[a] * rt;
		v[a] = f->cfg.bias[a] + sigma * sim_noise_gauss(f->seed, 0, a, f->run, k);
	}
}

static void fxas_make_sample(const struct fxas *f, uint64_t k, int16_t out[3])
{
	double v[3];
	double lsb = sim_fxas_lsb_dps(f);

	sim_fxas_sample_true(f, k, v);
	for (unsigned a = 0; a < 3; a++)
		out[a] = (int16_t)sim_noise_quantise(v[a], lsb, -32768, 32767);
}

static void fxas_fifo_push(struct fxas *f, const int16_t s[3], uint64_t k)
{
	unsigned mode = fxas_fmode(f);

	if (f->fifo_cnt == FXAS_FIFO_DEPTH) {
		f->f_ovf = true;
		if (mode == 2) /* stop mode: discard new samples */
			return;
		f->fifo_head = (f->fifo_head + 1) % FXAS_FIFO_DEPTH;
		f->fifo_cnt--;
	}
	memcpy(f->fifo[(f->fifo_head + f->fifo_cnt) % FXAS_FIFO_DEPTH], s, 3 * sizeof(int16_t));
	f->fifo_cnt++;
	unsigned wmrk = f->reg[FXAS_REG_F_SETUP] & 0x3F;
	if (!f->f_event && ((wmrk && f->fifo_cnt >= wmrk) || f->f_ovf)) {
		f->f_event = true;
		f->f_event_sample = k;
	}
}

static void fxas_advance(struct chip *c, int64_t now)
{
	struct fxas *f = to_fxas(c);

	if (f->booting && now >= f->boot_end) {
		f->booting = false;
		f->bootend = true;
	}
	if (f->mode != FXAS_ACTIVE)
		return;
	uint64_t n = sample_clock_count(&f->sc, now);
	if (n <= f->ngen)
		return;
	uint64_t fresh = n - f->ngen;
	if (fxas_fmode(f)) {
		uint64_t first = fresh > FXAS_FIFO_DEPTH ? n - FXAS_FIFO_DEPTH : f->ngen;
		if (fresh > FXAS_FIFO_DEPTH && f->fifo_cnt)
			f->f_ovf = true;
		for (uint64_t k = first; k < n; k++) {
			int16_t s[3];
			fxas_make_sample(f, k, s);
			fxas_fifo_push(f, s, k);
		}
	}
	fxas_make_sample(f, n - 1, f->out);
	uint8_t dr = f->dr_status;
	uint8_t ow = (uint8_t)(fresh > 1 ? 0x07 : (dr & 0x07));
	dr |= (uint8_t)(ow << 4) | 0x07;
	dr = (uint8_t)((dr & 0x77) | 0x08 | ((dr & 0x70) ? 0x80 : 0));
	f->dr_status = dr;
	f->ngen = n;
}

static void fxas_clear_axis(struct fxas *f, unsigned axis)
{
	uint8_t dr = (uint8_t)(f->dr_status & ~((1u << axis) | (0x10u << axis)));
	dr &= 0x77;
	if (dr & 0x07)
		dr |= 0x08;
	if (dr & 0x70)
		dr |= 0x80;
	f->dr_status = dr;
}

static uint8_t fxas_f_status(const struct fxas *f)
{
	unsigned wmrk = f->reg[FXAS_REG_F_SETUP] & 0x3F;
	uint8_t v = (uint8_t)f->fifo_cnt;
	if (f->f_ovf)
		v |= 0x80;
	if (wmrk && f->fifo_cnt >= wmrk)
		v |= 0x40;
	return v;
}

static uint8_t fxas_f_event(const struct fxas *f)
{
	if (!f->f_event)
		return 0;
	uint64_t age = f->ngen - 1 - f->f_event_sample;
	return (uint8_t)(0x20 | (age > 31 ? 31 : age));
}

static int fxas_ack(struct chip *c, int64_t now)
{
	(void)c;
	(void)now;
	return 0; /* the FXAS keeps ACKing during its boot; see reset_write_acked */
}

static uint8_t fxas_next(const struct fxas *f, uint8_t a)
{
	if (a == 0x06)
		return (f->reg[FXAS_REG_CTRL_REG3] & FXAS_CTRL3_WRAPTOONE) ? 0x01 : 0x00;
	return (uint8_t)(a + 1);
}

static int fxas_read(struct chip *c, uint8_t reg, uint8_t *buf, size_t n, int64_t now)
{
	struct fxas *f = to_fxas(c);
	int16_t latch[3];
	uint8_t a = reg;

	fxas_advance(c, now);
	memcpy(latch, f->out, sizeof(latch));
	bool fifo = fxas_fmode(f) != 0;
	if (fifo && f->fifo_cnt)
		memcpy(latch, f->fifo[f->fifo_head], sizeof(latch));
	for (size_t i = 0; i < n; i++) {
		uint8_t v = 0;
		switch (a) {
		case FXAS_REG_STATUS:
			v = fifo ? fxas_f_status(f) : f->dr_status;
			break;
		case 0x01: case 0x02: case 0x03: case 0x04: case 0x05: case 0x06: {
			unsigned axis = (unsigned)(a - 1) / 2;
			uint16_t w = (uint16_t)latch[axis];
			v = (a & 1) ? (uint8_t)(w >> 8) : (uint8_t)w;
			if (a & 1)
				fxas_clear_axis(f, axis);
			if (fifo && a == 0x06 && f->fifo_cnt) {
				/* Z LSB read: this FIFO sample is consumed, the next one shows */
				f->fifo_head = (f->fifo_head + 1) % FXAS_FIFO_DEPTH;
				f->fifo_cnt--;
				if (f->fifo_cnt)
					memcpy(latch, f->fifo[f->fifo_head], sizeof(latch));
			}
			break;
		}
		case FXAS_REG_DR_STATUS:
			v = f->dr_status;
			break;
		case FXAS_REG_F_STATUS:
			v = fxas_f_status(f);
			/* reading F_STATUS clears F_OVF and the FIFO event (docs/simulator.md) */
			f->f_ovf = false;
			f->f_event = false;
			break;
		case FXAS_REG_F_EVENT:
			v = fxas_f_event(f);
			break;
		case FXAS_REG_INT_SRC_FLAG:
			v = (uint8_t)((f->bootend ? FXAS_INT_BOOTEND : 0) |
				      ((f->dr_status & 0x08) ? FXAS_INT_SRC_DRDY : 0) |
				      (f->f_event ? FXAS_INT_SRC_FIFO : 0));
			f->bootend = false;
			break;
		case FXAS_REG_WHO_AM_I:
			v = f->cfg.who_am_i;
			break;
		case FXAS_REG_TEMP: {
			double t = nearbyint(f->cfg.temperature_c);
			v = (uint8_t)(int8_t)(t < -128 ? -128 : t > 127 ? 127 : t);
			break;
		}
		case FXAS_REG_CTRL_REG1:
			v = (uint8_t)(f->reg[a] | (f->booting ? FXAS_CTRL1_RST : 0));
			break;
		case FXAS_REG_RT_SRC:
			v = 0;
			break;
		case FXAS_REG_F_SETUP: case FXAS_REG_CTRL_REG0: case FXAS_REG_RT_CFG:
		case FXAS_REG_RT_THS: case FXAS_REG_RT_COUNT: case FXAS_REG_CTRL_REG2:
		case FXAS_REG_CTRL_REG3:
			v = f->reg[a];
			break;
		default:
			v = 0; /* reserved */
			break;
		}
		buf[i] = v;
		a = fxas_next(f, a);
	}
	c->ptr = a;
	return 0;
}

static void fxas_start_run(struct fxas *f, int64_t now, enum fxas_mode from)
{
	f->run++;
	f->ngen = 0;
	f->dr_status = 0;
	f->fifo_head = f->fifo_cnt = 0;
	f->f_ovf = f->f_event = false;
	f->sc.t_valid = now + (from == FXAS_READY ? FXAS_READY_TO_ACTIVE_NS
						  : FXAS_STANDBY_TO_ACTIVE_NS);
	f->sc.period_ns = sample_period_ns(sim_fxas_odr_hz(f), f->cfg.odr_error_ppm);
}

/* Returns 1 when the byte started a soft reset (the rest of the message is lost). */
static int fxas_write_ctrl1(struct fxas *f, uint8_t v, int64_t now)
{
	if (v & FXAS_CTRL1_RST) {
		fxas_regs_reset(f);
		f->booting = true;
		f->bootend = false;
		f->boot_end = now + (int64_t)(f->cfg.reset_time_ms * 1e6);
		return 1;
	}
	enum fxas_mode old = f->mode;
	uint8_t keep = f->reg[FXAS_REG_CTRL_REG1];
	if (old == FXAS_ACTIVE) /* DR and ST are not changed while active */
		v = (uint8_t)((keep & (FXAS_CTRL1_DR_MASK | FXAS_CTRL1_ST)) |
			      (v & (FXAS_CTRL1_ACTIVE | FXAS_CTRL1_READY)));
	f->reg[FXAS_REG_CTRL_REG1] = (uint8_t)(v & 0x3F);
	enum fxas_mode nm = (v & FXAS_CTRL1_ACTIVE) ? FXAS_ACTIVE
			    : (v & FXAS_CTRL1_READY) ? FXAS_READY : FXAS_STANDBY;
	if (nm == FXAS_ACTIVE && old != FXAS_ACTIVE)
		fxas_start_run(f, now, old);
	f->mode = nm;
	return 0;
}

static int fxas_write(struct chip *c, uint8_t reg, const uint8_t *buf, size_t n, int64_t now)
{
	struct fxas *f = to_fxas(c);
	uint8_t a = reg;

	fxas_advance(c, now);
	for (size_t i = 0; i < n; i++) {
		uint8_t v = buf[i];
		bool cfg_ok = f->mode != FXAS_ACTIVE && !f->booting;
		switch (a) {
		case FXAS_REG_CTRL_REG1:
			if (f->booting)
				break;
			if (fxas_write_ctrl1(f, v, now)) {
				c->ptr = FXAS_REG_CTRL_REG1;
				return f->cfg.reset_write_acked ? 0 : -EREMOTEIO;
			}
			break;
		case FXAS_REG_F_SETUP: case FXAS_REG_CTRL_REG0: case FXAS_REG_RT_CFG:
		case FXAS_REG_RT_THS: case FXAS_REG_RT_COUNT: case FXAS_REG_CTRL_REG2:
			if (cfg_ok)
				f->reg[a] = v;
			break;
		case FXAS_REG_CTRL_REG3:
			if (cfg_ok)
				f->reg[a] = v & 0x0D;
			break;
		default:
			break; /* read-only or reserved: ignored */
		}
		a = fxas_next(f, a);
	}
	c->ptr = a;
	return 0;
}

static void fxas_reset_op(struct chip *c, int64_t now)
{
	struct fxas *f = to_fxas(c);
	struct scn_chip cfg = f->cfg;
	uint64_t seed = f->seed, run = f->run;

	sim_fxas_init(f, &cfg, seed, now);
	f->run = run;
}

const struct chip_ops sim_fxas_ops = {
	.name = "FXAS21002C",
	.reset = fxas_reset_op,
	.advance = fxas_advance,
	.ack = fxas_ack,
	.write = fxas_write,
	.read = fxas_read,
};
