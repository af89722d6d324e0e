/* test_crc32.c - CRC-32 (zlib) check value and incremental use. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "crc32.h"

static void test_check_value(void **state)
{
	(void)state;
	assert_int_equal(crc32_compute("123456789", 9), 0xCBF43926u);
}

static void test_empty(void **state)
{
	(void)state;
	assert_int_equal(crc32_compute("", 0), 0);
}

static void test_known_vectors(void **state)
{
	(void)state;
	/* zlib.crc32(b"a") and zlib.crc32(b"The quick brown fox jumps over the lazy dog") */
	assert_int_equal(crc32_compute("a", 1), 0xE8B7BE43u);
	assert_int_equal(crc32_compute("The quick brown fox jumps over the lazy dog", 43), 0x414FA339u);
}

static void test_incremental_equals_one_shot(void **state)
{
	uint8_t buf[1000];
	uint32_t one, inc;

	(void)state;
	for (size_t i = 0; i < sizeof(buf); i++)
		buf[i] = (uint8_t)(i * 7 + 3);
	one = crc32_compute(buf, sizeof(buf));
	for (size_t split = 0; split <= sizeof(buf); split += 37) {
		inc = crc32_update(0, buf, split);
		inc = crc32_update(inc, buf + split, sizeof(buf) - split);
		assert_int_equal(inc, one);
	}
	inc = 0;
	for (size_t i = 0; i < sizeof(buf); i++)
		inc = crc32_update(inc, buf + i, 1);
	assert_int_equal(inc, one);
}

static void test_detects_bit_flip(void **state)
{
	uint8_t buf[64] = { 0 };
	uint32_t a;

	(void)state;
	a = crc32_compute(buf, sizeof(buf));
	buf[17] ^= 0x10;
	assert_int_not_equal(crc32_compute(buf, sizeof(buf)), a);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_check_value),
		cmocka_unit_test(test_empty),
		cmocka_unit_test(test_known_vectors),
		cmocka_unit_test(test_incremental_equals_one_shot),
		cmocka_unit_test(test_detects_bit_flip),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
