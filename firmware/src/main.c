/* main.c - imulogd: parse, validate, open, probe, configure, record, close - in a straight line.
 * Exit codes: see enum exit_code in cli.h and docs/imulogd.md. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "acq.h"
#include "cli.h"
#include "fxas21002c.h"
#include "gpio.h"
#include "i2c_dev.h"
#include "log.h"
#include "mma8451q.h"
#include "outpath.h"
#include "recorder.h"
#include "selftest.h"
#include "sysops.h"
#include "timeutil.h"

#ifndef IMULOG_VERSION
#define IMULOG_VERSION "0.0.0"
#endif

/* Directory mode: names tried for starts in the same second (imulog-STAMP.imlog, -1, -2, ...). */
#define OUT_ATTEMPTS 100u

/* Describe a failed chip bring-up step and exit with EXIT_SETUP. */
static _Noreturn void die_chip(const char *chip, uint8_t addr, const char *bus, const char *step,
			       int err, const struct chip_fault *fault)
{
	if (err == -ENXIO || err == -EREMOTEIO)
		die(EXIT_SETUP, "no %s at 0x%02X on %s: %s", chip, addr, bus, strerror(-err));
	if (err == -ENODEV && fault->valid)
		die(EXIT_SETUP, "%s at 0x%02X on %s: WHO_AM_I (reg 0x%02X) reads 0x%02X, expected 0x%02X",
		    chip, addr, bus, fault->reg, fault->actual, fault->expected);
	if (err == -EIO && fault->valid)
		die(EXIT_SETUP, "%s at 0x%02X on %s: %s (reg 0x%02X) reads 0x%02X after writing 0x%02X",
		    chip, addr, bus, fault->what, fault->reg, fault->actual, fault->expected);
	if (err == -ETIMEDOUT && fault->valid)
		die(EXIT_SETUP, "%s at 0x%02X on %s: %s did not clear within 50 ms", chip, addr, bus,
		    fault->what);
	if (err == -E2BIG && fault->valid) /* a driver writes more than the descriptor records */
		die(EXIT_INTERNAL, "%s driver: %s before writing reg 0x%02X (a bug: please report)",
		    chip, fault->what, fault->reg);
	die(EXIT_SETUP, "%s at 0x%02X on %s: %s failed: %s", chip, addr, bus, step, strerror(-err));
}

