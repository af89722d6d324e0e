/* sysops.h - the process's place in the system: real-time scheduling, CPU affinity, memory lock,
 * privilege drop, and the checks --check-config can make without hardware.
 *
 * Error rule: every call returns 0 or a negative errno (from the failing system call, unchanged;
 * -EINVAL for a value the system refuses to take, e.g. an unknown user) and then writes one line
 * into err naming the call, the value and the fix (no "imulogd: " prefix, no newline).
 */
#ifndef IMULOG_SYSOPS_H
#define IMULOG_SYSOPS_H

#include <stddef.h>

#include "cli.h"

/* What can be checked before opening any device: --user names an existing, non-root account (and
 * we can switch to it: root, or already that user); --cpu names a CPU this process may run on;
 * --rt-priority is within the system's SCHED_FIFO range; the --out directory (or the folder of
 * the --out file) exists and an --out file does not. */
int sysops_check(const struct cli_config *c, char *err, size_t n);

/* In this order: SCHED_FIFO at c->rt_priority (if > 0), sched_setaffinity to c->cpu (if >= 0),
 * mlockall(MCL_CURRENT | MCL_FUTURE) (if c->mlock). Stops at the first failure. */
int sysops_apply_sched(const struct cli_config *c, char *err, size_t n);

/* Become user (its uid, gid and supplementary groups) for good:
 * - user "" : nothing to do, 0;
 * - euid 0  : initgroups, setresgid, setresuid, then verify that uid/gid are the user's in all
 *             three slots and that setuid(0) fails; -EINVAL for an unknown user or for root itself;
 * - not root: 0 if the process already is that user, else -EPERM (a process that is not root
 *             cannot change its user: start as root, or omit --user). */
int sysops_drop_privileges(const char *user, char *err, size_t n);

#endif
