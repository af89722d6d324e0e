/*
 * gpio_watch.c - test client: configure one simulated (or real) IMU chip's data-ready
 * interrupt over i2c-dev, then watch its INT line with libgpiod 1.6 and print each event.
 *
 *   gpio_watch [--bus N] --sensor gyro|accel [--int 1|2] [--dr CODE] [--ipol 0|1]
 *              [--chip NAME] --line OFFSET [--edge rising|falling|both] [--active-low]
 *              [--mode wait|ppoll] [--count N] [--timeout-ms T] [--read-data yes|no]
 *              [--clear-for-ms T]
 *
 * Output, one line each:  "ev rising|falling SEC.NSEC"  (the event timestamp),
 * "wake SEC.NSEC" (ppoll mode: CLOCK_MONOTONIC when ppoll returned), "timeout".
 * --read-data yes reads STATUS+XYZ (7 bytes, I2C_RDWR) after each event that asserted the
 * pin, clearing the data-ready source.  --clear-for-ms T first spends T ms reading the data
 * every 0.5 ms without reading any event (to overflow the event queue), waits 10 ms (the
 * next assert then also meets a full queue), then reads events.
 * Exit status: 0 done, 1 error, 2 usage.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <gpiod.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

static void die(const char *what)
{
	fprintf(stderr, "gpio_watch: %s: %s\n", what, strerror(errno));
	exit(1);
}

static int i2c_fd;

static void wr(unsigned addr, unsigned reg, unsigned val)
{
	unsigned char b[2] = { (unsigned char)reg, (unsigned char)val };
	struct i2c_msg m = { (unsigned short)addr, 0, 2, b };
	struct i2c_rdwr_ioctl_data d = { &m, 1 };
	if (ioctl(i2c_fd, I2C_RDWR, &d) != 1)
		die("i2c write");
}

static void read_data(unsigned addr)
{
	unsigned char reg = 0, b[7];
	struct i2c_msg m[2] = { { (unsigned short)addr, 0, 1, &reg },
				{ (unsigned short)addr, I2C_M_RD, 7, b } };
	struct i2c_rdwr_ioctl_data d = { m, 2 };
	if (ioctl(i2c_fd, I2C_RDWR, &d) != 2)
		die("i2c read");
}

static void print_ts(const char *tag, const struct timespec *ts)
{
	printf("%s %lld.%09ld\n", tag, (long long)ts->tv_sec, ts->tv_nsec);
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "bus", 1, 0, 'b' },        { "sensor", 1, 0, 's' },  { "int", 1, 0, 'i' },
		{ "dr", 1, 0, 'd' },         { "ipol", 1, 0, 'p' },    { "chip", 1, 0, 'c' },
		{ "line", 1, 0, 'l' },       { "edge", 1, 0, 'e' },    { "active-low", 0, 0, 'a' },
		{ "mode", 1, 0, 'm' },       { "count", 1, 0, 'n' },   { "timeout-ms", 1, 0, 't' },
		{ "read-data", 1, 0, 'r' },  { "clear-for-ms", 1, 0, 'x' }, { 0, 0, 0, 0 },
	};
	int bus = 1, pin = 1, dr = 3, ipol = 0, line_off = -1, active_low = 0, count = 10;
	int timeout_ms = 1000, read_dat = 1, clear_ms = 0;
	const char *sensor = NULL, *chipname = "gpiochip0", *edge = "both", *mode = "wait";
	int o;

	while ((o = getopt_long(argc, argv, "", opts, NULL)) != -1) {
		switch (o) {
		case 'b': bus = atoi(optarg); break;
		case 's': sensor = optarg; break;
		case 'i': pin = atoi(optarg); break;
		case 'd': dr = atoi(optarg); break;
		case 'p': ipol = atoi(optarg); break;
		case 'c': chipname = optarg; break;
		case 'l': line_off = atoi(optarg); break;
		case 'e': edge = optarg; break;
		case 'a': active_low = 1; break;
		case 'm': mode = optarg; break;
		case 'n': count = atoi(optarg); break;
		case 't': timeout_ms = atoi(optarg); break;
		case 'r': read_dat = !strcmp(optarg, "yes"); break;
		case 'x': clear_ms = atoi(optarg); break;
		default: return 2;
		}
	}
	if (!sensor || line_off < 0 || (strcmp(sensor, "gyro") && strcmp(sensor, "accel"))) {
		fprintf(stderr, "usage: gpio_watch --sensor gyro|accel --line OFFSET [...]\n");
		return 2;
	}
	bool gyro = !strcmp(sensor, "gyro");
	unsigned addr = gyro ? 0x21 : 0x1D;
	char path[32];
	snprintf(path, sizeof(path), "/dev/i2c-%d", bus);
	i2c_fd = open(path, O_RDWR);
	if (i2c_fd < 0)
		die(path);

	/* libgpiod first, so no edge of the configuration is missed */
	struct gpiod_chip *chip = gpiod_chip_open_lookup(chipname);
	if (!chip)
		die("gpiod_chip_open_lookup");
	struct gpiod_line *line = gpiod_chip_get_line(chip, (unsigned)line_off);
	if (!line)
		die("gpiod_chip_get_line");
	int flags = active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
	int rc = !strcmp(edge, "rising") ? gpiod_line_request_rising_edge_events_flags(line, "gw", flags)
		 : !strcmp(edge, "falling") ? gpiod_line_request_falling_edge_events_flags(line, "gw", flags)
		 : gpiod_line_request_both_edges_events_flags(line, "gw", flags);
	if (rc)
		die("gpiod_line_request_*_events");

	if (gyro) { /* standby, DRDY on INTpin with IPOL, active at DR */
		wr(addr, 0x13, 0x00);
		wr(addr, 0x14, (unsigned)(0x04 | (pin == 1 ? 0x08 : 0) | (ipol ? 0x02 : 0)));
		wr(addr, 0x13, (unsigned)(dr << 2 | 0x02));
	} else {
		wr(addr, 0x2A, 0x00);
		wr(addr, 0x2C, ipol ? 0x02 : 0x00);
		wr(addr, 0x2D, 0x01);
		wr(addr, 0x2E, pin == 1 ? 0x01 : 0x00);
		wr(addr, 0x2A, (unsigned)(dr << 3 | 0x01));
	}
	/* the electrical level that means "asserted", as a libgpiod event type */
	int assert_type = (ipol ^ active_low) ? GPIOD_LINE_EVENT_RISING_EDGE
					      : GPIOD_LINE_EVENT_FALLING_EDGE;

	if (clear_ms > 0) {
		struct timespec t0, t;
		clock_gettime(CLOCK_MONOTONIC, &t0);
		do {
			read_data(addr);
			usleep(500);
			clock_gettime(CLOCK_MONOTONIC, &t);
		} while ((t.tv_sec - t0.tv_sec) * 1000 + (t.tv_nsec - t0.tv_nsec) / 1000000 <
			 clear_ms);
		usleep(10000); /* the next sample's edge finds the queue still full */
	}

	int fd = gpiod_line_event_get_fd(line);
	if (fd < 0)
		die("gpiod_line_event_get_fd");
	for (int n = 0; n < count;) {
		struct timespec to = { timeout_ms / 1000, (long)(timeout_ms % 1000) * 1000000 };
		struct gpiod_line_event ev;
		if (!strcmp(mode, "ppoll")) {
			struct pollfd p = { fd, POLLIN | POLLPRI, 0 };
			int r = ppoll(&p, 1, &to, NULL);
			if (r < 0)
				die("ppoll");
			if (r == 0) {
				puts("timeout");
				break;
			}
			struct timespec w;
			clock_gettime(CLOCK_MONOTONIC, &w);
			print_ts("wake", &w);
			if (gpiod_line_event_read_fd(fd, &ev))
				die("gpiod_line_event_read_fd");
		} else {
			int r = gpiod_line_event_wait(line, &to);
			if (r < 0)
				die("gpiod_line_event_wait");
			if (r == 0) {
				puts("timeout");
				break;
			}
			if (gpiod_line_event_read(line, &ev))
				die("gpiod_line_event_read");
		}
		print_ts(ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? "ev rising" : "ev falling",
			 &ev.ts);
		n++;
		if (read_dat && clear_ms == 0 && ev.event_type == assert_type)
			read_data(addr);
	}
	fflush(stdout);
	gpiod_line_release(line);
	gpiod_chip_close(chip);
	close(i2c_fd);
	return 0;
}
