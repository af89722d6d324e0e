/* test_sysops.c - the system checks of --check-config, scheduling/affinity/memory lock, and the
 * privilege drop (in a child process, which keeps the test runner's identity). Runs as root or
 * not: each test takes the branch the current identity allows and asserts its outcome. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <pwd.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"
#include "sysops.h"

static void base_config(struct cli_config *c)
{
	char *argv[] = { "imulogd", "--mode=timer", "--out=/tmp/", NULL };
	char err[256];

	assert_int_equal(cli_parse(3, argv, c, err, sizeof(err)), 0);
}

/* The lowest CPU this process may run on. */
static int first_cpu(void)
{
	cpu_set_t set;

	assert_int_equal(sched_getaffinity(0, sizeof(set), &set), 0);
	for (int i = 0; i < CPU_SETSIZE; i++)
		if (CPU_ISSET(i, &set))
			return i;
	fail_msg("no CPU in the affinity mask");
	return -1;
}

static void test_check_user(void **state)
{
	struct cli_config c;
	char err[512];

	(void)state;
	base_config(&c);
	assert_int_equal(sysops_check(&c, err, sizeof(err)), 0);
	strcpy(c.user, "no-such-user-imulog");
	assert_int_equal(sysops_check(&c, err, sizeof(err)), -EINVAL);
	assert_string_equal(err, "--user no-such-user-imulog: no such user (create it, e.g. "
			    "'useradd --system no-such-user-imulog', or name another)");
	strcpy(c.user, "root");
	assert_int_equal(sysops_check(&c, err, sizeof(err)), -EINVAL);
	assert_string_equal(err, "--user root is root: nothing would be dropped (name an "
			    "unprivileged user)");
	strcpy(c.user, "nobody");
	if (geteuid() == 0) {
		assert_int_equal(sysops_check(&c, err, sizeof(err)), 0);
	} else {
		assert_int_equal(sysops_check(&c, err, sizeof(err)), -EPERM);
		assert_non_null(strstr(err, "not running as root"));
	}
}

static void test_check_cpu_priority(void **state)
{
	struct cli_config c;
	char err[512];

	(void)state;
	base_config(&c);
	c.cpu = first_cpu();
	assert_int_equal(sysops_check(&c, err, sizeof(err)), 0);
	c.cpu = CPU_SETSIZE - 1;
	assert_int_equal(sysops_check(&c, err, sizeof(err)), -EINVAL);
	assert_non_null(strstr(err, "--cpu 1023: no such CPU available to this process"));
	c.cpu = -1;
	c.rt_priority = 99;
	assert_int_equal(sysops_check(&c, err, sizeof(err)), 0); /* Linux: 1..99 */
}

static void test_check_out(void **state)
{
	struct cli_config c;
	char err[512], path[64];
	int fd;

	(void)state;
	base_config(&c);
	c.out = "/nonexistent-imulog/";
	assert_int_equal(sysops_check(&c, err, sizeof(err)), -ENOTDIR);
	assert_string_equal(err, "output directory /nonexistent-imulog/ does not exist (create it "
			    "first: 'make install' creates /var/lib/imulog)");
	c.out = "/nonexistent-imulog/run.imlog";
	assert_int_equal(sysops_check(&c, err, sizeof(err)), -ENOENT);
	assert_string_equal(err, "the folder of output file /nonexistent-imulog/run.imlog does not "
			    "exist");
	snprintf(path, sizeof(path), "/tmp/imulog-test-sysops-XXXXXX");
	fd = mkstemp(path);
	assert_true(fd >= 0);
	close(fd);
	c.out = path;
	assert_int_equal(sysops_check(&c, err, sizeof(err)), -EEXIST);
	assert_non_null(strstr(err, "already exists (refusing to overwrite it)"));
	unlink(path);
	assert_int_equal(sysops_check(&c, err, sizeof(err)), 0);
}

