/*
 * test_sim_i2cdev.c - i2c-dev ioctl/read/write semantics of the simulator, and the scenario
 * parser.  Includes the sources (no interposition involved).
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#include <linux/i2c-dev.h>

#include "noise.c"
#include "signal.c"
#include "simclock.c"
#include "truth.c"
#include "scenario.c"
#include "fxas_model.c"
#include "mma_model.c"
#include "i2cdev.c"

#define MS 1000000ll

struct rig {
	struct scenario scn;
	struct fxas g;
	struct mma a;
	struct i2cdev_bus bus;
	struct i2cdev_file file;
};

static int rig_setup(void **state)
{
	static struct rig r;
	memset(&r, 0, sizeof(r));
	scenario_defaults(&r.scn);
	sim_fxas_init(&r.g, &r.scn.gyro, r.scn.seed, 0);
	sim_mma_init(&r.a, &r.scn.accel, r.scn.seed, 0);
	sim_i2c_bus_init(&r.bus);
	assert_int_equal(sim_i2c_bus_add(&r.bus, &r.g.chip), 0);
	assert_int_equal(sim_i2c_bus_add(&r.bus, &r.a.chip), 0);
	sim_i2c_file_init(&r.file);
	*state = &r;
	return 0;
}

static long rdwr(struct rig *r, struct i2c_msg *m, unsigned n, int64_t now)
{
	struct i2c_rdwr_ioctl_data d = { m, n };
	return sim_i2c_ioctl(&r->bus, &r->file, I2C_RDWR, (unsigned long)&d, now);
}

static long reg_read(struct rig *r, uint16_t addr, uint8_t reg, uint8_t *buf, uint16_t n,
		     int64_t now)
{
	struct i2c_msg m[2] = { { addr, 0, 1, &reg }, { addr, I2C_M_RD, n, buf } };
	return rdwr(r, m, 2, now);
}

static void test_funcs(void **state)
{
	struct rig *r = *state;
	unsigned long f = 0;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_FUNCS, (unsigned long)&f, 0), 0);
	assert_true(f & I2C_FUNC_I2C);
	assert_true((f & I2C_FUNC_SMBUS_EMUL) == I2C_FUNC_SMBUS_EMUL);
	assert_false(f & I2C_FUNC_10BIT_ADDR);
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, 0x1234, 0, 0), -ENOTTY);
}

static void test_rdwr_who_am_i(void **state)
{
	struct rig *r = *state;
	uint8_t b = 0;
	assert_int_equal(reg_read(r, 0x21, 0x0C, &b, 1, 0), 2); /* returns nmsgs */
	assert_int_equal(b, 0xD7);
	assert_int_equal(reg_read(r, 0x1D, 0x0D, &b, 1, 0), 2);
	assert_int_equal(b, 0x1A);
}

static void test_absent_address_enxio(void **state)
{
	struct rig *r = *state;
	uint8_t b[4] = { 0xAA, 0xAA, 0xAA, 0xAA };
	assert_int_equal(reg_read(r, 0x20, 0x0C, b, 4, 0), -ENXIO);
	assert_int_equal(reg_read(r, 0x1C, 0x0D, b, 4, 0), -ENXIO);
	for (int i = 0; i < 4; i++)
		assert_int_equal(b[i], 0xAA); /* nothing transferred */
	/* an absent chip from the scenario */
	r->bus.nchips = 1;
	assert_int_equal(reg_read(r, 0x1D, 0x0D, b, 1, 0), -ENXIO);
}

static void test_rdwr_limits_einval(void **state)
{
	struct rig *r = *state;
	static struct i2c_msg m[43];
	static uint8_t big[8193];
	uint8_t reg = 0x0C;

	for (int i = 0; i < 43; i++)
		m[i] = (struct i2c_msg){ 0x21, 0, 1, &reg };
	assert_int_equal(rdwr(r, m, 43, 0), -EINVAL);
	assert_int_equal(rdwr(r, m, 42, 0), 42);
	assert_int_equal(rdwr(r, m, 0, 0), -EINVAL);
	assert_int_equal(rdwr(r, NULL, 1, 0), -EINVAL);
	struct i2c_msg l[2] = { { 0x21, 0, 1, &reg }, { 0x21, I2C_M_RD, 8193, big } };
	assert_int_equal(rdwr(r, l, 2, 0), -EINVAL);
	l[1].len = 8192;
	assert_int_equal(rdwr(r, l, 2, 0), 2);
	l[1].flags |= I2C_M_TEN;
	assert_int_equal(rdwr(r, l, 2, 0), -EOPNOTSUPP);
}

