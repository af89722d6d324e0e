/* test_fxas21002c.c - FXAS21002C driver against an in-process register-array fake. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>

#include <cmocka.h>

#include "fake_i2c.h"
#include "fxas21002c.h"
#include "fxas21002c_regs.h"

#define ADDR 0x21

struct fx {
	struct fake_bus bus;
	struct xport xp;
	struct fake_chip *chip;
	struct fxas_state st;
};

static int setup(void **state)
{
	static struct fx f;

	memset(&f, 0, sizeof(f));
	f.chip = fake_add_chip(&f.bus, ADDR);
	f.chip->regs[FXAS_REG_WHO_AM_I] = FXAS_WHO_AM_I_PROD;
	f.chip->rst_reg = FXAS_REG_CTRL_REG1;
	f.chip->rst_mask = FXAS_CTRL_REG1_RST_MASK;
	f.xp = fake_xport(&f.bus);
	*state = &f;
	return 0;
}

static struct fxas_config cfg(unsigned int dps, double odr)
{
	return (struct fxas_config){ .addr = ADDR, .range_dps = dps, .odr_hz = odr };
}

static void test_probe_ok(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(f->st.who_am_i, 0xD7);
	assert_false(f->st.engineering_sample);
}

static void test_probe_engineering_sample(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	f->chip->regs[FXAS_REG_WHO_AM_I] = 0xD6;
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_true(f->st.engineering_sample);
}

static void test_probe_wrong_who_am_i(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	f->chip->regs[FXAS_REG_WHO_AM_I] = 0xD1; /* FXAS21000 */
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), -ENODEV);
	assert_true(f->st.fault.valid);
	assert_int_equal(f->st.fault.actual, 0xD1);
	assert_int_equal(f->st.fault.expected, 0xD7);
	assert_int_equal(f->st.fault.reg, 0x0C);
}

static void test_probe_absent_passes_errno(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	c.addr = 0x20; /* nothing there */
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), -ENXIO);
	f->bus.fail_next = 1;
	f->bus.fail_err = -ETIMEDOUT;
	c.addr = ADDR;
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), -ETIMEDOUT);
}

static void test_probe_rejects_bad_config(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(300, 200);

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), -EINVAL);
	c = cfg(250, 150);
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), -EINVAL);
}

static void test_reset_tolerates_nack(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	f->chip->nack_reset_write = 1;
	f->chip->reset_nack_reads = 3;
	f->chip->reset_busy_reads = 2;
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(fxas_reset(&f->st), 0);
	assert_int_equal(f->chip->regs[FXAS_REG_CTRL_REG1] & FXAS_CTRL_REG1_RST_MASK, 0);
	assert_true(f->bus.delay_us >= 1000); /* >= 1 ms before the first access */
}

static void test_reset_timeout(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	f->chip->reset_busy_reads = 1000; /* RST never clears */
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(fxas_reset(&f->st), -ETIMEDOUT);
	assert_true(f->bus.delay_us >= 45000 && f->bus.delay_us <= 60000);
}

static void test_reset_other_error_passes(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	f->bus.fail_next = 1;
	f->bus.fail_err = -EBADF;
	assert_int_equal(fxas_reset(&f->st), -EBADF);
}

