/* imlog_reader.h - a small, independent parser of imulog v1.0/1.1 recordings for the C tests
 * (header-only). It shares no code with recorder.c: its own bitwise CRC and LE decoding, written
 * from docs/format.md. It checks every structural rule and records the blocks it finds. */
#ifndef IMULOG_TEST_IMLOG_READER_H
#define IMULOG_TEST_IMLOG_READER_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RD_MAX_BLOCKS 2048

struct rd_block {
	size_t offset;        /* of the sync */
	uint32_t seq;
	uint16_t type, len;
	uint32_t n;
	const uint8_t *payload;
};

struct rd_file {
	uint8_t *data;
	size_t size;
	uint32_t header_len;
	uint16_t n_sensors, desc_len, minor;
	uint64_t file_id, recording_id; /* 1.1 header extension (0 in 1.0) */
	uint32_t segment_index;
	struct rd_block blocks[RD_MAX_BLOCKS];
	int n_blocks;
	size_t tail;          /* bytes after the last complete block */
	char error[128];      /* first structural problem, or "" */
};

static inline uint32_t rd_crc(const uint8_t *p, size_t n, uint32_t crc)
{
	crc = ~crc;
	while (n--) {
		crc ^= *p++;
		for (int k = 0; k < 8; k++)
			crc = (crc & 1) ? (crc >> 1) ^ 0xEDB88320u : crc >> 1;
	}
	return ~crc;
}

static inline uint16_t rd_u16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static inline uint32_t rd_u32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline int64_t rd_i64(const uint8_t *p) { return (int64_t)((uint64_t)rd_u32(p) | (uint64_t)rd_u32(p + 4) << 32); }
static inline double rd_f64(const uint8_t *p)
{
	uint64_t u = (uint64_t)rd_u32(p) | (uint64_t)rd_u32(p + 4) << 32;
	double d;

	memcpy(&d, &u, 8);
	return d;
}

static inline int rd_fail(struct rd_file *f, const char *msg, size_t off)
{
	if (!f->error[0])
		snprintf(f->error, sizeof(f->error), "%s at offset %zu", msg, off);
	return -1;
}

static inline uint64_t rd_u64(const uint8_t *p) { return (uint64_t)rd_u32(p) | (uint64_t)rd_u32(p + 4) << 32; }

/* Parse the recording in data[0, size) (f takes ownership of data, a malloc'd buffer).
 * 0 if the whole file is well formed (a torn tail is reported in f->tail, not as an error). */
