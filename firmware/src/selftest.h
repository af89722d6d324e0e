/* selftest.h - imulogd --self-test: each chip's built-in electrostatic self-test.
 *
 * For a configured, active chip: average N frames with the self-test bit off, put the chip in
 * Standby, set the bit, activate, let it settle, average N frames with it on, then Standby with the
 * bit clear again. Deflection = on - off per axis, compared with a pass band (docs/config.md,
 * "Self-test": which bands are datasheet values and which are unverified working values).
 *
 * FXAS21002C: CTRL_REG1.ST, at +-250 dps. MMA8451Q: CTRL_REG2.ST, at +-4 g (the range the NXP
 * figures are quoted at).
 *
 * Every selected chip is tried, also after another failed; the report (text, or JSON with --json:
 * selftest_json.h) covers each: measured, absent, wrong WHO_AM_I, or the step that failed.
 *
 * Error rule: int calls return 0 or a negative errno from the transport, unchanged; -EIO if the
 * self-test bit did not take (read back), -ETIMEDOUT if the chip produced no new data (ZYXDR).
 */
#ifndef IMULOG_SELFTEST_H
#define IMULOG_SELFTEST_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "cli.h"
#include "sensor.h"
#include "transport.h"

#define SELFTEST_SAMPLES 64  /* frames averaged with the self-test bit off, and again on */
#define SELFTEST_DISCARD 4   /* frames dropped after each activation (filter settling) */

/* What selftest_run needs to know about one chip. */
struct selftest_spec {
	const char *chip;             /* "FXAS21002C" */
	const char *unit;             /* unit of the deflection and bands: "dps", "g" */
	unsigned int range;           /* full scale the test runs at, in unit: 250 (dps), 4 (g) */
	int decimals;                 /* digits after the point when printing a value in unit */
	uint8_t addr;
	uint8_t id_reg, id_expected;  /* WHO_AM_I register and the part's value */
	uint8_t active_reg;           /* Standby <-> Active: */
	uint8_t standby_clear;        /*   bits cleared for Standby */
	uint8_t active_set;           /*   bits set for Active */
	uint8_t st_reg, st_mask;      /* the self-test bit (written in Standby) */
	unsigned int settle_us;       /* wait after activation */
	unsigned int period_us;       /* 1/ODR */
	double unit_per_count;
	double lo[3], hi[3];          /* pass band of the deflection per axis, in unit */
	void (*decode)(const uint8_t buf[SENSOR_FRAME_LEN], struct imu_frame *f);
};

struct selftest_result {
	double off[3], on[3];         /* mean output, unit */
	double deflection[3];         /* on - off, unit */
	bool pass[3];
};

/* What became of one chip in a --self-test run. */
enum selftest_status {
	SELFTEST_PASSED,      /* measured, every axis inside its band */
	SELFTEST_FAILED,      /* measured, an axis outside its band */
	SELFTEST_ABSENT,      /* the address is not ACKed (ENXIO, EREMOTEIO) */
	SELFTEST_WRONG_ID,    /* WHO_AM_I is not the part's */
	SELFTEST_ERROR,       /* another bring-up or measurement failure */
};

struct selftest_chip {
	const char *sensor;           /* "gyro", "accel" */
	struct selftest_spec spec;
	enum selftest_status status;
	bool id_read;                 /* WHO_AM_I was read: id holds the value */
	uint8_t id;
	char error[256];              /* why it was not measured (one line); "" when measured */
	struct selftest_result res;   /* valid for SELFTEST_PASSED and SELFTEST_FAILED */
};

/* "passed", "failed", "absent", "wrong_who_am_i", "error". */
const char *selftest_status_name(enum selftest_status s);

/* A failed bring-up step (step: "probe", "soft reset", ...; fault: the driver's, or NULL) or
 * measurement into ch: its status, error ("no FXAS21002C at 0x21 on /dev/i2c-1: ...", "...
 * WHO_AM_I (reg 0x0C) reads 0x2A, expected 0xD7") and, for a wrong WHO_AM_I, the value read. */
void selftest_chip_error(struct selftest_chip *ch, const char *bus, const char *step, int err,
			 const struct chip_fault *fault);

/* The specs (bands, registers, timing) for an FXAS21002C at +-250 dps / an MMA8451Q at +-4 g,
 * running at odr_hz. */
void selftest_fxas_spec(uint8_t addr, double odr_hz, struct selftest_spec *s);
void selftest_mma_spec(uint8_t addr, double odr_hz, struct selftest_spec *s);

/* The measurement above on a configured, active chip; leaves it in Standby with the bit clear
 * (also after an error, as far as the bus allows). */
int selftest_run(const struct xport *xp, const struct selftest_spec *s, unsigned int nsamples,
		 struct selftest_result *r);

/* One line per axis, "FXAS21002C X: deflection +63.9 dps (pass 50..80)", with " FAILED" after a
 * deflection outside its band. Returns the number of failed axes. */
unsigned int selftest_print(FILE *f, const struct selftest_spec *s,
			    const struct selftest_result *r);

/* --self-test: open the bus, probe/reset/configure the selected chips and test each; the report
 * as text or (c->json) JSON on stdout, each failure also as a line on stderr. Returns the exit
 * code: EXIT_SETUP if the bus or any chip failed before its verdict, else EXIT_SELFTEST_FAILED if
 * an axis is outside its band, else EXIT_OK. */
int selftest_main(const struct cli_config *c);

#endif
