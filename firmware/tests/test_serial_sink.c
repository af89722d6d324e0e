/* test_serial_sink.c - the tty sink over a pty: raw mode and rate, frames in order with their
 * seq, a full queue dropping instead of waiting, a blocked link given up at close, a hung-up
 * link ending the stream (serial_sink.h). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "recorder.h"
#include "serial_baud.h"
#include "serial_frame.h"
#include "serial_sink.h"

struct pty {
	int master;
	char slave[64];
};

static int pty_setup(void **state)
{
	struct pty *p = calloc(1, sizeof(*p));

	if (!p)
		return -1;
	p->master = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
	if (p->master < 0 || grantpt(p->master) < 0 || unlockpt(p->master) < 0 ||
	    ptsname_r(p->master, p->slave, sizeof(p->slave)) != 0)
		return -1;
	*state = p;
	return 0;
}

static int pty_teardown(void **state)
{
	struct pty *p = *state;

	if (p->master >= 0)
		close(p->master);
	free(p);
	return 0;
}

/* Everything the master can read within a short wait for more (the sink has been closed, so
 * all its bytes are there). */
static size_t drain(int fd, uint8_t *buf, size_t cap)
{
	size_t n = 0;
	struct pollfd p = { .fd = fd, .events = POLLIN };

	while (n < cap && poll(&p, 1, 200) == 1 && (p.revents & POLLIN)) {
		ssize_t r = read(fd, buf + n, cap - n);

		if (r <= 0)
			break;
		n += (size_t)r;
	}
	return n;
}

static void test_open_errors(void **state)
{
	struct pty *p = *state;
	struct serial_sink *s;

	assert_int_equal(serial_sink_open("/dev/null", 115200, 0, &s), -ENOTTY);
	assert_null(s);
	assert_int_equal(serial_sink_open("/nonexistent/tty", 115200, 0, &s), -ENOENT);
	assert_int_equal(serial_sink_open(p->slave, 12345, 0, &s), -EINVAL);
}

static void test_frames_in_order(void **state)
{
	struct pty *p = *state;
	struct serial_sink *s;
	struct serial_sink_stats st;
	struct termios t;
	static uint8_t wire[8192], work[4096];
	uint8_t bodies[3][100];
	size_t n, start = 0;
	int fd, k = 0;

	for (int i = 0; i < 3; i++)
		memset(bodies[i], i ? 0x10 * i : 0, sizeof(bodies[i]));
	assert_int_equal(serial_sink_open(p->slave, 460800, 0, &s), 0);
	fd = open(p->slave, O_RDONLY | O_NOCTTY); /* the settings the sink made */
	assert_true(fd >= 0);
	assert_int_equal(tcgetattr(fd, &t), 0);
	close(fd);
	assert_int_equal(cfgetospeed(&t), B460800);
	assert_int_equal(t.c_lflag & (ICANON | ECHO), 0);
	assert_int_equal(t.c_oflag & OPOST, 0);
	assert_int_equal(t.c_cflag & CSIZE, CS8);
	assert_int_equal(serial_sink_send(s, SFRAME_HEADER, bodies[0], 100), 0);
	assert_int_equal(serial_sink_send(s, SFRAME_BLOCK, bodies[1], 100), 0);
	assert_int_equal(serial_sink_send(s, SFRAME_BLOCK, bodies[2], 50), 0);
	assert_int_equal(serial_sink_close(s, 1000, &st), 0);
	assert_int_equal(st.offered, 3);
	assert_int_equal(st.sent, 3);
	assert_int_equal(st.dropped, 0);
	n = drain(p->master, wire, sizeof(wire));
	assert_int_equal(st.bytes_sent + 1, n); /* and the 0x00 sent at open */
	assert_int_equal(wire[0], 0);
	for (size_t i = 1; i < n; i++) {
		struct sframe f;

		if (wire[i])
			continue;
		if (i > start + 1) {
			assert_int_equal(sframe_decode(wire + start + 1, i - start - 1, work,
						       sizeof(work), &f), k == 2 ? 50 : 100);
			assert_int_equal(f.type, k ? SFRAME_BLOCK : SFRAME_HEADER);
			assert_int_equal(f.seq, k);
			assert_int_equal(f.dropped, 0);
			assert_memory_equal(f.body, bodies[k], f.body_len);
			k++;
		}
		start = i;
	}
	assert_int_equal(k, 3);
}

/* Nobody reads the link: a frame larger than the pty can buffer blocks the thread, the next
 * one finds the queue full and is dropped at once; close gives up the blocked one. */
static void test_blocked_link_drops_and_close_gives_up(void **state)
{
	struct pty *p = *state;
	struct serial_sink *s;
	struct serial_sink_stats st;
	size_t big = 1u << 20;
	uint8_t *b = calloc(1, big);

	assert_non_null(b);
	assert_int_equal(serial_sink_open(p->slave, 921600, 4096, &s), 0);
	assert_int_equal(serial_sink_send(s, SFRAME_BLOCK, b, big), 0); /* an empty queue takes it */
	assert_int_equal(serial_sink_send(s, SFRAME_BLOCK, b, 100), -ENOBUFS);
	assert_int_equal(serial_sink_dropped(s), 1);
	serial_sink_stats(s, &st);
	assert_int_equal(st.offered, 2);
	assert_int_equal(serial_sink_close(s, 50, &st), 0);
	assert_int_equal(st.sent, 0);
	assert_int_equal(st.dropped, 2);
	assert_true(st.bytes_sent > 0 && st.bytes_sent < big);
	free(b);
}

