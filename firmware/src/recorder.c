/* recorder.c - imulog format v1.1 writer (docs/format.md; every byte little-endian). */
#include "recorder.h"

#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "crc32.h"
#include "rec_writer.h"
#include "serial_baud.h"
#include "serial_frame.h"
#include "serial_sink.h"

static const uint8_t rec_magic[8] = { 0x89, 'I', 'M', 'U', 'L', 'O', 'G', 0x0A };
static const uint8_t rec_sync[8] = { 0xA5, 0x5A, 'I', 'M', 'B', 'L', 'K', 0x0D };

/* Pending blocks, in flush order: GAP and DRAIN before SAMPLE (format.md §4). END is written by
 * rec_close and rec_rotate only. */
enum { P_EVENT, P_GAP, P_DRAIN, P_SAMPLE, P_TEMP, P_COUNT };

static const struct {
	uint16_t type;
	uint16_t len;
	uint32_t cap;
} pending_spec[P_COUNT] = {
	[P_EVENT] = { REC_TYPE_EVENT, REC_LEN_EVENT, 256 },
	[P_GAP] = { REC_TYPE_GAP, REC_LEN_GAP, 1024 },
	[P_DRAIN] = { REC_TYPE_DRAIN, REC_LEN_DRAIN, 1024 },
	[P_SAMPLE] = { REC_TYPE_SAMPLE, REC_LEN_SAMPLE, REC_SAMPLE_BLOCK_MAX },
	[P_TEMP] = { REC_TYPE_TEMP, REC_LEN_TEMP, 256 },
};

struct pending {
	uint8_t *buf;     /* REC_BLOCK_HEADER_LEN bytes of room, then cap records */
	uint32_t n;
	int64_t first_ns; /* time of the first pending record */
};

struct rec {
	struct rec_writer *w;
	char *path;
	int err;          /* sticky: ours or the writer's */
	uint32_t block_seq;
	uint32_t file_tag; /* low 32 bits of file_id, in every block header */
	uint64_t bytes;   /* in the current segment */
	unsigned int n_sensors;
	bool dirty;       /* written since the last fsync */
	int64_t last_fsync_ns;
	int64_t fsync_interval_ns;
	uint8_t *hdr;     /* the encoded header, re-used (patched) for the next segment */
	size_t hdr_len;
	struct pending p[P_COUNT];
	struct serial_sink *sink;   /* or NULL */
	int64_t last_hdr_ns;        /* when the header was last sent to the sink */
	int64_t last_drop_event_ns; /* when the last STREAM_DROP EVENT was written */
	uint32_t drops_reported;    /* the sink's drop count in that EVENT */
};

/* ---- little-endian encoding ---- */

