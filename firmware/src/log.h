/* log.h - stderr logging, fatal-error helpers and a rate limiter for run-time errors.
 *
 * Error rule: logging cannot fail (stderr write errors are ignored). die() and die_errno() do not
 * return. Every message is one line prefixed with "imulogd: ". There is no global logger state:
 * callers that want --quiet behaviour check their own flag, and a rate limiter is a struct the
 * caller owns.
 */
#ifndef IMULOG_LOG_H
#define IMULOG_LOG_H

#include <stdbool.h>
#include <stdint.h>

#define LOG_PROG "imulogd"

/* Print "imulogd: <message>\n" on stderr. */
void log_msg(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Print "imulogd: <message>\n" on stderr and exit with status code. */
_Noreturn void die(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Same, appending ": <strerror(-err)>" (err is a negative errno). */
_Noreturn void die_errno(int code, int err, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* At most `burst` events per `interval_ns` window; the rest are counted as suppressed. */
struct ratelimit {
	int64_t interval_ns;
	unsigned int burst;
	int64_t window_start_ns;
	unsigned int in_window;
	unsigned int suppressed; /* suppressed since the last allowed event */
	bool started;
};

void ratelimit_init(struct ratelimit *rl, int64_t interval_ns, unsigned int burst);

/* True if an event at now_ns may be reported. When it returns true, *suppressed (if not NULL)
 * receives the number of events dropped since the previous allowed one, and the count restarts. */
bool ratelimit_allow(struct ratelimit *rl, int64_t now_ns, unsigned int *suppressed);

/* errno name ("EIO") for a positive errno value, or "E?" if unknown. */
const char *log_errno_name(int errnum);

#endif
