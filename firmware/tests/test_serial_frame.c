/* test_serial_frame.c - COBS and the serial frame: known vectors, round trips, worst-case sizes
 * and every kind of damage (serial_frame.h). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "crc32.h"
#include "serial_frame.h"

static void check_vector(const uint8_t *in, size_t n, const uint8_t *want, size_t wn)
{
	uint8_t enc[64], dec[64];

	assert_int_equal(cobs_encode(in, n, enc, sizeof(enc)), wn);
	assert_memory_equal(enc, want, wn);
	assert_int_equal(cobs_decode(enc, wn, dec, sizeof(dec)), n);
	if (n)
		assert_memory_equal(dec, in, n);
}

/* The examples of Cheshire & Baker's COBS (as listed for it on Wikipedia). */
static void test_cobs_known_vectors(void **state)
{
	(void)state;
	check_vector((const uint8_t[]){ 0x00 }, 1, (const uint8_t[]){ 0x01, 0x01 }, 2);
	check_vector((const uint8_t[]){ 0x00, 0x00 }, 2, (const uint8_t[]){ 0x01, 0x01, 0x01 }, 3);
	check_vector((const uint8_t[]){ 0x00, 0x11, 0x00 }, 3,
		     (const uint8_t[]){ 0x01, 0x02, 0x11, 0x01 }, 4);
	check_vector((const uint8_t[]){ 0x11, 0x22, 0x00, 0x33 }, 4,
		     (const uint8_t[]){ 0x03, 0x11, 0x22, 0x02, 0x33 }, 5);
	check_vector((const uint8_t[]){ 0x11, 0x22, 0x33, 0x44 }, 4,
		     (const uint8_t[]){ 0x05, 0x11, 0x22, 0x33, 0x44 }, 5);
	check_vector((const uint8_t[]){ 0x11, 0x00, 0x00, 0x00 }, 4,
		     (const uint8_t[]){ 0x02, 0x11, 0x01, 0x01, 0x01 }, 5);
	check_vector(NULL, 0, (const uint8_t[]){ 0x01 }, 1);
}

/* 254 non-zero bytes: one 0xFF block; this encoder then ends with a code 0x01 (no bytes, no
 * zero), and a decoder takes the form without it too. */
static void test_cobs_full_block(void **state)
{
	uint8_t in[254], enc[300], dec[300];

	(void)state;
	for (int i = 0; i < 254; i++)
		in[i] = (uint8_t)(i + 1);
	assert_int_equal(cobs_encode(in, 254, enc, sizeof(enc)), 256);
	assert_int_equal(enc[0], 0xFF);
	assert_int_equal(enc[255], 0x01);
	assert_int_equal(cobs_decode(enc, 256, dec, sizeof(dec)), 254);
	assert_memory_equal(dec, in, 254);
	assert_int_equal(cobs_decode(enc, 255, dec, sizeof(dec)), 254);
	assert_memory_equal(dec, in, 254);
}

static uint64_t rng(uint64_t *s)
{
	*s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
	return *s >> 33;
}

/* Round trips of random data with few, many and no zeros, at the lengths around 254. */
static void test_cobs_round_trip_and_bound(void **state)
{
	static const size_t lens[] = { 1, 2, 253, 254, 255, 507, 508, 509, 1000, 4096 };
	uint8_t *in = malloc(4096), *enc = malloc(5000), *dec = malloc(5000);
	uint64_t s = 7;

	(void)state;
	for (size_t li = 0; li < sizeof(lens) / sizeof(lens[0]); li++)
		for (int zeros = 0; zeros < 3; zeros++) {
			size_t n = lens[li];
			ssize_t e;

			for (size_t i = 0; i < n; i++) {
				uint8_t b = (uint8_t)rng(&s);

				in[i] = zeros == 0 ? (uint8_t)(b | 1) : zeros == 1 ? (b < 8 ? 0 : b) : 0;
			}
			e = cobs_encode(in, n, enc, 5000);
			assert_true(e > 0 && (size_t)e <= cobs_max_encoded(n));
			if (zeros == 0) /* no zero at all: the worst case, exactly */
				assert_int_equal(e, cobs_max_encoded(n));
			assert_null(memchr(enc, 0, (size_t)e));
			assert_int_equal(cobs_decode(enc, (size_t)e, dec, 5000), n);
			assert_memory_equal(dec, in, n);
			/* one byte short of the encoded length: refused, never overrun */
			assert_int_equal(cobs_encode(in, n, enc, (size_t)e - 1), -EMSGSIZE);
		}
	free(in);
	free(enc);
	free(dec);
}

