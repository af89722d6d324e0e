/* test_selftest_json.c - the --self-test report's pieces that need no bus: the classification
 * of a failed step (status, message, WHO_AM_I read), the status names, and the JSON document
 * (measured, absent and wrong-WHO_AM_I chips, a bus that did not open, string escaping, a
 * write failure). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "selftest.h"
#include "selftest_json.h"

static void gyro_chip(struct selftest_chip *ch)
{
	memset(ch, 0, sizeof(*ch));
	ch->sensor = "gyro";
	selftest_fxas_spec(0x21, 200.0, &ch->spec);
}

static void accel_chip(struct selftest_chip *ch)
{
	memset(ch, 0, sizeof(*ch));
	ch->sensor = "accel";
	selftest_mma_spec(0x1D, 200.0, &ch->spec);
}

/* selftest_json_print into out (NUL-terminated); returns its result. */
static int json_to(char *out, size_t n, const char *bus, const char *bus_error,
		   const struct selftest_chip *chips, size_t count)
{
	FILE *m = fmemopen(out, n, "w");
	int r;

	assert_non_null(m);
	r = selftest_json_print(m, bus, bus_error, chips, count);
	fclose(m);
	return r;
}

static void test_status_names(void **state)
{
	(void)state;
	assert_string_equal(selftest_status_name(SELFTEST_PASSED), "passed");
	assert_string_equal(selftest_status_name(SELFTEST_FAILED), "failed");
	assert_string_equal(selftest_status_name(SELFTEST_ABSENT), "absent");
	assert_string_equal(selftest_status_name(SELFTEST_WRONG_ID), "wrong_who_am_i");
	assert_string_equal(selftest_status_name(SELFTEST_ERROR), "error");
	assert_string_equal(selftest_status_name((enum selftest_status)99), "?");
}

static void test_chip_error_classes(void **state)
{
	struct selftest_chip ch;
	const struct chip_fault id = { .valid = true, .what = "WHO_AM_I", .reg = 0x0C,
				       .expected = 0xD7, .actual = 0x2A };

	(void)state;
	gyro_chip(&ch);
	selftest_chip_error(&ch, "/dev/i2c-1", "probe", -ENXIO, NULL);
	assert_int_equal(ch.status, SELFTEST_ABSENT);
	assert_false(ch.id_read);
	assert_string_equal(ch.error, "no FXAS21002C at 0x21 on /dev/i2c-1: No such device or "
				      "address");
	gyro_chip(&ch);
	selftest_chip_error(&ch, "/dev/i2c-1", "probe", -EREMOTEIO, NULL);
	assert_int_equal(ch.status, SELFTEST_ABSENT); /* a NACKing chip counts as not there */

	gyro_chip(&ch);
	selftest_chip_error(&ch, "/dev/i2c-1", "probe", -ENODEV, &id);
	assert_int_equal(ch.status, SELFTEST_WRONG_ID);
	assert_true(ch.id_read);
	assert_int_equal(ch.id, 0x2A);
	assert_string_equal(ch.error, "FXAS21002C at 0x21 on /dev/i2c-1: WHO_AM_I (reg 0x0C) "
				      "reads 0x2A, expected 0xD7");

	accel_chip(&ch);
	selftest_chip_error(&ch, "/dev/i2c-3", "self-test", -EIO, NULL);
	assert_int_equal(ch.status, SELFTEST_ERROR);
	assert_string_equal(ch.error, "MMA8451Q at 0x1D on /dev/i2c-3: self-test: the self-test "
				      "bit did not take");
	accel_chip(&ch);
	selftest_chip_error(&ch, "/dev/i2c-3", "self-test", -ETIMEDOUT, NULL);
	assert_string_equal(ch.error, "MMA8451Q at 0x1D on /dev/i2c-3: self-test: no new data "
				      "(ZYXDR never set)");
	accel_chip(&ch);
	selftest_chip_error(&ch, "/dev/i2c-3", "configuration", -EIO, &id);
	assert_int_equal(ch.status, SELFTEST_ERROR);
	assert_non_null(strstr(ch.error, "configuration failed: Input/output error"));
}

