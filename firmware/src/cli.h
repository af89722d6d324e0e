/* cli.h - imulogd options: the command line (getopt_long) and the INI config file (--config FILE,
 * read by config.c) into one configuration struct.
 *
 * Every option has ONE setter (one validation, one message); the command line and the file both go
 * through it, the file first, so the command line overrides the file. Cross-field checks (a sensor
 * selected, interrupt lines, the mode built in) run once after both.
 *
 * Error rule: cli_parse() returns 0 on success, or -EINVAL with a one-line description of what is
 * wrong in err (no "imulogd: " prefix, no newline): "invalid --rate '300': ..." for the command
 * line, "FILE:LINE: invalid [acquisition] rate '300': ..." for the file. It prints nothing.
 */
#ifndef IMULOG_CLI_H
#define IMULOG_CLI_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "acq.h"

/* Exit codes (also in --help and docs/imulogd.md). */
enum exit_code {
	EXIT_OK = 0,
	EXIT_INTERNAL = 1,
	EXIT_USAGE = 2,
	EXIT_SETUP = 3,  /* bus or chip setup failed (or a fatal chip error during the run) */
	EXIT_OUTPUT = 4, /* cannot create the output file */
	EXIT_IO = 5,     /* write/fsync failed during the run */
	EXIT_SELFTEST_FAILED = 6, /* --self-test: a chip's self-test deflection is out of its band */
};

enum cli_action { CLI_RUN, CLI_HELP, CLI_VERSION, CLI_CHECK_CONFIG, CLI_SELF_TEST };

struct cli_int_line {           /* an interrupt line of one chip */
	bool wired;                 /* false: not given */
	char chip[64];              /* gpiochip: name ("gpiochip0"), path ("/dev/gpiochip0") or label */
	unsigned int line;          /* line offset */
	unsigned int pin;           /* chip INT pin it is wired to: 1 or 2 (default 1) */
};

#define CLI_DEFAULT_BUS "1"
#define CLI_DEFAULT_GYRO_ADDR 0x21
#define CLI_DEFAULT_ACCEL_ADDR 0x1D
#define CLI_DEFAULT_RATE_HZ 200.0
#define CLI_DEFAULT_GYRO_RANGE 250
#define CLI_DEFAULT_ACCEL_RANGE 2
#define CLI_DEFAULT_OUT "."
#define CLI_DEFAULT_MODE ACQ_MODE_FIFO
#define CLI_DEFAULT_WATERMARK 0 /* auto: acq_fifo_default_watermark() */
#define CLI_DEFAULT_FSYNC_NS 1000000000LL           /* 1 s */
#define CLI_DEFAULT_STATUS_NS 60000000000LL         /* 60 s */
#define CLI_MIN_ROTATE_BYTES (1024ULL * 1024ULL)    /* 1 MiB */
#define CLI_MIN_ROTATE_NS 10000000000LL             /* 10 s */

struct cli_config {
	enum cli_action action;
	char bus_path[256];     /* /dev/i2c-N or the given path */
	uint16_t bus_num;       /* N, or 0xFFFF if the path is not /dev/i2c-N */
	uint8_t gyro_addr;
	uint8_t accel_addr;
	bool use_gyro;
	bool use_accel;
	double rate_hz;
	unsigned int gyro_range_dps;
	unsigned int accel_range_g;
	const char *out;        /* points into argv, a literal, or out_buf (so do not copy the
				 * struct by value and keep using the copy's out) */
	int64_t duration_ns;    /* 0 = until SIGINT/SIGTERM */
	bool quiet;
	enum acq_mode mode;

	char out_buf[4096];              /* storage for out when it comes from the config file */
	char config_path[4096];          /* "" = none */
	struct cli_int_line gyro_int, accel_int;  /* --gyro-int CHIP:LINE[:PIN], --accel-int ... */
	bool int_active_high;            /* --int-active high|low (default low = chips' reset IPOL) */
	unsigned int fifo_watermark;     /* --watermark N, 1..31; 0 = auto (the default) */
	int64_t fsync_interval_ns;       /* --fsync-interval S, 0.01..60 (default 1 s) */
	uint64_t rotate_bytes;           /* --rotate-size SIZE (k/M/G suffixes), 0 = off; min 1 MiB */
	int64_t rotate_interval_ns;      /* --rotate-time S (s/m/h suffixes), 0 = off; min 10 s */
	int64_t status_interval_ns;      /* --status-interval S, 0 = off (default 60 s) */
	int rt_priority;                 /* --rt-priority N, 1..99 SCHED_FIFO; 0 = off */
	int cpu;                         /* --cpu N, pin to CPU N; -1 = off */
	bool mlock;                      /* --mlock: mlockall(MCL_CURRENT|MCL_FUTURE) */
	char user[64];                   /* --user NAME: drop to it after opening devices; "" = none */
	char serial_path[256];           /* --serial TTY: stream the recording there; "" = none */
	unsigned int baud;               /* --baud B: a standard rate (default 921600) */
	bool serial_only;                /* --serial-only: the stream instead of a file */
	bool json;                       /* --json: --self-test's report as JSON (selftest_json.h) */
};

/* Defaults, then the file named by --config (if any), then the command line; then the cross-field
 * checks. */
int cli_parse(int argc, char **argv, struct cli_config *cfg, char *err, size_t errlen);
void cli_print_help(FILE *f);

/* The effective configuration as an INI file that --config reads back to the same struct (every
 * key, defaults included). Returns 0, or -EIO if writing to f failed. */
int cli_print_config(const struct cli_config *cfg, FILE *f);

/* --check-config: the checks that need the running system but no hardware (sysops_check: the
 * user, the CPU, the output directory); then the effective configuration on stdout and EXIT_OK,
 * or "imulogd: <problem>" on stderr and EXIT_USAGE. */
int cli_check_config_main(const struct cli_config *cfg);

#endif
