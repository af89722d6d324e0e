/* test_crc32.c - CRC-32 (zlib) check value and incremental use. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "crc32.h"
#include "crc32_table.h"

/* The definition, one bit at a time (reflected 0xEDB88320). */
static uint32_t crc_bitwise(uint32_t crc, const uint8_t *p, size_t len)
{
	crc = ~crc;
	while (len--) {
		crc ^= *p++;
		for (int k = 0; k < 8; k++)
			crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
	}
	return ~crc;
}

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

/* Table k entry n = the CRC register after byte n followed by k zero bytes (no inversions). */
static void test_tables_match_the_definition(void **state)
{
	(void)state;
	for (unsigned int n = 0; n < 256; n++) {
		uint32_t c = n;

		for (int k = 0; k < 8; k++) {
			for (int b = 0; b < 8; b++)
				c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
			assert_int_equal(crc32_slice[k][n], c);
		}
	}
}

/* Every length 0..300 at every alignment 0..7, against the bitwise definition. */
static void test_every_length_and_alignment_matches_bitwise(void **state)
{
	uint8_t buf[320];
	uint32_t x = 12345;

	(void)state;
	for (size_t i = 0; i < sizeof(buf); i++) {
		x = x * 1103515245u + 12345u;
		buf[i] = (uint8_t)(x >> 16);
	}
	for (size_t off = 0; off < 8; off++)
		for (size_t len = 0; len <= 300; len++) {
			assert_int_equal(crc32_update(0, buf + off, len), crc_bitwise(0, buf + off, len));
			assert_int_equal(crc32_update(0xDEADBEEFu, buf + off, len),
					 crc_bitwise(0xDEADBEEFu, buf + off, len));
		}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_check_value),
		cmocka_unit_test(test_empty),
		cmocka_unit_test(test_known_vectors),
		cmocka_unit_test(test_incremental_equals_one_shot),
		cmocka_unit_test(test_detects_bit_flip),
		cmocka_unit_test(test_tables_match_the_definition),
		cmocka_unit_test(test_every_length_and_alignment_matches_bitwise),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
