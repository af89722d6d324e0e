/* rotate.c - when and where a recording continues in a new segment (see rotate.h). */
#include "rotate.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/random.h>

#define SUFFIX ".imlog"

int rotate_init(struct rotate *r, const char *path, uint64_t max_bytes, int64_t interval_ns,
		int64_t now_ns)
{
	char probe[PATH_MAX];

	memset(r, 0, sizeof(*r));
	if (strlen(path) >= sizeof(r->first) ||
	    rotate_segment_path(path, UINT_MAX, probe, sizeof(probe)) < 0)
		return -ENAMETOOLONG; /* (so that every segment's name fits) */
	strcpy(r->first, path);
	strcpy(r->current, path);
	r->max_bytes = max_bytes;
	r->interval_ns = interval_ns;
	r->seg_start_ns = now_ns;
	return 0;
}

int rotate_segment_path(const char *first, unsigned int index, char *buf, size_t n)
{
	size_t len = strlen(first), sl = strlen(SUFFIX);
	int w;

	if (len > sl && strcmp(first + len - sl, SUFFIX) == 0)
		w = snprintf(buf, n, "%.*s.s%03u%s", (int)(len - sl), first, index, SUFFIX);
	else
		w = snprintf(buf, n, "%s.s%03u", first, index);
	return (w < 0 || (size_t)w >= n) ? -ENAMETOOLONG : 0;
}

bool rotate_due(const struct rotate *r, const struct rec *rec, int64_t now_ns)
{
	if (now_ns < r->not_before_ns)
		return false;
	if (r->requested)
		return true;
	if (r->max_bytes && rec_bytes_written(rec) >= r->max_bytes)
		return true;
	return r->interval_ns > 0 && now_ns - r->seg_start_ns >= r->interval_ns;
}

int rotate_file_id(uint64_t *id)
{
	*id = 0;
	while (getrandom(id, sizeof(*id), 0) != (ssize_t)sizeof(*id))
		if (errno != EINTR)
			return -errno;
	return 0;
}

int rotate_now(struct rotate *r, struct rec *rec, const struct rec_end *ends, int64_t now_ns,
	       int *why)
{
	char path[PATH_MAX];
	uint64_t id;
	int err;

	*why = 0;
	err = rotate_segment_path(r->first, r->index + 1, path, sizeof(path));
	if (!err)
		err = rotate_file_id(&id);
	if (!err)
		err = rec_rotate(rec, path, id, ends, now_ns);
	if (err == 0) {
		strcpy(r->current, path);
		r->index++;
		r->seg_start_ns = now_ns;
		r->requested = false;
		r->warned = false;
		r->not_before_ns = 0;
		return 0;
	}
	if (rec_error(rec))
		return rec_error(rec);
	/* The new file could not be created: go on in this one, try again later. */
	*why = err;
	r->not_before_ns = now_ns + ROTATE_RETRY_NS;
	r->requested = false;
	return 0;
}