static void check_configure(struct fx *f, unsigned int dps, uint8_t fs, double odr, uint8_t dr)
{
	struct fxas_config c = cfg(dps, odr);
	struct sensor_info info;
	uint64_t d0;

	f->bus.n_log = 0;
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	d0 = f->bus.delay_us;
	assert_int_equal(fxas_configure(&f->st), 0);
	/* Standby first, then CTRL_REG0, CTRL_REG3, F_SETUP, CTRL_REG2, CTRL_REG1 (ACTIVE last). */
	assert_int_equal(f->bus.n_log, 6);
	assert_int_equal(f->bus.log[0][1], FXAS_REG_CTRL_REG1);
	assert_int_equal(f->bus.log[0][2], 0x00);
	assert_int_equal(f->bus.log[1][1], FXAS_REG_CTRL_REG0);
	assert_int_equal(f->bus.log[1][2], fs);
	assert_int_equal(f->bus.log[2][1], FXAS_REG_CTRL_REG3);
	assert_int_equal(f->bus.log[2][2], 0);
	assert_int_equal(f->bus.log[3][1], FXAS_REG_F_SETUP);
	assert_int_equal(f->bus.log[3][2], 0);
	assert_int_equal(f->bus.log[4][1], FXAS_REG_CTRL_REG2);
	assert_int_equal(f->bus.log[4][2], 0);
	assert_int_equal(f->bus.log[5][1], FXAS_REG_CTRL_REG1);
	assert_int_equal(f->bus.log[5][2], (dr << 2) | 0x02);
	/* Standby -> Active wait: 62 ms + 1/ODR. */
	assert_true(f->bus.delay_us - d0 >= 62000 + (uint64_t)(1e6 / odr) - 1);
	/* Descriptor. */
	fxas_get_info(&f->st, &info);
	assert_int_equal(info.n_config_regs, 5);
	assert_int_equal(info.config_regs[0][0], FXAS_REG_CTRL_REG0);
	assert_int_equal(info.config_regs[0][1], fs);
	assert_int_equal(info.config_regs[4][0], FXAS_REG_CTRL_REG1);
	assert_int_equal(info.config_regs[4][1], (dr << 2) | 0x02);
	assert_int_equal(info.raw_bits, 16);
	assert_true(fabs(info.scale - dps * 1.024 / 32768.0 * M_PI / 180.0) < 1e-15);
	assert_true(fabs(info.full_scale - dps * M_PI / 180.0) < 1e-12);
	assert_true(info.odr_hz == odr);
}

static void test_configure_ranges_and_rates(void **state)
{
	struct fx *f = *state;

	check_configure(f, 250, 3, 200, 2);
	check_configure(f, 500, 2, 800, 0);
	check_configure(f, 1000, 1, 400, 1);
	check_configure(f, 2000, 0, 100, 3);
	check_configure(f, 250, 3, 50, 4);
	check_configure(f, 250, 3, 12.5, 6);
}

static void test_scale_250dps(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	/* 7.8125 mdps/LSB = 1.3635e-4 rad/s (datasheet sensitivity, not 250/32768) */
	assert_true(fabs(f->st.scale - 1.36354e-4) < 1e-9);
	c = cfg(2000, 200);
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_true(fabs(f->st.scale - 1.09083e-3) < 1e-8); /* 62.5 mdps */
}

static void test_configure_readback_mismatch(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(500, 200);

	f->chip->stuck = 1;
	f->chip->stuck_reg = FXAS_REG_CTRL_REG0;
	f->chip->regs[FXAS_REG_CTRL_REG0] = 0x00;
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(fxas_configure(&f->st), -EIO);
	assert_true(f->st.fault.valid);
	assert_int_equal(f->st.fault.reg, FXAS_REG_CTRL_REG0);
	assert_int_equal(f->st.fault.expected, 2);
	assert_int_equal(f->st.fault.actual, 0);
}

static void test_decode(void **state)
{
	const uint8_t buf[7] = { 0x0F, 0x80, 0x00, 0x7F, 0xFF, 0x12, 0x34 };
	struct imu_frame fr;

	(void)state;
	fxas_decode_frame(buf, &fr);
	assert_int_equal(fr.status, 0x0F);
	assert_int_equal(fr.raw[0], -32768);
	assert_int_equal(fr.raw[1], 32767);
	assert_int_equal(fr.raw[2], 0x1234);
}

static void test_read_frame_status_bits(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);
	struct imu_frame fr;
	int reads;

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	f->chip->regs[0] = 0x88; /* ZYXOW | ZYXDR */
	f->chip->regs[1] = 0xFF;
	f->chip->regs[2] = 0xFE; /* -2 */
	reads = f->bus.reads;
	assert_int_equal(fxas_read_frame(&f->st, &fr), 0);
	assert_int_equal(f->bus.reads - reads, 1); /* ONE burst */
	assert_true(fr.status & SENSOR_STATUS_ZYXDR_MASK);
	assert_true(fr.status & SENSOR_STATUS_ZYXOW_MASK);
	assert_int_equal(fr.raw[0], -2);
	f->chip->regs[0] = 0x00;
	assert_int_equal(fxas_read_frame(&f->st, &fr), 0);
	assert_false(fr.status & SENSOR_STATUS_ZYXDR_MASK);
	f->bus.fail_next = 1;
	f->bus.fail_err = -EREMOTEIO;
	assert_int_equal(fxas_read_frame(&f->st, &fr), -EREMOTEIO);
}

