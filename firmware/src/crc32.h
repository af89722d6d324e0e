/* crc32.h - CRC-32 IEEE 802.3 / zlib (reflected poly 0xEDB88320, init and final XOR 0xFFFFFFFF).
 *
 * Error rule: these functions cannot fail. Incremental use: crc = 0; crc = crc32_update(crc, a, n);
 * crc = crc32_update(crc, b, m); gives the same value as crc32_compute over a||b (zlib convention:
 * the running value is the finished CRC of the bytes so far).
 */
#ifndef IMULOG_CRC32_H
#define IMULOG_CRC32_H

#include <stddef.h>
#include <stdint.h>

uint32_t crc32_update(uint32_t crc, const void *buf, size_t len);

static inline uint32_t crc32_compute(const void *buf, size_t len)
{
	return crc32_update(0, buf, len);
}

#endif