static void put_u16(uint8_t *p, uint16_t v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u64(uint8_t *p, uint64_t v)
{
	for (int i = 0; i < 8; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static void put_i64(uint8_t *p, int64_t v)
{
	put_u64(p, (uint64_t)v);
}

static void put_f64(uint8_t *p, double v)
{
	uint64_t u;

	memcpy(&u, &v, sizeof(u));
	put_u64(p, u);
}

/* char[n]: NUL-padded, no terminator needed if it fills the field. */
static void put_str(uint8_t *p, size_t n, const char *s)
{
	size_t l = s ? strnlen(s, n) : 0;

	memset(p, 0, n);
	if (l)
		memcpy(p, s, l);
}

/* ---- errors ---- */

/* The sticky error: ours, or the writer thread's first failure. */
static int check(struct rec *r)
{
	if (!r->err)
		r->err = recw_error(r->w);
	return r->err;
}

static int fail(struct rec *r, int err)
{
	if (err == -ENOBUFS) /* a full queue: nothing was queued, and it is not sticky */
		return err;
	if (!r->err)
		r->err = err;
	return r->err;
}

/* ---- header ---- */

static void encode_descriptor(uint8_t *d, unsigned int id, const struct rec_sensor *s)
{
	const struct sensor_info *in = &s->info;

	memset(d, 0, REC_SENSOR_DESC_LEN);
	d[0] = (uint8_t)id;
	d[1] = (uint8_t)in->kind;
	d[2] = 3;
	d[3] = in->who_am_i;
	put_str(d + 4, 16, in->chip);
	put_u16(d + 20, s->i2c_bus);
	d[22] = s->i2c_addr;
	d[23] = in->raw_bits;
	put_f64(d + 24, in->odr_hz);
	put_f64(d + 32, in->full_scale);
	put_f64(d + 40, in->scale);
	put_str(d + 48, 16, in->unit);
	put_str(d + 64, 16, in->range_label);
	put_str(d + 80, 16, in->oversampling);
	put_str(d + 96, 4, "XYZ");
	d[100] = 1; /* axis_sign: +1 +1 +1 (chip frame) in 1.0 */
	d[101] = 1;
	d[102] = 1;
	d[103] = in->has_temp ? 1 : 0;
	put_f64(d + 104, in->has_temp ? in->temp_scale : 0.0);
	for (unsigned int i = 0; i < in->n_config_regs && i < SENSOR_MAX_CONFIG_REGS; i++) {
		d[112 + 2 * i] = in->config_regs[i][0];
		d[113 + 2 * i] = in->config_regs[i][1];
	}
	/* 1.1 (format.md §1.1, offsets 128..151) */
	d[128] = s->acq_mode;
	d[129] = s->fifo_watermark;
	d[130] = s->int_wired ? 1 : 0;
	put_i64(d + 136, s->poll_period_ns);
	put_i64(d + 144, s->ts_error_bound_ns);
}

/* Offset of the 1.1 header extension (format.md §1.2): right after the descriptors. */
static size_t ext_offset(unsigned int n_sensors)
{
	return REC_HEADER_FIXED_LEN + (size_t)n_sensors * REC_SENSOR_DESC_LEN;
}

/* Encode the header into r->hdr (kept for the next segments). */
static int encode_header(struct rec *r, const struct rec_header *h)
{
	size_t len = ext_offset(h->n_sensors) + REC_HEADER_EXT_LEN + 4;
	char host[65];
	uint8_t *b;

	len = (len + 7) & ~(size_t)7;
	b = calloc(1, len);
	if (!b)
		return -ENOMEM;
	memcpy(b, rec_magic, 8);
	put_u16(b + 8, REC_VERSION_MAJOR);
	put_u16(b + 10, REC_VERSION_MINOR);
	put_u32(b + 12, (uint32_t)len);
	put_u32(b + 16, 0); /* compat_flags */
	put_u32(b + 20, 0); /* incompat_flags */
	put_i64(b + 24, h->t0_real_ns);
	put_i64(b + 32, h->t0_mono_ns);
	if (h->hostname) {
		put_str(b + 40, 64, h->hostname);
	} else {
		memset(host, 0, sizeof(host));
		if (gethostname(host, sizeof(host) - 1) < 0)
			host[0] = '\0';
		put_str(b + 40, 64, host);
	}
	put_str(b + 104, 32, h->daemon_version);
	put_u16(b + 136, (uint16_t)h->n_sensors);
	put_u16(b + 138, REC_SENSOR_DESC_LEN);
	put_u32(b + 140, 0);
	for (unsigned int i = 0; i < h->n_sensors; i++)
		encode_descriptor(b + REC_HEADER_FIXED_LEN + i * REC_SENSOR_DESC_LEN, i, &h->sensors[i]);
	r->hdr = b;
	r->hdr_len = len;
	return 0;
}

/* Set the segment's identity in the kept header and its CRC; the blocks get the new tag. */
static void set_segment(struct rec *r, uint64_t file_id, uint64_t recording_id,
			uint32_t segment_index)
{
	uint8_t *x = r->hdr + ext_offset(r->n_sensors);

	put_u64(x, file_id);
	put_u64(x + 8, recording_id);
	put_u32(x + 16, segment_index);
	put_u32(x + 20, 0);
	put_u32(r->hdr + r->hdr_len - 4, crc32_compute(r->hdr, r->hdr_len - 4));
	r->file_tag = (uint32_t)file_id;
	r->block_seq = 0;
	r->bytes = 0;
}

static uint32_t get_u32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const uint8_t *p)
{
	return (uint64_t)get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

/* ---- blocks ---- */

/* Fill in the header of the block in buf as block_seq seq; returns its total length. */
static size_t seal_block(struct rec *r, uint8_t *buf, uint32_t seq, uint16_t type, uint16_t len,
			 uint32_t n)
{
	uint32_t payload = n * len;
	uint32_t crc;

	memcpy(buf, rec_sync, 8);
	put_u32(buf + 8, seq);
	put_u16(buf + 12, type);
	put_u16(buf + 14, len);
	put_u32(buf + 16, n);
	put_u32(buf + 20, payload);
	put_u32(buf + 24, r->file_tag);
	crc = crc32_update(0, buf + 8, 20);
	crc = crc32_update(crc, buf + REC_BLOCK_HEADER_LEN, payload);
	put_u32(buf + 28, crc);
	return REC_BLOCK_HEADER_LEN + (size_t)payload;
}

/* Hand n sealed buffers (blocks, or the header) to the writer, all or nothing, followed by an
 * fsync if sync (in the same hand-over). blocking: after a full queue, wait for it to drain and
 * try once more (an empty queue takes any one write). */
static int emit(struct rec *r, const uint8_t *const bufs[], const size_t lens[], unsigned int n,
		uint32_t n_blocks, bool blocking, bool sync)
{
	int err = recw_write(r->w, bufs, lens, n, sync);

	if (err == -ENOBUFS && blocking) {
		recw_wait(r->w);
		err = recw_write(r->w, bufs, lens, n, sync);
	}
	if (err < 0)
		return fail(r, err);
	for (unsigned int i = 0; i < n; i++) {
		r->bytes += lens[i];
		if (r->sink) /* a frame the stream cannot take is counted there, never waited for */
			(void)serial_sink_send(r->sink, bufs[i] == r->hdr ? SFRAME_HEADER : SFRAME_BLOCK,
					       bufs[i], lens[i]);
	}
	r->block_seq += n_blocks;
	r->dirty = !sync;
	return 0;
}

/* Complete every pending block, in flush order, as one hand-over to the writer (with an fsync
 * after them if sync). */
static int flush_pending(struct rec *r, bool blocking, bool sync)
{
	const uint8_t *bufs[P_COUNT];
	size_t lens[P_COUNT];
	unsigned int n = 0;
	int err;

	if (check(r))
		return r->err;
	for (int i = 0; i < P_COUNT; i++) {
		struct pending *p = &r->p[i];

		if (!p->n)
			continue;
		lens[n] = seal_block(r, p->buf, r->block_seq + n, pending_spec[i].type,
				     pending_spec[i].len, p->n);
		bufs[n++] = p->buf;
	}
	if (!n) {
		if (sync && r->dirty) {
			err = recw_fsync(r->w);
			if (err < 0)
				return fail(r, err);
			r->dirty = false;
		}
		return 0;
	}
	err = emit(r, bufs, lens, n, n, blocking, sync);
	if (err < 0)
		return err;
	for (int i = 0; i < P_COUNT; i++)
		r->p[i].n = 0;
	return 0;
}

int rec_flush(struct rec *r)
{
	int err = flush_pending(r, true, false);

	if (err < 0)
		return err;
	recw_wait(r->w);
	return check(r);
}

/* Reserve the next record of pending block i; NULL (and *err) if the recorder has failed or the
 * full block cannot be handed to the writer (-ENOBUFS: the record is refused). The record header
 * (type, sensor, len) is filled in, the rest zeroed. */
static uint8_t *reserve(struct rec *r, int i, uint8_t sensor_id, int64_t t_ns, int *err)
{
	struct pending *p = &r->p[i];
	uint8_t *rec;

	*err = check(r);
	if (*err)
		return NULL;
	if (p->n == pending_spec[i].cap) {
		*err = flush_pending(r, false, false);
		if (*err < 0)
			return NULL;
	}
	if (p->n == 0)
		p->first_ns = t_ns;
	rec = p->buf + REC_BLOCK_HEADER_LEN + (size_t)p->n * pending_spec[i].len;
	memset(rec, 0, pending_spec[i].len);
	rec[0] = (uint8_t)pending_spec[i].type;
	rec[1] = sensor_id;
	put_u16(rec + 2, pending_spec[i].len);
	p->n++;
	return rec;
}

/* A block that just became full is flushed at once (with all the others). The record is
 * stored either way: a full queue only leaves the block pending (the next record retries). */
static int after_append(struct rec *r, int i)
{
	int err = 0;

	if (r->p[i].n == pending_spec[i].cap)
		err = flush_pending(r, false, false);
	return err == -ENOBUFS ? 0 : err;
}

int rec_sample(struct rec *r, uint8_t sensor_id, uint32_t seq, int64_t t_mono_ns,
	       const int16_t raw[3], uint16_t flags)
{
	int err;
	uint8_t *p = reserve(r, P_SAMPLE, sensor_id, t_mono_ns, &err);

	if (!p)
		return err;
	put_u32(p + 4, seq);
	put_i64(p + 8, t_mono_ns);
	for (int i = 0; i < 3; i++)
		put_u16(p + 16 + 2 * i, (uint16_t)raw[i]);
	put_u16(p + 22, flags);
	return after_append(r, P_SAMPLE);
}

int rec_gap(struct rec *r, uint8_t sensor_id, uint32_t count, int64_t t_start_ns, int64_t t_end_ns,
	    uint32_t seq_first, uint16_t reason, uint16_t flags)
{
	int err;
	uint8_t *p = reserve(r, P_GAP, sensor_id, t_end_ns, &err);

	if (!p)
		return err;
	put_u32(p + 4, count);
	put_i64(p + 8, t_start_ns);
	put_i64(p + 16, t_end_ns);
	put_u32(p + 24, seq_first);
	put_u16(p + 28, reason);
	put_u16(p + 30, flags);
	return after_append(r, P_GAP);
}

int rec_temp(struct rec *r, uint8_t sensor_id, int16_t raw, int64_t t_mono_ns)
{
	int err;
	uint8_t *p = reserve(r, P_TEMP, sensor_id, t_mono_ns, &err);

	if (!p)
		return err;
	put_u16(p + 4, (uint16_t)raw);
	put_i64(p + 8, t_mono_ns);
	return after_append(r, P_TEMP);
}

int rec_event(struct rec *r, uint8_t sensor_id, uint16_t code, int64_t t_mono_ns, const char *text)
{
	int err;
	uint8_t *p = reserve(r, P_EVENT, sensor_id, t_mono_ns, &err);

	if (!p)
		return err;
	put_u16(p + 4, code);
	put_i64(p + 8, t_mono_ns);
	put_str(p + 16, 48, text);
	return after_append(r, P_EVENT);
}

int rec_drain(struct rec *r, uint8_t sensor_id, uint32_t seq_first, uint16_t n_samples,
	      uint8_t fifo_count, uint8_t flags, int64_t t_read_start_ns, int64_t t_read_end_ns,
	      int64_t t_edge_ns)
{
	int err;
	uint8_t *p = reserve(r, P_DRAIN, sensor_id, t_read_end_ns, &err);

	if (!p)
		return err;
	put_u32(p + 4, seq_first);
	put_u16(p + 8, n_samples);
	p[10] = fifo_count;
	p[11] = flags;
	put_u32(p + 12, 0);
	put_i64(p + 16, t_read_start_ns);
	put_i64(p + 24, t_read_end_ns);
	put_i64(p + 32, t_edge_ns);
	return after_append(r, P_DRAIN);
}

#define STREAM_DROP_EVENT_NS 1000000000LL /* at most one STREAM_DROP EVENT a second */

/* The serial stream's time rules: the header again every SERIAL_HEADER_INTERVAL_NS (a receiver
 * that joins late or lost it can start), and a STREAM_DROP EVENT at most once a second while
 * frames are being dropped. */
static int stream_tick(struct rec *r, int64_t now_ns)
{
	uint32_t dropped = serial_sink_dropped(r->sink);
	char text[48];

	if (now_ns - r->last_hdr_ns >= SERIAL_HEADER_INTERVAL_NS) {
		(void)serial_sink_send(r->sink, SFRAME_HEADER, r->hdr, r->hdr_len);
		r->last_hdr_ns = now_ns;
	}
	if (dropped == r->drops_reported || now_ns - r->last_drop_event_ns < STREAM_DROP_EVENT_NS)
		return 0;
	snprintf(text, sizeof(text), "serial stream: %u frames dropped", dropped);
	r->drops_reported = dropped;
	r->last_drop_event_ns = now_ns;
	return rec_event(r, REC_SENSOR_NONE, REC_EVENT_STREAM_DROP, now_ns, text);
}

int rec_tick(struct rec *r, int64_t now_ns)
{
	bool sync = now_ns - r->last_fsync_ns >= r->fsync_interval_ns, flush = sync;
	int err;

	if (check(r))
		return r->err;
	if (r->sink) {
		err = stream_tick(r, now_ns);
		if (err < 0 && err != -ENOBUFS)
			return err;
	}
	for (int i = 0; i < P_COUNT && !flush; i++)
		flush = r->p[i].n && now_ns - r->p[i].first_ns >= REC_FLUSH_INTERVAL_NS;
	if (!flush)
		return 0;
	/* One hand-over: the pending blocks, and the fsync when it is due. */
	err = flush_pending(r, false, sync);
	if (err == -ENOBUFS)
		return 0; /* a full queue: the blocks stay pending, tried again next tick */
	if (err < 0)
		return err;
	if (sync)
		r->last_fsync_ns = now_ns;
	return 0;
}

/* ---- open / close ---- */

static void rec_free(struct rec *r)
{
	for (int i = 0; i < P_COUNT; i++)
		free(r->p[i].buf);
	free(r->hdr);
	free(r->path);
	free(r);
}

/* What the reader would refuse (format.md §2 rule 8) is refused here too. */
static bool header_valid(const struct rec_header *h)
{
	if (h->n_sensors < 1 || h->n_sensors > REC_MAX_SENSORS || !h->sensors)
		return false;
	for (unsigned int i = 0; i < h->n_sensors; i++)
		if (h->sensors[i].poll_period_ns < 0 || h->sensors[i].ts_error_bound_ns < 0)
			return false;
	return true;
}

/* Create path for a new segment: never overwrite, never follow a link planted at the name;
 * 0640: the data are for the recording user and its group. */
static int create_file(const char *path)
{
	int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0640);

	return fd < 0 ? -errno : fd;
}

struct rec *rec_open_fd(int fd, const char *path, const struct rec_header *h,
			const struct rec_opts *o, int *err)
{
	static const struct rec_opts defaults;
	struct rec *r;
	int e;

	if (!o)
		o = &defaults;
	if (!header_valid(h)) {
		close(fd);
		*err = -EINVAL;
		return NULL;
	}
	r = calloc(1, sizeof(*r));
	if (!r) {
		close(fd);
		*err = -ENOMEM;
		return NULL;
	}
	r->n_sensors = h->n_sensors;
	r->last_fsync_ns = h->t0_mono_ns;
	r->sink = o->sink;
	r->last_hdr_ns = h->t0_mono_ns;
	r->last_drop_event_ns = h->t0_mono_ns - STREAM_DROP_EVENT_NS;
	r->fsync_interval_ns = o->fsync_interval_ns > 0 ? o->fsync_interval_ns : REC_FSYNC_INTERVAL_NS;
	r->path = strdup(path ? path : "");
	e = r->path ? 0 : -ENOMEM;
	for (int i = 0; i < P_COUNT && !e; i++) {
		r->p[i].buf = malloc(REC_BLOCK_HEADER_LEN + (size_t)pending_spec[i].cap * pending_spec[i].len);
		if (!r->p[i].buf)
			e = -ENOMEM;
	}
	if (!e)
		e = encode_header(r, h);
	if (e < 0) {
		close(fd);
		rec_free(r);
		*err = e;
		return NULL;
	}
	set_segment(r, h->file_id, h->recording_id, h->segment_index);
	r->w = recw_open(fd, !o->no_thread, o->queue_bytes ? o->queue_bytes : REC_QUEUE_BYTES, &e);
	if (r->w) {
		const uint8_t *hb = r->hdr;

		/* Waited for: a header that cannot be written is an open failure. */
		e = emit(r, &hb, &r->hdr_len, 1, 0, false, false);
		if (!e)
			e = recw_wait(r->w);
	}
	if (e < 0) {
		if (r->w)
			recw_close(r->w);
		rec_free(r);
		*err = e;
		return NULL;
	}
	*err = 0;
	return r;
}

struct rec *rec_open(const char *path, const struct rec_header *h, const struct rec_opts *o,
		     int *err)
{
	int fd = create_file(path);
	struct rec *r;

	if (fd < 0) {
		*err = fd;
		return NULL;
	}
	r = rec_open_fd(fd, path, h, o, err);
	if (!r)
		unlink(path); /* no header, no file: a 0-byte file would block the next start */
	return r;
}

/* The END block (one record per sensor), handed to the writer. */
static int write_end(struct rec *r, const struct rec_end *ends, uint16_t stop_reason,
		     int64_t now_ns)
{
	size_t len = REC_BLOCK_HEADER_LEN + (size_t)r->n_sensors * REC_LEN_END;
	const uint8_t *cb;
	uint8_t *b = calloc(1, len);
	int err;

	if (!b)
		return -ENOMEM;
	for (unsigned int i = 0; i < r->n_sensors; i++) {
		uint8_t *p = b + REC_BLOCK_HEADER_LEN + i * REC_LEN_END;

		p[0] = REC_TYPE_END;
		p[1] = (uint8_t)i;
		put_u16(p + 2, REC_LEN_END);
		put_u32(p + 4, ends[i].recorded);
		put_u32(p + 8, ends[i].lost);
		put_u32(p + 12, ends[i].read_errors);
		put_i64(p + 16, now_ns);
		put_u32(p + 24, ends[i].retries);
		put_u16(p + 28, stop_reason);
	}
	len = seal_block(r, b, r->block_seq, REC_TYPE_END, REC_LEN_END, r->n_sensors);
	cb = b;
	err = emit(r, &cb, &len, 1, 1, true, false);
	free(b);
	return err;
}

int rec_close(struct rec *r, const struct rec_end *ends, uint16_t stop_reason, int64_t now_ns)
{
	int err = flush_pending(r, true, false), cerr;

	if (!err && ends)
		err = write_end(r, ends, stop_reason, now_ns);
	if (!err && r->dirty)
		err = recw_fsync(r->w);
	cerr = recw_close(r->w); /* joins the thread: its first error, else close()'s */
	if (!err)
		err = cerr;
	rec_free(r);
	return err;
}

int rec_rotate(struct rec *r, const char *path, uint64_t new_file_id, const struct rec_end *ends,
	       int64_t now_ns)
{
	const uint8_t *hb;
	char *np;
	int fd, err;

	if (!ends || !path)
		return -EINVAL;
	if (check(r))
		return r->err;
	np = strdup(path);
	if (!np)
		return -ENOMEM;
	fd = create_file(path);
	if (fd < 0) {
		free(np);
		return fd;
	}
	err = flush_pending(r, true, false);
	if (!err)
		err = write_end(r, ends, REC_STOP_ROTATED, now_ns);
	if (!err)
		err = recw_switch(r->w, fd); /* fsync and close the old file (in the thread) */
	else
		close(fd);
	if (err < 0) {
		unlink(path);
		free(np);
		return fail(r, err);
	}
	set_segment(r, new_file_id, get_u64(r->hdr + ext_offset(r->n_sensors) + 8),
		    get_u32(r->hdr + ext_offset(r->n_sensors) + 16) + 1);
	free(r->path);
	r->path = np;
	hb = r->hdr;
	r->last_fsync_ns = now_ns;
	return emit(r, &hb, &r->hdr_len, 1, 0, true, false);
}

const char *rec_path(const struct rec *r)
{
	return r->path;
}

int rec_error(const struct rec *r)
{
	return r->err ? r->err : recw_error(r->w);
}

uint32_t rec_blocks_written(const struct rec *r)
{
	return r->block_seq;
}

uint64_t rec_bytes_written(const struct rec *r)
{
	return r->bytes;
}
