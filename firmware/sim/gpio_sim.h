/*
 * gpio_sim.h - the simulated gpiochip behind the interposed libgpiod 1.6 (v1) API
 * (docs/simulator.md "GPIO edges").
 *
 * gpio_sim.c defines, with default visibility, the gpiod_* functions a daemon uses to wait for
 * INT edges.  A chip opened by the configured name, path, label or number ([gpio] section) is
 * a simulated one: its lines carry the INT1/INT2 pins of the chip models, edges come from the
 * models' pin levels (chip.h: int_level, next_int_change and the int_cb notification) with
 * their true CLOCK_MONOTONIC instants, and every edge-event request gets a real fd, a timerfd
 * armed (TFD_TIMER_ABSTIME) at the next instant the line can change, so the caller's own
 * poll/ppoll/epoll wakes at the right time.  Any other chip, and any object pointer that is
 * not ours, goes to the real libgpiod (dlsym(RTLD_NEXT)).
 *
 * Error rule: as libgpiod: int functions return -1 and pointer functions NULL with errno set.
 */
#ifndef IMUSIM_GPIO_SIM_H
#define IMUSIM_GPIO_SIM_H

#include <pthread.h>

#include "chip.h"
#include "scenario.h"

#define GPIO_SIM_MAX_CHIPS 8 /* simulated chip handles open at once */

/* The library's shared simulator state, as preload.c owns it. */
struct sim_shared {
	pthread_mutex_t *lock;      /* the one mutex of the models and the bus */
	const struct scenario *scn;
	struct chip *gyro, *accel;  /* NULL when not present */
};

/* Provided by preload.c: its state, set up on first use (the same lazy one-time init as the
 * first open of /dev/i2c-N); NULL when the setup failed (bad scenario). */
const struct sim_shared *sim_shared(void);

#endif
