/* acq_timer.c - the timer-polling loop (docs/imulogd.md "Timer-polling mode"). */
#include "acq_timer.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "timeutil.h"

#define ACQ_TEMP_INTERVAL_NS NS_PER_SEC /* TEMP once per second (format.md §3.3) */

/* One tick for one sensor: one burst; on a transfer error one immediate retry. Returns the
 * recorder's result; a non-transfer errno is stored in s->fatal_err. */
static int poll_sensor(const struct acq_params *p, struct acq_sensor *s)
{
	struct imu_frame f;
	uint16_t flags = 0;
	int64_t t0, t1;
	int err;

	t0 = time_mono_ns();
	err = s->ops->read_frame(s->drv, &f);
	t1 = time_mono_ns();
	if (err < 0 && sensor_err_is_transfer(err)) {
		s->cnt.read_errors++;
		t0 = time_mono_ns();
		err = s->ops->read_frame(s->drv, &f);
		t1 = time_mono_ns();
		if (err == 0) {
			s->cnt.retries++;
			flags = REC_SAMPLE_RETRIED;
		} else if (sensor_err_is_transfer(err)) {
			s->cnt.read_errors++;
		}
	}
	if (err < 0 && !sensor_err_is_transfer(err)) {
		s->fatal_err = err;
		return 0;
	}
	if (err < 0)
		return acq_sensor_read_failed(p->rec, s, p->bus_path, err, t1);
	/* Timestamp: midpoint of the transfer that returned the data. */
	return acq_sensor_frame(p->rec, s, &f, t0 + (t1 - t0) / 2, flags);
}

static int poll_temp(const struct acq_params *p, struct acq_sensor *s, int64_t now)
{
	int16_t raw;
	int64_t t0, t1;
	int err;

	if (!s->ops->read_temp || now < s->next_temp_ns)
		return 0;
	s->next_temp_ns += ACQ_TEMP_INTERVAL_NS;
	if (s->next_temp_ns <= now) /* after a stall: next one a second from now */
		s->next_temp_ns = now + ACQ_TEMP_INTERVAL_NS;
	t0 = time_mono_ns();
	err = s->ops->read_temp(s->drv, &raw);
	t1 = time_mono_ns();
	if (err < 0) {
		if (!sensor_err_is_transfer(err)) {
			s->fatal_err = err;
			return 0;
		}
		s->cnt.read_errors++;
		return acq_sensor_read_failed(p->rec, s, p->bus_path, err, t1);
	}
	return rec_temp(p->rec, s->id, raw, t0 + (t1 - t0) / 2);
}

static const char *stop_name(uint16_t reason)
{
	switch (reason) {
	case REC_STOP_DURATION: return "duration reached";
	case REC_STOP_SIGINT: return "SIGINT";
	case REC_STOP_SIGTERM: return "SIGTERM";
	case REC_STOP_IO_ERROR: return "I/O error";
	case REC_STOP_CHIP_ERROR: return "chip error";
	}
	return "?";
}

int acq_timer_run(const struct acq_params *p, struct acq_outcome *out)
{
	/* Poll at twice the ODR: the chip's clock and ours differ, so polling at the ODR itself
	 * would alias (a sample read twice or skipped every 1/(eps*ODR) s); at 2x every sample is
	 * seen at least once between two of its successors, and ZYXDR filters the repeats. */
	const int64_t period = llround((double)NS_PER_SEC / (2.0 * p->rate_hz));
	int64_t start, next, now;
	char text[48];
	int err = 0;

	memset(out, 0, sizeof(*out));
	/* Prime: one read per chip, discarded, so ZYXOW left over from samples produced before
	 * acquisition started (bring-up of the other chip, file creation) is cleared and not
	 * counted as loss; sequence numbers count samples produced from here on. A failure here is
	 * harmless: the loop's own reads report it. */
	for (unsigned int i = 0; i < p->n_sensors; i++) {
		struct imu_frame f;

		(void)p->sensors[i].ops->read_frame(p->sensors[i].drv, &f);
	}
	start = time_mono_ns();
	out->t_start_ns = start;
	for (unsigned int i = 0; i < p->n_sensors; i++)
		acq_sensor_start(&p->sensors[i], start);
	snprintf(text, sizeof(text), "%s mode, %g Hz, poll %g Hz", acq_mode_name(p->mode), p->rate_hz,
		 2.0 * p->rate_hz);
	err = rec_event(p->rec, REC_SENSOR_NONE, REC_EVENT_START, start, text);

	next = start;
	while (!err) {
		next += period;
		(void)time_sleep_until_mono(next); /* only EINVAL possible, deadline is valid */
		now = time_mono_ns();
		if (now - next > ACQ_TIMER_RESYNC_PERIODS * period)
			next = now; /* host stall: resume from now instead of a burst of late ticks */

		for (unsigned int i = 0; i < p->n_sensors && !err; i++)
			err = poll_sensor(p, &p->sensors[i]);
		for (unsigned int i = 0; i < p->n_sensors && !err; i++)
			err = poll_temp(p, &p->sensors[i], now);
		if (err)
			break;
		for (unsigned int i = 0; i < p->n_sensors; i++) {
			struct acq_sensor *s = &p->sensors[i];

			if (s->fatal_err && !out->chip_err) {
				out->chip_err = s->fatal_err;
				out->stop_reason = REC_STOP_CHIP_ERROR;
				log_msg("%s at 0x%02X on %s: fatal bus error: %s", s->chip, s->addr,
					p->bus_path, strerror(-s->fatal_err));
			}
		}
		if (out->chip_err)
			break;
		err = rec_tick(p->rec, now);
		if (err)
			break;
		if (acq_check_signal(p->sigfd, &out->stop_reason) > 0)
			break;
		if (p->duration_ns > 0 && now - start >= p->duration_ns) {
			out->stop_reason = REC_STOP_DURATION;
			break;
		}
	}
	out->t_stop_ns = time_mono_ns();
	if (err) {
		out->stop_reason = REC_STOP_IO_ERROR;
		return err;
	}
	return rec_event(p->rec, REC_SENSOR_NONE, REC_EVENT_STOP, out->t_stop_ns,
			 stop_name(out->stop_reason));
}