static void test_cobs_decode_rejects(void **state)
{
	uint8_t out[16];

	(void)state;
	assert_int_equal(cobs_decode((const uint8_t[]){ 0x03, 0x11 }, 2, out, 16), -EBADMSG);
	assert_int_equal(cobs_decode((const uint8_t[]){ 0x02, 0x00 }, 2, out, 16), -EBADMSG);
	assert_int_equal(cobs_decode((const uint8_t[]){ 0x00 }, 1, out, 16), -EBADMSG);
	assert_int_equal(cobs_decode((const uint8_t[]){ 0x05, 1, 2, 3, 4 }, 5, out, 2), -EMSGSIZE);
}

static const uint8_t body[] = { 0xA5, 0x5A, 'I', 'M', 'B', 'L', 'K', 0x0D, 0, 0, 0, 0,
				1, 0, 24, 0, 0, 0, 0, 0 };

/* A frame's fields in the documented order (docs/format.md, "Serial stream"). */
static void test_frame_layout(void **state)
{
	struct sframe f = { .type = SFRAME_BLOCK, .seq = 0x01020304, .dropped = 5, .body = body,
			    .body_len = sizeof(body) };
	uint8_t work[64], wire[64], dec[64];
	ssize_t n = sframe_encode(&f, work, sizeof(work), wire, sizeof(wire));
	const uint8_t head[16] = { 2, 1, 0, 0, 4, 3, 2, 1, 5, 0, 0, 0, sizeof(body), 0, 0, 0 };
	uint32_t crc;

	(void)state;
	assert_true(n > 0 && (size_t)n <= sframe_max_wire(sizeof(body)));
	assert_int_equal(wire[n - 1], 0);
	assert_null(memchr(wire, 0, (size_t)n - 1));
	assert_int_equal(cobs_decode(wire, (size_t)n - 1, dec, sizeof(dec)), 16 + sizeof(body) + 4);
	assert_memory_equal(dec, head, 16);
	assert_memory_equal(dec + 16, body, sizeof(body));
	crc = crc32_compute(dec, 16 + sizeof(body));
	assert_int_equal(dec[36] | dec[37] << 8 | dec[38] << 16 | (uint32_t)dec[39] << 24, crc);
}

static void test_frame_round_trip(void **state)
{
	struct sframe f = { .type = SFRAME_HEADER, .seq = 7, .dropped = 0xFFFFFFFF, .body = body,
			    .body_len = sizeof(body) }, g;
	uint8_t work[64], wire[64], dec[64];
	ssize_t n = sframe_encode(&f, work, sizeof(work), wire, sizeof(wire));

	(void)state;
	assert_int_equal(sframe_decode(wire, (size_t)n - 1, dec, sizeof(dec), &g), sizeof(body));
	assert_int_equal(g.type, SFRAME_HEADER);
	assert_int_equal(g.seq, 7);
	assert_int_equal(g.dropped, 0xFFFFFFFF);
	assert_int_equal(g.body_len, sizeof(body));
	assert_memory_equal(g.body, body, sizeof(body));
	/* an empty body is a frame too */
	f.body_len = 0;
	n = sframe_encode(&f, work, sizeof(work), wire, sizeof(wire));
	assert_int_equal(sframe_decode(wire, (size_t)n - 1, dec, sizeof(dec), &g), 0);
}

