/* test_chips.c - the chip-driver table and chip_bring_up for both drivers on the register fake:
 * the failed step's name, the FIFO and interrupt configuration each acquisition mode asks for
 * (register values and the descriptor's register log), and the run-time ops through the table
 * (one FIFO burst, the CTRL_REG1 read-back check, standby). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "chips.h"
#include "fake_i2c.h"
#include "fxas21002c_regs.h"
#include "mma8451q_regs.h"

#define FXAS_ADDR 0x21
#define MMA_ADDR 0x1D
#define MAX_READS 512

/* The fake bus behind a transport that also records every read (register, length), to check
 * what one burst reads and whether a frame was read and discarded after activation. */
struct bus {
	struct fake_bus fb;
	struct fake_chip *chip;
	struct xport xp;
	uint8_t read_reg[MAX_READS];
	size_t read_len[MAX_READS];
	int n_reads;
	int reads_at_last_write;
};

static int rec_read_regs(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len)
{
	struct bus *b = ctx;

	if (b->n_reads < MAX_READS) {
		b->read_reg[b->n_reads] = reg;
		b->read_len[b->n_reads] = len;
	}
	b->n_reads++;
	return fake_read_regs(&b->fb, addr, reg, buf, len);
}

static int rec_write_reg(void *ctx, uint8_t addr, uint8_t reg, uint8_t val)
{
	struct bus *b = ctx;

	b->reads_at_last_write = b->n_reads;
	return fake_write_reg(&b->fb, addr, reg, val);
}

static void rec_delay_us(void *ctx, unsigned int us)
{
	fake_delay_us(&((struct bus *)ctx)->fb, us);
}

static const struct xport_ops rec_ops = {
	.read_regs = rec_read_regs, .write_reg = rec_write_reg, .delay_us = rec_delay_us,
};

/* What differs between the two drivers, for the tests that run on both. */
struct drv_case {
	const struct chip_driver *drv;
	uint8_t addr, who_reg, who, rst_reg, rst_mask, ctrl1_reg;
	unsigned int range;
	uint8_t stuck_reg;        /* a configuration register to make stick */
	const char *stuck_name;
	const char *name, *range_label;
	enum sensor_kind kind;
};

static const struct drv_case fxas_case = {
	.drv = &chip_driver_fxas21002c, .addr = FXAS_ADDR, .who_reg = FXAS_REG_WHO_AM_I,
	.who = FXAS_WHO_AM_I_PROD, .rst_reg = FXAS_REG_CTRL_REG1, .rst_mask = FXAS_CTRL_REG1_RST_MASK,
	.ctrl1_reg = FXAS_REG_CTRL_REG1, .range = 250, .stuck_reg = FXAS_REG_F_SETUP,
	.stuck_name = "F_SETUP", .name = "FXAS21002C", .range_label = "250dps",
	.kind = SENSOR_KIND_GYRO,
};

static const struct drv_case mma_case = {
	.drv = &chip_driver_mma8451q, .addr = MMA_ADDR, .who_reg = MMA_REG_WHO_AM_I,
	.who = MMA_WHO_AM_I_VALUE, .rst_reg = MMA_REG_CTRL_REG2, .rst_mask = MMA_CTRL_REG2_RST_MASK,
	.ctrl1_reg = MMA_REG_CTRL_REG1, .range = 2, .stuck_reg = MMA_REG_CTRL_REG4,
	.stuck_name = "CTRL_REG4", .name = "MMA8451Q", .range_label = "2g",
	.kind = SENSOR_KIND_ACCEL,
};

static const struct drv_case *const cases[] = { &fxas_case, &mma_case };

struct fx {
	struct bus bus;
	struct chip chip;
};

static void fx_init(struct fx *f, const struct drv_case *dc, const struct sensor_acq *acq)
{
	memset(f, 0, sizeof(*f));
	f->bus.chip = fake_add_chip(&f->bus.fb, dc->addr);
	f->bus.chip->regs[dc->who_reg] = dc->who;
	f->bus.chip->rst_reg = dc->rst_reg;
	f->bus.chip->rst_mask = dc->rst_mask;
	f->bus.xp = (struct xport){ .ops = &rec_ops, .ctx = &f->bus };
	f->chip.drv = dc->drv;
	f->chip.cfg = (struct chip_config){ .addr = dc->addr, .range = dc->range, .odr_hz = 200 };
	if (acq)
		f->chip.cfg.acq = *acq;
}

static void bring_up_ok(struct fx *f)
{
	const char *step = NULL;

	assert_int_equal(chip_bring_up(&f->chip, &f->bus.xp, &step), 0);
	assert_non_null(step);
}

