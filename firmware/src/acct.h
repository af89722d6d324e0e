/* acct.h - per-sensor accounting: every sample the chip produced is either a SAMPLE record or
 * counted in a GAP with its cause (format.md §3.1: recorded + Σ gap.count = produced).
 *
 * Knows nothing of the chips' status bits or of the acquisition modes: a mode says "this sample,
 * at this time" or "these n samples are lost, for this reason", and the accounting numbers them,
 * writes the records, keeps the totals, rate-limits the error messages and EVENTs, and notices a
 * sensor that has gone silent.
 *
 * Error rule: int calls return the recorder's result (0 or a negative errno). A full writer
 * queue (-ENOBUFS from the recorder) is not an error here: the refused samples are counted and
 * written as one WRITER_BACKLOG GAP when the queue has room again.
 */
#ifndef IMULOG_ACCT_H
#define IMULOG_ACCT_H

#include <stdbool.h>
#include <stdint.h>

#include "log.h"
#include "recorder.h"

#define ACCT_N_REASONS 8 /* GAP reasons 0..7 (format.md §3.2) */

struct acct_counters {
	uint32_t recorded;    /* SAMPLE records written */
	uint32_t lost;        /* sum of GAP counts */
	uint32_t lost_by_reason[ACCT_N_REASONS];
	uint32_t lost_estimated; /* part of lost that is an estimate (GAP flag ESTIMATED) */
	uint32_t read_errors; /* failed transfers (a failed retry counts again) */
	uint32_t retries;     /* reads that succeeded only after a retry */
	uint32_t recoveries;  /* chip re-initialisations after a reset or an unplug */
};

struct acct {
	/* Set by the caller before acct_start. */
	uint8_t id;                /* sensor_id in the recording */
	const char *chip;          /* for messages: "FXAS21002C" */
	uint8_t addr;
	const char *bus_path;
	double odr_hz;             /* nominal */

	struct acct_counters cnt;
	uint32_t next_seq;         /* seq of the next sample the chip produces */
	bool have_sample;
	int64_t last_sample_ns;    /* stamp of the last SAMPLE, or acquisition start */
	int64_t last_progress_ns;  /* last SAMPLE or GAP (for the silence check) */
	bool silent;               /* warned: no data for ACCT_SILENT_NS */
	bool ever_silent;
	uint32_t backlog;          /* samples refused by a full writer queue, not yet in a GAP */
	uint32_t backlog_seq;
	int64_t backlog_t_ns;
	/* Transfer-failure episode. */
	bool failing;
	int64_t fail_since_ns;
	uint32_t fail_count;       /* failed transfers in this episode */
	uint32_t fail_retried;     /* transfers of this episode that succeeded on their retry */
	int64_t last_fail_ns;
	int fail_err;
	struct ratelimit rl_event;
};

/* No SAMPLE and no GAP for this long: the sensor is silent (a warning, and exit status 3). */
#define ACCT_SILENT_NS (2 * 1000000000LL)
/* A transfer-failure episode ends after this long without a failure. */
#define ACCT_EPISODE_QUIET_NS (1000000000LL)

void acct_start(struct acct *a, int64_t t_start_ns);

/* The next sample the chip produced (seq = next_seq), stamped t_ns. */
int acct_sample(struct rec *r, struct acct *a, const int16_t raw[3], int64_t t_ns, uint16_t flags);

/* count >= 1 samples the chip produced are lost (seq next_seq ...), found at t_end_ns.
 * gap_flags: REC_GAP_ESTIMATED when count is not an exact chip count. */
int acct_gap(struct rec *r, struct acct *a, uint32_t count, int64_t t_end_ns, uint16_t reason,
	     uint16_t gap_flags);

/* A transfer that failed (err negative): counted; the first of an episode is logged once
 * ("retrying"), and READ_ERROR EVENTs are written under a rate limit (10 per 10 s). */
int acct_transfer_failed(struct rec *r, struct acct *a, int err, int64_t t_ns);
/* A transfer that succeeded. retried: it succeeded only after failing (counted as a retry). */
void acct_transfer_ok(struct acct *a, int64_t t_ns, bool retried);

/* An EVENT about this sensor, and a log line unless quiet (text: up to 47 bytes). */
int acct_event(struct rec *r, struct acct *a, uint16_t code, int64_t t_ns, bool quiet,
	       const char *text);

/* At every wake-up: logs a warning the moment the sensor has produced neither a SAMPLE nor a GAP
 * for ACCT_SILENT_NS (and a notice when data comes back), and ends a transfer-failure episode
 * ACCT_EPISODE_QUIET_NS after its last failure with one line of counts. */
void acct_check(struct acct *a, int64_t now_ns);

/* The chip delivered data at t_ns (before it is numbered: a mode may hold samples back to stamp
 * them later): not silent. */
void acct_alive(struct acct *a, int64_t t_ns);

/* Samples the chip is accounted to have produced so far (recorded + lost). */
static inline uint32_t acct_produced(const struct acct *a)
{
	return a->next_seq;
}

#endif
