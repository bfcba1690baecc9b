/*
** test_crc32.c: the slicing-by-8 CRC-32 against its definition: every table
** entry recomputed from the polynomial, the standard check value, and the
** bitwise CRC at every length 0..300 from every start offset 0..15 (the
** eight-byte loop, its tail and unaligned starts), plus chaining.
*/
#include <stdint.h>
#include <string.h>

#include "crc32.h"
#include "unit.h"

/* The definition: one bit at a time. */
static uint32_t crc32_bitwise(uint32_t crc, const unsigned char *p, size_t n)
{
    crc = ~crc;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

TEST(crc32_table_from_polynomial)
{
    int bad = 0;
    for (int i = 0; i < 256; i++) {
        uint32_t c = (uint32_t)i;
        for (int k = 0; k < 8; k++) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
        bad += crc32_table_entry(0, i) != c;
        for (int k = 1; k < 8; k++) {
            uint32_t prev = crc32_table_entry(k - 1, i);
            bad += crc32_table_entry(k, i) !=
                   ((prev >> 8) ^ crc32_table_entry(0, (int)(prev & 0xffu)));
        }
    }
    CHECK(bad == 0);
    CHECK(crc32_table_entry(8, 0) == 0 && crc32_table_entry(0, 256) == 0);
}

TEST(crc32_check_value) { CHECK(crc32_update(0, "123456789", 9) == 0xcbf43926u); }

TEST(crc32_every_length_and_offset)
{
    unsigned char buf[320];
    uint64_t s = 0x9e3779b97f4a7c15ull;
    for (size_t i = 0; i < sizeof buf; i++) {
        s ^= s << 13, s ^= s >> 7, s ^= s << 17;
        buf[i] = (unsigned char)(s >> 24);
    }
    int bad = 0;
    for (size_t off = 0; off < 16; off++)
        for (size_t n = 0; n + off <= 300; n++)
            bad += crc32_update(0, buf + off, n) != crc32_bitwise(0, buf + off, n);
    CHECK(bad == 0);
    /* chaining: any split gives the CRC of the whole */
    uint32_t whole = crc32_update(0, buf, 300);
    for (size_t cut = 0; cut <= 300; cut += 7)
        bad += crc32_update(crc32_update(0, buf, cut), buf + cut, 300 - cut) != whole;
    CHECK(bad == 0);
}