static void test_json_measured_and_absent(void **state)
{
	struct selftest_chip chips[2];
	char out[8192];

	(void)state;
	gyro_chip(&chips[0]);
	chips[0].status = SELFTEST_FAILED;
	chips[0].id_read = true;
	chips[0].id = 0xD7;
	for (int a = 0; a < 3; a++) {
		chips[0].res.off[a] = 0.25;
		chips[0].res.on[a] = 64.25;
		chips[0].res.deflection[a] = 64.0;
		chips[0].res.pass[a] = a != 1;
	}
	accel_chip(&chips[1]);
	selftest_chip_error(&chips[1], "/dev/i2c-1", "probe", -ENXIO, NULL);
	assert_int_equal(json_to(out, sizeof(out), "/dev/i2c-1", NULL, chips, 2), 0);

	assert_non_null(strstr(out, "\"format\": \"imulogd-self-test\", \"version\": 1"));
	assert_non_null(strstr(out, "\"bus\": \"/dev/i2c-1\", \"bus_error\": null, "
				    "\"pass\": false"));
	assert_non_null(strstr(out, "{\"sensor\": \"gyro\", \"part\": \"FXAS21002C\", "
				    "\"address\": 33, \"status\": \"failed\""));
	assert_non_null(strstr(out, "\"who_am_i\": {\"register\": 12, \"read\": 215, "
				    "\"expected\": 215}"));
	assert_non_null(strstr(out, "\"unit\": \"dps\", \"range\": 250"));
	assert_non_null(strstr(out, "{\"axis\": \"x\", \"off\": 0.25, \"on\": 64.25, "
				    "\"deflection\": 64, \"lo\": 50, \"hi\": 80, \"pass\": true}"));
	assert_non_null(strstr(out, "\"axis\": \"y\", \"off\": 0.25, \"on\": 64.25, "
				    "\"deflection\": 64, \"lo\": 50, \"hi\": 80, \"pass\": false}"));
	/* the absent chip: no WHO_AM_I read, its reason, its bands, no measurement */
	assert_non_null(strstr(out, "\"address\": 29, \"status\": \"absent\""));
	assert_non_null(strstr(out, "\"who_am_i\": {\"register\": 13, \"read\": null, "
				    "\"expected\": 26}"));
	assert_non_null(strstr(out, "\"error\": \"no MMA8451Q at 0x1D on /dev/i2c-1: No such "
				    "device or address\", \"unit\": \"g\", \"range\": 4"));
	assert_non_null(strstr(out, "{\"axis\": \"z\", \"off\": null, \"on\": null, "
				    "\"deflection\": null, \"lo\": 0.495849609, \"hi\": 1.48754883, "
				    "\"pass\": null}"));
	assert_string_equal(out + strlen(out) - 7, "\n  ]\n}\n");
}

static void test_json_pass_only_when_all_passed(void **state)
{
	struct selftest_chip chips[2];
	char out[8192];

	(void)state;
	gyro_chip(&chips[0]);
	accel_chip(&chips[1]);
	chips[0].status = chips[1].status = SELFTEST_PASSED;
	assert_int_equal(json_to(out, sizeof(out), "/dev/i2c-1", NULL, chips, 2), 0);
	assert_non_null(strstr(out, "\"pass\": true,"));
	assert_int_equal(json_to(out, sizeof(out), "/dev/i2c-1", NULL, chips, 1), 0);
	assert_non_null(strstr(out, "\"pass\": true,"));
	chips[1].status = SELFTEST_WRONG_ID;
	assert_int_equal(json_to(out, sizeof(out), "/dev/i2c-1", NULL, chips, 2), 0);
	assert_non_null(strstr(out, "\"pass\": false,"));
}

static void test_json_bus_error_and_escaping(void **state)
{
	char out[1024];

	(void)state;
	assert_int_equal(json_to(out, sizeof(out), "/dev/i2c-\"7\\", "cannot open:\tno\n", NULL, 0),
			 0);
	assert_non_null(strstr(out, "\"bus\": \"/dev/i2c-\\\"7\\\\\", "
				    "\"bus_error\": \"cannot open:\\u0009no\\u000a\", "
				    "\"pass\": false,\n  \"chips\": []\n}\n"));
}

static void test_json_write_failure(void **state)
{
	struct selftest_chip ch;
	char out[64];

	(void)state;
	gyro_chip(&ch);
	ch.status = SELFTEST_PASSED;
	FILE *m = fmemopen(out, sizeof(out), "w");

	assert_non_null(m);
	setvbuf(m, NULL, _IONBF, 0);
	assert_int_equal(selftest_json_print(m, "/dev/i2c-1", NULL, &ch, 1), -EIO);
	fclose(m);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_status_names),
		cmocka_unit_test(test_chip_error_classes),
		cmocka_unit_test(test_json_measured_and_absent),
		cmocka_unit_test(test_json_pass_only_when_all_passed),
		cmocka_unit_test(test_json_bus_error_and_escaping),
		cmocka_unit_test(test_json_write_failure),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