static void test_nack_window_eremoteio(void **state)
{
	struct rig *r = *state;
	uint8_t w[2] = { MMA_REG_CTRL_REG2, 0x40 }, b;
	struct i2c_msg m = { 0x1D, 0, 2, w };
	assert_int_equal(rdwr(r, &m, 1, 5 * MS), 1);
	assert_int_equal(reg_read(r, 0x1D, 0x2B, &b, 1, 5 * MS + 10000), -EREMOTEIO);
	assert_int_equal(reg_read(r, 0x1D, 0x2B, &b, 1, 6 * MS), 2);
	assert_int_equal(b, 0);
	/* FXAS: reset write not ACKed */
	w[0] = FXAS_REG_CTRL_REG1;
	m.addr = 0x21;
	assert_int_equal(rdwr(r, &m, 1, 5 * MS), -EREMOTEIO);
}

static void test_slave_and_smbus(void **state)
{
	struct rig *r = *state;
	union i2c_smbus_data d;
	struct i2c_smbus_ioctl_data s = { I2C_SMBUS_READ, 0x0C, I2C_SMBUS_BYTE_DATA, &d };

	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SLAVE, 0x80, 0), -EINVAL);
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SLAVE_FORCE, 0x80, 0), -EINVAL);
	/* no address set yet: address 0 is absent */
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), -ENXIO);
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SLAVE, 0x21, 0), 0);
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	assert_int_equal(d.byte, 0xD7);
	/* write byte data, read back as word (little-endian: CTRL_REG0 low, RT_CFG high) */
	s.read_write = I2C_SMBUS_WRITE;
	s.command = FXAS_REG_CTRL_REG0;
	d.byte = 0x03;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	s.read_write = I2C_SMBUS_READ;
	s.size = I2C_SMBUS_WORD_DATA;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	assert_int_equal(d.word, 0x0003);
	/* I2C block read of 3 bytes from WHO_AM_I */
	s.size = I2C_SMBUS_I2C_BLOCK_DATA;
	s.command = 0x0C;
	d.block[0] = 3;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	assert_int_equal(d.block[0], 3);
	assert_int_equal(d.block[1], 0xD7);
	assert_int_equal(d.block[2], 0x03);
	d.block[0] = 33;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), -EINVAL);
	/* quick and byte (pointer-setting) commands */
	s.size = I2C_SMBUS_QUICK;
	s.read_write = I2C_SMBUS_WRITE;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	s.size = I2C_SMBUS_BYTE;
	s.command = 0x0C;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	s.read_write = I2C_SMBUS_READ;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), 0);
	assert_int_equal(d.byte, 0xD7);
	s.size = 99;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&s, 0), -EINVAL);
}

static void test_read_write_fd(void **state)
{
	struct rig *r = *state;
	uint8_t reg = 0x0D, b = 0;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SLAVE, 0x1D, 0), 0);
	assert_int_equal(sim_i2c_write(&r->bus, &r->file, &reg, 1, 0), 1);
	assert_int_equal(sim_i2c_read(&r->bus, &r->file, &b, 1, 0), 1);
	assert_int_equal(b, 0x1A);
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SLAVE, 0x1C, 0), 0);
	assert_int_equal(sim_i2c_read(&r->bus, &r->file, &b, 1, 0), -ENXIO);
}

static const char *write_tmp(const char *text)
{
	static char path[64];
	snprintf(path, sizeof(path), "/tmp/test_sim_scn_%d.txt", (int)getpid());
	FILE *f = fopen(path, "w");
	assert_non_null(f);
	fputs(text, f);
	fclose(f);
	return path;
}

