/* acq.h - acquisition: the mode-independent sensor bookkeeping and the mode dispatcher.
 *
 * The mode is a runtime enum. Only ACQ_MODE_TIMER (acq_timer.c: absolute-deadline polling at
 * 2 x ODR) exists now; a data-ready / FIFO-watermark mode (libgpiod, behind its own file) plugs in
 * as another case of acq_run() and reuses acq_sensor_* below.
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

#include "log.h"
#include "recorder.h"
#include "sensor.h"

enum acq_mode {
	ACQ_MODE_TIMER = 0, /* poll STATUS+XYZ at 2 x ODR, keep frames with ZYXDR */
	ACQ_MODE_DRDY = 1,  /* one read per data-ready edge (libgpiod), stamped with the edge time */
	ACQ_MODE_FIFO = 2,  /* the chip FIFO drained in bursts at a watermark (edge or timer) */
};

struct acq_counters {
	uint32_t recorded;    /* SAMPLE records written */
	uint32_t lost;        /* sum of GAP counts */
	uint32_t read_errors; /* failed transfers (a failed retry counts again) */
	uint32_t retries;     /* reads that succeeded only after a retry */
};

struct acq_sensor {
	/* Set by the caller. */
	uint8_t id;                    /* sensor_id in the recording */
	const char *chip;              /* for messages: "FXAS21002C" */
	uint8_t addr;
	double odr_hz;
	const struct sensor_ops *ops;
	void *drv;

	/* Results. */
	struct acq_counters cnt;
	int fatal_err;                 /* non-transfer errno that stopped the run, or 0 */

	/* Loop state (acq_sensor_start initialises it). */
	uint32_t next_seq;
	bool have_sample;
	int64_t last_sample_ns;        /* or acquisition start while !have_sample */
	bool failing;                  /* reads failed since the last good frame */
	int64_t next_temp_ns;
	struct ratelimit rl_log;
	struct ratelimit rl_event;
};

struct acq_params {
	enum acq_mode mode;
	double rate_hz;        /* nominal ODR of every sensor */
	int64_t duration_ns;   /* 0: until a signal */
	int sigfd;             /* non-blocking signalfd for SIGINT/SIGTERM */
	struct rec *rec;
	const char *bus_path;  /* for messages */
	bool quiet;
	struct acq_sensor *sensors;
	unsigned int n_sensors;
};

struct acq_outcome {
	uint16_t stop_reason;  /* enum rec_stop_reason */
	int chip_err;
	int64_t t_start_ns;
	int64_t t_stop_ns;
};

const char *acq_mode_name(enum acq_mode mode);
/* 0, -EINVAL for an unknown name, -ENOSYS for a known mode not built in. */
int acq_mode_parse(const char *name, enum acq_mode *mode);

int acq_run(const struct acq_params *p, struct acq_outcome *out);

/* ---- shared by the mode implementations ---- */

void acq_sensor_start(struct acq_sensor *s, int64_t t_start_ns);

/* Samples lost between two observations dt_ns apart at the nominal ODR: round(dt·ODR) − 1,
 * at least 1. */
uint32_t acq_estimate_lost(int64_t dt_ns, double odr_hz);

/* Account one successful read of frame f at time t (midpoint of the transfer): keep it if ZYXDR,
 * write a GAP first if ZYXOW or after a read-error outage, then the SAMPLE. extra_flags adds
 * REC_SAMPLE_RETRIED. Returns the recorder's result. */
int acq_sensor_frame(struct rec *r, struct acq_sensor *s, const struct imu_frame *f, int64_t t_ns,
		     uint16_t extra_flags);

/* Account a read that failed even after its retry (err is negative): log and EVENT under a rate
 * limit, mark the sensor failing. Returns the recorder's result. */
int acq_sensor_read_failed(struct rec *r, struct acq_sensor *s, const char *bus_path, int err,
			   int64_t t_ns);

/* Poll the non-blocking signalfd: 1 and *stop_reason (REC_STOP_SIGINT/SIGTERM) if a signal
 * arrived, 0 if none, or a negative errno. */
int acq_check_signal(int sigfd, uint16_t *stop_reason);

#endif
