/*
 * scenario.h - simulator scenario: defaults, file parser, environment overrides.
 *
 * Shared by the wrapper (sim/imusim.c, which validates the file before running the command)
 * and the preload library (which loads it again from IMUSIM_SCENARIO).  See docs/simulator.md
 * for the file format.  Error rule: functions return 0 on success and -1 on failure, with a
 * one-line message "FILE:LINE: problem" (or "NAME: problem" for environment values) in err.
 */
#ifndef IMUSIM_SCENARIO_H
#define IMUSIM_SCENARIO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SCN_ERR_MAX 512

/* Per-chip scene.  Units are the chip's output units: gyro deg/s, accel g. */
struct scn_chip {
	bool present;
	uint8_t address;        /* 7-bit I2C address */
	uint8_t who_am_i;
	double odr_error_ppm;   /* oscillator error: +1000 ppm = chip runs 0.1 % fast */
	double bias[3];         /* constant offset per axis */
	double white_noise[3];  /* density N per axis (units/sqrt(Hz)); sigma = N*sqrt(ODR) */
	double gravity[3];      /* accel only: specific force of gravity, g */
	double temperature_c;   /* gyro only: TEMP register value */
	double reset_time_ms;   /* gyro: boot time after RST (RST reads 1); accel: NACK window */
	bool reset_write_acked; /* gyro only: does the write that sets RST get its ACK? */
};

struct scenario {
	uint64_t seed;
	int bus;
	struct scn_chip gyro;
	struct scn_chip accel;
};

/* Fill s with the documented defaults. */
void scenario_defaults(struct scenario *s);

/* Parse path into s (on top of whatever s holds, normally the defaults). */
int scenario_load(struct scenario *s, const char *path, char *err, size_t errlen);

/* Parse an unsigned decimal/hex seed or a bus number from a string (command line, environment). */
int scenario_parse_seed(const char *text, uint64_t *out);
int scenario_parse_bus(const char *text, int *out);

#endif
