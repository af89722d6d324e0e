/* recorder.h - writer of the imulog recording format v1.1 (docs/format.md).
 *
 * The handle is opaque. Records are queued in one pending block per record type and completed as
 * blocks by the flush rules of format.md §4:
 *   - every pending block is completed at each fsync tick (rec_tick, once per fsync interval,
 *     default 1 s), when one of them fills up (SAMPLE: 4096 records), and when the first record
 *     of one is REC_FLUSH_INTERVAL_NS (1 s) old (for fsync intervals above 1 s); always all of
 *     them, in the order EVENT, GAP, DRAIN, SAMPLE, TEMP (so GAP and DRAIN come before SAMPLE);
 *   - the blocks of a tick and its fsync are one hand-over to the writer thread (one wake-up,
 *     one writev), and fsync happens at most once per fsync interval and at close.
 *
 * Writer thread (default): completed blocks go to a bounded queue that one writer thread drains
 * with write()/fsync(), so storage never blocks the caller. The thread never reads a clock (the
 * fsync interval is measured in rec_tick, in the caller's thread) and waits on a condition
 * variable without timeout. When the queue cannot take a flush, the record that needed it is
 * refused with -ENOBUFS (nothing queued, not sticky: the caller accounts the loss as a
 * WRITER_BACKLOG gap and goes on). With rec_opts.no_thread every write happens in the caller's
 * thread, synchronously.
 *
 * Error rule: int calls return 0 on success or a negative errno (from write(2), fsync(2), ...).
 * The first write error is sticky: the next rec_* call (rec_tick, rec_close, ...) returns it and
 * nothing more is written, so the file holds every block completed before the failure.
 * rec_open*() return NULL and store the negative errno in *err.
 */
#ifndef IMULOG_RECORDER_H
#define IMULOG_RECORDER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sensor.h"

#define REC_VERSION_MAJOR 1
#define REC_VERSION_MINOR 1
#define REC_HEADER_FIXED_LEN 144
#define REC_SENSOR_DESC_LEN 152   /* 128 in 1.0; 1.1 appends 24 bytes (format.md §1.1) */
#define REC_HEADER_EXT_LEN 24     /* the 1.1 header extension after the descriptors (§1.2) */
#define REC_BLOCK_HEADER_LEN 32
#define REC_MAX_SENSORS 16
#define REC_SAMPLE_BLOCK_MAX 4096
#define REC_FLUSH_INTERVAL_NS 1000000000LL
#define REC_FSYNC_INTERVAL_NS 1000000000LL
#define REC_QUEUE_BYTES (16u << 20)  /* default writer-thread queue */

enum rec_type {
	REC_TYPE_SAMPLE = 1,
	REC_TYPE_GAP = 2,
	REC_TYPE_TEMP = 3,
	REC_TYPE_END = 4,
	REC_TYPE_EVENT = 5,
	REC_TYPE_DRAIN = 6,
};

enum rec_len {
	REC_LEN_SAMPLE = 24,
	REC_LEN_GAP = 32,
	REC_LEN_TEMP = 16,
	REC_LEN_END = 32,
	REC_LEN_EVENT = 64,
	REC_LEN_DRAIN = 40,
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
	REC_GAP_UNPLUG = 7,
};

/* GAP flags (1.1) */
#define REC_GAP_ESTIMATED 0x0001  /* count estimated from elapsed time, not an exact chip count */

/* DRAIN flags */
#define REC_DRAIN_OVERFLOW 0x01   /* F_OVF was set */
#define REC_DRAIN_EDGE     0x02   /* t_edge_ns is a watermark/data-ready edge time */

enum rec_stop_reason {
	REC_STOP_DURATION = 0,
	REC_STOP_SIGINT = 1,
	REC_STOP_SIGTERM = 2,
	REC_STOP_IO_ERROR = 3,
	REC_STOP_CHIP_ERROR = 4,
	REC_STOP_ROTATED = 5,
};

enum rec_event_code {
	REC_EVENT_START = 1,
	REC_EVENT_STOP = 2,
	REC_EVENT_READ_ERROR = 3,
	REC_EVENT_CHIP_REINIT = 4,
	REC_EVENT_WRITE_ERROR = 5,
	REC_EVENT_CHIP_LOST = 6,
	REC_EVENT_ROTATE = 7,
	REC_EVENT_STATUS = 8,
	REC_EVENT_STREAM_DROP = 9, /* the serial stream dropped frames (text: how many so far) */
};

enum rec_acq_mode { REC_ACQ_UNKNOWN = 0, REC_ACQ_TIMER = 1, REC_ACQ_DRDY = 2, REC_ACQ_FIFO = 3 };

#define REC_SENSOR_NONE 0xFF
#define REC_BUS_UNKNOWN 0xFFFF

/* One sensor descriptor; its sensor_id is its index in rec_header.sensors. */
struct rec_sensor {
	struct sensor_info info;
	uint16_t i2c_bus;   /* N of /dev/i2c-N, or REC_BUS_UNKNOWN */
	uint8_t i2c_addr;
	uint8_t acq_mode;           /* enum rec_acq_mode */
	uint8_t fifo_watermark;     /* samples, 0 = no FIFO */
	bool int_wired;             /* an interrupt line timestamps this sensor */
	int64_t poll_period_ns;     /* timer: poll period; fifo without INT: drain period; else 0 */
	int64_t ts_error_bound_ns;  /* bound of |t_mono_ns - true sample instant|, >= 0 */
};