static void test_scenario_parse(void **state)
{
	struct scenario s;
	char err[SCN_ERR_MAX], want[SCN_ERR_MAX + 64];
	(void)state;

	scenario_defaults(&s);
	assert_int_equal(s.bus, 1);
	assert_int_equal(s.gyro.address, 0x21);
	assert_int_equal(s.accel.address, 0x1D);
	const char *p = write_tmp("# comment\nseed = 42\nbus=3\n[gyro]\naddress = 0x20 # SA0 low\n"
				  "white_noise = 0.01\nbias = 1, 2 3\n[accel]\npresent = no\n"
				  "gravity = 0 -1 0\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), 0);
	assert_int_equal(s.seed, 42);
	assert_int_equal(s.bus, 3);
	assert_int_equal(s.gyro.address, 0x20);
	assert_true(s.gyro.white_noise[2] == 0.01);
	assert_true(s.gyro.bias[1] == 2.0);
	assert_false(s.accel.present);
	assert_true(s.accel.gravity[1] == -1.0);

	scenario_defaults(&s);
	p = write_tmp("[gyro]\n\nfrobnicate = 1\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), -1);
	snprintf(want, sizeof(want), "%s:3: unknown key 'frobnicate'", p);
	assert_string_equal(err, want);
	p = write_tmp("[accel]\nreset_write_acked = yes\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), -1);
	assert_non_null(strstr(err, ":2: key 'reset_write_acked' is not allowed"));
	p = write_tmp("[gyro]\nbias = 1 x 3\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), -1);
	assert_non_null(strstr(err, ":2: bias:"));
	p = write_tmp("[gyro]\naddress = 0x80\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), -1);
	p = write_tmp("[magnet]\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), -1);
	p = write_tmp("seed = 1\nseed = 2\n");
	assert_int_equal(scenario_load(&s, p, err, sizeof(err)), -1);
	unlink(p);
	assert_int_equal(scenario_load(&s, "/nonexistent/x", err, sizeof(err)), -1);
}

/* ---- bus occupancy and the fault hook (faults.c plugs in here) ---- */

static void test_bus_bits_per_transfer(void **state)
{
	struct rig *r = *state;
	uint8_t b[7], w[2] = { 0x13, 0x00 };
	struct i2c_msg m = { 0x21, 0, 2, w };

	/* the daemon's frame read: [S addr+W reg][Sr addr+R 7 bytes] P = 1+9+9 + 1+9+63 + 1 */
	assert_int_equal(reg_read(r, 0x21, 0x00, b, 7, 0), 2);
	assert_int_equal(r->bus.last_bits, 93);
	/* register write: S addr reg val P = 1 + 27 + 1 */
	assert_int_equal(rdwr(r, &m, 1, 0), 1);
	assert_int_equal(r->bus.last_bits, 29);
	/* absent address: START, address byte without ACK, STOP */
	assert_int_equal(reg_read(r, 0x22, 0x00, b, 7, 0), -ENXIO);
	assert_int_equal(r->bus.last_bits, 11);
	/* SMBus byte-data read: [S addr cmd][Sr addr byte] P */
	union i2c_smbus_data d;
	struct i2c_smbus_ioctl_data sd = { I2C_SMBUS_READ, 0x0C, I2C_SMBUS_BYTE_DATA, &d };
	r->file.addr = 0x21;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&sd, 0), 0);
	assert_int_equal(r->bus.last_bits, 39);
	/* read(): one message */
	assert_int_equal(sim_i2c_read(&r->bus, &r->file, b, 3, 0), 3);
	assert_int_equal(r->bus.last_bits, 1 + 9 + 27 + 1);
	/* rejected before the wire: costs nothing */
	assert_int_equal(rdwr(r, &m, 0, 0), -EINVAL);
	assert_int_equal(r->bus.last_bits, 0);
}

/* Which calls are transfers, and which chips each addressed (bit chip->id). */
static void test_transfer_and_its_chips(void **state)
{
	struct rig *r = *state;
	uint8_t b[7], reg = 0x0C;
	unsigned long funcs;

	assert_int_equal(reg_read(r, 0x21, 0x00, b, 7, 0), 2);
	assert_true(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, 1u << r->g.chip.id);
	/* one transfer to both chips; an absent address adds nothing */
	struct i2c_msg two[3] = { { 0x21, 0, 1, &reg }, { 0x1D, I2C_M_RD, 1, b },
				  { 0x50, I2C_M_RD, 1, b } };
	assert_int_equal(rdwr(r, two, 3, 0), -ENXIO);
	assert_true(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, (1u << r->g.chip.id) | (1u << r->a.chip.id));
	assert_int_equal(reg_read(r, 0x50, 0x00, b, 1, 0), -ENXIO);
	assert_true(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, 0);
	/* a chip that does not ACK is still addressed (MMA soft-reset window) */
	uint8_t rst[2] = { MMA_REG_CTRL_REG2, MMA_CTRL2_RST };
	struct i2c_msg m = { 0x1D, 0, 2, rst };
	assert_int_equal(rdwr(r, &m, 1, 0), 1);
	assert_int_equal(reg_read(r, 0x1D, 0x0D, b, 1, 1), -EREMOTEIO);
	assert_true(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, 1u << r->a.chip.id);
	/* read() and write() are transfers to the I2C_SLAVE address */
	r->file.addr = 0x21;
	assert_int_equal(sim_i2c_read(&r->bus, &r->file, b, 1, 0), 1);
	assert_true(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, 1u << r->g.chip.id);
	/* not transfers: other ioctls, and calls refused before the bus */
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_FUNCS, (unsigned long)&funcs, 0), 0);
	assert_false(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, 0);
	assert_int_equal(reg_read(r, 0x21, 0x00, b, 7, 0), 2);
	assert_int_equal(rdwr(r, &m, 0, 0), -EINVAL);
	assert_false(r->bus.last_transfer);
	assert_int_equal(r->bus.last_chips, 0);
}

struct hook_log {
	int calls;
	struct chip *chip;
	int64_t now;
	int rc;
	int64_t extra;
};

static int test_hook(void *ctx, struct chip *c, int64_t now, int64_t *extra_ns)
{
	struct hook_log *h = ctx;
	h->calls++;
	h->chip = c;
	h->now = now;
	*extra_ns = h->extra;
	return h->rc;
}

static void test_fault_hook_fails_transfers_before_the_chip(void **state)
{
	struct rig *r = *state;
	struct hook_log h = { .rc = -EREMOTEIO, .extra = 123 };
	uint8_t b = 0, w[2] = { MMA_REG_CTRL_REG1, 0x01 };
	struct i2c_msg m = { 0x1D, 0, 2, w };

	r->bus.fault = test_hook;
	r->bus.fault_ctx = &h;
	assert_int_equal(rdwr(r, &m, 1, 7), -EREMOTEIO);
	assert_int_equal(h.calls, 1);
	assert_true(r->bus.last_transfer); /* failed by the hook: the first address's chip */
	assert_int_equal(r->bus.last_chips, 1u << r->a.chip.id);
	assert_ptr_equal(h.chip, &r->a.chip);
	assert_int_equal(h.now, 7);
	assert_int_equal(r->bus.last_extra_ns, 123);
	assert_int_equal(r->bus.last_bits, 11);
	/* the write never reached the chip: still in standby */
	h.rc = 0;
	assert_int_equal(reg_read(r, 0x1D, MMA_REG_CTRL_REG1, &b, 1, 8), 2);
	assert_int_equal(b, 0x00);
	assert_int_equal(h.calls, 2); /* once per transfer, not per message */
	/* every entry point asks it: SMBus, read(), write(); errno passes through */
	h.rc = -ETIMEDOUT;
	union i2c_smbus_data d;
	struct i2c_smbus_ioctl_data sd = { I2C_SMBUS_READ, 0x0C, I2C_SMBUS_BYTE_DATA, &d };
	r->file.addr = 0x21;
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_SMBUS, (unsigned long)&sd, 0),
			 -ETIMEDOUT);
	assert_ptr_equal(h.chip, &r->g.chip);
	h.rc = -EIO;
	assert_int_equal(sim_i2c_read(&r->bus, &r->file, &b, 1, 0), -EIO);
	h.rc = -ENXIO;
	assert_int_equal(sim_i2c_write(&r->bus, &r->file, w, 2, 0), -ENXIO);
	assert_int_equal(h.calls, 5);
	/* an address with no chip is passed as NULL; argument errors come first */
	h.rc = 0;
	assert_int_equal(reg_read(r, 0x50, 0, &b, 1, 0), -ENXIO);
	assert_null(h.chip);
	assert_int_equal(rdwr(r, &m, 0, 0), -EINVAL);
	assert_int_equal(h.calls, 6);
}

