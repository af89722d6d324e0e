/* serial_baud.c - standard line rates and the stream's byte budget (serial_baud.h). */
#include "serial_baud.h"

#include <errno.h>
#include <stdio.h>

#include "recorder.h"
#include "serial_frame.h"

static const struct {
	unsigned int baud;
	speed_t speed;
} rates[] = {
	{ 50, B50 }, { 75, B75 }, { 110, B110 }, { 134, B134 }, { 150, B150 }, { 200, B200 },
	{ 300, B300 }, { 600, B600 }, { 1200, B1200 }, { 1800, B1800 }, { 2400, B2400 },
	{ 4800, B4800 }, { 9600, B9600 }, { 19200, B19200 }, { 38400, B38400 },
	{ 57600, B57600 }, { 115200, B115200 }, { 230400, B230400 }, { 460800, B460800 },
	{ 500000, B500000 }, { 576000, B576000 }, { 921600, B921600 }, { 1000000, B1000000 },
	{ 1152000, B1152000 }, { 1500000, B1500000 }, { 2000000, B2000000 },
	{ 2500000, B2500000 }, { 3000000, B3000000 }, { 3500000, B3500000 },
	{ 4000000, B4000000 },
};
#define N_RATES (sizeof(rates) / sizeof(rates[0]))

int serial_baud_speed(unsigned int baud, speed_t *speed)
{
	for (size_t i = 0; i < N_RATES; i++)
		if (rates[i].baud == baud) {
			*speed = rates[i].speed;
			return 0;
		}
	return -EINVAL;
}

const char *serial_baud_list(void)
{
	return "50, 75, 110, 134, 150, 200, 300, 600, 1200, 1800, 2400, 4800, 9600, 19200, "
	       "38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000, 1152000, "
	       "1500000, 2000000, 2500000, 3000000, 3500000, 4000000";
}

/* Wire bytes of a frame whose body is body bytes: COBS adds one byte per 254 and one, the
 * frame its header and CRC, the delimiter one. */
static double frame_bytes(double body)
{
	double f = body + SFRAME_OVERHEAD;

	return f + f / 254.0 + 2.0;
}

double serial_stream_bytes_per_s(const struct serial_load *l)
{
	double samples = l->rate_hz * l->n_sensors; /* SAMPLE records per second */
	double drains = l->fifo_watermark ? samples / l->fifo_watermark : 0.0;
	double flushes = 1e9 / (double)(l->flush_interval_ns > 0 ? l->flush_interval_ns : 1000000000);
	double hdr = (double)((REC_HEADER_FIXED_LEN + l->n_sensors * REC_SENSOR_DESC_LEN +
			       REC_HEADER_EXT_LEN + 4 + 7) & ~7u);
	double total;

	if (flushes < samples / REC_SAMPLE_BLOCK_MAX)
		flushes = samples / REC_SAMPLE_BLOCK_MAX; /* full SAMPLE blocks flush sooner */
	if (flushes < 1.0)
		flushes = 1.0;
	/* Per flush one block of each type with records: SAMPLE, DRAIN, TEMP; each a frame. */
	total = frame_bytes(REC_BLOCK_HEADER_LEN + samples / flushes * REC_LEN_SAMPLE) * flushes;
	if (drains > 0)
		total += frame_bytes(REC_BLOCK_HEADER_LEN + drains / flushes * REC_LEN_DRAIN) * flushes;
	if (l->n_temp)
		total += frame_bytes(REC_BLOCK_HEADER_LEN + l->n_temp * REC_LEN_TEMP / flushes) * flushes;
	if (l->status_interval_ns > 0)
		total += frame_bytes(REC_BLOCK_HEADER_LEN + REC_LEN_EVENT) * 1e9 /
			 (double)l->status_interval_ns;
	total += frame_bytes(hdr) * 1e9 / (double)SERIAL_HEADER_INTERVAL_NS;
	return total;
}

unsigned int serial_baud_needed(double bytes_per_s)
{
	for (size_t i = 0; i < N_RATES; i++)
		if (rates[i].baud / 10.0 >= bytes_per_s * (1.0 + SERIAL_MARGIN))
			return rates[i].baud;
	return 0;
}

int serial_baud_check(unsigned int baud, const struct serial_load *l, char *msg, size_t n)
{
	double need = serial_stream_bytes_per_s(l), with = need * (1.0 + SERIAL_MARGIN);
	unsigned int use;
	int w;

	if (baud / 10.0 >= with)
		return 0;
	w = snprintf(msg, n, "--baud %u carries %.1f kB/s; %g Hz with %u sensor%s needs %.1f kB/s "
		     "(%.1f kB/s + %.0f %% margin)", baud, baud / 10.0 / 1000.0, l->rate_hz,
		     l->n_sensors, l->n_sensors == 1 ? "" : "s", with / 1000.0, need / 1000.0,
		     SERIAL_MARGIN * 100.0);
	use = serial_baud_needed(need);
	if (w >= 0 && (size_t)w < n) {
		if (use)
			snprintf(msg + w, n - (size_t)w, ": use %u or more", use);
		else
			snprintf(msg + w, n - (size_t)w, ": no standard rate carries it (at most "
				 "4000000); lower --rate or record fewer sensors");
	}
	return -ERANGE;
}
