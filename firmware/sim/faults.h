/*
 * faults.h - scripted faults ([fault] sections of the scenario; docs/simulator.md "Faults").
 *
 * A fault is active on the simulator clock from origin + at to origin + at + duration, where
 * the origin is the instant the library set the simulator up (the program's first open of a
 * /dev/i2c-N path).  No clock and no interposition here: callers pass `now`, and act on the
 * results (fail the transfer, add its time, stall the host).
 *
 * - Transfer faults (nack, timeout, lockup, slow, and the ENXIO of an unplugged chip) are asked
 *   once per transfer (one ioctl I2C_RDWR/I2C_SMBUS, read or write) by sim_faults_transfer().
 * - Chip-state faults (reset, unplug, who_am_i, stuck) act on the chip model through its ops
 *   (reset, set_who_am_i, set_stuck) at their scheduled instant, applied by sim_faults_apply()
 *   before the next transfer (a model only changes when it is looked at).
 * - Host stalls are taken by the caller when sim_faults_stall_due() returns a length.
 * - Every fault that began is logged with sim_truth_fault() by sim_faults_finish() (at exit).
 *
 * Random NACKs come from sim_noise_mix64 over (seed, fault index, transfer number within the
 * fault), so the same seed and the same program give the same NACKs.
 *
 * Error rule: sim_faults_transfer() returns 0 or the negative errno the transfer fails with;
 * the other functions cannot fail.
 */
#ifndef IMUSIM_FAULTS_H
#define IMUSIM_FAULTS_H

#include <stdbool.h>
#include <stdint.h>

#include "chip.h"
#include "scenario.h"

#define FAULTS_NEVER INT64_MAX
#define FAULTS_DEFAULT_ADAPTER_TIMEOUT_NS 1000000000ll /* i2c-core: adap->timeout = HZ */

struct fault_state {
	int64_t t_start, t_end;  /* scheduled window on the simulator clock (t_end may be NEVER) */
	bool started, ended;
	uint64_t transfers;      /* transfers that met this fault while it was active */
	uint64_t hits;           /* ... and that it failed or slowed */
};

struct sim_faults {
	const struct scn_fault *cfg;
	unsigned n;
	uint64_t seed;
	struct chip *chips[2];      /* by scn target: gyro, accel (NULL if absent) */
	bool unplugged[2];
	int64_t next_event;         /* earliest start/end not yet applied */
	int64_t next_stall;         /* earliest stall not yet taken */
	int64_t adapter_timeout_ns; /* per-transfer time of a timeout fault without timeout_ms */
	struct fault_state st[SCN_MAX_FAULTS];
};

/* Schedule the scenario's faults from `origin`.  Chips may be NULL (not present). */
void sim_faults_init(struct sim_faults *f, const struct scenario *s, int64_t origin,
		     struct chip *gyro, struct chip *accel);

/* Apply the starts and ends scheduled at or before now (cheap when none is due). */
void sim_faults_apply(struct sim_faults *f, int64_t now);

/* One transfer to chip c (NULL: no chip at the address) starting at now.  Returns 0 or the
 * errno (negative) it fails with before anything reaches a chip; *extra_ns (always set) is the
 * time it takes beyond its own bus time. */
int sim_faults_transfer(struct sim_faults *f, struct chip *c, int64_t now, int64_t *extra_ns);

/* Length (ns) of the host stall due at now, once per stall fault; 0 if none. */
int64_t sim_faults_stall_due(struct sim_faults *f, int64_t now);
static inline bool sim_faults_stall_pending(const struct sim_faults *f, int64_t now)
{
	return now >= f->next_stall;
}

/* Log every fault that began to the truth file; ongoing ones end at now. */
void sim_faults_finish(struct sim_faults *f, int64_t now);

/* Names used in the scenario and the truth file. */
const char *sim_fault_type_name(int type);
const char *sim_fault_target_name(int target);

#endif
