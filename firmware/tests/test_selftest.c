/* test_selftest.c - the self-test measurement on a register fake whose outputs move by a set
 * deflection while the chip's self-test bit is set: averages, bands, verdicts, the printed lines,
 * the register discipline (the bit changes only in Standby; Standby with the bit clear at the end)
 * and the errors (no data, bit not taking, bus errors passed up unchanged). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "fake_i2c.h"
#include "fxas21002c_regs.h"
#include "mma8451q_regs.h"
#include "selftest.h"

/* The fake bus plus a chip model: a burst from 0x00 returns STATUS (ZYXDR while Active) and
 * base + (self-test bit set ? defl : 0) per axis, big-endian; counts are left-justified by
 * `shift` bits (2 for the MMA8451Q's 14-bit data). */
struct st_fake {
	struct fake_bus bus;
	const struct selftest_spec *spec;
	int16_t base[3], defl[3];
	unsigned int shift;
	int st_changed_while_active; /* register discipline violations */
	int frames;
};

static int st_read(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len)
{
	struct st_fake *f = ctx;
	struct fake_chip *c = fake_find(&f->bus, addr);
	int err = fake_read_regs(&f->bus, addr, reg, buf, len);

	if (err < 0 || reg != 0x00 || len != SENSOR_FRAME_LEN)
		return err;
	bool active = c->regs[f->spec->active_reg] & f->spec->active_set;
	bool st = c->regs[f->spec->st_reg] & f->spec->st_mask;

	buf[0] = active ? SENSOR_STATUS_ZYXDR_MASK : 0;
	for (int a = 0; a < 3; a++) {
		uint16_t v = (uint16_t)((int16_t)(f->base[a] + (st ? f->defl[a] : 0)) << f->shift);

		buf[1 + 2 * a] = (uint8_t)(v >> 8);
		buf[2 + 2 * a] = (uint8_t)v;
	}
	f->frames += active;
	return 0;
}

static int st_write(void *ctx, uint8_t addr, uint8_t reg, uint8_t val)
{
	struct st_fake *f = ctx;
	struct fake_chip *c = fake_find(&f->bus, addr);

	if (c && reg == f->spec->st_reg) {
		uint8_t old = c->regs[reg];
		bool was_active = c->regs[f->spec->active_reg] & f->spec->active_set;

		if ((old ^ val) & f->spec->st_mask && was_active)
			f->st_changed_while_active++;
	}
	return fake_write_reg(&f->bus, addr, reg, val);
}

static void st_delay(void *ctx, unsigned int us)
{
	fake_delay_us(&((struct st_fake *)ctx)->bus, us);
}

static const struct xport_ops st_ops = { .read_regs = st_read, .write_reg = st_write,
					 .delay_us = st_delay };

static struct xport setup(struct st_fake *f, const struct selftest_spec *spec, int16_t defl)
{
	struct fake_chip *c;

	memset(f, 0, sizeof(*f));
	f->spec = spec;
	c = fake_add_chip(&f->bus, spec->addr);
	c->regs[spec->active_reg] |= spec->active_set; /* configured and Active */
	for (int a = 0; a < 3; a++) {
		f->base[a] = (int16_t)(10 * (a + 1));
		f->defl[a] = defl;
	}
	return (struct xport){ .ops = &st_ops, .ctx = f };
}

static void expect_left_clean(const struct st_fake *f)
{
	const struct fake_chip *c = &f->bus.chips[0];

	assert_int_equal(f->st_changed_while_active, 0);
	assert_int_equal(c->regs[f->spec->st_reg] & f->spec->st_mask, 0);
	assert_int_equal(c->regs[f->spec->active_reg] & f->spec->active_set, 0);
}

/* selftest_print into out; returns its count of failed axes. */
static unsigned int print_to(char *out, size_t n, const struct selftest_spec *s,
			     const struct selftest_result *r)
{
	FILE *m = fmemopen(out, n, "w");
	unsigned int failed;

	assert_non_null(m);
	failed = selftest_print(m, s, r);
	fclose(m);
	return failed;
}

static void test_fxas_pass(void **state)
{
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;

	(void)state;
	selftest_fxas_spec(0x21, 200.0, &s);
	assert_true(s.lo[0] == 50.0 && s.hi[2] == 80.0);
	assert_true(s.unit_per_count == 0.0078125);
	xp = setup(&f, &s, 8191); /* the reported +8191 LSB at +-250 dps */
	assert_int_equal(selftest_run(&xp, &s, 32, &r), 0);
	for (int a = 0; a < 3; a++) {
		assert_float_equal(r.off[a], 10.0 * (a + 1) * 0.0078125, 1e-12);
		assert_float_equal(r.deflection[a], 8191 * 0.0078125, 1e-9);
		assert_true(r.pass[a]);
	}
	/* 32 + 4 discarded frames, twice. */
	assert_int_equal(f.frames, 2 * (32 + SELFTEST_DISCARD));
	/* The settling wait after switching the bit on (62 ms + 1/ODR) was requested. */
	assert_true(f.bus.delay_us >= 67000);
	expect_left_clean(&f);
}

