/* recorder.h - writer of the imulog recording format v1.0 (docs/format.md).
 *
 * The handle is opaque. Records are queued in one pending block per record type and written as
 * blocks (one write() each) by the flush rules of format.md §4:
 *   - the SAMPLE block is flushed when it holds 4096 records or 0.5 s after its first record, and
 *     every other pending block is flushed at the same moment, in the order EVENT, GAP, SAMPLE, TEMP
 *     (so GAP comes before SAMPLE); a non-SAMPLE block that fills up, or whose first record is
 *     0.5 s old, triggers the same flush;
 *   - fsync at most once per second (rec_tick) and at close.
 *
 * Error rule: int calls return 0 on success or a negative errno (from write(2), fsync(2), ...).
 * The first write error is sticky: later calls return it and write nothing more, so the file
 * holds every block completed before the failure. rec_open*() return NULL and store the negative
 * errno in *err.
 */
#ifndef IMULOG_RECORDER_H
#define IMULOG_RECORDER_H

#include <stdint.h>

#include "sensor.h"

#define REC_VERSION_MAJOR 1
#define REC_VERSION_MINOR 0
#define REC_HEADER_FIXED_LEN 144
#define REC_SENSOR_DESC_LEN 128
#define REC_BLOCK_HEADER_LEN 32
#define REC_MAX_SENSORS 16
#define REC_SAMPLE_BLOCK_MAX 4096
#define REC_FLUSH_INTERVAL_NS 500000000LL
#define REC_FSYNC_INTERVAL_NS 1000000000LL

enum rec_type {
	REC_TYPE_SAMPLE = 1,
	REC_TYPE_GAP = 2,
	REC_TYPE_TEMP = 3,
	REC_TYPE_END = 4,
	REC_TYPE_EVENT = 5,
};

enum rec_len {
	REC_LEN_SAMPLE = 24,
	REC_LEN_GAP = 32,
	REC_LEN_TEMP = 16,
	REC_LEN_END = 32,
	REC_LEN_EVENT = 64,
};

/* SAMPLE flags */
#define REC_SAMPLE_OVERWRITE        0x0001
#define REC_SAMPLE_RETRIED          0x0002
#define REC_SAMPLE_TS_RECONSTRUCTED 0x0004

enum rec_gap_reason {
	REC_GAP_OVERWRITE = 1,
	REC_GAP_READ_ERROR = 2,
	REC_GAP_FIFO_OVERFLOW = 3,
	REC_GAP_CHIP_RESET = 4,
	REC_GAP_WRITER_BACKLOG = 5,
	REC_GAP_HOST_STALL = 6,
};

enum rec_stop_reason {
	REC_STOP_DURATION = 0,
	REC_STOP_SIGINT = 1,
	REC_STOP_SIGTERM = 2,
	REC_STOP_IO_ERROR = 3,
	REC_STOP_CHIP_ERROR = 4,
};

enum rec_event_code {
	REC_EVENT_START = 1,
	REC_EVENT_STOP = 2,
	REC_EVENT_READ_ERROR = 3,
	REC_EVENT_CHIP_REINIT = 4,
	REC_EVENT_WRITE_ERROR = 5,
};

#define REC_SENSOR_NONE 0xFF
#define REC_BUS_UNKNOWN 0xFFFF

/* One sensor descriptor; its sensor_id is its index in rec_header.sensors. */
struct rec_sensor {
	struct sensor_info info;
	uint16_t i2c_bus;   /* N of /dev/i2c-N, or REC_BUS_UNKNOWN */
	uint8_t i2c_addr;
};

struct rec_header {
	int64_t t0_real_ns;
	int64_t t0_mono_ns;
	const char *hostname;       /* NULL: gethostname() */
	const char *daemon_version; /* "imulogd 0.1.0" */
	unsigned int n_sensors;     /* 1..16 */
	const struct rec_sensor *sensors;
};

/* Per-sensor totals for the END record. */
struct rec_end {
	uint32_t recorded;
	uint32_t lost;
	uint32_t read_errors;
	uint32_t retries;
};

struct rec;

/* Create path (O_EXCL: never overwrites; -EEXIST if it exists) and write the header. */
struct rec *rec_open(const char *path, const struct rec_header *h, int *err);
/* Same on an open, writable fd, which the recorder owns from now on (closed on failure too);
 * path is used only for messages. */
struct rec *rec_open_fd(int fd, const char *path, const struct rec_header *h, int *err);

int rec_sample(struct rec *r, uint8_t sensor_id, uint32_t seq, int64_t t_mono_ns,
	       const int16_t raw[3], uint16_t flags);
int rec_gap(struct rec *r, uint8_t sensor_id, uint32_t count, int64_t t_start_ns, int64_t t_end_ns,
	    uint32_t seq_first, uint16_t reason);
int rec_temp(struct rec *r, uint8_t sensor_id, int16_t raw, int64_t t_mono_ns);
/* text is truncated to 48 bytes. */
int rec_event(struct rec *r, uint8_t sensor_id, uint16_t code, int64_t t_mono_ns, const char *text);

/* Apply the time-based rules at now_ns: flush pending blocks whose first record is 0.5 s old,
 * fsync if something was written and the last fsync is 1 s old. Call it every loop iteration. */
int rec_tick(struct rec *r, int64_t now_ns);
/* Flush every pending block now. */
int rec_flush(struct rec *r);

/* Clean close: flush, one END block (ends[i] for sensor i, n = number of sensors), fsync, close.
 * After an earlier write error it only closes the file and returns that error. Always frees r. */
int rec_close(struct rec *r, const struct rec_end *ends, uint16_t stop_reason, int64_t now_ns);

const char *rec_path(const struct rec *r);
/* 0, or the sticky negative errno of the first failed write. */
int rec_error(const struct rec *r);
/* Blocks written so far. */
uint32_t rec_blocks_written(const struct rec *r);

#endif
