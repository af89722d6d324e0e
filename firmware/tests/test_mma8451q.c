/* test_mma8451q.c - MMA8451Q driver against an in-process register-array fake. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>

#include <cmocka.h>

#include "fake_i2c.h"
#include "mma8451q.h"
#include "mma8451q_regs.h"

#define ADDR 0x1D

struct fx {
	struct fake_bus bus;
	struct xport xp;
	struct fake_chip *chip;
	struct mma_state st;
};

static int setup(void **state)
{
	static struct fx f;

	memset(&f, 0, sizeof(f));
	f.chip = fake_add_chip(&f.bus, ADDR);
	f.chip->regs[MMA_REG_WHO_AM_I] = MMA_WHO_AM_I_VALUE;
	f.chip->rst_reg = MMA_REG_CTRL_REG2;
	f.chip->rst_mask = MMA_CTRL_REG2_RST_MASK;
	f.xp = fake_xport(&f.bus);
	*state = &f;
	return 0;
}

static struct mma_config cfg(unsigned int g, double odr)
{
	return (struct mma_config){ .addr = ADDR, .range_g = g, .odr_hz = odr };
}

static void test_probe_ok_and_mismatch(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(2, 200);

	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(f->st.who_am_i, 0x1A);
	f->chip->regs[MMA_REG_WHO_AM_I] = 0x2A; /* MMA8452Q */
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), -ENODEV);
	assert_int_equal(f->st.fault.actual, 0x2A);
	assert_int_equal(f->st.fault.expected, 0x1A);
	c.addr = 0x1C;
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), -ENXIO);
}

static void test_probe_rejects_bad_config(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(16, 200);

	assert_int_equal(mma_probe(&f->st, &f->xp, &c), -EINVAL);
	c = cfg(2, 25); /* 25 Hz: FXAS only */
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), -EINVAL);
}

static void test_reset_nacks_ignored(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(2, 200);

	f->chip->nack_reset_write = 1;
	f->chip->reset_nack_reads = 4;
	f->chip->reset_busy_reads = 3;
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(mma_reset(&f->st), 0);
	assert_int_equal(f->chip->regs[MMA_REG_CTRL_REG2] & MMA_CTRL_REG2_RST_MASK, 0);
}

static void test_reset_timeout(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(2, 200);

	f->chip->reset_busy_reads = 10000;
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(mma_reset(&f->st), -ETIMEDOUT);
}

static void check_configure(struct fx *f, unsigned int g, uint8_t fs, double odr, uint8_t dr,
			    int lnoise)
{
	struct mma_config c = cfg(g, odr);
	struct sensor_info info;
	uint8_t ctrl1 = (uint8_t)((dr << 3) | (lnoise ? 0x04 : 0) | 0x01);
	uint64_t d0, wait;

	f->bus.n_log = 0;
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	d0 = f->bus.delay_us;
	assert_int_equal(mma_configure(&f->st), 0);
	assert_int_equal(f->bus.n_log, 6);
	assert_int_equal(f->bus.log[0][1], MMA_REG_CTRL_REG1); /* Standby first */
	assert_int_equal(f->bus.log[0][2], 0);
	assert_int_equal(f->bus.log[1][1], MMA_REG_XYZ_DATA_CFG);
	assert_int_equal(f->bus.log[1][2], fs);
	assert_int_equal(f->bus.log[2][1], MMA_REG_CTRL_REG2);
	assert_int_equal(f->bus.log[2][2], 0x02); /* MODS = 10 high resolution */
	assert_int_equal(f->bus.log[3][1], MMA_REG_F_SETUP);
	assert_int_equal(f->bus.log[3][2], 0);
	assert_int_equal(f->bus.log[4][1], MMA_REG_CTRL_REG4);
	assert_int_equal(f->bus.log[4][2], 0);
	assert_int_equal(f->bus.log[5][1], MMA_REG_CTRL_REG1); /* ACTIVE last */
	assert_int_equal(f->bus.log[5][2], ctrl1);
	wait = f->bus.delay_us - d0;
	assert_true(wait >= 20000);
	assert_true(wait >= (uint64_t)(2e6 / odr) + 1000);
	mma_get_info(&f->st, &info);
	assert_int_equal(info.n_config_regs, 5);
	assert_int_equal(info.config_regs[4][0], MMA_REG_CTRL_REG1);
	assert_int_equal(info.config_regs[4][1], ctrl1);
	assert_int_equal(info.raw_bits, 14);
	assert_true(fabs(info.scale - 9.80665 / (4096.0 * 2 / g)) < 1e-15);
	assert_string_equal(info.oversampling, lnoise ? "high-res+lnoise" : "high-res");
	assert_false(info.has_temp);
}

static void test_configure_ranges_and_rates(void **state)
{
	struct fx *f = *state;

	check_configure(f, 2, 0, 200, 2, 1);
	check_configure(f, 4, 1, 800, 0, 1);
	check_configure(f, 8, 2, 400, 1, 0); /* LNOISE limits the range to 4 g: off at 8 g */
	check_configure(f, 2, 0, 100, 3, 1);
	check_configure(f, 2, 0, 50, 4, 1);
	check_configure(f, 2, 0, 12.5, 5, 1);
}