static void test_read_temp(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);
	int16_t t;

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	f->chip->regs[FXAS_REG_TEMP] = 0xE7;
	assert_int_equal(fxas_read_temp(&f->st, &t), 0);
	assert_int_equal(t, -25);
	f->chip->regs[FXAS_REG_TEMP] = 23;
	assert_int_equal(fxas_sensor_ops.read_temp(&f->st, &t), 0);
	assert_int_equal(t, 23);
}

/* FIFO on: stop mode with the watermark in F_SETUP (1..31), WRAPTOONE, the FIFO interrupt on
 * INT1 active-high; the Standby -> Active wait as without the FIFO, but no frame read and
 * discarded (it would take a sample out of the FIFO unaccounted). */
static void test_configure_fifo(void **state)
{
	struct fx *f = *state;
	static const uint8_t wms[] = { 1, 16, 31 };
	struct fxas_config c = cfg(250, 400);
	int reads_frames, reads_fifo;
	uint64_t d0;

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	reads_frames = f->bus.reads;
	assert_int_equal(fxas_configure(&f->st), 0);
	reads_frames = f->bus.reads - reads_frames;
	for (size_t i = 0; i < sizeof(wms); i++) {
		c.acq = (struct sensor_acq){ .fifo_watermark = wms[i], .int_fifo = true, .int_pin = 1,
					     .int_active_high = true };
		f->bus.n_log = 0;
		assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
		d0 = f->bus.delay_us;
		reads_fifo = f->bus.reads;
		assert_int_equal(fxas_configure(&f->st), 0);
		reads_fifo = f->bus.reads - reads_fifo;
		assert_int_equal(reads_fifo, reads_frames - 1);
		assert_int_equal(f->bus.n_log, 6);
		assert_int_equal(f->bus.log[2][1], FXAS_REG_CTRL_REG3);
		assert_int_equal(f->bus.log[2][2], FXAS_CTRL_REG3_WRAPTOONE_MASK);
		assert_int_equal(f->bus.log[3][1], FXAS_REG_F_SETUP);
		assert_int_equal(f->bus.log[3][2], 0x80 | wms[i]);
		assert_int_equal(f->bus.log[4][1], FXAS_REG_CTRL_REG2);
		assert_int_equal(f->bus.log[4][2], FXAS_CTRL_REG2_INT_EN_FIFO_MASK |
						   FXAS_CTRL_REG2_INT_CFG_FIFO_MASK |
						   FXAS_CTRL_REG2_IPOL_MASK);
		assert_int_equal(f->st.ctrl1, (1 << 2) | FXAS_CTRL_REG1_ACTIVE_MASK);
		assert_true(f->bus.delay_us - d0 >= 62000 + 2500);
	}
}

/* One burst: F_STATUS (F_OVF, F_WMKF, F_CNT) then want samples, s16 big-endian; only the
 * min(F_CNT, want) valid ones are decoded. */
static void test_read_fifo(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);
	const uint8_t s0[6] = { 0x7F, 0xFF, 0x80, 0x00, 0x00, 0x01 };
	const uint8_t s2[6] = { 0xFF, 0xFE, 0x12, 0x34, 0x00, 0x00 };
	const uint8_t s31[6] = { 0xAB, 0xCD, 0x01, 0x00, 0xFF, 0x00 };
	struct fifo_burst b;
	int reads;

	c.acq.fifo_watermark = 16;
	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	memcpy(f->chip->regs + 1, s0, 6);
	memcpy(f->chip->regs + 1 + 12, s2, 6);
	memcpy(f->chip->regs + 1 + 6 * 31, s31, 6);
	memset(f->chip->regs + 1 + 18, 0x11, 6);

	f->chip->regs[0] = SENSOR_F_STATUS_OVF_MASK | 3;
	memset(&b, 0x5A, sizeof(b));
	reads = f->bus.reads;
	assert_int_equal(fxas_read_fifo(&f->st, 5, &b), 0);
	assert_int_equal(f->bus.reads - reads, 1);
	assert_int_equal(b.f_status, 0x83);
	assert_int_equal(b.count, 3);
	assert_true(b.overflow);
	assert_int_equal(b.n, 3);
	assert_int_equal(b.raw[0][0], 32767);
	assert_int_equal(b.raw[0][1], -32768);
	assert_int_equal(b.raw[0][2], 1);
	assert_int_equal(b.raw[2][0], -2);
	assert_int_equal(b.raw[2][1], 0x1234);
	assert_int_equal(b.raw[3][0], 0x5A5A); /* past F_CNT: not decoded */

	f->chip->regs[0] = SENSOR_F_STATUS_WMKF_MASK | 32;
	assert_int_equal(fxas_sensor_ops.read_fifo(&f->st, SENSOR_FIFO_DEPTH, &b), 0);
	assert_false(b.overflow);
	assert_int_equal(b.count, 32);
	assert_int_equal(b.n, 32);
	assert_int_equal((uint16_t)b.raw[31][0], 0xABCD);
	assert_int_equal(b.raw[31][1], 256);
	assert_int_equal(b.raw[31][2], -256);

	f->chip->regs[0] = 9; /* fewer asked for than stored */
	assert_int_equal(fxas_read_fifo(&f->st, 2, &b), 0);
	assert_int_equal(b.count, 9);
	assert_int_equal(b.n, 2);

	f->bus.fail_next = 1;
	f->bus.fail_err = -EREMOTEIO;
	assert_int_equal(fxas_read_fifo(&f->st, 4, &b), -EREMOTEIO);
	reads = f->bus.reads;
	assert_int_equal(fxas_read_fifo(&f->st, 0, &b), -EINVAL);
	assert_int_equal(fxas_read_fifo(&f->st, 33, &b), -EINVAL);
	assert_int_equal(f->bus.reads, reads);
}

