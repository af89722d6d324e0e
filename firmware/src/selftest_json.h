/* selftest_json.h - imulogd --self-test --json: the self-test report as one JSON document.
 *
 * The document (docs/imulogd.md, "--self-test --json"):
 *
 *   {"format": "imulogd-self-test", "version": 1, "imulogd": "0.1.0", "bus": "/dev/i2c-1",
 *    "bus_error": null or "the bus open error", "pass": true|false,
 *    "chips": [{"sensor": "gyro", "part": "FXAS21002C", "address": 33, "status": "passed",
 *               "who_am_i": {"register": 12, "read": 215 or null, "expected": 215},
 *               "error": null or "one line", "unit": "dps", "range": 250,
 *               "axes": [{"axis": "x", "off": .., "on": .., "deflection": .., "lo": .., "hi": ..,
 *                         "pass": true}, ...]}, ...]}
 *
 * Numbers are plain JSON numbers (addresses and register values decimal); off, on, deflection
 * and pass are null for a chip that was not measured. "pass" is true when the bus opened and
 * every chip was measured with every axis inside its band.
 *
 * Error rule: returns 0, or -EIO if writing to f failed.
 */
#ifndef IMULOG_SELFTEST_JSON_H
#define IMULOG_SELFTEST_JSON_H

#include <stddef.h>
#include <stdio.h>

#include "selftest.h"

#define SELFTEST_JSON_VERSION 1

/* The report of n chips on bus; bus_error: why the bus could not be opened (then n = 0), or
 * NULL. */
int selftest_json_print(FILE *f, const char *bus, const char *bus_error,
			const struct selftest_chip *chips, size_t n);

#endif
