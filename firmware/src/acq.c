/* acq.c - the mode table and the loop head and tail every mode shares (see acq.h). */
#include "acq.h"

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "acq_drdy.h"
#include "acq_fifo.h"
#include "acq_recover.h"
#include "acq_timer.h"
#include "serial_sink.h"
#include "timeutil.h"

#define ACQ_TEMP_INTERVAL_NS NS_PER_SEC /* TEMP once per second (format.md §3.3) */

/* The modes, as chrony registers its refclock drivers: a mode whose run is NULL is known by name
 * but not built in, so the option still parses and is refused with its own message. */
static const struct {
	const char *name;
	int (*run)(const struct acq_params *p, struct acq_outcome *out);
} acq_modes[] = {
	[ACQ_MODE_TIMER] = { "timer", acq_timer_run },
	[ACQ_MODE_DRDY] = { "drdy", acq_drdy_run },
	[ACQ_MODE_FIFO] = { "fifo", acq_fifo_run },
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
	if ((unsigned int)p->mode >= ACQ_N_MODES || !acq_modes[p->mode].run ||
	    p->n_sensors > ACQ_MAX_SENSORS)
		return -EINVAL;
	return acq_modes[p->mode].run(p, out);
}

void acq_describe(enum acq_mode mode, double rate_hz, unsigned int fifo_watermark, bool irq,
		  int64_t frame_read_ns, struct rec_sensor *d)
{
	const double period_ns = 1e9 / rate_hz;

	d->int_wired = irq;
	d->fifo_watermark = (uint8_t)fifo_watermark;
	switch (mode) {
	case ACQ_MODE_TIMER:
		/* the stamp is the middle of the read that found the sample, which the chip produced
		 * at most one (dithered) poll interval before the read began */
		d->acq_mode = REC_ACQ_TIMER;
		d->poll_period_ns = llround(period_ns / 2);
		/* + the other chip's read and a TEMP read that may come first in the same tick */
		d->ts_error_bound_ns = acq_timer_max_poll_gap_ns(d->poll_period_ns) + 3 * frame_read_ns;
		break;
	case ACQ_MODE_DRDY:
		d->acq_mode = REC_ACQ_DRDY;
		d->poll_period_ns = 0;
		d->ts_error_bound_ns = ACQ_DRDY_TS_BOUND_NS;
		break;
	case ACQ_MODE_FIFO:
		d->acq_mode = REC_ACQ_FIFO;
		d->poll_period_ns = irq ? 0 : llround(fifo_watermark * period_ns);
		d->ts_error_bound_ns = acq_fifo_ts_bound_ns(rate_hz, irq);
		break;
	}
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

int acq_begin(struct acq_loop *l, const struct acq_params *p, struct acq_outcome *out,
	      const char *text)
{
	int64_t now = time_mono_ns();

	memset(out, 0, sizeof(*out));
	*l = (struct acq_loop){ .p = p, .out = out, .start_ns = now };
	l->next_status_ns = p->status_interval_ns > 0 ? now + p->status_interval_ns : INT64_MAX;
	out->t_start_ns = now;
	for (unsigned int i = 0; i < p->n_sensors; i++) {
		struct acq_sensor *s = &p->sensors[i];

		acct_start(&s->a, now);
		s->fatal_err = 0;
		s->next_temp_ns = now;
		acq_recover_start(s, now);
	}
	return rec_event(p->rec, REC_SENSOR_NONE, REC_EVENT_START, now, text);
}

static void status_line(struct acq_loop *l, int64_t now)
{
	const struct acq_params *p = l->p;
	char buf[256];
	int len = snprintf(buf, sizeof(buf), "status %.0f s:",
			   (double)(now - l->start_ns) / (double)NS_PER_SEC);

	for (unsigned int i = 0; i < p->n_sensors && len > 0 && (size_t)len < sizeof(buf); i++) {
		const struct acct *a = &p->sensors[i].a;

		len += snprintf(buf + len, sizeof(buf) - (size_t)len,
				"%s %s recorded %u lost %u errors %u%s", i ? ";" : "", a->chip,
				a->cnt.recorded, a->cnt.lost, a->cnt.read_errors,
				p->sensors[i].lost ? " (unplugged)" : a->silent ? " (silent)" : "");
	}
	if (p->sink && len > 0 && (size_t)len < sizeof(buf)) {
		struct serial_sink_stats st;

		serial_sink_stats(p->sink, &st);
		snprintf(buf + len, sizeof(buf) - (size_t)len, "; serial sent %u dropped %u%s",
			 st.sent, st.dropped, st.link_err ? " (link failed)" : "");
	}
	log_msg("%s", buf);
}

int64_t acq_deadline(const struct acq_loop *l)
{
	int64_t d = l->next_status_ns;

	if (l->p->duration_ns > 0 && l->start_ns + l->p->duration_ns < d)
		d = l->start_ns + l->p->duration_ns;
	return d;
}

/* Continue in the next segment (rotate.h): an EVENT ROTATE naming it in the old file, then the
 * recorder's END records and the new header. A new file that cannot be created is a warning. */
static int rotate(struct acq_loop *l, int64_t now)
{
	const struct acq_params *p = l->p;
	struct rec_end ends[ACQ_MAX_SENSORS];
	char next[PATH_MAX], text[64];
	const char *base;
	int err, why;

	err = rotate_segment_path(p->rot->first, p->rot->index + 1, next, sizeof(next));
	if (err < 0)
		return err; /* (rotate_init checked that the names fit) */
	base = strrchr(next, '/');
	base = base ? base + 1 : next;
	snprintf(text, sizeof(text), "to %.60s", base);
	err = rec_event(p->rec, REC_SENSOR_NONE, REC_EVENT_ROTATE, now, text);
	if (err < 0)
		return err;
	acq_ends(p, ends);
	err = rotate_now(p->rot, p->rec, ends, now, &why);
	if (err < 0)
		return err;
	if (why && !p->rot->warned) {
		log_msg("warning: cannot start segment %s: %s; recording goes on in %s (next try in "
			"%lld s)", next, strerror(-why), p->rot->current,
			(long long)(ROTATE_RETRY_NS / NS_PER_SEC));
		p->rot->warned = true;
	} else if (!why && !p->quiet) {
		log_msg("segment %u: %s", p->rot->index, p->rot->current);
	}
	return 0;
}

int acq_tail(struct acq_loop *l, int64_t now)
{
	const struct acq_params *p = l->p;
	struct acq_outcome *out = l->out;
	int err;

	for (unsigned int i = 0; i < p->n_sensors; i++) {
		struct acq_sensor *s = &p->sensors[i];

		if (s->fatal_err && !out->chip_err) {
			out->chip_err = s->fatal_err;
			out->stop_reason = REC_STOP_CHIP_ERROR;
			log_msg("%s at 0x%02X on %s: fatal bus error: %s", s->a.chip, s->a.addr,
				p->bus_path, strerror(-s->fatal_err));
		}
		acct_check(&s->a, now);
		if (s->a.ever_silent)
			out->silent = true;
	}
	if (out->chip_err) {
		l->stop = true;
		return 0;
	}
	err = rec_tick(p->rec, now);
	if (err < 0)
		return err;
	if (now >= l->next_status_ns) {
		if (!p->quiet)
			status_line(l, now);
		l->next_status_ns += p->status_interval_ns;
		if (l->next_status_ns <= now)
			l->next_status_ns = now + p->status_interval_ns;
	}
	for (int sig; (sig = acq_check_signal(p->sigfd, &out->stop_reason)) > 0;) {
		if (sig == SIGHUP && p->rot)
			p->rot->requested = true;
		else if (sig != SIGHUP)
			l->stop = true;
	}
	if (!l->stop && p->duration_ns > 0 && now - l->start_ns >= p->duration_ns) {
		out->stop_reason = REC_STOP_DURATION;
		l->stop = true;
	}
	if (!l->stop && p->rot && rotate_due(p->rot, p->rec, now))
		return rotate(l, now);
	return 0;
}

void acq_ends(const struct acq_params *p, struct rec_end *ends)
{
	for (unsigned int i = 0; i < p->n_sensors; i++) {
		const struct acct_counters *c = &p->sensors[i].a.cnt;

		ends[i] = (struct rec_end){ .recorded = c->recorded, .lost = c->lost,
					    .read_errors = c->read_errors, .retries = c->retries };
	}
}

int acq_end(struct acq_loop *l, int err)
{
	struct acq_outcome *out = l->out;

	out->t_stop_ns = time_mono_ns();
	if (err) {
		out->stop_reason = REC_STOP_IO_ERROR;
		return err;
	}
	return rec_event(l->p->rec, REC_SENSOR_NONE, REC_EVENT_STOP, out->t_stop_ns,
			 stop_name(out->stop_reason));
}

int acq_check_signal(int sigfd, uint16_t *stop_reason)
{
	struct signalfd_siginfo si;
	ssize_t n = read(sigfd, &si, sizeof(si));

	if (n < 0)
		return (errno == EAGAIN || errno == EINTR) ? 0 : -errno;
	if (n != (ssize_t)sizeof(si))
		return 0;
	if (si.ssi_signo == SIGINT || si.ssi_signo == SIGTERM)
		*stop_reason = si.ssi_signo == SIGINT ? REC_STOP_SIGINT : REC_STOP_SIGTERM;
	return (int)si.ssi_signo;
}

int acq_xfer(struct acq_loop *l, struct acq_sensor *s, acq_xfer_fn fn, void *arg, int64_t *t0,
	     int64_t *t1, bool *retried, int *rec_err)
{
	int err;

	*retried = false;
	*rec_err = 0;
	for (int attempt = 0; attempt < 2; attempt++) {
		*t0 = time_mono_ns();
		err = fn(s, arg);
		*t1 = time_mono_ns();
		if (err == 0) {
			*retried = attempt > 0;
			acct_transfer_ok(&s->a, *t1, *retried);
			acq_recover_ok(s, *t1);
			return 0;
		}
		if (!sensor_err_is_transfer(err)) {
			s->fatal_err = err;
			return err;
		}
		*rec_err = acct_transfer_failed(l->p->rec, &s->a, err, *t1);
		if (*rec_err)
			return err;
	}
	acq_recover_failed(s, *t1);
	return err;
}

static int read_temp_op(struct acq_sensor *s, void *arg)
{
	return s->chip->drv->ops->read_temp(chip_state(s->chip), arg);
}

int acq_poll_temp(struct acq_loop *l, struct acq_sensor *s, int64_t now)
{
	int16_t raw;
	int64_t t0, t1;
	bool retried;
	int err, rerr;

	if (!s->chip->drv->ops->read_temp || now < s->next_temp_ns)
		return 0;
	s->next_temp_ns += ACQ_TEMP_INTERVAL_NS;
	if (s->next_temp_ns <= now) /* after a stall: next one a second from now */
		s->next_temp_ns = now + ACQ_TEMP_INTERVAL_NS;
	if (s->lost) /* not read while lost; the deadline still moves on (the loop waits on it) */
		return 0;
	err = acq_xfer(l, s, read_temp_op, &raw, &t0, &t1, &retried, &rerr);
	if (rerr)
		return rerr;
	if (err < 0)
		return 0;
	err = rec_temp(l->p->rec, s->a.id, raw, t0 + (t1 - t0) / 2);
	return err == -ENOBUFS ? 0 : err;
}

void acq_episode_clip_reset(struct acq_sensor *s, double period_ns)
{
	int64_t hi = s->episode_lo_ns + llround(period_ns);

	if (s->episode_reason == REC_GAP_CHIP_RESET && s->episode_hi_ns > hi)
		s->episode_hi_ns = hi;
}

uint32_t acq_episode_estimate(const struct acq_sensor *s)
{
	int64_t mid = s->episode_lo_ns + (s->episode_hi_ns - s->episode_lo_ns) / 2;
	double n = (double)(mid - s->a.last_sample_ns) * s->a.odr_hz / (double)NS_PER_SEC;

	return n > 0.5 ? (uint32_t)llround(n) : 0;
}

int acq_read_edges(struct acq_sensor *s, int64_t *t_ns, unsigned int max, int64_t now)
{
	int n = gpio_line_read(s->irq, t_ns, max, now);

	if (n != -EPROTO)
		return n;
	log_msg("%s: GPIO line %s reports event times not on CLOCK_MONOTONIC (Linux < 5.7): use "
		"--mode fifo without INT lines", s->a.chip, gpio_line_name(s->irq));
	s->fatal_err = -EPROTO;
	return 0;
}

int acq_finish_lost(struct acq_loop *l, int err)
{
	const struct acq_params *p = l->p;

	for (unsigned int i = 0; i < p->n_sensors && !err; i++) {
		struct acq_sensor *s = &p->sensors[i];
		bool pending;

		err = acq_recover_finish(l, s, time_mono_ns(), &pending);
		if (!err && pending)
			err = acct_gap(p->rec, &s->a, acq_episode_estimate(s), time_mono_ns(),
				       s->episode_reason, REC_GAP_ESTIMATED);
	}
	return err;
}
