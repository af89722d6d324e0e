/* test_chip_setup.c - verified configuration writes and their register log. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "chip_setup.h"
#include "fake_i2c.h"

#define ADDR 0x21

static void test_log_records_every_write_and_refuses_a_ninth(void **state)
{
	static struct fake_bus bus;
	struct chip_reg_log log = { 0 };
	struct chip_fault fault = { 0 };
	struct sensor_info info = { 0 };

	(void)state;
	memset(&bus, 0, sizeof(bus));
	fake_add_chip(&bus, ADDR);
	struct xport xp = fake_xport(&bus);

	for (uint8_t r = 0; r < SENSOR_MAX_CONFIG_REGS; r++)
		assert_int_equal(chip_write_verify(&xp, ADDR, "reg", (uint8_t)(0x10 + r),
						   (uint8_t)(0xA0 + r), 0xFF, &fault, &log), 0);
	assert_int_equal(log.n, SENSOR_MAX_CONFIG_REGS);
	int writes = bus.writes;
	/* a ninth pair would be dropped from the descriptor: an error, and nothing written */
	assert_int_equal(chip_write_verify(&xp, ADDR, "reg", 0x30, 0x01, 0xFF, &fault, &log),
			 -E2BIG);
	assert_true(fault.valid);
	assert_int_equal(fault.reg, 0x30);
	assert_int_equal(bus.writes, writes);
	chip_reg_log_export(&log, &info);
	assert_int_equal(info.n_config_regs, SENSOR_MAX_CONFIG_REGS);
	assert_int_equal(info.config_regs[7][0], 0x17);
	assert_int_equal(info.config_regs[7][1], 0xA7);
	/* without a log there is no limit */
	assert_int_equal(chip_write_verify(&xp, ADDR, "reg", 0x30, 0x01, 0xFF, &fault, NULL), 0);
}

static void test_read_back_mismatch_names_the_register(void **state)
{
	static struct fake_bus bus;
	struct chip_fault fault = { 0 };
	struct fake_chip *c;

	(void)state;
	memset(&bus, 0, sizeof(bus));
	c = fake_add_chip(&bus, ADDR);
	c->stuck_reg = 0x2A;
	c->stuck = 1;
	struct xport xp = fake_xport(&bus);

	assert_int_equal(chip_write_verify(&xp, ADDR, "CTRL_REG1", 0x2A, 0x05, 0xFF, &fault, NULL),
			 -EIO);
	assert_true(fault.valid);
	assert_int_equal(fault.reg, 0x2A);
	assert_int_equal(fault.expected, 0x05);
}

/* Samples produced during the wait after Active: the first at turn-on, one per period after. */
static void test_settle_count(void **state)
{
	(void)state;
	/* MMA8451Q at 800 Hz: turn-on 2/ODR + 1 ms = 3.5 ms, wait 20 ms: 3.5, 4.75, ... 19.75 */
	assert_int_equal(chip_settle_count(20000, 3500, 800), 14);
	/* FXAS21002C at 800 Hz: first at 60 ms, wait 63.25 ms: 60, 61.25, 62.5 */
	assert_int_equal(chip_settle_count(63250, 60000, 800), 3);
	assert_int_equal(chip_settle_count(3500, 3500, 800), 1);     /* exactly at the end */
	assert_int_equal(chip_settle_count(3499, 3500, 800), 0);     /* the wait ends first */
	assert_int_equal(chip_settle_count(67000, 60000, 12.5), 1);  /* 80 ms periods */
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_log_records_every_write_and_refuses_a_ninth),
		cmocka_unit_test(test_read_back_mismatch_names_the_register),
		cmocka_unit_test(test_settle_count),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
