/* acq_recover.h - bring back a chip that reset or stopped answering, for every mode.
 *
 * A chip is *lost* after ACQ_LOST_FAILURES consecutive failed transfers spanning ACQ_LOST_NS; it
 * is then probed every ACQ_PROBE_INTERVAL_NS (or the mode's shorter probe_interval_ns: the FIFO
 * mode probes once per drain interval, so a chip that kept its data loses none of it) (one CTRL_REG1 read-back) instead of being read. A
 * chip is *suspect* when its mode saw no data where data was due; the next poll reads CTRL_REG1
 * back. A chip that answers with its configuration intact resumes (a bus fault, not a chip
 * fault: the mode's own accounting finds what was lost). A chip that lost its configuration
 * (reset, power cycle) is brought up again (chips.h chip_bring_up) and the episode is one
 * CHIP_REINIT EVENT; its mode then writes one GAP (CHIP_RESET, or UNPLUG if the chip did not
 * answer at all) estimated from [episode_lo_ns, episode_hi_ns], the interval in which the chip
 * stopped producing.
 *
 * Error rule: acq_recover_poll returns an enum acq_chip_state or a negative recorder errno.
 */
#ifndef IMULOG_ACQ_RECOVER_H
#define IMULOG_ACQ_RECOVER_H

#include "acq.h"

#define ACQ_LOST_FAILURES 3
#define ACQ_LOST_NS (100 * 1000000LL)
#define ACQ_PROBE_INTERVAL_NS (200 * 1000000LL)

enum acq_chip_state {
	ACQ_CHIP_OK = 0,       /* read it */
	ACQ_CHIP_DOWN = 1,     /* lost: do not read it */
	ACQ_CHIP_RESUMED = 2,  /* answers again, configuration intact */
	ACQ_CHIP_REINIT = 3,   /* re-initialised: a new run; account the episode */
};

void acq_recover_start(struct acq_sensor *s, int64_t now_ns);
void acq_recover_ok(struct acq_sensor *s, int64_t now_ns);
void acq_recover_failed(struct acq_sensor *s, int64_t now_ns);
/* The mode saw no data where data was due at now_ns (the last data came at last_data_ns). */
void acq_recover_suspect(struct acq_sensor *s, int64_t now_ns);
/* Call before reading the sensor at every wake-up. */
int acq_recover_poll(struct acq_loop *l, struct acq_sensor *s, int64_t now_ns);
/* At the end of a run: a chip still lost gets its CHIP_LOST EVENT; returns the recorder's
 * result; *pending is true if the caller must write the episode's GAP
 * (episode_reason/lo/hi are set). */
int acq_recover_finish(struct acq_loop *l, struct acq_sensor *s, int64_t now_ns, bool *pending);

#endif