static void test_fxas_stuck_fails(void **state)
{
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;
	char out[1024];

	(void)state;
	selftest_fxas_spec(0x21, 200.0, &s);
	xp = setup(&f, &s, 0); /* outputs do not move */
	assert_int_equal(selftest_run(&xp, &s, 16, &r), 0);
	assert_int_equal(print_to(out, sizeof(out), &s, &r), 3);
	assert_string_equal(out, "FXAS21002C X: deflection +0.0 dps (pass 50..80) FAILED\n"
				 "FXAS21002C Y: deflection +0.0 dps (pass 50..80) FAILED\n"
				 "FXAS21002C Z: deflection +0.0 dps (pass 50..80) FAILED\n");
	expect_left_clean(&f);
}

static void test_fxas_printed_line(void **state)
{
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;
	char out[1024];

	(void)state;
	selftest_fxas_spec(0x20, 800.0, &s);
	xp = setup(&f, &s, 8179); /* 63.9 dps */
	f.defl[2] = 12000;        /* 93.75 dps: too much */
	assert_int_equal(selftest_run(&xp, &s, 8, &r), 0);
	assert_int_equal(print_to(out, sizeof(out), &s, &r), 1);
	assert_string_equal(out, "FXAS21002C X: deflection +63.9 dps (pass 50..80)\n"
				 "FXAS21002C Y: deflection +63.9 dps (pass 50..80)\n"
				 "FXAS21002C Z: deflection +93.8 dps (pass 50..80) FAILED\n");
}

static void test_mma_bands(void **state)
{
	static const int16_t typ[3] = { 181, 255, 2031 };
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;

	(void)state;
	selftest_mma_spec(0x1D, 200.0, &s);
	for (int a = 0; a < 3; a++) {
		assert_float_equal(s.lo[a], typ[a] * 0.5 / 2048.0, 1e-12);
		assert_float_equal(s.hi[a], typ[a] * 1.5 / 2048.0, 1e-12);
	}
	xp = setup(&f, &s, 0);
	f.shift = 2;
	for (int a = 0; a < 3; a++)
		f.defl[a] = typ[a];
	f.defl[0] = 80; /* X below 50 % of its typical 181 */
	assert_int_equal(selftest_run(&xp, &s, 16, &r), 0);
	assert_float_equal(r.deflection[1], 255.0 / 2048.0, 1e-12);
	assert_false(r.pass[0]);
	assert_true(r.pass[1]);
	assert_true(r.pass[2]);
	expect_left_clean(&f);
	/* The MMA8451Q waits at least 20 ms after activation. */
	assert_true(s.settle_us >= 20000);
}

static void test_no_data_times_out(void **state)
{
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;

	(void)state;
	selftest_mma_spec(0x1D, 200.0, &s);
	xp = setup(&f, &s, 100);
	f.bus.chips[0].regs[s.active_reg] = 0; /* never Active: ZYXDR never set */
	assert_int_equal(selftest_run(&xp, &s, 16, &r), -ETIMEDOUT);
	expect_left_clean(&f);
}

static void test_bit_not_taking(void **state)
{
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;

	(void)state;
	selftest_mma_spec(0x1D, 200.0, &s);
	xp = setup(&f, &s, 100);
	f.bus.chips[0].stuck_reg = s.st_reg;
	f.bus.chips[0].stuck = 1;
	assert_int_equal(selftest_run(&xp, &s, 4, &r), -EIO);
	assert_int_equal(f.st_changed_while_active, 0);
}

static void test_bus_error_passes_up(void **state)
{
	struct selftest_spec s;
	struct selftest_result r;
	struct st_fake f;
	struct xport xp;

	(void)state;
	selftest_fxas_spec(0x21, 200.0, &s);
	xp = setup(&f, &s, 8191);
	f.bus.fail_next = 1;
	f.bus.fail_err = -EREMOTEIO;
	assert_int_equal(selftest_run(&xp, &s, 4, &r), -EREMOTEIO);
	/* An absent chip: ENXIO from the first read, unchanged. */
	xp = setup(&f, &s, 8191);
	f.bus.chips[0].addr = 0x50;
	assert_int_equal(selftest_run(&xp, &s, 4, &r), -ENXIO);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_fxas_pass),
		cmocka_unit_test(test_fxas_stuck_fails),
		cmocka_unit_test(test_fxas_printed_line),
		cmocka_unit_test(test_mma_bands),
		cmocka_unit_test(test_no_data_times_out),
		cmocka_unit_test(test_bit_not_taking),
		cmocka_unit_test(test_bus_error_passes_up),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
