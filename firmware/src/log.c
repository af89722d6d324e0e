/* log.c - stderr logging, die helpers, rate limiter. */
#include "log.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void vlog(const char *fmt, va_list ap, int err)
{
	char line[1024];

	vsnprintf(line, sizeof(line), fmt, ap);
	if (err)
		fprintf(stderr, "%s: %s: %s\n", LOG_PROG, line, strerror(-err));
	else
		fprintf(stderr, "%s: %s\n", LOG_PROG, line);
}

void log_msg(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vlog(fmt, ap, 0);
	va_end(ap);
}

void die(int code, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vlog(fmt, ap, 0);
	va_end(ap);
	exit(code);
}

void die_errno(int code, int err, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vlog(fmt, ap, err < 0 ? err : -err);
	va_end(ap);
	exit(code);
}

void ratelimit_init(struct ratelimit *rl, int64_t interval_ns, unsigned int burst)
{
	memset(rl, 0, sizeof(*rl));
	rl->interval_ns = interval_ns;
	rl->burst = burst;
}

bool ratelimit_allow(struct ratelimit *rl, int64_t now_ns, unsigned int *suppressed)
{
	if (!rl->started || now_ns - rl->window_start_ns >= rl->interval_ns) {
		rl->started = true;
		rl->window_start_ns = now_ns;
		rl->in_window = 0;
	}
	if (rl->in_window >= rl->burst) {
		rl->suppressed++;
		return false;
	}
	rl->in_window++;
	if (suppressed)
		*suppressed = rl->suppressed;
	rl->suppressed = 0;
	return true;
}

const char *log_errno_name(int errnum)
{
	const char *name = strerrorname_np(errnum);

	return name ? name : "E?";
}
