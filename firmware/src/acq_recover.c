/* acq_recover.c - chip reset and unplug recovery (see acq_recover.h). */
#include "acq_recover.h"

#include <stdio.h>
#include <string.h>

#include "timeutil.h"

static int64_t probe_interval(const struct acq_sensor *s)
{
	return s->probe_interval_ns > 0 && s->probe_interval_ns < ACQ_PROBE_INTERVAL_NS
		       ? s->probe_interval_ns
		       : ACQ_PROBE_INTERVAL_NS;
}

void acq_recover_start(struct acq_sensor *s, int64_t now)
{
	s->lost = s->suspect = false;
	s->last_ok_ns = s->last_data_ns = now;
	s->first_fail_ns = 0;
	s->consecutive_failures = 0;
}

void acq_recover_ok(struct acq_sensor *s, int64_t now)
{
	s->last_ok_ns = now;
	s->consecutive_failures = 0;
}

void acq_recover_failed(struct acq_sensor *s, int64_t now)
{
	if (!s->consecutive_failures)
		s->first_fail_ns = now;
	s->consecutive_failures++;
}

void acq_recover_suspect(struct acq_sensor *s, int64_t now)
{
	if (!s->suspect && !s->lost) {
		s->suspect = true;
		s->suspect_ns = now;
	}
}

/* Bring the chip up again after it lost its configuration. */
static int reinit(struct acq_loop *l, struct acq_sensor *s, int64_t now, uint16_t reason,
		  int64_t lo, int64_t hi)
{
	const char *step;
	char text[48];
	int err = chip_bring_up(s->chip, s->xp, &step);

	if (err < 0) {
		if (!s->lost) {
			log_msg("%s at 0x%02X on %s: re-initialisation failed at %s: %s; re-probing",
				s->a.chip, s->a.addr, l->p->bus_path, step, strerror(-err));
			s->lost = true;
			s->first_fail_ns = hi;
			s->last_ok_ns = lo;
		}
		s->next_probe_ns = time_mono_ns() + probe_interval(s);
		return ACQ_CHIP_DOWN;
	}
	s->lost = s->suspect = false;
	s->consecutive_failures = 0;
	s->last_ok_ns = s->last_data_ns = time_mono_ns();
	s->episode_reason = reason;
	s->episode_lo_ns = lo;
	s->episode_hi_ns = hi;
	s->a.cnt.recoveries++;
	if (reason == REC_GAP_UNPLUG)
		snprintf(text, sizeof(text), "re-initialised after %.2f s unplugged",
			 (double)(now - lo) / (double)NS_PER_SEC);
	else
		snprintf(text, sizeof(text), "re-initialised after a chip reset");
	err = acct_event(l->p->rec, &s->a, REC_EVENT_CHIP_REINIT, now, false, text);
	return err < 0 ? err : ACQ_CHIP_REINIT;
}

int acq_recover_poll(struct acq_loop *l, struct acq_sensor *s, int64_t now)
{
	int err;

	if (!s->lost && s->consecutive_failures >= ACQ_LOST_FAILURES &&
	    now - s->last_ok_ns >= ACQ_LOST_NS) {
		s->lost = true;
			s->next_probe_ns = now;
		log_msg("%s at 0x%02X on %s: not answering since %.3f s ago; re-probing every %.3f s",
			s->a.chip, s->a.addr, l->p->bus_path,
			(double)(now - s->last_ok_ns) / (double)NS_PER_SEC,
			(double)probe_interval(s) / (double)NS_PER_SEC);
	}
	if (!s->lost && !s->suspect)
		return ACQ_CHIP_OK;
	if (s->lost && now < s->next_probe_ns)
		return ACQ_CHIP_DOWN;

	err = s->chip->drv->ops->check(chip_state(s->chip));
	if (!s->lost) { /* suspect */
		s->suspect = false;
		if (err == -ESTALE)
			return reinit(l, s, now, REC_GAP_CHIP_RESET, s->last_data_ns, s->suspect_ns);
		return ACQ_CHIP_OK; /* configured (no data yet), or a transfer error the mode counts */
	}
	s->next_probe_ns = now + probe_interval(s);
	if (sensor_err_is_transfer(err))
		return ACQ_CHIP_DOWN;
	if (err == 0) {
		s->lost = false;
		s->consecutive_failures = 0;
		s->last_ok_ns = now;
		log_msg("%s at 0x%02X on %s: answers again after %.3f s, configuration intact",
			s->a.chip, s->a.addr, l->p->bus_path,
			(double)(now - s->first_fail_ns) / (double)NS_PER_SEC);
		return ACQ_CHIP_RESUMED;
	}
	if (err != -ESTALE) {
		s->fatal_err = err;
		return ACQ_CHIP_DOWN;
	}
	return reinit(l, s, now, REC_GAP_UNPLUG, s->last_ok_ns, s->first_fail_ns);
}

int acq_recover_finish(struct acq_loop *l, struct acq_sensor *s, int64_t now, bool *pending)
{
	char text[48];

	*pending = false;
	if (!s->lost)
		return 0;
	s->episode_reason = REC_GAP_UNPLUG;
	s->episode_lo_ns = s->last_ok_ns;
	s->episode_hi_ns = s->first_fail_ns > s->last_ok_ns ? s->first_fail_ns : now;
	*pending = true;
	snprintf(text, sizeof(text), "not answering for %.2f s at the stop",
		 (double)(now - s->last_ok_ns) / (double)NS_PER_SEC);
	return acct_event(l->p->rec, &s->a, REC_EVENT_CHIP_LOST, now, false, text);
}