/* check: CTRL_REG1's DR and ACTIVE as configured, or -ESTALE (reset, power cycle); READY and
 * the other bits are not compared; transport errors pass through. */
static void test_check(void **state)
{
	struct fx *f = *state;
	struct fxas_config c = cfg(250, 200);
	const uint8_t ctrl1 = (2 << 2) | FXAS_CTRL_REG1_ACTIVE_MASK;

	assert_int_equal(fxas_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(fxas_configure(&f->st), 0);
	assert_int_equal(f->chip->regs[FXAS_REG_CTRL_REG1], ctrl1);
	assert_int_equal(fxas_check(&f->st), 0);
	f->chip->regs[FXAS_REG_CTRL_REG1] = ctrl1 | FXAS_CTRL_REG1_READY_MASK;
	assert_int_equal(fxas_sensor_ops.check(&f->st), 0);
	f->chip->regs[FXAS_REG_CTRL_REG1] = (0 << 2) | FXAS_CTRL_REG1_ACTIVE_MASK; /* 800 Hz */
	assert_int_equal(fxas_check(&f->st), -ESTALE);
	f->chip->regs[FXAS_REG_CTRL_REG1] = ctrl1 & ~FXAS_CTRL_REG1_ACTIVE_MASK; /* Standby */
	assert_int_equal(fxas_check(&f->st), -ESTALE);
	f->chip->regs[FXAS_REG_CTRL_REG1] = 0x00; /* after a reset */
	assert_int_equal(fxas_check(&f->st), -ESTALE);
	f->chip->regs[FXAS_REG_CTRL_REG1] = ctrl1;
	f->bus.fail_next = 1;
	f->bus.fail_err = -EIO;
	assert_int_equal(fxas_check(&f->st), -EIO);
	assert_int_equal(fxas_check(&f->st), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_probe_ok, setup),
		cmocka_unit_test_setup(test_probe_engineering_sample, setup),
		cmocka_unit_test_setup(test_probe_wrong_who_am_i, setup),
		cmocka_unit_test_setup(test_probe_absent_passes_errno, setup),
		cmocka_unit_test_setup(test_probe_rejects_bad_config, setup),
		cmocka_unit_test_setup(test_reset_tolerates_nack, setup),
		cmocka_unit_test_setup(test_reset_timeout, setup),
		cmocka_unit_test_setup(test_reset_other_error_passes, setup),
		cmocka_unit_test_setup(test_configure_ranges_and_rates, setup),
		cmocka_unit_test_setup(test_scale_250dps, setup),
		cmocka_unit_test_setup(test_configure_readback_mismatch, setup),
		cmocka_unit_test(test_decode),
		cmocka_unit_test_setup(test_read_frame_status_bits, setup),
		cmocka_unit_test_setup(test_read_temp, setup),
		cmocka_unit_test_setup(test_configure_fifo, setup),
		cmocka_unit_test_setup(test_read_fifo, setup),
		cmocka_unit_test_setup(test_check, setup),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