/* Every single flipped bit, every dropped byte and every truncation is caught. */
static void test_frame_damage_is_caught(void **state)
{
	struct sframe f = { .type = SFRAME_BLOCK, .seq = 3, .body = body, .body_len = sizeof(body) },
		      g;
	uint8_t work[64], wire[64], bad[64], dec[64];
	size_t n = (size_t)sframe_encode(&f, work, sizeof(work), wire, sizeof(wire)) - 1;

	(void)state;
	for (size_t i = 0; i < n; i++)
		for (int b = 0; b < 8; b++) {
			memcpy(bad, wire, n);
			bad[i] ^= (uint8_t)(1u << b);
			assert_int_equal(sframe_decode(bad, n, dec, sizeof(dec), &g), -EBADMSG);
		}
	for (size_t i = 0; i < n; i++) {
		memcpy(bad, wire, i);
		memcpy(bad + i, wire + i + 1, n - i - 1);
		assert_int_equal(sframe_decode(bad, n - 1, dec, sizeof(dec), &g), -EBADMSG);
		assert_int_equal(sframe_decode(wire, i, dec, sizeof(dec), &g), -EBADMSG);
	}
}

static void test_frame_rejects_bad_arguments(void **state)
{
	struct sframe f = { .type = 3, .body = body, .body_len = sizeof(body) };
	uint8_t work[64], wire[64];

	(void)state;
	assert_int_equal(sframe_encode(&f, work, sizeof(work), wire, sizeof(wire)), -EINVAL);
	f.type = SFRAME_BLOCK;
	f.body_len = SFRAME_MAX_BODY + 1;
	assert_int_equal(sframe_encode(&f, work, sizeof(work), wire, sizeof(wire)), -EINVAL);
	f.body_len = sizeof(body);
	assert_int_equal(sframe_encode(&f, work, 10, wire, sizeof(wire)), -EMSGSIZE);
	assert_int_equal(sframe_encode(&f, work, sizeof(work), wire, 20), -EMSGSIZE);
}

/* The largest body, with no zero byte anywhere in the frame, fits sframe_max_wire exactly:
 * the bound the sink sizes its buffer with. */
static void test_frame_worst_case_size(void **state)
{
	size_t len = SFRAME_MAX_BODY, cap = sframe_max_wire(len);
	uint8_t *b = malloc(len), *work = malloc(SFRAME_OVERHEAD + len), *wire = malloc(cap);
	uint8_t *dec = malloc(SFRAME_OVERHEAD + len);
	struct sframe f = { .type = SFRAME_BLOCK, .seq = 0x01010101, .dropped = 0x01010101,
			    .body = b, .body_len = len }, g;
	ssize_t n;

	(void)state;
	memset(b, 0xAB, len);
	n = sframe_encode(&f, work, SFRAME_OVERHEAD + len, wire, cap);
	assert_true(n > 0 && (size_t)n <= cap);
	assert_true((size_t)n >= cap - 8); /* the frame header's zero bytes save a few */
	assert_int_equal(sframe_decode(wire, (size_t)n - 1, dec, SFRAME_OVERHEAD + len, &g), len);
	assert_memory_equal(g.body, b, len);
	free(b);
	free(work);
	free(wire);
	free(dec);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_cobs_known_vectors),
		cmocka_unit_test(test_cobs_full_block),
		cmocka_unit_test(test_cobs_round_trip_and_bound),
		cmocka_unit_test(test_cobs_decode_rejects),
		cmocka_unit_test(test_frame_layout),
		cmocka_unit_test(test_frame_round_trip),
		cmocka_unit_test(test_frame_damage_is_caught),
		cmocka_unit_test(test_frame_rejects_bad_arguments),
		cmocka_unit_test(test_frame_worst_case_size),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
