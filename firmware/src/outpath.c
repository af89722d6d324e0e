/* outpath.c - output file naming. */
#include "outpath.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "timeutil.h"

int outpath_resolve(const char *out, int64_t real_ns, char *buf, size_t n)
{
	struct stat st;
	struct tm tm;
	time_t secs = (time_t)(real_ns / NS_PER_SEC);
	char stamp[32];
	size_t l = strlen(out);
	int w;

	if (stat(out, &st) == 0 && S_ISDIR(st.st_mode)) {
		if (!gmtime_r(&secs, &tm))
			return -EOVERFLOW;
		strftime(stamp, sizeof(stamp), "%Y%m%dT%H%M%SZ", &tm);
		w = snprintf(buf, n, "%s%simulog-%s.imlog", out,
			     (l && out[l - 1] == '/') ? "" : "/", stamp);
	} else {
		w = snprintf(buf, n, "%s", out);
	}
	if (w < 0 || (size_t)w >= n)
		return -ENAMETOOLONG;
	return 0;
}
