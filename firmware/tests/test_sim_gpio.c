/*
 * test_sim_gpio.c - the libgpiod 1.6 interposition (gpio_sim.c) over real chip models, in
 * real time, with a local stand-in for preload.c's sim_shared() accessor.
 *
 * The test executable defines the gpiod_* functions itself (gpio_sim.c is #included), so
 * calls on objects that are not simulated reach the real libgpiod through dlsym(RTLD_NEXT),
 * exactly as in the preload library.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <string.h>

#include "noise.c"
#include "signal.c"
#include "simclock.c"
#include "truth.c"
#include "scenario.c"
#include "fxas_model.c"
#include "mma_model.c"
#include "gpio_sim.c"

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static struct scenario scn;
static struct fxas gyro;
static struct mma accel;
static struct sim_shared shared;

const struct sim_shared *sim_shared(void)
{
	return &shared;
}

static int setup(void **state)
{
	(void)state;
	scenario_defaults(&scn);
	scn.gpio.queue_depth = 4;
	int64_t now = simclock_now();
	sim_fxas_init(&gyro, &scn.gyro, 1, now);
	sim_mma_init(&accel, &scn.accel, 1, now);
	shared = (struct sim_shared){ &lock, &scn, &gyro.chip, &accel.chip };
	return 0;
}

static void wr(struct chip *c, uint8_t reg, uint8_t v)
{
	pthread_mutex_lock(&lock);
	assert_int_equal(c->ops->write(c, reg, &v, 1, simclock_now()), 0);
	pthread_mutex_unlock(&lock);
}

static int64_t read_data(struct chip *c)
{
	uint8_t b[7];
	pthread_mutex_lock(&lock);
	int64_t now = simclock_now();
	assert_int_equal(c->ops->read(c, 0, b, 7, now), 0);
	pthread_mutex_unlock(&lock);
	return now;
}

static int64_t ns(const struct gpiod_line_event *e)
{
	return (int64_t)e->ts.tv_sec * 1000000000ll + e->ts.tv_nsec;
}

static void test_open_variants(void **state)
{
	(void)state;
	struct gpiod_chip *c[5] = {
		gpiod_chip_open("/dev/gpiochip0"), gpiod_chip_open_by_name("gpiochip0"),
		gpiod_chip_open_by_number(0), gpiod_chip_open_by_label("imusim"),
		gpiod_chip_open_lookup("0"),
	};
	for (int i = 0; i < 5; i++) {
		assert_non_null(c[i]);
		assert_string_equal(gpiod_chip_name(c[i]), "gpiochip0");
		assert_string_equal(gpiod_chip_label(c[i]), "imusim");
		assert_int_equal(gpiod_chip_num_lines(c[i]), 54);
	}
	struct gpiod_line *l = gpiod_chip_get_line(c[0], 17);
	assert_non_null(l);
	assert_int_equal(gpiod_line_offset(l), 17);
	assert_ptr_equal(gpiod_line_get_chip(l), c[0]);
	assert_null(gpiod_chip_get_line(c[0], 54));
	assert_int_equal(errno, EINVAL);
	/* a line must be requested before its value is read */
	assert_int_equal(gpiod_line_get_value(l), -1);
	assert_int_equal(errno, EPERM);
	/* open drain is an output flag; output is not offered */
	assert_int_equal(gpiod_line_request_both_edges_events_flags(
				 l, "t", GPIOD_LINE_REQUEST_FLAG_OPEN_DRAIN), -1);
	assert_int_equal(errno, EINVAL);
	struct gpiod_line_request_config out = { "t", GPIOD_LINE_REQUEST_DIRECTION_OUTPUT, 0 };
	assert_int_equal(gpiod_line_request(l, &out, 0), -1);
	assert_int_equal(errno, EPERM);
	assert_int_equal(gpiod_line_request_input(l, "t"), 0);
	assert_true(gpiod_line_is_requested(l));
	assert_int_equal(gpiod_line_get_value(l), 1); /* active-low INT, idle */
	assert_int_equal(gpiod_line_request_input(l, "t"), -1);
	assert_int_equal(errno, EBUSY);
	assert_int_equal(gpiod_line_event_get_fd(l), -1);
	for (int i = 0; i < 5; i++)
		gpiod_chip_close(c[i]);
	/* not ours: the real libgpiod answers */
	errno = 0;
	assert_null(gpiod_chip_open("/nonexistent/gpiochip9"));
	assert_int_not_equal(errno, 0);
	assert_null(gpiod_chip_open_by_name("gpiochip7"));
}

/* Accel DRDY on INT1 (line 22), 800 Hz, both edges: falling at each sample instant (active
 * low), rising at the instant the data was read; ppoll on the fd wakes for each. */
