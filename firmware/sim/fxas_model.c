/*
 * fxas_model.c - FXAS21002C register model (FXAS21002C datasheet Rev. 2.1; NXP ISSDK
 * fxas21002.h; Linux fxas21002c_core.c; docs/simulator.md).
 *
 * Modes: standby (READY=0, ACTIVE=0), ready (READY=1), active (ACTIVE=1).  CTRL_REG0 accepts
 * writes in standby and ready (the Linux driver writes it in ready); the other configuration
 * registers in standby only; in active a write to CTRL_REG1 keeps its DR and ST fields (only
 * RST, ACTIVE and READY act) and every other write is ignored.  Data is valid
 * FXAS_*_TO_ACTIVE_NS after ACTIVE is set; sample k then has its sample-clock instant.
 *
 * Flag clearing rule: a sample's arrival sets XDR, YDR, ZDR and ZYXDR; an axis whose DR bit
 * was still set gets its OW bit and ZYXOW.  Reading OUT_x_MSB clears xDR and xOW; ZYXDR and
 * ZYXOW are the OR of the remaining per-axis bits, so they clear once all three MSBs are read.
 *
 * Samples are produced lazily, one by one from the last one produced up to `now` (at most
 * 2 x FIFO depth of them are looked at; past that every flag is saturated and only the last
 * FIFO-depth samples can still matter), so each INT source change has the instant of the
 * sample that caused it.
 */
#include "fxas_model.h"

#include <errno.h>
#include <string.h>

#include "noise.h"
#include "truth.h"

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

static double fxas_temperature_c(const struct fxas *f, int64_t now)
{
	return sim_signal_temperature_c(&f->sig, now);
}

static unsigned fxas_wmrk(const struct fxas *f)
{
	return f->reg[FXAS_REG_F_SETUP] & 0x3F;
}

static void fxas_regs_reset(struct fxas *f)
{
	memset(f->reg, 0, sizeof(f->reg));
	f->mode = FXAS_STANDBY;
	f->dr_status = 0;
	memset(f->out, 0, sizeof(f->out));
	sim_fifo_flush(&f->fifo);
	f->ngen = 0;
}

/* Pin levels from the sources, routing and polarity (CTRL_REG2); see chip.h. */
static void fxas_int_sync(struct fxas *f, int64_t t)
{
	uint8_t c2 = f->reg[FXAS_REG_CTRL_REG2];
	bool a[2] = { false, false };

	if ((c2 & FXAS_CTRL2_INT_EN_DRDY) && (f->dr_status & 0x08))
		a[(c2 & FXAS_CTRL2_INT_CFG_DRDY) ? 0 : 1] = true;
	if ((c2 & FXAS_CTRL2_INT_EN_FIFO) && f->fifo.event)
		a[(c2 & FXAS_CTRL2_INT_CFG_FIFO) ? 0 : 1] = true;
	bool ipol = c2 & FXAS_CTRL2_IPOL;
	chip_int_set(&f->chip, 1, chip_int_electrical(a[0], ipol), t);
	/* EXTCTRLEN = 1 makes INT2 an input: not driven, the pull-up holds it at 1 */
	chip_int_set(&f->chip, 2, (f->reg[FXAS_REG_CTRL_REG3] & FXAS_CTRL3_EXTCTRLEN)
			   ? 1 : chip_int_electrical(a[1], ipol), t);
}

void sim_fxas_init(struct fxas *f, const struct scn_chip *cfg, uint64_t seed, int64_t now)
{
	memset(f, 0, sizeof(*f));
	f->chip.ops = &sim_fxas_ops;
	f->chip.addr = cfg->address;
	f->chip.id = 0;
	f->chip.int_pin[0] = f->chip.int_pin[1] = 1; /* active-low, not asserted */
	f->cfg = *cfg;
	f->seed = seed;
	chip_hooks_init(&f->hooks);
	fxas_regs_reset(f);
	f->bootend = true;
	(void)sim_signal_init(&f->sig, cfg, seed, 0); /* cfg was validated by the parser */
	sim_signal_set_origin(&f->sig, now);
}

