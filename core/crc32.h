/*
** crc32.h: CRC-32 (IEEE 802.3, as zlib's crc32), the checksum of model files
** and training checkpoints.
**
** Pure computation, no state: safe from any thread.
*/
#ifndef CRC32_H
#define CRC32_H

#include <stddef.h>
#include <stdint.h>

/* CRC-32 of n bytes at data (only read), continuing from crc: start with 0;
** crc32_update(crc32_update(0, a, n), b, m) is the CRC of a followed by b.
** crc32_update(0, "123456789", 9) == 0xcbf43926. */
uint32_t crc32_update(uint32_t crc, const void *data, size_t n);

/* Entry [k][i] of the slicing-by-8 table (k 0..7, i 0..255; 0 outside), for
** the test that recomputes the table from the polynomial. */
uint32_t crc32_table_entry(int k, int i);

#endif