/* The configuration as written (fake write log, standby first) and as logged in the descriptor
 * (the same writes without the standby one). */
static void assert_config(const struct fx *f, const uint8_t (*want)[2], unsigned int n)
{
	const struct fake_bus *b = &f->bus.fb;
	struct sensor_info info;

	assert_int_equal(b->n_log, (int)n + 1);
	assert_int_equal(b->log[0][2], 0x00); /* Standby */
	for (unsigned int i = 0; i < n; i++) {
		assert_int_equal(b->log[i + 1][0], f->chip.cfg.addr);
		assert_int_equal(b->log[i + 1][1], want[i][0]);
		assert_int_equal(b->log[i + 1][2], want[i][1]);
	}
	chip_get_info(&f->chip, &info);
	assert_int_equal(info.n_config_regs, n);
	for (unsigned int i = 0; i < n; i++) {
		assert_int_equal(info.config_regs[i][0], want[i][0]);
		assert_int_equal(info.config_regs[i][1], want[i][1]);
	}
	for (unsigned int i = n; i < SENSOR_MAX_CONFIG_REGS; i++)
		assert_int_equal(info.config_regs[i][0] | info.config_regs[i][1], 0);
}

/* After the last configuration write: one 7-byte frame read from 0x00 and discarded (frames), or
 * no read at all (FIFO on: the mode's first drain empties it, so no sample goes unaccounted). */
static void assert_discard_read(const struct fx *f, bool expected)
{
	const struct bus *b = &f->bus;
	int after = b->n_reads - b->reads_at_last_write;

	if (!expected) {
		assert_int_equal(after, 1); /* the read-back of CTRL_REG1 only */
		return;
	}
	assert_int_equal(after, 2);
	assert_int_equal(b->read_reg[b->n_reads - 1], 0x00);
	assert_int_equal(b->read_len[b->n_reads - 1], SENSOR_FRAME_LEN);
}

static void test_table(void **state)
{
	(void)state;
	for (size_t i = 0; i < 2; i++) {
		const struct chip_driver *d = cases[i]->drv;

		assert_string_equal(d->name, cases[i]->name);
		assert_int_equal(d->kind, cases[i]->kind);
		assert_non_null(d->probe);
		assert_non_null(d->reset);
		assert_non_null(d->configure);
		assert_non_null(d->standby);
		assert_non_null(d->get_info);
		assert_non_null(d->fault);
		assert_non_null(d->probe_warning);
		assert_non_null(d->ops->read_frame);
		assert_non_null(d->ops->read_fifo);
		assert_non_null(d->ops->check);
	}
	assert_non_null(chip_driver_fxas21002c.ops->read_temp);
	assert_null(chip_driver_mma8451q.ops->read_temp);
}

/* Frames (no FIFO, no interrupts): the bring-up ends with a discarded frame; the info is the
 * configured chip's. */
static void test_bring_up_frames(void **state)
{
	static struct fx f;

	(void)state;
	for (size_t i = 0; i < 2; i++) {
		struct sensor_info info;
		const char *step = NULL;

		fx_init(&f, cases[i], NULL);
		assert_int_equal(chip_bring_up(&f.chip, &f.bus.xp, &step), 0);
		assert_string_equal(step, "configuration");
		assert_discard_read(&f, true);
		chip_get_info(&f.chip, &info);
		assert_string_equal(info.chip, cases[i]->name);
		assert_int_equal(info.kind, cases[i]->kind);
		assert_int_equal(info.who_am_i, cases[i]->who);
		assert_int_equal(info.n_config_regs, 5);
		assert_string_equal(info.range_label, cases[i]->range_label);
		assert_null(f.chip.drv->probe_warning(chip_state(&f.chip)));
	}
}

static void test_engineering_sample_warning(void **state)
{
	static struct fx f;

	(void)state;
	fx_init(&f, &fxas_case, NULL);
	f.bus.chip->regs[FXAS_REG_WHO_AM_I] = FXAS_WHO_AM_I_ENG;
	bring_up_ok(&f);
	assert_string_equal(f.chip.drv->probe_warning(chip_state(&f.chip)), "engineering sample");
}

/* Each failing step is named, the driver's errno comes back unchanged, and the fault says what
 * was found; a later step is not attempted. */
