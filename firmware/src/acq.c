/* acq.c - acquisition dispatch and the per-sensor loss accounting (format.md §3.1, §3.2). */
#include "acq.h"

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "acq_timer.h"
#include "timeutil.h"

#define ACQ_LOG_INTERVAL_NS   (10 * NS_PER_SEC) /* run-time error messages: 5 per 10 s */
#define ACQ_LOG_BURST         5
#define ACQ_EVENT_INTERVAL_NS (10 * NS_PER_SEC) /* READ_ERROR events: 10 per 10 s per sensor */
#define ACQ_EVENT_BURST       10

/* The modes, as chrony registers its refclock drivers: a mode whose run is NULL is known by name
 * but not built in, so the option still parses and is refused with its own message. */
static const struct {
	const char *name;
	int (*run)(const struct acq_params *p, struct acq_outcome *out);
} acq_modes[] = {
	[ACQ_MODE_TIMER] = { "timer", acq_timer_run },
	[ACQ_MODE_DRDY] = { "drdy", NULL },
	[ACQ_MODE_FIFO] = { "fifo", NULL },
};

#define ACQ_N_MODES (sizeof(acq_modes) / sizeof(acq_modes[0]))

const char *acq_mode_name(enum acq_mode mode)
{
	return (unsigned int)mode < ACQ_N_MODES ? acq_modes[mode].name : "?";
}

int acq_mode_parse(const char *name, enum acq_mode *mode)
{
	for (unsigned int i = 0; i < ACQ_N_MODES; i++) {
		if (!strcmp(name, acq_modes[i].name)) {
			if (!acq_modes[i].run)
				return -ENOSYS;
			*mode = (enum acq_mode)i;
			return 0;
		}
	}
	return -EINVAL;
}

int acq_run(const struct acq_params *p, struct acq_outcome *out)
{
	if ((unsigned int)p->mode >= ACQ_N_MODES || !acq_modes[p->mode].run)
		return -EINVAL;
	return acq_modes[p->mode].run(p, out);
}

void acq_sensor_start(struct acq_sensor *s, int64_t t_start_ns)
{
	memset(&s->cnt, 0, sizeof(s->cnt));
	s->fatal_err = 0;
	s->next_seq = 0;
	s->have_sample = false;
	s->last_sample_ns = t_start_ns;
	s->failing = false;
	s->next_temp_ns = t_start_ns;
	ratelimit_init(&s->rl_log, ACQ_LOG_INTERVAL_NS, ACQ_LOG_BURST);
	ratelimit_init(&s->rl_event, ACQ_EVENT_INTERVAL_NS, ACQ_EVENT_BURST);
}

uint32_t acq_estimate_lost(int64_t dt_ns, double odr_hz)
{
	double periods = (double)dt_ns * odr_hz / (double)NS_PER_SEC;
	long long n = llround(periods) - 1;

	if (n < 1)
		return 1;
	if (n > (long long)UINT32_MAX)
		return UINT32_MAX;
	return (uint32_t)n;
}

int acq_sensor_frame(struct rec *r, struct acq_sensor *s, const struct imu_frame *f, int64_t t_ns,
		     uint16_t extra_flags)
{
	const double period_ns = (double)NS_PER_SEC / s->odr_hz;
	int64_t dt = t_ns - s->last_sample_ns;
	uint16_t flags = extra_flags;
	uint16_t reason = 0;
	uint32_t count = 0;
	int err;

	if (!(f->status & SENSOR_STATUS_ZYXDR_MASK))
		return 0; /* no new sample since the last read: polled faster than the ODR */

	if (f->status & SENSOR_STATUS_ZYXOW_MASK)
		flags |= REC_SAMPLE_OVERWRITE;
	if (s->failing && (double)dt > 1.5 * period_ns) {
		/* Reads failed for longer than a sample period: samples went by unread. */
		reason = REC_GAP_READ_ERROR;
		count = acq_estimate_lost(dt, s->odr_hz);
	} else if (f->status & SENSOR_STATUS_ZYXOW_MASK) {
		/* The chip overwrote at least one unread sample; how many is only estimated. */
		reason = REC_GAP_OVERWRITE;
		count = acq_estimate_lost(dt, s->odr_hz);
	}
	s->failing = false;
	if (count) {
		err = rec_gap(r, s->id, count, s->last_sample_ns, t_ns, s->next_seq, reason, 0);
		if (err < 0)
			return err;
		s->next_seq += count;
		s->cnt.lost += count;
	}
	err = rec_sample(r, s->id, s->next_seq, t_ns, f->raw, flags);
	if (err < 0)
		return err;
	s->next_seq++;
	s->cnt.recorded++;
	s->have_sample = true;
	s->last_sample_ns = t_ns;
	return 0;
}

int acq_sensor_read_failed(struct rec *r, struct acq_sensor *s, const char *bus_path, int err,
			   int64_t t_ns)
{
	unsigned int suppressed = 0;
	char text[48];

	s->failing = true;
	if (ratelimit_allow(&s->rl_log, t_ns, &suppressed)) {
		if (suppressed)
			log_msg("%s at 0x%02X on %s: read failed after retry: %s (%u similar messages suppressed)",
				s->chip, s->addr, bus_path, strerror(-err), suppressed);
		else
			log_msg("%s at 0x%02X on %s: read failed after retry: %s", s->chip, s->addr,
				bus_path, strerror(-err));
	}
	if (ratelimit_allow(&s->rl_event, t_ns, NULL)) {
		snprintf(text, sizeof(text), "%s: %s", log_errno_name(-err), strerror(-err));
		return rec_event(r, s->id, REC_EVENT_READ_ERROR, t_ns, text);
	}
	return 0;
}

int acq_check_signal(int sigfd, uint16_t *stop_reason)
{
	struct signalfd_siginfo si;
	ssize_t n = read(sigfd, &si, sizeof(si));

	if (n < 0)
		return (errno == EAGAIN || errno == EINTR) ? 0 : -errno;
	if (n != (ssize_t)sizeof(si))
		return 0;
	*stop_reason = si.ssi_signo == SIGINT ? REC_STOP_SIGINT : REC_STOP_SIGTERM;
	return 1;
}
