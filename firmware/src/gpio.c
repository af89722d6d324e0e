/* gpio.c - libgpiod 1.6 wrapper (see gpio.h). */
#include "gpio.h"

#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GPIO_READ_BATCH 16 /* libgpiod reads at most 16 kernel events per call */
#define GPIO_MAX_CLOCK_SKEW_NS (3600LL * 1000000000LL) /* a stamp this far from now: not MONOTONIC */

struct gpio_line {
	struct gpiod_chip *chip;
	struct gpiod_line *line;
	int fd;
	char name[96];
};

const char *gpio_lib_version(void)
{
	return gpiod_version_string();
}

int gpio_line_open(const char *chip, unsigned int offset, bool active_high, const char *consumer,
		   struct gpio_line **out, char *err, size_t errlen)
{
	struct gpio_line *l = calloc(1, sizeof(*l));
	int flags = active_high ? 0 : GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
	int e;

	*out = NULL;
	if (!l)
		return -ENOMEM;
	snprintf(l->name, sizeof(l->name), "%s:%u", chip, offset);
	l->chip = gpiod_chip_open_lookup(chip);
	if (!l->chip) {
		e = -errno;
		snprintf(err, errlen, "cannot open GPIO chip %s: %s", chip, strerror(-e));
		free(l);
		return e;
	}
	if (offset >= gpiod_chip_num_lines(l->chip)) {
		snprintf(err, errlen, "GPIO chip %s has %u lines: no line %u", chip,
			 gpiod_chip_num_lines(l->chip), offset);
		gpiod_chip_close(l->chip);
		free(l);
		return -EINVAL;
	}
	l->line = gpiod_chip_get_line(l->chip, offset);
	if (!l->line || gpiod_line_request_rising_edge_events_flags(l->line, consumer, flags) < 0) {
		const char *holder = NULL;

		e = -errno;
		if (e == -EBUSY && l->line) /* the line info read by gpiod_chip_get_line */
			holder = gpiod_line_consumer(l->line);
		if (holder && *holder)
			snprintf(err, errlen, "cannot request GPIO line %s for edge events: %s "
				 "(another program holds it: consumer \"%.32s\")", l->name,
				 strerror(-e), holder);
		else
			snprintf(err, errlen, "cannot request GPIO line %s for edge events: %s%s",
				 l->name, strerror(-e),
				 e == -EBUSY ? " (another program holds it)" : "");
		gpiod_chip_close(l->chip);
		free(l);
		return e;
	}
	l->fd = gpiod_line_event_get_fd(l->line);
	if (l->fd < 0) {
		e = -errno;
		snprintf(err, errlen, "GPIO line %s: no event fd: %s", l->name, strerror(-e));
		gpio_line_close(l);
		return e;
	}
	*out = l;
	return 0;
}

void gpio_line_close(struct gpio_line *l)
{
	if (!l)
		return;
	if (l->line)
		gpiod_line_release(l->line);
	gpiod_chip_close(l->chip);
	free(l);
}

int gpio_line_fd(const struct gpio_line *l)
{
	return l->fd;
}

const char *gpio_line_name(const struct gpio_line *l)
{
	return l->name;
}

int gpio_line_read(struct gpio_line *l, int64_t *t_ns, unsigned int max, int64_t now_ns)
{
	struct gpiod_line_event ev[GPIO_READ_BATCH];
	unsigned int want = max < GPIO_READ_BATCH ? max : GPIO_READ_BATCH;
	int n = gpiod_line_event_read_multiple(l->line, ev, want);

	if (n < 0)
		return -errno;
	for (int i = 0; i < n; i++) {
		int64_t t = (int64_t)ev[i].ts.tv_sec * 1000000000LL + ev[i].ts.tv_nsec;

		if (t - now_ns > GPIO_MAX_CLOCK_SKEW_NS || now_ns - t > GPIO_MAX_CLOCK_SKEW_NS)
			return -EPROTO;
		t_ns[i] = t;
	}
	return n;
}
