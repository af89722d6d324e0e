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
#include "acq_fifo.h"
#include "chips.h"
#include "gpio.h"
#include "i2c_dev.h"
#include "log.h"
#include "outpath.h"
#include "recorder.h"
#include "rotate.h"
#include "selftest.h"
#include "serial_sink.h"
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

/* The INT line of one chip, opened before privileges are dropped; NULL when not wired. */
static struct gpio_line *open_int_line(const struct cli_int_line *spec, bool active_high,
				       const char *chip)
{
	struct gpio_line *line;
	char msg[256];
	int err;

	if (!spec->wired)
		return NULL;
	err = gpio_line_open(spec->chip, spec->line, active_high, "imulogd", &line, msg, sizeof(msg));
	if (err < 0)
		die(EXIT_SETUP, "%s INT line: %s", chip, msg);
	return line;
}

/* Time of a 7-byte frame read on this bus, ns: from the best of three 1-byte reads (39 bus
 * clocks) scaled to the frame's 93 (docs/imulogd.md, "Timestamp bounds"). */
static int64_t frame_read_ns(const struct xport *xp, uint8_t addr, uint8_t reg /* harmless to read */)
{
	int64_t best = INT64_MAX;

	for (int i = 0; i < 3; i++) {
		uint8_t v;
		int64_t t0 = time_mono_ns();

		if (xport_read_reg(xp, addr, reg, &v) == 0 && time_mono_ns() - t0 < best)
			best = time_mono_ns() - t0;
	}
	return best == INT64_MAX ? 0 : best * 93 / 39;
}

/* The serial stream's tty (serial_sink.h), opened with the other devices; NULL without
 * --serial. Its queue holds SERIAL_QUEUE_SECONDS of the line rate, at least the minimum. */
static struct serial_sink *open_serial(const struct cli_config *cfg)
{
	size_t queue = (size_t)cfg->baud / 10u * SERIAL_QUEUE_SECONDS;
	struct serial_sink *sink;
	int err;

	if (!cfg->serial_path[0])
		return NULL;
	err = serial_sink_open(cfg->serial_path, cfg->baud,
			       queue > SERIAL_QUEUE_MIN_BYTES ? queue : SERIAL_QUEUE_MIN_BYTES, &sink);
	if (err == -ENOTTY)
		die(EXIT_OUTPUT, "serial port %s is not a terminal", cfg->serial_path);
	if (err < 0)
		die_errno(EXIT_OUTPUT, err, "cannot open serial port %s", cfg->serial_path);
	return sink;
}

/* The stream's summary at the end (not quiet), or its failure (always). */
static void serial_summary(const struct cli_config *cfg, const struct serial_sink_stats *st)
{
	if (st->link_err)
		log_msg("serial %s failed: %s; the stream ended there (%u frames not sent)",
			cfg->serial_path, strerror(-st->link_err), st->dropped);
	else if (!cfg->quiet)
		log_msg("serial %s: sent %u frames (%llu bytes), dropped %u", cfg->serial_path,
			st->sent, (unsigned long long)st->bytes_sent, st->dropped);
}

static uint64_t random_id(void)
{
	uint64_t id;
	int err = rotate_file_id(&id);

	if (err < 0)
		die_errno(EXIT_INTERNAL, err, "getrandom");
	return id;
}

