/* outpath.h - turn --out FILE|DIR into the recording's path.
 *
 * Error rule: returns 0 or a negative errno (-ENAMETOOLONG if buf is too small).
 */
#ifndef IMULOG_OUTPATH_H
#define IMULOG_OUTPATH_H

#include <stddef.h>
#include <stdint.h>

/* If out is an existing directory: out/imulog-YYYYMMDDTHHMMSSZ.imlog, named after real_ns (UTC).
 * Otherwise out itself. */
int outpath_resolve(const char *out, int64_t real_ns, char *buf, size_t n);

#endif