static inline int rd_parse_data(struct rd_file *f, uint8_t *data, size_t size)
{
	static const uint8_t magic[8] = { 0x89, 'I', 'M', 'U', 'L', 'O', 'G', 0x0A };
	static const uint8_t sync[8] = { 0xA5, 0x5A, 'I', 'M', 'B', 'L', 'K', 0x0D };
	size_t off, ext;
	uint32_t tag;

	memset(f, 0, sizeof(*f));
	f->data = data;
	f->size = size;
	if (f->size < 148 || memcmp(f->data, magic, 8))
		return rd_fail(f, "bad magic", 0);
	f->minor = rd_u16(f->data + 10);
	if (rd_u16(f->data + 8) != 1 || f->minor > 1)
		return rd_fail(f, "bad version", 8);
	f->header_len = rd_u32(f->data + 12);
	f->n_sensors = rd_u16(f->data + 136);
	f->desc_len = rd_u16(f->data + 138);
	ext = 144 + (size_t)f->n_sensors * f->desc_len + (f->minor ? 24 : 0);
	if (f->header_len % 8 || f->header_len > f->size || f->header_len > 65536 ||
	    f->header_len < ext + 4 || f->desc_len < (f->minor ? 152 : 128) ||
	    f->n_sensors < 1 || f->n_sensors > 16)
		return rd_fail(f, "bad header_len", 12);
	if (rd_u32(f->data + 16) || rd_u32(f->data + 20) || rd_u32(f->data + 140))
		return rd_fail(f, "flags/reserved not 0", 16);
	if (rd_crc(f->data, f->header_len - 4, 0) != rd_u32(f->data + f->header_len - 4))
		return rd_fail(f, "bad header crc", f->header_len - 4);
	for (size_t i = ext; i < f->header_len - 4; i++)
		if (f->data[i])
			return rd_fail(f, "header padding not 0", i);
	if (f->minor) {
		const uint8_t *x = f->data + ext - 24;

		f->file_id = rd_u64(x);
		f->recording_id = rd_u64(x + 8);
		f->segment_index = rd_u32(x + 16);
		if (rd_u32(x + 20))
			return rd_fail(f, "header extension reserved not 0", ext - 4);
	}
	tag = (uint32_t)f->file_id;

	off = f->header_len;
	while (off < f->size) {
		const uint8_t *b = f->data + off;
		struct rd_block *bl;
		uint32_t n, plen, crc;
		uint16_t type, len;

		if (f->size - off < 32) {
			f->tail = f->size - off;
			break;
		}
		if (memcmp(b, sync, 8))
			return rd_fail(f, "bad sync", off);
		type = rd_u16(b + 12);
		len = rd_u16(b + 14);
		n = rd_u32(b + 16);
		plen = rd_u32(b + 20);
		if (len < 4 || len % 4 || n < 1 || plen != n * len || plen > 1048576)
			return rd_fail(f, "inconsistent block header", off);
		if (rd_u32(b + 24) != tag)
			return rd_fail(f, "block file_tag is not the file's", off);
		if (f->size - off - 32 < plen) {
			f->tail = f->size - off;
			break;
		}
		crc = rd_crc(b + 8, 20, 0);
		crc = rd_crc(b + 32, plen, crc);
		if (crc != rd_u32(b + 28))
			return rd_fail(f, "bad block crc", off);
		if (f->n_blocks == RD_MAX_BLOCKS)
			return rd_fail(f, "too many blocks", off);
		if (rd_u32(b + 8) != (uint32_t)f->n_blocks)
			return rd_fail(f, "block_seq jump", off);
		for (uint32_t i = 0; i < n; i++) {
			const uint8_t *r = b + 32 + (size_t)i * len;

			if (r[0] != type || rd_u16(r + 2) != len)
				return rd_fail(f, "record header mismatch", off);
		}
		bl = &f->blocks[f->n_blocks++];
		*bl = (struct rd_block){ .offset = off, .seq = rd_u32(b + 8), .type = type, .len = len,
					 .n = n, .payload = b + 32 };
		off += 32 + plen;
	}
	return 0;
}

/* rd_parse_data on the contents of a file. */
static inline int rd_parse(struct rd_file *f, const char *path)
{
	FILE *fp = fopen(path, "rb");
	uint8_t *data;
	long sz;

	memset(f, 0, sizeof(*f));
	if (!fp)
		return rd_fail(f, "cannot open", 0);
	fseek(fp, 0, SEEK_END);
	sz = ftell(fp);
	fseek(fp, 0, SEEK_SET);
	data = malloc(sz > 0 ? (size_t)sz : 1);
	if (fread(data, 1, (size_t)sz, fp) != (size_t)sz) {
		fclose(fp);
		free(data);
		return rd_fail(f, "short read", 0);
	}
	fclose(fp);
	return rd_parse_data(f, data, (size_t)sz);
}

static inline const uint8_t *rd_record(const struct rd_block *b, uint32_t i)
{
	return b->payload + (size_t)i * b->len;
}

static inline const uint8_t *rd_desc(const struct rd_file *f, unsigned int i)
{
	return f->data + 144 + (size_t)i * f->desc_len;
}

static inline void rd_free(struct rd_file *f)
{
	free(f->data);
	f->data = NULL;
}

#endif