struct rec_header {
	int64_t t0_real_ns;
	int64_t t0_mono_ns;
	const char *hostname;       /* NULL: gethostname() */
	const char *daemon_version; /* "imulogd 0.1.0" */
	unsigned int n_sensors;     /* 1..16 */
	const struct rec_sensor *sensors;
	uint64_t file_id;           /* random per file (the daemon: getrandom()) */
	uint64_t recording_id;      /* the same in every segment: file_id of segment 0 */
	uint32_t segment_index;     /* 0, 1, ... */
};

struct serial_sink;

struct rec_opts {
	int64_t fsync_interval_ns;  /* 0 = REC_FSYNC_INTERVAL_NS (1 s) */
	size_t queue_bytes;         /* writer-thread queue; 0 = default REC_QUEUE_BYTES (16 MiB) */
	bool no_thread;             /* write in the caller's thread (unit tests, golden files) */
	/* The serial stream (serial_sink.h), or NULL: every header and block handed to the writer
	 * is also sent as a frame, in the same order; rec_tick sends the header again every
	 * SERIAL_HEADER_INTERVAL_NS and writes a STREAM_DROP EVENT (at most once a second) when
	 * the stream has dropped frames since the last one. The caller owns the sink and closes it
	 * after rec_close. */
	struct serial_sink *sink;
};

/* Per-sensor totals for the END record. */
struct rec_end {
	uint32_t recorded;
	uint32_t lost;
	uint32_t read_errors;
	uint32_t retries;
};

struct rec;

/* Create path (O_EXCL|O_NOFOLLOW, 0640: never overwrites; -EEXIST if it exists) and write the
 * header (synchronously, before the writer thread starts). o may be NULL (defaults). */
struct rec *rec_open(const char *path, const struct rec_header *h, const struct rec_opts *o,
		     int *err);
/* Same on an open, writable fd, which the recorder owns from now on (closed on failure too);
 * path is used only for messages. */
struct rec *rec_open_fd(int fd, const char *path, const struct rec_header *h,
			const struct rec_opts *o, int *err);

int rec_sample(struct rec *r, uint8_t sensor_id, uint32_t seq, int64_t t_mono_ns,
	       const int16_t raw[3], uint16_t flags);
/* flags: REC_GAP_ESTIMATED or 0. */
int rec_gap(struct rec *r, uint8_t sensor_id, uint32_t count, int64_t t_start_ns, int64_t t_end_ns,
	    uint32_t seq_first, uint16_t reason, uint16_t flags);
int rec_temp(struct rec *r, uint8_t sensor_id, int16_t raw, int64_t t_mono_ns);
/* text is truncated to 48 bytes. */
int rec_event(struct rec *r, uint8_t sensor_id, uint16_t code, int64_t t_mono_ns, const char *text);
/* One FIFO drain (format.md §3.6); flags: REC_DRAIN_OVERFLOW | REC_DRAIN_EDGE. */
int rec_drain(struct rec *r, uint8_t sensor_id, uint32_t seq_first, uint16_t n_samples,
	      uint8_t fifo_count, uint8_t flags, int64_t t_read_start_ns, int64_t t_read_end_ns,
	      int64_t t_edge_ns);

/* Apply the time-based rules at now_ns: flush pending blocks whose first record is 0.5 s old,
 * fsync (or ask the writer thread to) if something was written and the last fsync is one fsync
 * interval old. Call it every loop iteration. A full queue is not an error here: the pending
 * blocks stay pending and the next tick tries again. */
int rec_tick(struct rec *r, int64_t now_ns);
/* Complete every pending block now and wait until the writer thread has written everything
 * queued (a synchronisation point for tests and tools, not for the sampling loop). -ENOBUFS if
 * the queue cannot take the pending blocks even when empty (a queue smaller than one flush). */
int rec_flush(struct rec *r);

/* Rotation: finish this segment (flush, END records with stop_reason ROTATED and the totals so
 * far, fsync, close) and continue in a new file at path (O_EXCL|O_NOFOLLOW, 0640), header as at
 * open but segment_index + 1 and a new file_id (given). Block seq restarts at 0 in each file;
 * sample seqs simply continue. With the writer thread the old file's flush, fsync and close
 * happen in the thread; only the open() of the new file is in the caller's thread. On an open
 * failure (e.g. -EEXIST) nothing has changed: the recording goes on in the current segment. */
int rec_rotate(struct rec *r, const char *path, uint64_t new_file_id, const struct rec_end *ends,
	       int64_t now_ns);

/* Clean close: flush, one END block (ends[i] for sensor i, n = number of sensors), fsync, join
 * the writer thread, close.
 * After an earlier write error it only closes the file and returns that error. Always frees r. */
int rec_close(struct rec *r, const struct rec_end *ends, uint16_t stop_reason, int64_t now_ns);

const char *rec_path(const struct rec *r);
/* 0, or the sticky negative errno of the first failed write. */
int rec_error(const struct rec *r);
/* Blocks completed in the current segment (written, or queued for the writer thread). */
uint32_t rec_blocks_written(const struct rec *r);
/* Bytes in the current segment (header and completed blocks, written or queued). */
uint64_t rec_bytes_written(const struct rec *r);

#endif
