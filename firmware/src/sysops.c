/* sysops.c - scheduling, affinity, memory lock, privilege drop and the system checks (sysops.h). */
#include "sysops.h"

#include <errno.h>
#include <grp.h>
#include <limits.h>
#include <pwd.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "outpath.h"
#include "timeutil.h"

static int say(int r, char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static int say(int r, char *err, size_t n, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(err, n, fmt, ap);
	va_end(ap);
	return r;
}

/* getpwnam_r into caller storage; 0, -ENOENT (no such user) or -errno. */
static int lookup_user(const char *user, struct passwd *pw, char *buf, size_t len)
{
	struct passwd *res = NULL;
	int r = getpwnam_r(user, pw, buf, len, &res);

	if (r)
		return -r;
	return res ? 0 : -ENOENT;
}

static int check_user(const char *user, char *err, size_t n)
{
	struct passwd pw;
	char buf[4096];
	int r;

	if (!user[0])
		return 0;
	r = lookup_user(user, &pw, buf, sizeof(buf));
	if (r == -ENOENT)
		return say(-EINVAL, err, n, "--user %s: no such user (create it, e.g. 'useradd "
			   "--system %s', or name another)", user, user);
	if (r < 0)
		return say(r, err, n, "--user %s: cannot look the user up: %s", user, strerror(-r));
	if (pw.pw_uid == 0)
		return say(-EINVAL, err, n, "--user %s is root: nothing would be dropped (name an "
			   "unprivileged user)", user);
	if (geteuid() != 0 && geteuid() != pw.pw_uid)
		return say(-EPERM, err, n, "--user %s: cannot switch user when not running as root "
			   "(running as uid %u: start as root, or omit --user)", user,
			   (unsigned int)geteuid());
	return 0;
}

static int check_cpu(int cpu, char *err, size_t n)
{
	cpu_set_t set;

	if (cpu < 0)
		return 0;
	if (sched_getaffinity(0, sizeof(set), &set) < 0)
		return say(-errno, err, n, "sched_getaffinity failed: %s", strerror(errno));
	if (!CPU_ISSET(cpu, &set))
		return say(-EINVAL, err, n, "--cpu %d: no such CPU available to this process (%d "
			   "available; see 'nproc' and the cpuset)", cpu, CPU_COUNT(&set));
	return 0;
}

static int check_priority(int prio, char *err, size_t n)
{
	int lo = sched_get_priority_min(SCHED_FIFO), hi = sched_get_priority_max(SCHED_FIFO);

	if (prio > 0 && (prio < lo || prio > hi))
		return say(-EINVAL, err, n, "--rt-priority %d: outside this system's SCHED_FIFO "
			   "range %d..%d", prio, lo, hi);
	return 0;
}

static int check_out(const char *out, char *err, size_t n)
{
	char path[PATH_MAX];
	bool is_dir;
	struct stat st;
	int r = outpath_resolve(out, time_real_ns(), 0, path, sizeof(path), &is_dir);

	if (r == -ENOTDIR)
		return say(r, err, n, "output directory %s does not exist (create it first: 'make "
			   "install' creates /var/lib/imulog)", out);
	if (r == -ENOENT)
		return say(r, err, n, "the folder of output file %s does not exist", out);
	if (r < 0)
		return say(r, err, n, "--out %s: %s", out, strerror(-r));
	if (!is_dir && lstat(path, &st) == 0)
		return say(-EEXIST, err, n, "output file %s already exists (refusing to overwrite it)",
			   path);
	return 0;
}

int sysops_check(const struct cli_config *c, char *err, size_t n)
{
	int r;

	if ((r = check_user(c->user, err, n)) < 0 || (r = check_cpu(c->cpu, err, n)) < 0 ||
	    (r = check_priority(c->rt_priority, err, n)) < 0 || (r = check_out(c->out, err, n)) < 0)
		return r;
	return 0;
}

int sysops_apply_sched(const struct cli_config *c, char *err, size_t n)
{
	if (c->rt_priority > 0) {
		struct sched_param sp = { .sched_priority = c->rt_priority };

		if (sched_setscheduler(0, SCHED_FIFO, &sp) < 0) {
			int e = errno;
			struct rlimit rl = { 0, 0 };

			getrlimit(RLIMIT_RTPRIO, &rl);
			if (e == EPERM)
				return say(-e, err, n, "cannot set SCHED_FIFO priority %d: %s (needs "
					   "CAP_SYS_NICE or RLIMIT_RTPRIO >= %d, now %llu; the service "
					   "unit sets LimitRTPRIO=99)", c->rt_priority, strerror(e),
					   c->rt_priority, (unsigned long long)rl.rlim_cur);
			return say(-e, err, n, "cannot set SCHED_FIFO priority %d: %s", c->rt_priority,
				   strerror(e));
		}
	}
	if (c->cpu >= 0) {
		cpu_set_t set;

		CPU_ZERO(&set);
		CPU_SET(c->cpu, &set);
		if (sched_setaffinity(0, sizeof(set), &set) < 0) {
			int e = errno;

			return say(-e, err, n, "cannot pin to CPU %d (sched_setaffinity): %s (is it "
				   "online and in this process's cpuset? see 'nproc')", c->cpu,
				   strerror(e));
		}
	}
	if (c->mlock && mlockall(MCL_CURRENT | MCL_FUTURE) < 0) {
		int e = errno;

		return say(-e, err, n, "cannot lock memory (mlockall): %s (needs CAP_IPC_LOCK or a "
			   "large enough RLIMIT_MEMLOCK; the service unit sets LimitMEMLOCK=infinity)",
			   strerror(e));
	}
	return 0;
}

int sysops_drop_privileges(const char *user, char *err, size_t n)
{
	struct passwd pw;
	char buf[4096];
	uid_t ru, eu, su;
	gid_t rg, eg, sg;
	int r;

	if (!user[0])
		return 0;
	r = check_user(user, err, n);
	if (r < 0)
		return r;
	r = lookup_user(user, &pw, buf, sizeof(buf));
	if (r < 0)
		return say(r, err, n, "--user %s: cannot look the user up: %s", user, strerror(-r));
	if (geteuid() != 0)
		return 0; /* check_user: already that user */
	if (initgroups(pw.pw_name, pw.pw_gid) < 0)
		return say(-errno, err, n, "cannot drop privileges to %s: initgroups: %s", user,
			   strerror(errno));
	if (setresgid(pw.pw_gid, pw.pw_gid, pw.pw_gid) < 0)
		return say(-errno, err, n, "cannot drop privileges to %s: setresgid(%u): %s", user,
			   (unsigned int)pw.pw_gid, strerror(errno));
	if (setresuid(pw.pw_uid, pw.pw_uid, pw.pw_uid) < 0)
		return say(-errno, err, n, "cannot drop privileges to %s: setresuid(%u): %s", user,
			   (unsigned int)pw.pw_uid, strerror(errno));
	if (getresuid(&ru, &eu, &su) < 0 || getresgid(&rg, &eg, &sg) < 0 || ru != pw.pw_uid ||
	    eu != pw.pw_uid || su != pw.pw_uid || rg != pw.pw_gid || eg != pw.pw_gid ||
	    sg != pw.pw_gid)
		return say(-EPERM, err, n, "privilege drop to %s incomplete (uids %u/%u/%u, gids "
			   "%u/%u/%u)", user, (unsigned int)ru, (unsigned int)eu, (unsigned int)su,
			   (unsigned int)rg, (unsigned int)eg, (unsigned int)sg);
	if (setuid(0) == 0 || seteuid(0) == 0)
		return say(-EPERM, err, n, "privilege drop to %s failed: root could be regained", user);
	return 0;
}