static void test_i2c_timeout_sets_the_adapter_timeout(void **state)
{
	struct rig *r = *state;

	assert_int_equal(r->bus.timeout_ns, 1000000000ll); /* i2c-core default: HZ */
	assert_int_equal(sim_i2c_ioctl(&r->bus, &r->file, I2C_TIMEOUT, 5, 0), 0);
	assert_int_equal(r->bus.timeout_ns, 50 * MS); /* units of 10 ms */
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_funcs, rig_setup),
		cmocka_unit_test_setup(test_rdwr_who_am_i, rig_setup),
		cmocka_unit_test_setup(test_absent_address_enxio, rig_setup),
		cmocka_unit_test_setup(test_rdwr_limits_einval, rig_setup),
		cmocka_unit_test_setup(test_nack_window_eremoteio, rig_setup),
		cmocka_unit_test_setup(test_slave_and_smbus, rig_setup),
		cmocka_unit_test_setup(test_read_write_fd, rig_setup),
		cmocka_unit_test_setup(test_bus_bits_per_transfer, rig_setup),
		cmocka_unit_test_setup(test_transfer_and_its_chips, rig_setup),
		cmocka_unit_test_setup(test_fault_hook_fails_transfers_before_the_chip, rig_setup),
		cmocka_unit_test_setup(test_i2c_timeout_sets_the_adapter_timeout, rig_setup),
		cmocka_unit_test(test_scenario_parse),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
