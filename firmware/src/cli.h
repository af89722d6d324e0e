/* cli.h - imulogd command line (getopt_long) into a configuration struct.
 *
 * Error rule: cli_parse() returns 0 on success, or -EINVAL with a one-line description of what is
 * wrong in err (no "imulogd: " prefix, no newline). It prints nothing.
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
};

enum cli_action { CLI_RUN, CLI_HELP, CLI_VERSION };

#define CLI_DEFAULT_BUS "1"
#define CLI_DEFAULT_GYRO_ADDR 0x21
#define CLI_DEFAULT_ACCEL_ADDR 0x1D
#define CLI_DEFAULT_RATE_HZ 200.0
#define CLI_DEFAULT_GYRO_RANGE 250
#define CLI_DEFAULT_ACCEL_RANGE 2
#define CLI_DEFAULT_OUT "."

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
	const char *out;        /* points into argv or a literal */
	int64_t duration_ns;    /* 0 = until SIGINT/SIGTERM */
	bool quiet;
	enum acq_mode mode;
};

int cli_parse(int argc, char **argv, struct cli_config *cfg, char *err, size_t errlen);
void cli_print_help(FILE *f);

#endif