/* The other end hangs up: the write fails, the stream ends, later frames are dropped. */
static void test_hang_up_ends_the_stream(void **state)
{
	struct pty *p = *state;
	struct serial_sink *s;
	struct serial_sink_stats st;
	uint8_t b[64] = { 1 };

	assert_int_equal(serial_sink_open(p->slave, 115200, 0, &s), 0);
	close(p->master);
	p->master = -1;
	assert_int_equal(serial_sink_send(s, SFRAME_BLOCK, b, sizeof(b)), 0);
	assert_int_equal(serial_sink_close(s, 50, &st), -EIO);
	assert_int_equal(st.link_err, -EIO);
	assert_int_equal(st.sent, 0);
	assert_int_equal(st.dropped, 1);
}

/* The recorder's hook (rec_opts.sink): the stream carries the file's exact bytes - the header,
 * then every block in file order - and the header again after SERIAL_HEADER_INTERVAL_NS. */
static void test_recorder_streams_its_file(void **state)
{
	struct pty *p = *state;
	char dir[] = "/tmp/imulog-test-XXXXXX", path[64];
	struct rec_sensor sen = { .info = { .chip = "FXAS21002C", .kind = SENSOR_KIND_GYRO,
					    .who_am_i = 0xD7, .raw_bits = 16, .odr_hz = 200,
					    .full_scale = 4.36, .scale = 1e-4, .unit = "rad/s",
					    .range_label = "250dps", .oversampling = "none" } };
	struct rec_header h = { .t0_real_ns = 1, .t0_mono_ns = 1000, .hostname = "h",
				.daemon_version = "imulogd test", .n_sensors = 1, .sensors = &sen,
				.file_id = 0x1122334455667788ULL, .recording_id = 0x1122334455667788ULL };
	struct rec_end end = { .recorded = 3 };
	struct serial_sink *s;
	struct serial_sink_stats st;
	struct rec_opts o = { .no_thread = true };
	static uint8_t wire[65536], work[65536], file[65536], stream[65536];
	size_t n, fn, sn = 0, start = 0, headers = 0, hlen = 0;
	int16_t raw[3] = { 1, -2, 3 };
	struct rec *r;
	int err;
	FILE *f;

	assert_non_null(mkdtemp(dir));
	snprintf(path, sizeof(path), "%s/r.imlog", dir);
	assert_int_equal(serial_sink_open(p->slave, 921600, 0, &s), 0);
	o.sink = s;
	r = rec_open(path, &h, &o, &err);
	assert_non_null(r);
	for (uint32_t i = 0; i < 3; i++)
		assert_int_equal(rec_sample(r, 0, i, 2000 + i, raw, 0), 0);
	assert_int_equal(rec_flush(r), 0);
	assert_int_equal(rec_tick(r, 1000 + SERIAL_HEADER_INTERVAL_NS), 0); /* header again */
	assert_int_equal(rec_close(r, &end, REC_STOP_DURATION, 3000), 0);
	assert_int_equal(serial_sink_close(s, 1000, &st), 0);
	assert_int_equal(st.dropped, 0);
	n = drain(p->master, wire, sizeof(wire));
	f = fopen(path, "rb");
	assert_non_null(f);
	fn = fread(file, 1, sizeof(file), f);
	fclose(f);
	unlink(path);
	rmdir(dir);
	for (size_t i = 1; i < n; i++) { /* the stream's bodies, the repeated header once */
		struct sframe fr;
		ssize_t b;

		if (wire[i])
			continue;
		b = sframe_decode(wire + start + 1, i - start - 1, work, sizeof(work), &fr);
		assert_true(b > 0);
		start = i;
		if (fr.type == SFRAME_HEADER) {
			if (headers++) {
				assert_int_equal(fr.body_len, hlen);
				assert_memory_equal(fr.body, stream, hlen);
				continue;
			}
			hlen = fr.body_len;
		}
		memcpy(stream + sn, fr.body, fr.body_len);
		sn += fr.body_len;
	}
	assert_int_equal(headers, 2);
	assert_int_equal(sn, fn);
	assert_memory_equal(stream, file, fn);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_open_errors, pty_setup, pty_teardown),
		cmocka_unit_test_setup_teardown(test_frames_in_order, pty_setup, pty_teardown),
		cmocka_unit_test_setup_teardown(test_blocked_link_drops_and_close_gives_up, pty_setup,
						pty_teardown),
		cmocka_unit_test_setup_teardown(test_hang_up_ends_the_stream, pty_setup,
						pty_teardown),
		cmocka_unit_test_setup_teardown(test_recorder_streams_its_file, pty_setup,
						pty_teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
