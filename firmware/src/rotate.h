/* rotate.h - when and where a recording continues in a new segment (format.md §4.1).
 *
 * A rotation is due when the current segment holds max_bytes or more (rec_bytes_written), when
 * interval_ns has passed since the segment began, or when one was requested (SIGHUP). Segment k
 * of a recording whose first file is DIR/NAME.imlog is DIR/NAME.sKKK.imlog (k >= 1, at least
 * three digits), so a directory listing sorts the segments after their first file; a first
 * file without the .imlog suffix gets .sKKK appended. The recorder does the work (rec_rotate:
 * END records ROTATED, fsync, close, new header with segment_index + 1); this file only decides
 * and names. A segment that cannot be created (the name exists, the disk is full) leaves the
 * recording in the current file: one warning, and the next try no sooner than
 * ROTATE_RETRY_NS later.
 *
 * Error rule: int calls return 0 or a negative errno. No global state.
 */
#ifndef IMULOG_ROTATE_H
#define IMULOG_ROTATE_H

#include <limits.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "recorder.h"

#define ROTATE_RETRY_NS 10000000000LL /* 10 s after a failed rotation */

struct rotate {
	char first[PATH_MAX];      /* path of segment 0 */
	char current[PATH_MAX];    /* path of the current segment */
	uint64_t max_bytes;        /* 0: no size rule */
	int64_t interval_ns;       /* 0: no time rule */
	unsigned int index;        /* current segment */
	int64_t seg_start_ns;      /* when the current segment began */
	int64_t not_before_ns;     /* after a failure: no new try before this */
	bool requested;            /* a rotation was asked for (SIGHUP) */
	bool warned;               /* the failure of the current attempt was reported */
};

/* -ENAMETOOLONG if path, or the name of any of its segments, does not fit in PATH_MAX. */
int rotate_init(struct rotate *r, const char *path, uint64_t max_bytes, int64_t interval_ns,
		int64_t now_ns);
/* The path of segment index (>= 1) of the recording whose first file is first. */
int rotate_segment_path(const char *first, unsigned int index, char *buf, size_t n);
bool rotate_due(const struct rotate *r, const struct rec *rec, int64_t now_ns);
/* Start segment index + 1 now (ends: the per-sensor totals so far). 0 when done or when the new
 * file could not be created (then the recording goes on in the current segment: *why says why,
 * and r->warned tells whether that was already reported); a negative errno only for a failure
 * of the current file (the recorder's sticky error). */
int rotate_now(struct rotate *r, struct rec *rec, const struct rec_end *ends, int64_t now_ns,
	       int *why);
/* A random 64-bit file id (getrandom). */
int rotate_file_id(uint64_t *id);

#endif
