/* dither.c - the golden-ratio deadline dither (see dither.h). */
#include "dither.h"

#include <math.h>

int64_t dither_offset_ns(uint64_t n, double width_ns)
{
	return llround((fmod((double)n * DITHER_GOLDEN, 1.0) - 0.5) * width_ns);
}