void sim_fxas_sample_true(struct fxas *f, uint64_t k, double v[3])
{
	sim_signal_value(&f->sig, f->hooks.run, k, sim_fxas_odr_hz(f), 1.0, v);
}

/* What the chip adds on top of the signal: the self-test deflection (CTRL_REG1.ST), times the
 * scene's self_test_scale. */
static void fxas_add_deflection(const struct fxas *f, double v[3])
{
	if (f->reg[FXAS_REG_CTRL_REG1] & FXAS_CTRL1_ST)
		for (unsigned a = 0; a < 3; a++)
			v[a] += FXAS_ST_DPS * f->cfg.self_test_scale;
}

static void fxas_make_sample(struct fxas *f, uint64_t k, int16_t out[3])
{
	double v[3];
	double lsb = sim_fxas_lsb_dps(f);

	sim_fxas_sample_true(f, k, v);
	fxas_add_deflection(f, v);
	for (unsigned a = 0; a < 3; a++)
		out[a] = (int16_t)sim_noise_quantise(v[a], lsb, -32768, 32767);
}

/* Arrival of sample k: flags, and the FIFO (whose entry repeats the last sample if stuck). */
static void fxas_arrive(struct fxas *f, uint64_t k, bool fifo)
{
	f->dr_status = sim_status_arrive(f->dr_status);
	if (fifo) {
		int16_t s[3];
		if (f->hooks.stuck)
			memcpy(s, f->out, sizeof(s));
		else
			fxas_make_sample(f, k, s);
		sim_fifo_push(&f->fifo, s, (enum sim_fifo_mode)fxas_fmode(f), fxas_wmrk(f), k);
		memcpy(f->out, s, sizeof(s));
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
	bool fifo = fxas_fmode(f) != 0;
	uint64_t k0 = f->ngen;
	for (uint64_t k = k0; k < n; k++) {
		if (k - k0 == FXAS_FIFO_DEPTH + 2 && n - k > FXAS_FIFO_DEPTH)
			k = n - FXAS_FIFO_DEPTH; /* flags saturated; only the last 32 can matter */
		fxas_arrive(f, k, fifo);
		fxas_int_sync(f, sample_clock_instant(&f->sc, k));
	}
	if (!fifo && !f->hooks.stuck)
		fxas_make_sample(f, n - 1, f->out);
	f->ngen = n;
}

static void fxas_clear_axis(struct fxas *f, unsigned axis)
{
	f->dr_status = sim_status_clear_axis(f->dr_status, axis);
}

static uint8_t fxas_f_status(const struct fxas *f)
{
	return sim_fifo_status(&f->fifo, fxas_wmrk(f));
}

static uint8_t fxas_f_event(const struct fxas *f)
{
	if (!f->fifo.event)
		return 0;
	uint64_t age = f->ngen - 1 - f->fifo.event_sample;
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
	bool popped = false;

	fxas_advance(c, now);
	bool fifo = fxas_fmode(f) != 0;
	const int16_t *front = fifo ? sim_fifo_front(&f->fifo) : NULL;
	memcpy(latch, front ? front : f->out, sizeof(latch));
	for (size_t i = 0; i < n; i++) {
		uint8_t v = 0;
		switch (a) {
		case FXAS_REG_STATUS:
			if (!fifo) {
				v = f->dr_status;
				break;
			}
			__attribute__((fallthrough)); /* with the FIFO on, 0x00 is F_STATUS */
		case FXAS_REG_F_STATUS:
			v = fxas_f_status(f);
			sim_fifo_ack_event(&f->fifo); /* reading F_STATUS clears it */
			break;
		case 0x01: case 0x02: case 0x03: case 0x04: case 0x05: case 0x06: {
			unsigned axis = (unsigned)(a - 1) / 2;
			uint16_t w = (uint16_t)latch[axis];
			v = (a & 1) ? (uint8_t)(w >> 8) : (uint8_t)w;
			if (a & 1)
				fxas_clear_axis(f, axis);
			if (fifo && a == 0x06 && sim_fifo_count(&f->fifo)) {
				/* Z LSB read: this FIFO sample is consumed, the next one shows */
				sim_fifo_pop(&f->fifo);
				popped = true;
				if ((front = sim_fifo_front(&f->fifo)))
					memcpy(latch, front, sizeof(latch));
			}
			break;
		}
		case FXAS_REG_DR_STATUS:
			v = f->dr_status;
			break;
		case FXAS_REG_F_EVENT:
			v = fxas_f_event(f);
			break;
		case FXAS_REG_INT_SRC_FLAG:
			v = (uint8_t)((f->bootend ? FXAS_INT_BOOTEND : 0) |
				      ((f->dr_status & 0x08) ? FXAS_INT_SRC_DRDY : 0) |
				      (f->fifo.event ? FXAS_INT_SRC_FIFO : 0));
			f->bootend = false;
			break;
		case FXAS_REG_WHO_AM_I:
			v = chip_hooks_who_am_i(&f->hooks, f->cfg.who_am_i);
			break;
		case FXAS_REG_TEMP: {
			double t = nearbyint(fxas_temperature_c(f, now));
			v = (uint8_t)(int8_t)(t < -128 ? -128 : t > 127 ? 127 : t);
			break;
		}
		case FXAS_REG_CTRL_REG1:
			v = (uint8_t)(f->reg[a] | (f->booting ? FXAS_CTRL1_RST : 0));
			break;
		case FXAS_REG_RT_SRC:
			v = 0; /* rate-threshold function not modelled */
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
	fxas_int_sync(f, now);
	/* samples taken out of the FIFO move the instant the watermark is next reached,
	 * whether or not a pin changed: listeners re-ask next_int_change */
	if (popped)
		chip_int_resched(c, now);
	return 0;
}

static void fxas_start_run(struct fxas *f, int64_t now, enum fxas_mode from)
{
	f->hooks.run++;
	f->ngen = 0;
	f->dr_status = 0;
	sim_fifo_flush(&f->fifo);
	sample_clock_start(&f->sc,
			   now + (from == FXAS_READY ? FXAS_READY_TO_ACTIVE_NS
						     : FXAS_STANDBY_TO_ACTIVE_NS),
			   sim_fxas_odr_hz(f), &f->cfg);
	sim_signal_set_clock(&f->sig, f->hooks.run, &f->sc);
	sim_truth_run_begin(f->chip.id, &f->sc);
}

static void fxas_end_run(struct fxas *f, int64_t now)
{
	sim_truth_run_end(f->chip.id, now);
}

/* Returns 1 when the byte started a soft reset (the rest of the message is lost). */
static int fxas_write_ctrl1(struct fxas *f, uint8_t v, int64_t now)
{
	if (v & FXAS_CTRL1_RST) {
		if (f->mode == FXAS_ACTIVE)
			fxas_end_run(f, now);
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
	else if (nm != FXAS_ACTIVE && old == FXAS_ACTIVE)
		fxas_end_run(f, now);
	f->mode = nm;
	return 0;
}

static int fxas_write(struct chip *c, uint8_t reg, const uint8_t *buf, size_t n, int64_t now)
{
	struct fxas *f = to_fxas(c);
	uint8_t a = reg;
	int rc = 0;

	fxas_advance(c, now);
	for (size_t i = 0; i < n; i++) {
		uint8_t v = buf[i];
		bool standby = f->mode == FXAS_STANDBY && !f->booting;
		switch (a) {
		case FXAS_REG_CTRL_REG1:
			if (f->booting)
				break;
			if (fxas_write_ctrl1(f, v, now)) {
				c->ptr = FXAS_REG_CTRL_REG1;
				rc = f->cfg.reset_write_acked ? 0 : -EREMOTEIO;
				goto out;
			}
			break;
		case FXAS_REG_CTRL_REG0: /* standby or ready, as the Linux driver writes it */
			if (f->mode != FXAS_ACTIVE && !f->booting)
				f->reg[a] = v;
			break;
		case FXAS_REG_F_SETUP:
			if (standby) {
				f->reg[a] = v;
				if (!(v >> 6))
					sim_fifo_flush(&f->fifo); /* F_MODE = 00 empties the FIFO */
			}
			break;
		case FXAS_REG_RT_CFG:
			if (standby)
				f->reg[a] = v & 0x0F;
			break;
		case FXAS_REG_RT_THS: case FXAS_REG_RT_COUNT: case FXAS_REG_CTRL_REG2:
			if (standby)
				f->reg[a] = v;
			break;
		case FXAS_REG_CTRL_REG3:
			if (standby)
				f->reg[a] = v & 0x0D;
			break;
		default:
			break; /* read-only or reserved: ignored */
		}
		a = fxas_next(f, a);
	}
	c->ptr = a;
out:
	fxas_int_sync(f, now);
	chip_int_resched(c, now);
	return rc;
}

static void fxas_reset_op(struct chip *c, int64_t now)
{
	struct fxas *f = to_fxas(c);
	struct scn_chip cfg = f->cfg;
	struct chip_power_keep keep;

	if (f->mode == FXAS_ACTIVE)
		fxas_end_run(f, now);
	/* the scene's time zero survives a power cycle */
	chip_power_save(&keep, c, &f->hooks, f->sig.t_origin);
	sim_fxas_init(f, &cfg, f->seed, now);
	chip_power_restore(&keep, c, &f->hooks);
	sim_signal_set_origin(&f->sig, keep.origin_ns);
	fxas_int_sync(f, now); /* pins back to idle (active-low, not asserted) */
	chip_int_resched(c, now);
}

static void fxas_set_who_am_i(struct chip *c, int value)
{
	chip_hooks_set_who_am_i(&to_fxas(c)->hooks, value);
}

static void fxas_set_stuck(struct chip *c, bool stuck)
{
	to_fxas(c)->hooks.stuck = stuck;
}

static int fxas_int_level(struct chip *c, unsigned pin, int64_t now)
{
	fxas_advance(c, now);
	return c->int_pin[pin == 2 ? 1 : 0];
}

static int64_t fxas_next_int_change(struct chip *c, unsigned pin, int64_t now)
{
	struct fxas *f = to_fxas(c);
	uint8_t c2 = f->reg[FXAS_REG_CTRL_REG2];

	fxas_advance(c, now);
	if (f->mode != FXAS_ACTIVE || (pin == 2 && (f->reg[FXAS_REG_CTRL_REG3] &
						    FXAS_CTRL3_EXTCTRLEN)))
		return INT64_MAX;
	bool to1 = pin != 2;
	bool drdy = (c2 & FXAS_CTRL2_INT_EN_DRDY) && !!(c2 & FXAS_CTRL2_INT_CFG_DRDY) == to1;
	bool fifo = (c2 & FXAS_CTRL2_INT_EN_FIFO) && !!(c2 & FXAS_CTRL2_INT_CFG_FIFO) == to1 &&
		    fxas_fmode(f);
	if ((drdy && (f->dr_status & 0x08)) || (fifo && f->fifo.event))
		return INT64_MAX; /* asserted: only bus traffic releases it */
	if (!drdy && !fifo)
		return INT64_MAX;
	uint64_t k = f->ngen; /* the next sample */
	if (!drdy) /* FIFO only: the sample that raises F_EVENT */
		k += sim_fifo_samples_before_event(&f->fifo, fxas_wmrk(f));
	return sample_clock_instant(&f->sc, k);
}

const struct chip_ops sim_fxas_ops = {
	.name = "FXAS21002C",
	.reset = fxas_reset_op,
	.advance = fxas_advance,
	.ack = fxas_ack,
	.write = fxas_write,
	.read = fxas_read,
	.set_who_am_i = fxas_set_who_am_i,
	.set_stuck = fxas_set_stuck,
	.int_level = fxas_int_level,
	.next_int_change = fxas_next_int_change,
};