static void test_bring_up_failed_steps(void **state)
{
	static struct fx f;

	(void)state;
	for (size_t i = 0; i < 2; i++) {
		const struct drv_case *dc = cases[i];
		const char *step = NULL;
		const struct chip_fault *fault;

		/* probe: another part answers */
		fx_init(&f, dc, NULL);
		f.bus.chip->regs[dc->who_reg] = 0x42;
		assert_int_equal(chip_bring_up(&f.chip, &f.bus.xp, &step), -ENODEV);
		assert_string_equal(step, "probe");
		fault = chip_fault(&f.chip);
		assert_true(fault->valid);
		assert_string_equal(fault->what, "WHO_AM_I");
		assert_int_equal(fault->reg, dc->who_reg);
		assert_int_equal(fault->expected, dc->who);
		assert_int_equal(fault->actual, 0x42);
		assert_int_equal(f.bus.fb.writes, 0);

		/* probe: nothing at the address */
		fx_init(&f, dc, NULL);
		f.chip.cfg.addr = 0x77;
		assert_int_equal(chip_bring_up(&f.chip, &f.bus.xp, &step), -ENXIO);
		assert_string_equal(step, "probe");

		/* probe: a range the chip does not have */
		fx_init(&f, dc, NULL);
		f.chip.cfg.range = 3;
		assert_int_equal(chip_bring_up(&f.chip, &f.bus.xp, &step), -EINVAL);
		assert_string_equal(step, "probe");

		/* soft reset: RST never clears */
		fx_init(&f, dc, NULL);
		f.bus.chip->reset_busy_reads = 1000;
		assert_int_equal(chip_bring_up(&f.chip, &f.bus.xp, &step), -ETIMEDOUT);
		assert_string_equal(step, "soft reset");
		assert_true(chip_fault(&f.chip)->valid);
		assert_int_equal(chip_fault(&f.chip)->reg, dc->rst_reg);
		assert_int_equal(f.bus.fb.n_log, 0); /* no configuration write */

		/* configuration: a register that does not hold its value */
		fx_init(&f, dc, &(struct sensor_acq){ .fifo_watermark = 16, .int_fifo = true,
						      .int_pin = 1 });
		f.bus.chip->stuck = 1;
		f.bus.chip->stuck_reg = dc->stuck_reg;
		assert_int_equal(chip_bring_up(&f.chip, &f.bus.xp, &step), -EIO);
		assert_string_equal(step, "configuration");
		assert_string_equal(chip_fault(&f.chip)->what, dc->stuck_name);
		assert_int_equal(chip_fault(&f.chip)->reg, dc->stuck_reg);
		assert_int_equal(chip_fault(&f.chip)->actual, 0);
		/* not activated */
		assert_int_equal(f.bus.chip->regs[dc->ctrl1_reg], 0);
	}
}

/* FXAS21002C: CTRL_REG3.WRAPTOONE with the FIFO (a burst from 0x00 wraps 0x06 -> 0x01), F_SETUP
 * stop mode | watermark, CTRL_REG2 enables / routes (1 = INT1) / IPOL. */
static void test_fxas_acq_config(void **state)
{
	static const struct {
		struct sensor_acq acq;
		uint8_t ctrl3, f_setup, ctrl2;
	} v[] = {
		{ { 0 }, 0x00, 0x00, 0x00 },
		{ { .fifo_watermark = 16, .int_fifo = true, .int_pin = 1, .int_active_high = true },
		  0x08, 0x90, 0xC2 },
		{ { .fifo_watermark = 16, .int_fifo = true, .int_pin = 2 }, 0x08, 0x90, 0x40 },
		{ { .fifo_watermark = 7 }, 0x08, 0x87, 0x00 },
		{ { .fifo_watermark = 31, .int_fifo = true, .int_pin = 2, .int_active_high = true },
		  0x08, 0x9F, 0x42 },
		{ { .int_drdy = true, .int_pin = 1, .int_active_high = true }, 0x00, 0x00, 0x0E },
		{ { .int_drdy = true, .int_pin = 2 }, 0x00, 0x00, 0x04 },
	};
	static struct fx f;

	(void)state;
	for (size_t i = 0; i < sizeof(v) / sizeof(v[0]); i++) {
		const uint8_t ctrl1 = (2 << 2) | FXAS_CTRL_REG1_ACTIVE_MASK; /* 200 Hz, Active */
		const uint8_t want[5][2] = {
			{ FXAS_REG_CTRL_REG0, FXAS_FS_250DPS }, { FXAS_REG_CTRL_REG3, v[i].ctrl3 },
			{ FXAS_REG_F_SETUP, v[i].f_setup },     { FXAS_REG_CTRL_REG2, v[i].ctrl2 },
			{ FXAS_REG_CTRL_REG1, ctrl1 },
		};

		fx_init(&f, &fxas_case, &v[i].acq);
		bring_up_ok(&f);
		assert_config(&f, want, 5);
		assert_discard_read(&f, v[i].acq.fifo_watermark == 0);
		assert_int_equal(f.chip.st.fxas.ctrl1, ctrl1);
	}
}