int main(int argc, char **argv)
{
	struct cli_config cfg;
	char msg[512], path[PATH_MAX];
	struct i2c_dev bus;
	struct chip chips[ACQ_MAX_SENSORS];
	struct rec_sensor desc[ACQ_MAX_SENSORS];
	struct acq_sensor acq[ACQ_MAX_SENSORS];
	struct rec_end ends[ACQ_MAX_SENSORS];
	struct acq_params ap;
	struct acq_outcome out;
	struct rec *rec;
	struct serial_sink *sink;
	struct serial_sink_stats sst;
	sigset_t sigs;
	unsigned int n = 0, wm;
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

	/* 2. SIGINT/SIGTERM/SIGHUP become readable events on a signalfd, polled by the loop (no handler,
	 *    no global flag). Blocked before anything else so a stop request is never lost. */
	/* A shell starts background jobs with SIGINT ignored, and an ignored signal is discarded
	 * rather than queued: restore the default disposition first (blocked, it never runs). */
	signal(SIGINT, SIG_DFL);
	signal(SIGTERM, SIG_DFL);
	/* Signals that would end the process without its END records: a closed stdout (SIGPIPE,
	 * e.g. `imulogd ... | head -1`), a hang-up of the terminal, a stray SIGUSR1. Ignored: the
	 * recording goes on (write errors on stdout are then plain errors, not fatal). */
	signal(SIGPIPE, SIG_IGN);
	signal(SIGUSR1, SIG_IGN);
	/* SIGHUP asks for a new segment (rotate.h; systemd's ExecReload). */
	signal(SIGHUP, SIG_DFL);
	sigemptyset(&sigs);
	sigaddset(&sigs, SIGINT);
	sigaddset(&sigs, SIGTERM);
	sigaddset(&sigs, SIGHUP);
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

	/* 3b. The serial stream's tty, if any (a device: opened before privileges are dropped). */
	sink = open_serial(&cfg);

	/* 4. Probe, reset and configure each chip (datasheet order; see the drivers), with the
	 *    FIFO and interrupts the mode needs; open their INT lines. */
	wm = cfg.fifo_watermark ? cfg.fifo_watermark : acq_fifo_default_watermark(cfg.rate_hz);
	memset(desc, 0, sizeof(desc));
	memset(acq, 0, sizeof(acq));
	for (unsigned int k = 0; k < 2; k++) {
		const bool gyro = k == 0;
		const struct cli_int_line *irq = gyro ? &cfg.gyro_int : &cfg.accel_int;
		struct chip *c = &chips[n];
		const char *step, *warning;

		if (gyro ? !cfg.use_gyro : !cfg.use_accel)
			continue;
		*c = (struct chip){ .drv = gyro ? &chip_driver_fxas21002c : &chip_driver_mma8451q };
		if (cfg.mode == ACQ_MODE_DRDY && !irq->wired)
			die(EXIT_USAGE, "--mode drdy needs the %s's data-ready line: --%s-int CHIP:LINE",
			    c->drv->name, gyro ? "gyro" : "accel");
		c->cfg = (struct chip_config){
			.addr = gyro ? cfg.gyro_addr : cfg.accel_addr,
			.range = gyro ? cfg.gyro_range_dps : cfg.accel_range_g,
			.odr_hz = cfg.rate_hz,
			.acq = { .fifo_watermark = cfg.mode == ACQ_MODE_FIFO ? (uint8_t)wm : 0,
				 .int_drdy = cfg.mode == ACQ_MODE_DRDY,
				 .int_fifo = cfg.mode == ACQ_MODE_FIFO && irq->wired,
				 .int_pin = (uint8_t)(irq->pin ? irq->pin : 1),
				 .int_active_high = cfg.int_active_high },
		};
		if (cfg.mode != ACQ_MODE_TIMER)
			acq[n].irq = open_int_line(irq, cfg.int_active_high, c->drv->name);
		err = chip_bring_up(c, i2c_dev_xport(&bus), &step);
		if (err < 0)
			die_chip(c->drv->name, c->cfg.addr, cfg.bus_path, step, err, chip_fault(c));
		warning = c->drv->probe_warning(chip_state(c));
		if (warning)
			log_msg("warning: %s at 0x%02X on %s: %s", c->drv->name, c->cfg.addr,
				cfg.bus_path, warning);
		chip_get_info(c, &desc[n].info);
		desc[n].i2c_addr = c->cfg.addr;
		desc[n].i2c_bus = cfg.bus_num;
		acq_describe(cfg.mode, cfg.rate_hz, c->cfg.acq.fifo_watermark, acq[n].irq != NULL,
			     frame_read_ns(i2c_dev_xport(&bus), c->cfg.addr, 0x0D), &desc[n]);
		acq[n].a = (struct acct){ .id = (uint8_t)n, .chip = c->drv->name, .addr = c->cfg.addr,
					  .bus_path = cfg.bus_path, .odr_hz = cfg.rate_hz };
		acq[n].chip = c;
		acq[n].xp = i2c_dev_xport(&bus);
		n++;
	}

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
	hdr.file_id = random_id();
	hdr.recording_id = hdr.file_id;
	hdr.segment_index = 0;
	struct rec_opts ropts = { .fsync_interval_ns = cfg.fsync_interval_ns, .sink = sink };

	rec = NULL;
	if (cfg.serial_only) { /* the stream instead of a file: the blocks go to /dev/null */
		int nfd = open("/dev/null", O_WRONLY | O_CLOEXEC);

		snprintf(path, sizeof(path), "%s", "/dev/null");
		if (nfd < 0)
			die_errno(EXIT_INTERNAL, -errno, "/dev/null");
		rec = rec_open_fd(nfd, path, &hdr, &ropts, &err);
		if (!rec)
			die_errno(EXIT_INTERNAL, err, "cannot start the stream");
	}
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
		rec = rec_open(path, &hdr, &ropts, &err);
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
	if (cfg.serial_only)
		printf("streaming to %s (no file)\n", cfg.serial_path);
	else
		printf("recording to %s\n", path);
	fflush(stdout);
	if (sink && !cfg.quiet && !cfg.serial_only)
		log_msg("streaming to %s at %u baud", cfg.serial_path, cfg.baud);
	struct rotate rot;

	if (rotate_init(&rot, path, cfg.rotate_bytes, cfg.rotate_interval_ns, time_mono_ns()) < 0)
		die(EXIT_OUTPUT, "output path %s is too long to name its segments", path);

	/* 6. Record until the duration, a signal, or a fatal error. */
	ap = (struct acq_params){ .mode = cfg.mode, .rate_hz = cfg.rate_hz, .fifo_watermark = wm,
				  .duration_ns = cfg.duration_ns,
				  .status_interval_ns = cfg.status_interval_ns, .sigfd = sigfd,
				  .rec = rec, .rot = cfg.serial_only ? NULL : &rot,
				  .sink = sink, .bus_path = cfg.bus_path,
				  .quiet = cfg.quiet,
				  .sensors = acq, .n_sensors = n };
	if (!cfg.quiet) {
		char how[64] = "";

		if (cfg.mode == ACQ_MODE_FIFO)
			snprintf(how, sizeof(how), ", watermark %u%s", wm,
				 acq[0].irq ? "" : " (drained on a timer)");
		log_msg("%s mode, %g Hz%s, %u sensor%s (libgpiod %s)%s", acq_mode_name(cfg.mode),
			cfg.rate_hz, how, n, n == 1 ? "" : "s", gpio_lib_version(),
			cfg.duration_ns ? "" : "; stop with Ctrl-C or SIGTERM");
	}
	rerr = acq_run(&ap, &out);

	/* 7. Close: flush, END records, fsync, close (after a write error: just close). */
	acq_ends(&ap, ends);
	err = rec_close(rec, ends, out.stop_reason, time_mono_ns());
	if (!rerr)
		rerr = err;
	if (sink) { /* after the END block: what is queued goes out while the link takes it */
		serial_sink_close(sink, SERIAL_CLOSE_WAIT_MS, &sst);
		serial_summary(&cfg, &sst);
	}

	/* 8. Leave the chips in Standby (best effort) and release the bus. */
	for (unsigned int i = 0; i < n; i++) {
		(void)chip_standby(&chips[i]);
		gpio_line_close(acq[i].irq);
	}
	i2c_dev_close(&bus);
	close(sigfd);

	if (rerr < 0) {
		log_msg("write to %s failed: %s; recording stopped (the file keeps what was written)",
			rot.current, strerror(-rerr));
		return EXIT_IO;
	}
	for (unsigned int i = 0; i < n && !cfg.quiet; i++) {
		const struct acct_counters *c = &acq[i].a.cnt;

		log_msg("%s: recorded %u, lost %u (overflow %u, overwrite %u, read errors %u, reset %u, "
			"unplug %u, stall %u, backlog %u; %u estimated), transfer errors %u, retries %u, "
			"re-initialisations %u", acq[i].a.chip, c->recorded, c->lost,
			c->lost_by_reason[REC_GAP_FIFO_OVERFLOW], c->lost_by_reason[REC_GAP_OVERWRITE],
			c->lost_by_reason[REC_GAP_READ_ERROR], c->lost_by_reason[REC_GAP_CHIP_RESET],
			c->lost_by_reason[REC_GAP_UNPLUG], c->lost_by_reason[REC_GAP_HOST_STALL],
			c->lost_by_reason[REC_GAP_WRITER_BACKLOG], c->lost_estimated, c->read_errors,
			c->retries, c->recoveries);
	}
	if (out.chip_err)
		return EXIT_SETUP;
	if (out.silent) {
		log_msg("a sensor went silent during the recording (see the warnings above)");
		return EXIT_SETUP;
	}
	return EXIT_OK;
}
