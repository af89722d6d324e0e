/* gpio.h - the one place that calls libgpiod (v1.6 API on Debian bookworm).
 *
 * Today only the library version is reported; a data-ready / FIFO-watermark acquisition mode will
 * add here: open a line for edge events, wait for an edge (1 event, 0 timeout, negative errno),
 * read its kernel timestamp, and the event fd for the main loop's ppoll. The v1 and v2 libgpiod
 * APIs are incompatible; nothing outside this file may depend on which one is installed.
 *
 * Error rule: calls cannot fail.
 */
#ifndef IMULOG_GPIO_H
#define IMULOG_GPIO_H

/* Version string of the libgpiod the daemon is running with, e.g. "1.6.3". */
const char *gpio_lib_version(void);

#endif