/* MMA8451Q: F_SETUP stop mode | watermark; CTRL_REG3 (IPOL) and CTRL_REG5 (routing, 1 = INT1)
 * only when an interrupt is enabled in CTRL_REG4. */
static void test_mma_acq_config(void **state)
{
	const uint8_t ctrl1 = (2 << 3) | MMA_CTRL_REG1_LNOISE_MASK | MMA_CTRL_REG1_ACTIVE_MASK;
	static const struct {
		struct sensor_acq acq;
		uint8_t regs[5][2]; /* between F_SETUP and CTRL_REG1 */
		unsigned int n;
		uint8_t f_setup;
	} v[] = {
		{ { 0 }, { { MMA_REG_CTRL_REG4, 0x00 } }, 1, 0x00 },
		{ { .fifo_watermark = 7, .int_fifo = true, .int_pin = 1, .int_active_high = true },
		  { { MMA_REG_CTRL_REG3, 0x02 }, { MMA_REG_CTRL_REG4, 0x40 }, { MMA_REG_CTRL_REG5, 0x40 } },
		  3, 0x87 },
		{ { .fifo_watermark = 16, .int_fifo = true, .int_pin = 2 },
		  { { MMA_REG_CTRL_REG3, 0x00 }, { MMA_REG_CTRL_REG4, 0x40 }, { MMA_REG_CTRL_REG5, 0x00 } },
		  3, 0x90 },
		{ { .fifo_watermark = 16 }, { { MMA_REG_CTRL_REG4, 0x00 } }, 1, 0x90 },
		{ { .int_drdy = true, .int_pin = 1, .int_active_high = true },
		  { { MMA_REG_CTRL_REG3, 0x02 }, { MMA_REG_CTRL_REG4, 0x01 }, { MMA_REG_CTRL_REG5, 0x01 } },
		  3, 0x00 },
		{ { .int_drdy = true, .int_pin = 2 },
		  { { MMA_REG_CTRL_REG3, 0x00 }, { MMA_REG_CTRL_REG4, 0x01 }, { MMA_REG_CTRL_REG5, 0x00 } },
		  3, 0x00 },
	};
	static struct fx f;

	(void)state;
	for (size_t i = 0; i < sizeof(v) / sizeof(v[0]); i++) {
		uint8_t want[SENSOR_MAX_CONFIG_REGS][2] = {
			{ MMA_REG_XYZ_DATA_CFG, MMA_FS_2G },
			{ MMA_REG_CTRL_REG2, MMA_MODS_HIRES },
			{ MMA_REG_F_SETUP, v[i].f_setup },
		};
		unsigned int n = 3;

		for (unsigned int j = 0; j < v[i].n; j++, n++) {
			want[n][0] = v[i].regs[j][0];
			want[n][1] = v[i].regs[j][1];
		}
		want[n][0] = MMA_REG_CTRL_REG1;
		want[n++][1] = ctrl1;
		fx_init(&f, &mma_case, &v[i].acq);
		bring_up_ok(&f);
		assert_config(&f, (const uint8_t(*)[2])want, n);
		assert_discard_read(&f, v[i].acq.fifo_watermark == 0);
		assert_int_equal(f.chip.st.mma.ctrl1, ctrl1);
	}
}

/* read_fifo through the table: ONE transfer of 1 + 6·want bytes from 0x00, F_STATUS decoded,
 * min(F_CNT, want) samples kept. */