static void test_apply_sched(void **state)
{
	struct cli_config c;
	cpu_set_t saved, now;
	char err[512];
	int first = first_cpu(), r;

	(void)state;
	base_config(&c);
	assert_int_equal(sysops_apply_sched(&c, err, sizeof(err)), 0); /* nothing asked */

	assert_int_equal(sched_getaffinity(0, sizeof(saved), &saved), 0);
	c.cpu = first;
	assert_int_equal(sysops_apply_sched(&c, err, sizeof(err)), 0);
	assert_int_equal(sched_getaffinity(0, sizeof(now), &now), 0);
	assert_int_equal(CPU_COUNT(&now), 1);
	assert_true(CPU_ISSET(first, &now));
	assert_int_equal(sched_setaffinity(0, sizeof(saved), &saved), 0);
	c.cpu = CPU_SETSIZE - 1;
	assert_int_equal(sysops_apply_sched(&c, err, sizeof(err)), -EINVAL);
	assert_non_null(strstr(err, "cannot pin to CPU 1023 (sched_setaffinity): Invalid argument"));
	c.cpu = -1;

	c.rt_priority = 10;
	r = sysops_apply_sched(&c, err, sizeof(err));
	if (r == 0) {
		struct sched_param sp = { 0 };

		assert_int_equal(sched_getscheduler(0), SCHED_FIFO);
		assert_int_equal(sched_getparam(0, &sp), 0);
		assert_int_equal(sp.sched_priority, 10);
		sp.sched_priority = 0;
		assert_int_equal(sched_setscheduler(0, SCHED_OTHER, &sp), 0);
	} else {
		assert_int_equal(r, -EPERM);
		assert_non_null(strstr(err, "cannot set SCHED_FIFO priority 10: Operation not "
					    "permitted (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 10"));
	}
	c.rt_priority = 0;

	c.mlock = true;
	r = sysops_apply_sched(&c, err, sizeof(err));
	if (r == 0)
		assert_int_equal(munlockall(), 0);
	else
		assert_non_null(strstr(err, "cannot lock memory (mlockall): "));
}

static void test_drop_privileges(void **state)
{
	struct passwd *pw = getpwnam("nobody");
	char err[512];
	pid_t pid;
	int status;

	(void)state;
	assert_int_equal(sysops_drop_privileges("", err, sizeof(err)), 0);
	assert_int_equal(sysops_drop_privileges("no-such-user-imulog", err, sizeof(err)), -EINVAL);
	assert_non_null(strstr(err, "no such user"));
	assert_int_equal(sysops_drop_privileges("root", err, sizeof(err)), -EINVAL);
	assert_non_null(pw);
	if (geteuid() != 0) {
		assert_int_equal(sysops_drop_privileges("nobody", err, sizeof(err)), -EPERM);
		assert_non_null(strstr(err, "cannot switch user when not running as root"));
		return;
	}
	pid = fork();
	assert_true(pid >= 0);
	if (pid == 0) {
		uid_t ru, eu, su;
		gid_t groups[64];
		int ng;

		if (sysops_drop_privileges("nobody", err, sizeof(err)) < 0)
			_exit(10);
		if (getresuid(&ru, &eu, &su) < 0 || ru != pw->pw_uid || eu != pw->pw_uid ||
		    su != pw->pw_uid || getgid() != pw->pw_gid || getegid() != pw->pw_gid)
			_exit(11);
		ng = getgroups(64, groups);
		for (int i = 0; i < ng; i++)
			if (groups[i] == 0)
				_exit(12); /* root's group kept */
		if (setuid(0) == 0 || seteuid(0) == 0)
			_exit(13);
		/* Already that user: a second call is a no-op success. */
		if (sysops_drop_privileges("nobody", err, sizeof(err)) != 0)
			_exit(14);
		_exit(0);
	}
	assert_int_equal(waitpid(pid, &status, 0), pid);
	assert_true(WIFEXITED(status));
	assert_int_equal(WEXITSTATUS(status), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_check_user),
		cmocka_unit_test(test_check_cpu_priority),
		cmocka_unit_test(test_check_out),
		cmocka_unit_test(test_apply_sched),
		cmocka_unit_test(test_drop_privileges),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
