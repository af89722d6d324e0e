/* serial_baud.h - the serial stream's line rates: the standard termios rates, the stream's
 * byte rate for a configuration, and the check that a baud rate carries it
 * (docs/imulogd.md, "Serial streaming").
 *
 * The line is 8N1: 10 bits per byte, so B baud carry B / 10 bytes/s. The stream must fit with
 * SERIAL_MARGIN (10 %) to spare.
 *
 * Error rule: int calls return 0 or a negative errno (-EINVAL: not a standard rate; -ERANGE:
 * the rate cannot carry the stream, with the one-line reason in msg). No state.
 */
#ifndef IMULOG_SERIAL_BAUD_H
#define IMULOG_SERIAL_BAUD_H

#include <stddef.h>
#include <stdint.h>
#include <termios.h>

#define SERIAL_MARGIN 0.10                    /* headroom over the stream's byte rate */
#define SERIAL_HEADER_INTERVAL_NS 1000000000LL /* the file header is sent again every second */
#define SERIAL_DEFAULT_BAUD 921600u

/* What the stream carries per second (format.md: records, blocks, frames). */
struct serial_load {
	double rate_hz;             /* ODR of every sensor */
	unsigned int n_sensors;     /* 1..16 */
	unsigned int n_temp;        /* sensors that write TEMP records (1 Hz) */
	unsigned int fifo_watermark; /* samples per DRAIN record; 0: no DRAIN records */
	int64_t flush_interval_ns;  /* time between flushes of the pending blocks (<= 1 s) */
	int64_t status_interval_ns; /* a STATUS EVENT this often; 0: none */
};

/* termios speed of a standard rate; -EINVAL if baud is not one. */
int serial_baud_speed(unsigned int baud, speed_t *speed);
/* "50, 75, ..., 4000000": the standard rates, for messages. */
const char *serial_baud_list(void);
/* Bytes per second of the stream for this load, before the margin. */
double serial_stream_bytes_per_s(const struct serial_load *l);
/* The smallest standard rate that carries bytes_per_s with the margin, 0 if none does. */
unsigned int serial_baud_needed(double bytes_per_s);
/* 0 if baud carries the stream with the margin; else -ERANGE and msg: "--baud 115200 carries
 * 11.5 kB/s; 800 Hz with 2 sensors needs 56.8 kB/s (51.6 kB/s + 10 % margin): use 921600 or
 * more". */
int serial_baud_check(unsigned int baud, const struct serial_load *l, char *msg, size_t n);

#endif
