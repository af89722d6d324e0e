/* acct.c - per-sensor loss accounting (see acct.h; format.md §3.1, §3.2). */
#include "acct.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "timeutil.h"

#define ACCT_EVENT_INTERVAL_NS (10 * NS_PER_SEC) /* READ_ERROR events: 10 per 10 s per sensor */
#define ACCT_EVENT_BURST       10

void acct_start(struct acct *a, int64_t t_start_ns)
{
	memset(&a->cnt, 0, sizeof(a->cnt));
	a->next_seq = 0;
	a->have_sample = false;
	a->last_sample_ns = t_start_ns;
	a->last_progress_ns = t_start_ns;
	a->silent = a->ever_silent = false;
	a->backlog = 0;
	a->failing = false;
	ratelimit_init(&a->rl_event, ACCT_EVENT_INTERVAL_NS, ACCT_EVENT_BURST);
}

static void progress(struct acct *a, int64_t t_ns)
{
	a->last_progress_ns = t_ns;
	if (a->silent) {
		a->silent = false;
		log_msg("%s at 0x%02X on %s: data again", a->chip, a->addr, a->bus_path);
	}
}

void acct_alive(struct acct *a, int64_t t_ns)
{
	progress(a, t_ns);
}

/* Write the pending WRITER_BACKLOG gap, if any. 0 when written or nothing pending, -ENOBUFS
 * while the queue is still full, else the recorder's error. */
static int flush_backlog(struct rec *r, struct acct *a, int64_t t_ns)
{
	int err;

	if (!a->backlog)
		return 0;
	err = rec_gap(r, a->id, a->backlog, a->backlog_t_ns, t_ns, a->backlog_seq,
		      REC_GAP_WRITER_BACKLOG, 0);
	if (err < 0)
		return err;
	a->cnt.lost += a->backlog;
	a->cnt.lost_by_reason[REC_GAP_WRITER_BACKLOG] += a->backlog;
	a->backlog = 0;
	return 0;
}

/* The sample with seq next_seq could not be queued: it joins the backlog. */
static void refuse(struct acct *a, int64_t t_ns)
{
	if (!a->backlog) {
		a->backlog_seq = a->next_seq;
		a->backlog_t_ns = a->last_sample_ns;
	}
	a->backlog++;
	a->next_seq++;
	progress(a, t_ns);
}

int acct_sample(struct rec *r, struct acct *a, const int16_t raw[3], int64_t t_ns, uint16_t flags)
{
	/* The sample first: while the queue refuses samples the backlog grows into one GAP, written
	 * (with its lower seqs) as soon as a sample is taken again. */
	int err = rec_sample(r, a->id, a->next_seq, t_ns, raw, flags);

	if (err == -ENOBUFS) {
		refuse(a, t_ns);
		return 0;
	}
	if (err < 0)
		return err;
	err = flush_backlog(r, a, t_ns);
	if (err < 0 && err != -ENOBUFS)
		return err;
	a->next_seq++;
	a->cnt.recorded++;
	a->have_sample = true;
	a->last_sample_ns = t_ns;
	progress(a, t_ns);
	return 0;
}

int acct_gap(struct rec *r, struct acct *a, uint32_t count, int64_t t_end_ns, uint16_t reason,
	     uint16_t gap_flags)
{
	int err;

	if (!count)
		return 0;
	err = flush_backlog(r, a, t_end_ns);
	if (err == 0)
		err = rec_gap(r, a->id, count, a->last_sample_ns, t_end_ns, a->next_seq, reason,
			      gap_flags);
	if (err == -ENOBUFS) {
		/* Queue full: these samples are lost to the backlog as well; one GAP says so. */
		if (!a->backlog) {
			a->backlog_seq = a->next_seq;
			a->backlog_t_ns = a->last_sample_ns;
		}
		a->backlog += count;
		a->next_seq += count;
		return 0;
	}
	if (err < 0)
		return err;
	a->next_seq += count;
	a->cnt.lost += count;
	if (reason < ACCT_N_REASONS)
		a->cnt.lost_by_reason[reason] += count;
	if (gap_flags & REC_GAP_ESTIMATED)
		a->cnt.lost_estimated += count;
	progress(a, t_end_ns);
	return 0;
}

int acct_transfer_failed(struct rec *r, struct acct *a, int err, int64_t t_ns)
{
	char text[48];

	a->cnt.read_errors++;
	if (!a->failing) {
		a->failing = true;
		a->fail_since_ns = t_ns;
		a->fail_count = 0;
		a->fail_retried = 0;
		a->fail_err = err;
		log_msg("%s at 0x%02X on %s: transfer failed: %s; retrying", a->chip, a->addr,
			a->bus_path, strerror(-err));
	}
	a->fail_count++;
	a->last_fail_ns = t_ns;
	if (ratelimit_allow(&a->rl_event, t_ns, NULL)) {
		snprintf(text, sizeof(text), "%s: %s", log_errno_name(-err), strerror(-err));
		err = rec_event(r, a->id, REC_EVENT_READ_ERROR, t_ns, text);
		return err == -ENOBUFS ? 0 : err;
	}
	return 0;
}

void acct_transfer_ok(struct acct *a, int64_t t_ns, bool retried)
{
	(void)t_ns;
	if (retried) {
		a->cnt.retries++;
		a->fail_retried++;
	}
}

int acct_event(struct rec *r, struct acct *a, uint16_t code, int64_t t_ns, bool quiet,
	       const char *text)
{
	int err;

	if (!quiet || code == REC_EVENT_CHIP_LOST || code == REC_EVENT_CHIP_REINIT)
		log_msg("%s at 0x%02X on %s: %s", a->chip, a->addr, a->bus_path, text);
	err = rec_event(r, a->id, code, t_ns, text);
	return err == -ENOBUFS ? 0 : err;
}

void acct_check(struct acct *a, int64_t now_ns)
{
	if (a->failing && now_ns - a->last_fail_ns >= ACCT_EPISODE_QUIET_NS) {
		a->failing = false;
		log_msg("%s at 0x%02X on %s: transfers work again: %u failed (%s) over %.3f s, %u "
			"succeeded on a retry", a->chip, a->addr, a->bus_path, a->fail_count,
			log_errno_name(-a->fail_err),
			(double)(a->last_fail_ns - a->fail_since_ns) / (double)NS_PER_SEC, a->fail_retried);
	}
	if (a->silent || now_ns - a->last_progress_ns < ACCT_SILENT_NS)
		return;
	a->silent = a->ever_silent = true;
	log_msg("warning: %s at 0x%02X on %s: no data for %.1f s", a->chip, a->addr, a->bus_path,
		(double)(now_ns - a->last_progress_ns) / (double)NS_PER_SEC);
}