static void test_configure_readback_mismatch(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(4, 200);

	f->chip->stuck = 1;
	f->chip->stuck_reg = MMA_REG_XYZ_DATA_CFG;
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(mma_configure(&f->st), -EIO);
	assert_int_equal(f->st.fault.reg, MMA_REG_XYZ_DATA_CFG);
	assert_int_equal(f->st.fault.expected, 1);
}

static void test_decode_14bit_sign_extension(void **state)
{
	const uint8_t buf[7] = { 0x08, 0x80, 0x00, 0x7F, 0xFC, 0xFF, 0xFC };
	const uint8_t buf2[7] = { 0x00, 0x40, 0x00, 0x00, 0x04, 0x00, 0x00 };
	struct imu_frame fr;

	(void)state;
	mma_decode_frame(buf, &fr);
	assert_int_equal(fr.status, 0x08);
	assert_int_equal(fr.raw[0], -8192);
	assert_int_equal(fr.raw[1], 8191);
	assert_int_equal(fr.raw[2], -1);
	mma_decode_frame(buf2, &fr);
	assert_int_equal(fr.raw[0], 4096); /* +1 g at 2 g */
	assert_int_equal(fr.raw[1], 1);
	assert_int_equal(fr.raw[2], 0);
}

static void test_read_frame(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(2, 200);
	struct imu_frame fr;
	int reads;

	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	f->chip->regs[0] = 0x88;
	f->chip->regs[5] = 0xC0; /* Z = 0xC000 >> 2 = -4096 */
	reads = f->bus.reads;
	assert_int_equal(mma_sensor_ops.read_frame(&f->st, &fr), 0);
	assert_int_equal(f->bus.reads - reads, 1);
	assert_true(fr.status & SENSOR_STATUS_ZYXOW_MASK);
	assert_true(fr.status & SENSOR_STATUS_ZYXDR_MASK);
	assert_int_equal(fr.raw[2], -4096);
	assert_null(mma_sensor_ops.read_temp);
	f->bus.fail_next = 1;
	f->bus.fail_err = -EIO;
	assert_int_equal(mma_read_frame(&f->st, &fr), -EIO);
}

/* FIFO on: stop mode with the watermark in F_SETUP (1..31); the FIFO interrupt enabled in
 * CTRL_REG4, routed to INT2 (CTRL_REG5 = 0), active-high in CTRL_REG3; the turn-on wait as
 * without the FIFO, but no frame read and discarded. */
static void test_configure_fifo(void **state)
{
	struct fx *f = *state;
	static const uint8_t wms[] = { 1, 16, 31 };
	struct mma_config c = cfg(8, 100);
	int reads_frames, reads_fifo;
	uint64_t d0;

	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(mma_configure(&f->st), 0);
	for (size_t i = 0; i < sizeof(wms); i++) {
		/* the same interrupt writes without the FIFO, to compare the reads */
		c.acq = (struct sensor_acq){ .int_fifo = true, .int_pin = 2, .int_active_high = true };
		assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
		reads_frames = f->bus.reads;
		assert_int_equal(mma_configure(&f->st), 0);
		reads_frames = f->bus.reads - reads_frames;
		c.acq.fifo_watermark = wms[i];
		f->bus.n_log = 0;
		assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
		d0 = f->bus.delay_us;
		reads_fifo = f->bus.reads;
		assert_int_equal(mma_configure(&f->st), 0);
		reads_fifo = f->bus.reads - reads_fifo;
		assert_int_equal(reads_fifo, reads_frames - 1);
		assert_int_equal(f->bus.n_log, 8);
		assert_int_equal(f->bus.log[3][1], MMA_REG_F_SETUP);
		assert_int_equal(f->bus.log[3][2], 0x80 | wms[i]);
		assert_int_equal(f->bus.log[4][1], MMA_REG_CTRL_REG3);
		assert_int_equal(f->bus.log[4][2], MMA_CTRL_REG3_IPOL_MASK);
		assert_int_equal(f->bus.log[5][1], MMA_REG_CTRL_REG4);
		assert_int_equal(f->bus.log[5][2], MMA_INT_FIFO_MASK);
		assert_int_equal(f->bus.log[6][1], MMA_REG_CTRL_REG5);
		assert_int_equal(f->bus.log[6][2], 0x00);
		assert_int_equal(f->bus.log[7][1], MMA_REG_CTRL_REG1);
		assert_int_equal(f->st.ctrl1, (3 << 3) | MMA_CTRL_REG1_ACTIVE_MASK); /* no LNOISE at 8 g */
		assert_int_equal(f->bus.log[7][2], f->st.ctrl1);
		assert_true(f->bus.delay_us - d0 >= 20000);
	}
}

