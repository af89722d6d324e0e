/* acq.h - acquisition: the modes, registered in a table {name, run} as chrony registers its
 * refclock drivers, and the loop head and tail they share.
 *
 * Levels: acct.[ch] numbers samples and gaps for one sensor (no chip knowledge); each mode
 * (acq_timer.c, acq_drdy.c, acq_fifo.c) reads the chips its way and tells the accounting what
 * it found; acq_recover.c brings back a chip that reset or was unplugged; this file owns what
 * every mode does around that: the START event, and after every wake-up the loop tail (fatal
 * chip errors, the silence check, the recorder's time rules, the status line, signals, the
 * duration), and the STOP event with the stop reason's name.
 *
 * Error rule: int calls return 0 or a negative errno. acq_run() returns 0 after a clean stop and
 * the recorder's negative errno if a write failed; a fatal chip error is reported in
 * acq_outcome.chip_err with stop_reason REC_STOP_CHIP_ERROR (return value 0 unless the recorder
 * also failed).
 */
#ifndef IMULOG_ACQ_H
#define IMULOG_ACQ_H

#include <stdbool.h>
#include <stdint.h>

#include "acct.h"
#include "chips.h"
#include "gpio.h"
#include "recorder.h"
#include "rotate.h"

enum acq_mode {
	ACQ_MODE_TIMER = 0, /* poll STATUS+XYZ at 2 x ODR, keep frames with ZYXDR */
	ACQ_MODE_DRDY = 1,  /* one read per data-ready edge (libgpiod), stamped with the edge time */
	ACQ_MODE_FIFO = 2,  /* the chip FIFO drained in bursts at a watermark (edge or timer) */
};

#define ACQ_MAX_SENSORS 2

struct acq_sensor {
	struct acct a;             /* accounting; id, chip, addr, bus_path, odr_hz set by the caller */
	struct chip *chip;         /* driver and state: reads and recovery */
	const struct xport *xp;
	struct gpio_line *irq;     /* the chip's INT line, or NULL */
	int fatal_err;             /* non-transfer errno that stopped the run, or 0 */
	int64_t next_temp_ns;      /* next TEMP read (acq_poll_temp) */
	/* Recovery (acq_recover.c). */
	bool lost;                 /* not answering: re-probed every ACQ_PROBE_INTERVAL_NS */
	bool suspect;              /* the mode saw no data where data was due: check the chip */
	int64_t suspect_ns;
	int64_t next_probe_ns;
	int64_t probe_interval_ns; /* set by the mode (0: ACQ_PROBE_INTERVAL_NS) */
	int64_t last_ok_ns;        /* last successful transfer */
	int64_t first_fail_ns;     /* first failed transfer after last_ok_ns */
	int64_t last_data_ns;      /* last read that returned data (set by the mode) */
	unsigned int consecutive_failures;
	uint16_t episode_reason;   /* REC_GAP_CHIP_RESET or REC_GAP_UNPLUG after ACQ_CHIP_REINIT */
	int64_t episode_lo_ns, episode_hi_ns; /* the chip stopped producing between these */
};

struct acq_params {
	enum acq_mode mode;
	double rate_hz;            /* nominal ODR of every sensor */
	unsigned int fifo_watermark; /* fifo mode: samples per drain */
	int64_t duration_ns;       /* 0: until a signal */
	int64_t status_interval_ns; /* 0: no status line */
	int sigfd;                 /* non-blocking signalfd for SIGINT/SIGTERM (stop), SIGHUP (rotate) */
	struct rec *rec;
	struct rotate *rot;        /* segment rules, or NULL: one file */
	struct serial_sink *sink;  /* the serial stream (its counters in the status line), or NULL */
	const char *bus_path;      /* for messages */
	bool quiet;
	struct acq_sensor *sensors;
	unsigned int n_sensors;
};

struct acq_outcome {
	uint16_t stop_reason;      /* enum rec_stop_reason */
	int chip_err;
	int64_t t_start_ns;
	int64_t t_stop_ns;
	bool silent;               /* a sensor went silent at some point */
};

const char *acq_mode_name(enum acq_mode mode);
/* 0, -EINVAL for an unknown name, -ENOSYS for a known mode not built in. */
int acq_mode_parse(const char *name, enum acq_mode *mode);