int main(int argc, char **argv)
{
	struct cli_config cfg;
	char msg[512], path[PATH_MAX];
	struct i2c_dev bus;
	struct fxas_state gyro;
	struct mma_state accel;
	struct rec_sensor desc[2];
	struct acq_sensor acq[2];
	struct rec_end ends[2];
	struct acq_params ap;
	struct acq_outcome out;
	struct rec *rec;
	sigset_t sigs;
	unsigned int n = 0;
	int sigfd, err, rerr;

	/* 1. Parse and validate. */
	if (cli_parse(argc, argv, &cfg, msg, sizeof(msg)) < 0) {
		fprintf(stderr, "imulogd: %s\nTry 'imulogd --help'.\n", msg);
		return EXIT_USAGE;
	}
	if (cfg.action == CLI_HELP) {
		cli_print_help(stdout);
		return EXIT_OK;
	}
	if (cfg.action == CLI_VERSION) {
		printf("imulogd %s\n", IMULOG_VERSION);
		return EXIT_OK;
	}
	if (cfg.action == CLI_CHECK_CONFIG)
		return cli_check_config_main(&cfg);
	if (cfg.action == CLI_SELF_TEST)
		return selftest_main(&cfg);

	/* 2. SIGINT/SIGTERM become readable events on a signalfd, polled by the loop (no handler,
	 *    no global flag). Blocked before anything else so a stop request is never lost. */
	/* A shell starts background jobs with SIGINT ignored, and an ignored signal is discarded
	 * rather than queued: restore the default disposition first (blocked, it never runs). */
	signal(SIGINT, SIG_DFL);
	signal(SIGTERM, SIG_DFL);
	/* Signals that would end the process without its END records: a closed stdout (SIGPIPE,
	 * e.g. `imulogd ... | head -1`), a hang-up of the terminal, a stray SIGUSR1. Ignored: the
	 * recording goes on (write errors on stdout are then plain errors, not fatal). */
	signal(SIGPIPE, SIG_IGN);
	signal(SIGHUP, SIG_IGN);
	signal(SIGUSR1, SIG_IGN);
	sigemptyset(&sigs);
	sigaddset(&sigs, SIGINT);
	sigaddset(&sigs, SIGTERM);
	if (sigprocmask(SIG_BLOCK, &sigs, NULL) < 0)
		die_errno(EXIT_INTERNAL, -errno, "sigprocmask");
	sigfd = signalfd(-1, &sigs, SFD_NONBLOCK | SFD_CLOEXEC);
	if (sigfd < 0)
		die_errno(EXIT_INTERNAL, -errno, "signalfd");

	/* 3. Open the bus. */
	err = i2c_dev_open(&bus, cfg.bus_path);
	if (err < 0) {
		i2c_dev_describe_open_error(err, cfg.bus_path, msg, sizeof(msg));
		die(EXIT_SETUP, "%s", msg);
	}

	/* 4. Probe, reset and configure each chip (datasheet order; see the drivers). */
	memset(desc, 0, sizeof(desc));
	memset(acq, 0, sizeof(acq));
	if (cfg.use_gyro) {
		struct fxas_config gc = { .addr = cfg.gyro_addr, .range_dps = cfg.gyro_range_dps,
					  .odr_hz = cfg.rate_hz };

		err = fxas_probe(&gyro, i2c_dev_xport(&bus), &gc);
		if (err < 0)
			die_chip("FXAS21002C", gc.addr, cfg.bus_path, "probe", err, &gyro.fault);
		if (gyro.engineering_sample)
			log_msg("warning: FXAS21002C at 0x%02X on %s: WHO_AM_I 0x%02X (engineering sample)",
				gc.addr, cfg.bus_path, gyro.who_am_i);
		err = fxas_reset(&gyro);
		if (err < 0)
			die_chip("FXAS21002C", gc.addr, cfg.bus_path, "soft reset", err, &gyro.fault);
		err = fxas_configure(&gyro);
		if (err < 0)
			die_chip("FXAS21002C", gc.addr, cfg.bus_path, "configuration", err, &gyro.fault);
		fxas_get_info(&gyro, &desc[n].info);
		desc[n].i2c_addr = gc.addr;
		acq[n] = (struct acq_sensor){ .id = (uint8_t)n, .chip = "FXAS21002C", .addr = gc.addr,
					      .odr_hz = cfg.rate_hz, .ops = &fxas_sensor_ops,
					      .drv = &gyro };
		n++;
	}
	if (cfg.use_accel) {
		struct mma_config mc = { .addr = cfg.accel_addr, .range_g = cfg.accel_range_g,
					 .odr_hz = cfg.rate_hz };

		err = mma_probe(&accel, i2c_dev_xport(&bus), &mc);
		if (err < 0)
			die_chip("MMA8451Q", mc.addr, cfg.bus_path, "probe", err, &accel.fault);
		err = mma_reset(&accel);
		if (err < 0)
			die_chip("MMA8451Q", mc.addr, cfg.bus_path, "soft reset", err, &accel.fault);
		err = mma_configure(&accel);
		if (err < 0)
			die_chip("MMA8451Q", mc.addr, cfg.bus_path, "configuration", err, &accel.fault);
		mma_get_info(&accel, &desc[n].info);
		desc[n].i2c_addr = mc.addr;
		acq[n] = (struct acq_sensor){ .id = (uint8_t)n, .chip = "MMA8451Q", .addr = mc.addr,
					      .odr_hz = cfg.rate_hz, .ops = &mma_sensor_ops,
					      .drv = &accel };
		n++;
	}
	for (unsigned int i = 0; i < n; i++)
		desc[i].i2c_bus = cfg.bus_num;

	/* 4b. Devices open: real-time scheduling, memory lock, then drop root (sysops.h). */
	if (sysops_apply_sched(&cfg, msg, sizeof(msg)) < 0 ||
	    sysops_drop_privileges(cfg.user, msg, sizeof(msg)) < 0)
		die(EXIT_SETUP, "%s", msg);

	/* 5. Create the recording (never overwrite) and write its header. */
	struct rec_header hdr = { .t0_real_ns = time_real_ns() };

	hdr.t0_mono_ns = time_mono_ns(); /* read immediately after t0_real (format.md §1) */
	hdr.hostname = NULL;
	hdr.daemon_version = "imulogd " IMULOG_VERSION;
	hdr.n_sensors = n;
	hdr.sensors = desc;
	rec = NULL;
	for (unsigned int attempt = 0; !rec && attempt < OUT_ATTEMPTS; attempt++) {
		bool is_dir;

		err = outpath_resolve(cfg.out, hdr.t0_real_ns, attempt, path, sizeof(path), &is_dir);
		if (err == -ENOTDIR)
			die(EXIT_OUTPUT, "output directory %s does not exist (create it first: "
			    "'make install' creates /var/lib/imulog)", cfg.out);
		if (err == -ENOENT)
			die(EXIT_OUTPUT, "the folder of output file %s does not exist", cfg.out);
		if (err < 0)
			die_errno(EXIT_OUTPUT, err, "cannot create output file in %s", cfg.out);
		rec = rec_open(path, &hdr, NULL, &err);
		if (!rec && !(err == -EEXIST && is_dir)) { /* directory mode: take the next name */
			if (err == -EEXIST)
				die(EXIT_OUTPUT, "output file %s already exists (refusing to overwrite it)",
				    path);
			die_errno(EXIT_OUTPUT, err, "cannot create output file %s", path);
		}
	}
	if (!rec)
		die(EXIT_OUTPUT, "%u recordings already started in %s in the same second", OUT_ATTEMPTS,
		    cfg.out);
	printf("recording to %s\n", path);
	fflush(stdout);

	/* 6. Record until the duration, a signal, or a fatal error. */
	ap = (struct acq_params){ .mode = cfg.mode, .rate_hz = cfg.rate_hz,
				  .duration_ns = cfg.duration_ns, .sigfd = sigfd, .rec = rec,
				  .bus_path = cfg.bus_path, .quiet = cfg.quiet, .sensors = acq,
				  .n_sensors = n };
	if (!cfg.quiet)
		log_msg("%s mode, %g Hz, %u sensor%s (libgpiod %s)%s", acq_mode_name(cfg.mode),
			cfg.rate_hz, n, n == 1 ? "" : "s", gpio_lib_version(),
			cfg.duration_ns ? "" : "; stop with Ctrl-C or SIGTERM");
	rerr = acq_run(&ap, &out);

	/* 7. Close: flush, END records, fsync, close (after a write error: just close). */
	for (unsigned int i = 0; i < n; i++)
		ends[i] = (struct rec_end){ .recorded = acq[i].cnt.recorded, .lost = acq[i].cnt.lost,
					    .read_errors = acq[i].cnt.read_errors,
					    .retries = acq[i].cnt.retries };
	err = rec_close(rec, ends, out.stop_reason, time_mono_ns());
	if (!rerr)
		rerr = err;

	/* 8. Leave the chips in Standby (best effort) and release the bus. */
	if (cfg.use_gyro)
		(void)fxas_standby(&gyro);
	if (cfg.use_accel)
		(void)mma_standby(&accel);
	i2c_dev_close(&bus);
	close(sigfd);

	if (rerr < 0) {
		log_msg("write to %s failed: %s; recording stopped (the file keeps what was written)",
			path, strerror(-rerr));
		return EXIT_IO;
	}
	if (!cfg.quiet)
		for (unsigned int i = 0; i < n; i++)
			log_msg("%s: recorded %u, lost %u, read errors %u, retries %u", acq[i].chip,
				acq[i].cnt.recorded, acq[i].cnt.lost, acq[i].cnt.read_errors,
				acq[i].cnt.retries);
	if (out.chip_err)
		return EXIT_SETUP;
	return EXIT_OK;
}