/* One burst: F_STATUS then want samples, 14-bit left-justified (the low two bits ignored); only
 * the min(F_CNT, want) valid ones are decoded. */
static void test_read_fifo(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(2, 200);
	const uint8_t s0[6] = { 0x80, 0x00, 0x7F, 0xFC, 0xFF, 0xFF }; /* Z: -1, low bits set */
	const uint8_t s1[6] = { 0x7F, 0xFF, 0x40, 0x03, 0x00, 0x04 };
	struct fifo_burst b;
	int reads;

	c.acq.fifo_watermark = 16;
	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	memcpy(f->chip->regs + 1, s0, 6);
	memcpy(f->chip->regs + 7, s1, 6);

	f->chip->regs[0] = SENSOR_F_STATUS_WMKF_MASK | 2;
	memset(&b, 0x5A, sizeof(b));
	reads = f->bus.reads;
	assert_int_equal(mma_read_fifo(&f->st, 4, &b), 0);
	assert_int_equal(f->bus.reads - reads, 1);
	assert_int_equal(b.count, 2);
	assert_false(b.overflow);
	assert_int_equal(b.n, 2);
	assert_int_equal(b.raw[0][0], -8192);
	assert_int_equal(b.raw[0][1], 8191);
	assert_int_equal(b.raw[0][2], -1);
	assert_int_equal(b.raw[1][0], 8191);  /* 0x7FFF: the low bits are not data */
	assert_int_equal(b.raw[1][1], 4096);  /* +1 g at 2 g */
	assert_int_equal(b.raw[1][2], 1);
	assert_int_equal(b.raw[2][0], 0x5A5A); /* past F_CNT: not decoded */

	f->chip->regs[0] = SENSOR_F_STATUS_OVF_MASK | SENSOR_F_STATUS_WMKF_MASK | 32;
	assert_int_equal(mma_sensor_ops.read_fifo(&f->st, 1, &b), 0);
	assert_true(b.overflow);
	assert_int_equal(b.count, 32);
	assert_int_equal(b.n, 1);
	assert_int_equal(b.raw[0][0], -8192);

	f->bus.fail_next = 1;
	f->bus.fail_err = -ENXIO;
	assert_int_equal(mma_read_fifo(&f->st, 4, &b), -ENXIO);
	reads = f->bus.reads;
	assert_int_equal(mma_read_fifo(&f->st, 0, &b), -EINVAL);
	assert_int_equal(mma_read_fifo(&f->st, 33, &b), -EINVAL);
	assert_int_equal(f->bus.reads, reads);
}

/* check: CTRL_REG1 must read back exactly as configured, else -ESTALE; transport errors pass
 * through. */
static void test_check(void **state)
{
	struct fx *f = *state;
	struct mma_config c = cfg(2, 200);
	uint8_t ctrl1;

	assert_int_equal(mma_probe(&f->st, &f->xp, &c), 0);
	assert_int_equal(mma_configure(&f->st), 0);
	ctrl1 = f->chip->regs[MMA_REG_CTRL_REG1];
	assert_int_equal(ctrl1, (2 << 3) | MMA_CTRL_REG1_LNOISE_MASK | MMA_CTRL_REG1_ACTIVE_MASK);
	assert_int_equal(mma_check(&f->st), 0);
	f->chip->regs[MMA_REG_CTRL_REG1] = ctrl1 | MMA_CTRL_REG1_F_READ_MASK; /* 8-bit bursts */
	assert_int_equal(mma_sensor_ops.check(&f->st), -ESTALE);
	f->chip->regs[MMA_REG_CTRL_REG1] = ctrl1 & ~MMA_CTRL_REG1_LNOISE_MASK;
	assert_int_equal(mma_check(&f->st), -ESTALE);
	f->chip->regs[MMA_REG_CTRL_REG1] = 0x00; /* after a reset: Standby, 800 Hz */
	assert_int_equal(mma_check(&f->st), -ESTALE);
	f->chip->regs[MMA_REG_CTRL_REG1] = ctrl1;
	f->bus.fail_next = 1;
	f->bus.fail_err = -EREMOTEIO;
	assert_int_equal(mma_check(&f->st), -EREMOTEIO);
	assert_int_equal(mma_check(&f->st), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_probe_ok_and_mismatch, setup),
		cmocka_unit_test_setup(test_probe_rejects_bad_config, setup),
		cmocka_unit_test_setup(test_reset_nacks_ignored, setup),
		cmocka_unit_test_setup(test_reset_timeout, setup),
		cmocka_unit_test_setup(test_configure_ranges_and_rates, setup),
		cmocka_unit_test_setup(test_configure_readback_mismatch, setup),
		cmocka_unit_test(test_decode_14bit_sign_extension),
		cmocka_unit_test_setup(test_read_frame, setup),
		cmocka_unit_test_setup(test_configure_fifo, setup),
		cmocka_unit_test_setup(test_read_fifo, setup),
		cmocka_unit_test_setup(test_check, setup),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
