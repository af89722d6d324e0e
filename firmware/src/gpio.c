/* gpio.c - libgpiod wrapper (see gpio.h). */
#include "gpio.h"

#include <gpiod.h>

const char *gpio_lib_version(void)
{
	return gpiod_version_string();
}