static void test_read_fifo_through_table(void **state)
{
	static struct fx f;
	const struct sensor_acq acq = { .fifo_watermark = 16 };

	(void)state;
	for (size_t i = 0; i < 2; i++) {
		const struct sensor_ops *ops = cases[i]->drv->ops;
		struct fifo_burst b;
		int n0;

		fx_init(&f, cases[i], &acq);
		bring_up_ok(&f);
		memset(f.bus.chip->regs + 1, 0, 6 * SENSOR_FIFO_DEPTH);
		f.bus.chip->regs[1] = 0x10; /* sample 0: X = 0x1000 (MMA: 0x1000 / 4) */
		f.bus.chip->regs[7] = 0xF0; /* sample 1: X = 0xF000, negative */

		f.bus.chip->regs[0] = SENSOR_F_STATUS_WMKF_MASK | 20;
		n0 = f.bus.n_reads;
		assert_int_equal(ops->read_fifo(chip_state(&f.chip), 3, &b), 0);
		assert_int_equal(f.bus.n_reads - n0, 1);
		assert_int_equal(f.bus.read_reg[n0], 0x00);
		assert_int_equal(f.bus.read_len[n0], 1 + 6 * 3);
		assert_int_equal(b.f_status, 0x54);
		assert_int_equal(b.count, 20);
		assert_false(b.overflow);
		assert_int_equal(b.n, 3);
		assert_int_equal(b.raw[0][0], i ? 0x400 : 0x1000);
		assert_int_equal(b.raw[1][0], i ? -0x400 : -0x1000);

		f.bus.chip->regs[0] = 2;
		assert_int_equal(ops->read_fifo(chip_state(&f.chip), 8, &b), 0);
		assert_int_equal(f.bus.read_len[f.bus.n_reads - 1], 1 + 6 * 8);
		assert_int_equal(b.count, 2);
		assert_int_equal(b.n, 2);

		f.bus.chip->regs[0] = SENSOR_F_STATUS_OVF_MASK | SENSOR_F_STATUS_WMKF_MASK | 32;
		assert_int_equal(ops->read_fifo(chip_state(&f.chip), SENSOR_FIFO_DEPTH, &b), 0);
		assert_int_equal(f.bus.read_len[f.bus.n_reads - 1], 1 + 6 * SENSOR_FIFO_DEPTH);
		assert_true(b.overflow);
		assert_int_equal(b.count, 32);
		assert_int_equal(b.n, 32);

		/* want outside 1..32: refused before any transfer */
		n0 = f.bus.n_reads;
		assert_int_equal(ops->read_fifo(chip_state(&f.chip), 0, &b), -EINVAL);
		assert_int_equal(ops->read_fifo(chip_state(&f.chip), SENSOR_FIFO_DEPTH + 1, &b), -EINVAL);
		assert_int_equal(f.bus.n_reads, n0);
	}
}

/* check through the table: 0 while CTRL_REG1 holds the configuration, -ESTALE once it does not
 * (the chip reset: CTRL_REG1 is 0 again), the transport's errno otherwise. */
static void test_check_through_table(void **state)
{
	static struct fx f;

	(void)state;
	for (size_t i = 0; i < 2; i++) {
		const struct sensor_ops *ops = cases[i]->drv->ops;
		int n0;

		fx_init(&f, cases[i], NULL);
		bring_up_ok(&f);
		n0 = f.bus.n_reads;
		assert_int_equal(ops->check(chip_state(&f.chip)), 0);
		assert_int_equal(f.bus.n_reads - n0, 1);
		assert_int_equal(f.bus.read_reg[n0], cases[i]->ctrl1_reg);
		assert_int_equal(f.bus.read_len[n0], 1);
		f.bus.chip->regs[cases[i]->ctrl1_reg] = 0x00;
		assert_int_equal(ops->check(chip_state(&f.chip)), -ESTALE);
		f.bus.fb.fail_next = 1;
		f.bus.fb.fail_err = -EREMOTEIO;
		assert_int_equal(ops->check(chip_state(&f.chip)), -EREMOTEIO);
		/* brought up again: configured again */
		bring_up_ok(&f);
		assert_int_equal(ops->check(chip_state(&f.chip)), 0);
	}
}

static void test_standby(void **state)
{
	static struct fx f;

	(void)state;
	for (size_t i = 0; i < 2; i++) {
		fx_init(&f, cases[i], NULL);
		bring_up_ok(&f);
		assert_true(f.bus.chip->regs[cases[i]->ctrl1_reg] != 0);
		assert_int_equal(chip_standby(&f.chip), 0);
		assert_int_equal(f.bus.chip->regs[cases[i]->ctrl1_reg], 0);
		assert_int_equal(fake_last_write(&f.bus.fb, cases[i]->addr, cases[i]->ctrl1_reg), 0);
		assert_int_equal(cases[i]->drv->ops->check(chip_state(&f.chip)), -ESTALE);
		f.bus.fb.fail_next = 1;
		f.bus.fb.fail_err = -ENXIO;
		assert_int_equal(chip_standby(&f.chip), -ENXIO);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_table),
		cmocka_unit_test(test_bring_up_frames),
		cmocka_unit_test(test_engineering_sample_warning),
		cmocka_unit_test(test_bring_up_failed_steps),
		cmocka_unit_test(test_fxas_acq_config),
		cmocka_unit_test(test_mma_acq_config),
		cmocka_unit_test(test_read_fifo_through_table),
		cmocka_unit_test(test_check_through_table),
		cmocka_unit_test(test_standby),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