static void test_edges_and_fd(void **state)
{
	(void)state;
	struct gpiod_chip *c = gpiod_chip_open_lookup("gpiochip0");
	struct gpiod_line *l = gpiod_chip_get_line(c, 22);
	struct gpiod_line_event ev;
	struct timespec to = { 0, 200000000 };

	assert_int_equal(gpiod_line_request_both_edges_events(l, "t"), 0);
	int fd = gpiod_line_event_get_fd(l);
	assert_true(fd >= 0);
	assert_int_equal(gpiod_line_event_wait(l, &(struct timespec){ 0, 2000000 }), 0);
	wr(&accel.chip, MMA_REG_CTRL_REG4, MMA_INT_DRDY);
	wr(&accel.chip, MMA_REG_CTRL_REG5, MMA_INT_DRDY);
	wr(&accel.chip, MMA_REG_CTRL_REG1, 0x01);
	const struct sample_clock *sc = &accel.sc;
	int64_t prev = 0;
	for (uint64_t k = 0; k < 6; k++) {
		struct pollfd p = { fd, POLLIN, 0 };
		assert_int_equal(ppoll(&p, 1, &to, NULL), 1);
		assert_true(simclock_now() >= sample_clock_instant(sc, k)); /* not early */
		assert_int_equal(gpiod_line_event_read_fd(fd, &ev), 0);
		assert_int_equal(ev.event_type, GPIOD_LINE_EVENT_FALLING_EDGE);
		/* on the sample grid: n whole periods (n > 1 if this loop was slower than one
		 * period, e.g. under valgrind: that sample found the pin still asserted) */
		if (prev) {
			double n = nearbyint((double)(ns(&ev) - prev) / sc->period_ns);
			assert_true(n >= 1);
			assert_true(fabs((double)(ns(&ev) - prev) - n * sc->period_ns) <= 1.0);
		}
		prev = ns(&ev);
		int64_t tr = read_data(&accel.chip);
		assert_int_equal(gpiod_line_event_wait(l, &to), 1);
		assert_int_equal(gpiod_line_event_read(l, &ev), 0);
		assert_int_equal(ev.event_type, GPIOD_LINE_EVENT_RISING_EDGE);
		assert_int_equal(ns(&ev), tr);
	}
	/* level: without a data read no further edge comes */
	assert_int_equal(gpiod_line_event_wait(l, &to), 1);
	assert_int_equal(gpiod_line_event_read(l, &ev), 0);
	assert_int_equal(ev.event_type, GPIOD_LINE_EVENT_FALLING_EDGE);
	assert_int_equal(gpiod_line_get_value(l), 0);
	assert_int_equal(gpiod_line_event_wait(l, &(struct timespec){ 0, 20000000 }), 0);
	gpiod_line_release(l);
	/* ACTIVE_LOW: the same electrical edges are reported inverted, as the kernel does */
	assert_int_equal(gpiod_line_request_both_edges_events_flags(
				 l, "t", GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW), 0);
	assert_int_equal(gpiod_line_get_value(l), 1);
	int64_t tr = read_data(&accel.chip);
	assert_int_equal(gpiod_line_event_read(l, &ev), 0);
	assert_int_equal(ev.event_type, GPIOD_LINE_EVENT_FALLING_EDGE);
	assert_int_equal(ns(&ev), tr);
	assert_int_equal(gpiod_line_event_read(l, &ev), 0);
	assert_int_equal(ev.event_type, GPIOD_LINE_EVENT_RISING_EDGE);
	gpiod_chip_close(c);
	wr(&accel.chip, MMA_REG_CTRL_REG1, 0x00);
}

/* A reader that stops reading events: the queue (depth 4 here) keeps the oldest edges. */
static void test_queue_overflow(void **state)
{
	(void)state;
	struct gpiod_chip *c = gpiod_chip_open_lookup("gpiochip0");
	struct gpiod_line *l = gpiod_chip_get_line(c, 17); /* gyro INT1 */
	struct gpiod_line_event ev[16];

	assert_int_equal(gpiod_line_request_falling_edge_events(l, "t"), 0);
	wr(&gyro.chip, FXAS_REG_CTRL_REG2, FXAS_CTRL2_INT_EN_DRDY | FXAS_CTRL2_INT_CFG_DRDY);
	wr(&gyro.chip, FXAS_REG_CTRL_REG1, 0x02); /* 800 Hz, 60 ms start-up */
	const struct sample_clock *sc = &gyro.sc;
	while (simclock_now() < sample_clock_instant(sc, 12))
		(void)read_data(&gyro.chip);
	int n = gpiod_line_event_read_multiple(l, ev, 16);
	assert_int_equal(n, 4);
	assert_int_equal(ns(&ev[0]), sample_clock_instant(sc, 0));
	for (int i = 1; i < n; i++)
		assert_true(ns(&ev[i]) > ns(&ev[i - 1]));
	struct gs_line *gl = (struct gs_line *)(void *)l;
	assert_int_equal(gl->queued, 4);
	assert_true(gl->dropped >= 1); /* >= 9 unless this busy loop was descheduled */
	gpiod_chip_close(c);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_open_variants, setup),
		cmocka_unit_test_setup(test_edges_and_fd, setup),
		cmocka_unit_test_setup(test_queue_overflow, setup),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
