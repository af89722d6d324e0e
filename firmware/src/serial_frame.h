/* serial_frame.h - the serial stream's framing (docs/format.md, "Serial stream"): COBS with a
 * 0x00 delimiter around a 16-byte frame header, the body (a file header or one block, the exact
 * bytes of the recording) and a CRC-32. Pure functions, no I/O, no state.
 *
 * On the wire a frame is COBS(F) followed by one 0x00, where F is
 *   u8 type (SFRAME_HEADER, SFRAME_BLOCK), u8 version (1), u16 reserved (0), u32 frame_seq,
 *   u32 dropped, u32 body_len, body, u32 crc (CRC-32 of F's bytes before it),
 * every integer little-endian.
 *
 * Error rule: int calls return a length (>= 0) or a negative errno: -EINVAL for arguments out of
 * range, -EMSGSIZE when the output buffer is too small, -EBADMSG for bytes that are not a valid
 * frame (COBS, length, version or CRC).
 */
#ifndef IMULOG_SERIAL_FRAME_H
#define IMULOG_SERIAL_FRAME_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#define SFRAME_VERSION 1
#define SFRAME_HEAD_LEN 16            /* type, version, reserved, frame_seq, dropped, body_len */
#define SFRAME_CRC_LEN 4
#define SFRAME_OVERHEAD (SFRAME_HEAD_LEN + SFRAME_CRC_LEN)
#define SFRAME_MAX_BODY (1048576u + 32u) /* a block with the format's largest payload */

enum sframe_type { SFRAME_HEADER = 1, SFRAME_BLOCK = 2 };

struct sframe {
	uint8_t type;
	uint32_t seq;
	uint32_t dropped;
	const uint8_t *body;  /* decode: points into the caller's work buffer */
	size_t body_len;
};

/* COBS-encoded length of n bytes in the worst case (no zero byte in them): n + ceil(n/254),
 * at least 1. */
size_t cobs_max_encoded(size_t n);
/* Encode n bytes of in into out (cap bytes); no delimiter. Returns the encoded length. */
ssize_t cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);
/* Decode n COBS bytes (no delimiter, no zero byte) into out (cap bytes); the decoded length,
 * -EBADMSG for a zero byte or a code that runs past the end. */
ssize_t cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

/* Bytes a frame with a body of body_len bytes takes on the wire, worst case, with its
 * delimiter. */
size_t sframe_max_wire(size_t body_len);
/* The frame f (type, seq, dropped, body) as wire bytes, delimiter included, into out (cap
 * bytes; sframe_max_wire(f->body_len) always suffices). work must hold SFRAME_OVERHEAD +
 * body_len bytes (the unencoded frame). Returns the wire length. */
ssize_t sframe_encode(const struct sframe *f, uint8_t *work, size_t work_cap, uint8_t *out,
		      size_t cap);
/* One frame's wire bytes without the delimiter (n bytes) into *f; work (cap bytes) receives the
 * decoded frame and f->body points into it. Returns the body length or -EBADMSG. */
ssize_t sframe_decode(const uint8_t *in, size_t n, uint8_t *work, size_t cap, struct sframe *f);

#endif
