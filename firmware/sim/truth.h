/*
 * truth.h - what the simulator really did, written next to the recording for tests to compare
 * (docs/simulator.md "Truth file").
 *
 * Records, per chip, every active run (its sample clock and how many samples it produced) and
 * the bus transfers addressed to it, and, globally, the bus transfers, every injected fault
 * and free-form notes.  At library exit (a destructor) the
 * record is written to $IMUSIM_TRUTH (set by `imusim --truth PATH`) as JSON, plus one file
 * PATH.<chip>.instants per chip that ran: a .npy array of int64, the true instant (ns, the
 * simulator clock) of every produced sample of every run, in order.  Nothing is written if
 * IMUSIM_TRUTH is unset or if this process recorded nothing (a shell or helper process that
 * merely inherited LD_PRELOAD does not overwrite the daemon's truth).
 *
 * The record also counts the CPU time the simulator spends in the program it is preloaded
 * into (sim_truth_cpu_enter/leave below), written as "sim_cpu_ns".
 *
 * Global state: the record is the library's one truth registry (inherent: a destructor writes
 * it), guarded by its own mutex; it lives only in truth.c.  The CPU count is atomic (no lock on
 * the bus path), and each thread keeps its bracket depth in a thread-local variable of truth.c.
 *
 * Error rule: the recording functions cannot fail (an allocation failure marks the record
 * incomplete, written as "complete": false); sim_truth_write returns 0 or -1 with errno set.
 */
#ifndef IMUSIM_TRUTH_H
#define IMUSIM_TRUTH_H

#include <stdbool.h>
#include <stdint.h>

#include "sampleclock.h"
#include "scenario.h"

#define SIM_TRUTH_CHIPS 2 /* chip_id 0 gyro, 1 accel */

/* A run of chip chip_id starts with clock sc (copied).  An open run of that chip is first
 * closed at sc->t_valid. */
void sim_truth_run_begin(unsigned chip_id, const struct sample_clock *sc);
/* The open run of chip_id stops at now: it produced sample_clock_count(sc, now) samples. */
void sim_truth_run_end(unsigned chip_id, int64_t now);
/* An injected fault on chip ("gyro", "accel" or "bus"), type e.g. "nack", over
 * [t_start_ns, t_end_ns] (equal for an instantaneous one); detail may be NULL. */
void sim_truth_fault(const char *chip, const char *type, int64_t t_start_ns, int64_t t_end_ns,
		     const char *detail);
/* One bus transfer (an I2C_RDWR or I2C_SMBUS ioctl, a read or a write that reached the
 * adapter) that addressed the chips of chip_mask (bit chip_id; 0 = none), successful (ok) or
 * not: counted for the bus and for each of those chips.  Counting alone does not make the
 * record worth writing (see above). */
void sim_truth_transfer(unsigned chip_mask, bool ok);
/* A free-form key/value pair in the "notes" object (a repeated key keeps the last value). */
void sim_truth_note(const char *key, const char *value);
/* The scenario as effectively used (copied).  If never called, the writer derives it from
 * IMUSIM_SCENARIO, IMUSIM_SEED and IMUSIM_BUS exactly as the library does. */
void sim_truth_set_scenario(const struct scenario *s);

/* The simulator's CPU time.  The library runs on the program's own threads, so the program's
 * CPU time (getrusage, wait4) includes the simulator's.  Code that runs simulator work (the
 * fake i2c-dev's transfers, the simulated gpiochip's calls, the setup, the truth writer) is
 * bracketed by sim_truth_cpu_enter() ... sim_truth_cpu_leave() on the same thread, in the same
 * function: the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID) is read at both ends and the
 * difference counted; a bracket inside another one on the same thread counts with the outer
 * one.  Each bracket also counts the part of its two clock reads that falls outside it (taken
 * equal to the median time of empty brackets, measured at the first bracket and again at the
 * 64th, 128th, 256th, ..., the lowest kept), so that the program's CPU time minus the count is
 * the program's own. */
/* Only with IMUSIM_CPU=1 (the brackets cost two system calls each); otherwise the file's
 * sim_cpu_* keys are null and both calls return at once. */
void sim_truth_cpu_enter(void);
void sim_truth_cpu_leave(void);
/* The CPU time counted so far (ns), with this thread's open bracket up to now. */
uint64_t sim_truth_cpu_ns(void);
/* Brackets counted so far, and the calibrated cost (ns) added for each one's clock reads. */
uint64_t sim_truth_cpu_brackets(void);
int64_t sim_truth_cpu_probe_ns(void);

/* Write the record to path (and path.<chip>.instants); open runs are taken to end at now.  Its
 * last keys are the CPU count and, read just after it, the process's CPU time
 * (CLOCK_PROCESS_CPUTIME_ID, "process_cpu_ns"). */
int sim_truth_write(const char *path, int64_t now);
/* Forget everything, the CPU count too (tests). */
void sim_truth_clear(void);

#endif