int acq_run(const struct acq_params *p, struct acq_outcome *out);

/* The descriptor facts of a sensor in this mode (format 1.1): acq_mode, fifo_watermark,
 * int_wired, poll_period_ns and the stated timestamp-error bound; frame_read_ns is the measured
 * time of a 7-byte read on the bus. */
void acq_describe(enum acq_mode mode, double rate_hz, unsigned int fifo_watermark, bool irq,
		  int64_t frame_read_ns, struct rec_sensor *d);

/* ---- shared by the mode implementations ---- */

/* The loop's own state. */
struct acq_loop {
	const struct acq_params *p;
	struct acq_outcome *out;
	int64_t start_ns;
	int64_t next_status_ns;
	bool stop;
};

/* Acquisition starts now: the accounting of every sensor, the START event (text: the mode's
 * description). Returns the recorder's result. */
int acq_begin(struct acq_loop *l, const struct acq_params *p, struct acq_outcome *out,
	      const char *text);
/* After every wake-up: fatal chip errors, silence, rec_tick, the status line, signals, the
 * duration. Sets l->stop when the run ends; returns the recorder's result. */
int acq_tail(struct acq_loop *l, int64_t now_ns);
/* The run ended (err: the loop's recorder error or 0): the STOP event; acq_run's result. */
int acq_end(struct acq_loop *l, int err);
/* The deadline the loop must wake by even without data (duration, status line), INT64_MAX if
 * none. */
int64_t acq_deadline(const struct acq_loop *l);

/* TEMP once per second for a chip that has it (format.md §3.3); transfer errors are counted. */
int acq_poll_temp(struct acq_loop *l, struct acq_sensor *s, int64_t now_ns);

/* A chip that delivered data every sample period until episode_lo_ns and then reset (no data,
 * registers at their defaults) stopped within one period of it, however late the mode noticed
 * (episode_hi_ns: when it checked): narrow a CHIP_RESET episode to that period. For the modes
 * that see every sample (timer, drdy); an unplug's episode ends at the first failed transfer. */
void acq_episode_clip_reset(struct acq_sensor *s, double period_ns);
/* Estimated samples the chip produced after seq next_seq − 1 until it stopped in the episode
 * (lo..hi; the midpoint), at the nominal ODR from last_sample_ns; at least 0. */
uint32_t acq_episode_estimate(const struct acq_sensor *s);

/* After POLLIN on the sensor's INT line: up to max edge times (gpio_line_read). A kernel whose
 * event times are not CLOCK_MONOTONIC (Linux < 5.7) is logged and becomes the sensor's fatal
 * error (0 edges returned); other errors pass up unchanged. */
int acq_read_edges(struct acq_sensor *s, int64_t *t_ns, unsigned int max, int64_t now_ns);

/* At the end of a run, for a mode without a clock model: a chip still lost gets its CHIP_LOST
 * EVENT and its episode GAP estimated at the nominal ODR (acq_episode_estimate). */
int acq_finish_lost(struct acq_loop *l, int err);

/* Poll the non-blocking signalfd: 1 and *stop_reason (REC_STOP_SIGINT/SIGTERM) if a signal
 * arrived, 0 if none, or a negative errno. */
/* The next pending signal: 0 if none, else its number; SIGINT/SIGTERM also set *stop_reason. */
int acq_check_signal(int sigfd, uint16_t *stop_reason);
/* The per-sensor totals so far, for END records (n = p->n_sensors entries). */
void acq_ends(const struct acq_params *p, struct rec_end *ends);

/* One transfer (fn calls one driver op) with one immediate retry on a transfer error. *t0, *t1:
 * CLOCK_MONOTONIC around the attempt that succeeded (or the last one). Returns 0 (*retried says
 * whether the retry was needed; acct is told), the transfer errno when the retry failed too
 * (both failures counted and reported through acct), or a non-transfer errno (then stored in
 * s->fatal_err). The recorder's error, if reporting failed, goes to *rec_err. */
typedef int (*acq_xfer_fn)(struct acq_sensor *s, void *arg);
int acq_xfer(struct acq_loop *l, struct acq_sensor *s, acq_xfer_fn fn, void *arg, int64_t *t0,
	     int64_t *t1, bool *retried, int *rec_err);

#endif
