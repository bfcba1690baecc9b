/*
** fuzz.h: helpers shared by the libFuzzer targets in tests/fuzz.
**
** Each target is one LLVMFuzzerTestOneInput; tests/fuzz/run.sh builds it
** with -fsanitize=fuzzer,address,undefined against the sources it needs
** and runs it for a fixed number of inputs from tests/fuzz/corpus/NAME.
*/
#ifndef FUZZ_H
#define FUZZ_H

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Field i of data split at '\n', as a malloc'd string of exactly its
** length (so that ASan sees any read past its end), or NULL when data has
** fewer fields or the field is the single byte "-" (an absent value). */
static inline char *fuzz_field(const uint8_t *data, size_t size, int i)
{
    size_t a = 0;
    for (int k = 0; k < i; k++) {
        const uint8_t *nl = memchr(data + a, '\n', size - a);
        if (!nl) return NULL;
        a = (size_t)(nl - data) + 1;
    }
    const uint8_t *nl = memchr(data + a, '\n', size - a);
    size_t b = nl ? (size_t)(nl - data) : size;
    if (a > size || (b - a == 1 && data[a] == '-')) return NULL;
    char *s = malloc(b - a + 1);
    if (!s) abort();
    memcpy(s, data + a, b - a);
    s[b - a] = '\0';
    return s;
}

#endif
