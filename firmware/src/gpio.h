/* gpio.h - the one place that calls libgpiod (v1.6 API on Debian bookworm): a chip's interrupt
 * line requested for edge events, its fd for the loop's ppoll, and the kernel's edge timestamps.
 *
 * The v1 and v2 libgpiod APIs are incompatible; nothing outside this file depends on which one
 * is installed. The line is requested for the *asserting* edge only: for an active-low INT
 * (the chips' reset polarity) with GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW, so the kernel reports the
 * electrical falling edge as a rising event (Linux gpiolib-cdev.c).
 *
 * Event timestamps are CLOCK_MONOTONIC since Linux 5.7 (commit f8850206; before, REALTIME):
 * gpio_line_read refuses timestamps that are not on the monotonic clock with -EPROTO.
 *
 * Error rule: int calls return 0 (or a count) or a negative errno; gpio_line_open puts a
 * one-line description of a failure into err.
 */
#ifndef IMULOG_GPIO_H
#define IMULOG_GPIO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

struct gpio_line;

/* Version string of the libgpiod the daemon is running with, e.g. "1.6.3". */
const char *gpio_lib_version(void);

/* chip: a gpiochip name ("gpiochip0"), path ("/dev/gpiochip0"), label or number. */
int gpio_line_open(const char *chip, unsigned int line, bool active_high, const char *consumer,
		   struct gpio_line **out, char *err, size_t errlen);
void gpio_line_close(struct gpio_line *l);
/* The fd to poll for POLLIN. */
int gpio_line_fd(const struct gpio_line *l);
/* After POLLIN: read up to max pending asserting-edge timestamps (CLOCK_MONOTONIC ns), oldest
 * first; returns how many. */
int gpio_line_read(struct gpio_line *l, int64_t *t_ns, unsigned int max, int64_t now_ns);
/* "gpiochip0:17", for messages. */
const char *gpio_line_name(const struct gpio_line *l);

#endif
