/* tmpdir.h - a fresh directory per cmocka test, removed afterwards (setup/teardown helpers for
 * tests that write files). */
#ifndef IMULOG_TEST_TMPDIR_H
#define IMULOG_TEST_TMPDIR_H

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct tmp {
	char dir[64];
	char path[PATH_MAX]; /* dir/<name> */
};

static inline int tmpdir_setup(void **state, const char *name)
{
	struct tmp *t = calloc(1, sizeof(*t));

	if (!t)
		return -1;
	strcpy(t->dir, "/tmp/imulog-test-XXXXXX");
	if (!mkdtemp(t->dir)) {
		free(t);
		return -1;
	}
	snprintf(t->path, sizeof(t->path), "%s/%s", t->dir, name);
	*state = t;
	return 0;
}

static inline int tmpdir_teardown(void **state)
{
	struct tmp *t = *state;
	char cmd[PATH_MAX + 16];

	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", t->dir);
	if (system(cmd) != 0)
		fprintf(stderr, "cleanup of %s failed\n", t->dir);
	free(t);
	return 0;
}

#endif
