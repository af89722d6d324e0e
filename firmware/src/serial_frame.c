/* serial_frame.c - COBS framing of the serial stream (serial_frame.h, docs/format.md). */
#include "serial_frame.h"

#include <errno.h>
#include <string.h>

#include "crc32.h"

static void put_u32(uint8_t *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static uint32_t get_u32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

size_t cobs_max_encoded(size_t n)
{
	return n + n / 254 + 1;
}

/* Cheshire & Baker: each code byte k (1..255) is followed by k - 1 non-zero bytes; k < 255
 * stands for those bytes and one zero (the last code's zero is implied by the end). */
ssize_t cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
	size_t code_at = 0, o = 1;
	uint8_t code = 1;

	if (cap < 1)
		return -EMSGSIZE;
	for (size_t i = 0; i < n; i++) {
		if (in[i] == 0) {
			out[code_at] = code;
			code = 1;
			code_at = o++;
			if (o > cap)
				return -EMSGSIZE;
			continue;
		}
		if (o >= cap)
			return -EMSGSIZE;
		out[o++] = in[i];
		if (++code == 0xFF) {
			out[code_at] = code;
			code = 1;
			code_at = o++;
			if (o > cap)
				return -EMSGSIZE;
		}
	}
	out[code_at] = code;
	return (ssize_t)o;
}

ssize_t cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
	size_t i = 0, o = 0;

	while (i < n) {
		uint8_t code = in[i++];

		if (code == 0 || (size_t)code - 1 > n - i)
			return -EBADMSG;
		if ((size_t)code - 1 > cap - o)
			return -EMSGSIZE;
		for (uint8_t k = 1; k < code; k++) {
			if (in[i] == 0)
				return -EBADMSG;
			out[o++] = in[i++];
		}
		if (code < 0xFF && i < n) {
			if (o >= cap)
				return -EMSGSIZE;
			out[o++] = 0;
		}
	}
	return (ssize_t)o;
}

size_t sframe_max_wire(size_t body_len)
{
	return cobs_max_encoded(SFRAME_OVERHEAD + body_len) + 1;
}

ssize_t sframe_encode(const struct sframe *f, uint8_t *work, size_t work_cap, uint8_t *out,
		      size_t cap)
{
	size_t len;
	ssize_t w;

	if ((f->type != SFRAME_HEADER && f->type != SFRAME_BLOCK) || f->body_len > SFRAME_MAX_BODY ||
	    (f->body_len && !f->body))
		return -EINVAL;
	len = SFRAME_OVERHEAD + f->body_len;
	if (work_cap < len)
		return -EMSGSIZE;
	work[0] = f->type;
	work[1] = SFRAME_VERSION;
	work[2] = 0;
	work[3] = 0;
	put_u32(work + 4, f->seq);
	put_u32(work + 8, f->dropped);
	put_u32(work + 12, (uint32_t)f->body_len);
	if (f->body_len)
		memcpy(work + SFRAME_HEAD_LEN, f->body, f->body_len);
	put_u32(work + len - SFRAME_CRC_LEN, crc32_compute(work, len - SFRAME_CRC_LEN));
	if (cap < 1)
		return -EMSGSIZE;
	w = cobs_encode(work, len, out, cap - 1);
	if (w < 0)
		return w;
	out[w] = 0;
	return w + 1;
}

ssize_t sframe_decode(const uint8_t *in, size_t n, uint8_t *work, size_t cap, struct sframe *f)
{
	ssize_t len = cobs_decode(in, n, work, cap);
	uint32_t body;

	if (len < 0)
		return -EBADMSG; /* a frame longer than any valid one is not a frame either */
	if ((size_t)len < SFRAME_OVERHEAD || work[1] != SFRAME_VERSION ||
	    (work[0] != SFRAME_HEADER && work[0] != SFRAME_BLOCK))
		return -EBADMSG;
	body = get_u32(work + 12);
	if (body > SFRAME_MAX_BODY || (size_t)len != SFRAME_OVERHEAD + body)
		return -EBADMSG;
	if (get_u32(work + len - SFRAME_CRC_LEN) != crc32_compute(work, (size_t)len - SFRAME_CRC_LEN))
		return -EBADMSG;
	*f = (struct sframe){ .type = work[0], .seq = get_u32(work + 4),
			      .dropped = get_u32(work + 8), .body = work + SFRAME_HEAD_LEN,
			      .body_len = body };
	return (ssize_t)body;
}
