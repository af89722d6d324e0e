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

/* ---- signal terms of a chip section (sim/signal.c, sim/sampleclock.h; docs/simulator.md
 * "Noise model").  Units are the chip's output units (gyro deg/s, accel g); every term is 0 =
 * off by default and costs nothing then. ---- */
enum scn_motion { SCN_MOTION_NONE, SCN_MOTION_CONSTANT, SCN_MOTION_ROCKING, SCN_MOTION_STEP };

struct scn_signal {
	double bias_instability[3];  /* B: flicker with a flat ADEV floor 0.664 B over the band */
	double flicker_band_s[2];    /* tau band of the flat floor, s (default 1 .. 2000) */
	double rate_random_walk[3];  /* K, units/sqrt(s): ADEV K sqrt(tau/3) */
	double rate_ramp[3];         /* R, units/s: ADEV R tau / sqrt(2) */
	double bias_tempco[3];       /* units/degC; bias = bias + tempco (T - 25 degC) */
	double temp_ramp_c_per_hour; /* temperature profile: T0 + ramp t + A sin(2 pi t / P) */
	double temp_sine[2];         /* A (degC), P (s); P = 0: off */
	double vibration[4];         /* amplitude x y z, frequency Hz: A sin(2 pi f t) */
	enum scn_motion motion;
	double motion_value[3];      /* rate (gyro) or acceleration (accel) of the base */
	double motion_param[2];      /* rocking: period s; step: t_on s, t_off s */
	double odr_drift_ppm_per_hour; /* sensor clock: linear drift of the rate error */
};
/* ---- end signal terms ---- */

/* Per-chip scene.  Units are the chip's output units: gyro deg/s, accel g. */
struct scn_chip {
	bool present;
	uint8_t address;        /* 7-bit I2C address */
	uint8_t who_am_i;
	double odr_error_ppm;   /* oscillator error: +1000 ppm = chip runs 0.1 % fast */
	double bias[3];         /* constant offset per axis */
	double white_noise[3];  /* density N per axis (units/sqrt(Hz)); sigma = N*sqrt(ODR) */
	double gravity[3];      /* accel only: specific force of gravity, g */
	double temperature_c;   /* temperature at t = 0 (profile: sig); gyro: TEMP register */
	double reset_time_ms;   /* gyro: boot time after RST (RST reads 1); accel: NACK window */
	bool reset_write_acked; /* gyro only: does the write that sets RST get its ACK? */
	double self_test_scale; /* multiplies the modelled self-test deflection (0..10; 1) */
	struct scn_signal sig;  /* noise, temperature, vibration, motion, clock drift (below) */
};

/* ---- [gpio] section (gpio_sim.c: the simulated gpiochip carrying the INT pins) ---- */
enum scn_gpio_pin { SCN_GYRO_INT1, SCN_GYRO_INT2, SCN_ACCEL_INT1, SCN_ACCEL_INT2, SCN_NPINS };

struct scn_gpio {
	char chip_name[32];     /* gpiod_chip_name(), gpiod_chip_open_by_name() */
	char chip_path[64];     /* gpiod_chip_open() path */
	char chip_label[32];    /* gpiod_chip_label(), gpiod_chip_open_by_label() */
	unsigned num_lines;     /* lines on the simulated chip */
	int line[SCN_NPINS];    /* line offset wired to each INT pin, -1 = not wired */
	unsigned queue_depth;   /* per-request edge-event queue (kernel v1 FIFO: 16) */
	double irq_latency_us;  /* constant delay from the pin change to the event timestamp */
	int held_line;          /* a line another program has requested (EBUSY), -1 = none */
};
/* ---- end [gpio] ---- */

/* ---- virtual time and [fault] sections (H3: vtime.c, faults.c; docs/simulator.md) ---- */
enum scn_fault_type {
	SCN_FAULT_NACK, SCN_FAULT_TIMEOUT, SCN_FAULT_LOCKUP, SCN_FAULT_SLOW,   /* per transfer */
	SCN_FAULT_RESET, SCN_FAULT_UNPLUG, SCN_FAULT_WHO_AM_I, SCN_FAULT_STUCK, /* chip state */
	SCN_FAULT_STALL,                                                       /* host */
	SCN_FAULT_NTYPES
};
enum scn_fault_target { SCN_TARGET_GYRO = 0, SCN_TARGET_ACCEL = 1, SCN_TARGET_BUS = 2,
			SCN_TARGET_HOST = 3 };
#define SCN_MAX_FAULTS 32

struct scn_fault {
	int type;             /* enum scn_fault_type */
	int target;           /* enum scn_fault_target */
	int line;             /* line of the [fault] header, for messages */
	double at_s;          /* start, s after the simulator origin (first open of /dev/i2c-N) */
	double duration_s;    /* s; < 0 = until the end of the run */
	double rate;          /* nack: per-transfer probability (1 = burst) */
	double timeout_ms;    /* timeout, lockup: time a failing transfer takes; < 0 = adapter's */
	double delay_ms;      /* slow: extra time per transfer */
	int err;              /* lockup: errno of the failing transfers (ETIMEDOUT or EIO) */
	int who_am_i;         /* who_am_i: the value read */
	uint64_t seen;        /* keys given (bit per key of the parser's table) */
};

struct scn_vtime {
	int64_t monotonic_start_ns; /* virtual CLOCK_MONOTONIC at start */
	int64_t start_time_ns;      /* virtual CLOCK_REALTIME at start, ns since the Unix epoch */
	double bus_speed_hz;        /* SCL frequency: bus time of a transfer in virtual time */
};
/* ---- end virtual time and [fault] ---- */

struct scenario {
	uint64_t seed;
	int bus;
	struct scn_chip gyro;
	struct scn_chip accel;
	struct scn_gpio gpio;
	struct scn_vtime vtime;              /* H3 */
	struct scn_fault faults[SCN_MAX_FAULTS]; /* H3: in file order */
	unsigned nfaults;
};

/* Fill s with the documented defaults. */
void scenario_defaults(struct scenario *s);

/* Parse path into s (on top of whatever s holds, normally the defaults). */
int scenario_load(struct scenario *s, const char *path, char *err, size_t errlen);

/* Parse an unsigned decimal/hex seed or a bus number from a string (command line, environment). */
int scenario_parse_seed(const char *text, uint64_t *out);
int scenario_parse_bus(const char *text, int *out);

#endif
