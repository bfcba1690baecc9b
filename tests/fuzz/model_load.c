/*
** model_load.c (fuzz): model files (POST /v1/models/import, --model).
**
** The first input byte picks the mode. Odd: the rest goes to model_load
** as it is (header, length and checksum checks). Even: the rest is a
** payload, wrapped here in a correct header and CRC-32 so that mutations
** reach the payload parser instead of dying at the checksum. A model that
** loads must predict and save again to the same bytes.
*/
#include <assert.h>
#include <math.h>

#include "fuzz.h"
#include "model_io.h"

static void fuzz_use(const pinn_model *m, const unsigned char *buf, size_t len)
{
    double t[3] = {-1e300, 0.5, 1e300}, y[12], dy[12];
    assert(pinn_predict(m, t, 3, y, dy) == 0);
    unsigned char *again = NULL;
    size_t alen = 0;
    assert(model_save(m, &again, &alen) == MODEL_OK);
    assert(alen == len && memcmp(again, buf, len) == 0);
    free(again);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) return 0;
    unsigned char *buf;
    size_t len;
    if (data[0] & 1) {
        len = size - 1;
        buf = malloc(len ? len : 1);
        if (!buf) abort();
        memcpy(buf, data + 1, len);
    } else {
        size_t payload = size - 1;
        len = 24 + payload + 4;
        buf = malloc(len);
        if (!buf) abort();
        memcpy(buf, MODEL_MAGIC, 8);
        memset(buf + 8, 0, 16);
        buf[8] = MODEL_VERSION;
        for (int i = 0; i < 8; i++) buf[16 + i] = (unsigned char)((uint64_t)payload >> (8 * i));
        memcpy(buf + 24, data + 1, payload);
        uint32_t crc = model_crc32(0, buf, 24 + payload);
        for (int i = 0; i < 4; i++) buf[24 + payload + i] = (unsigned char)(crc >> (8 * i));
    }
    pinn_model *m = NULL;
    char err[256];
    model_status st = model_load(buf, len, &m, err, sizeof err);
    assert((st == MODEL_OK) == (m != NULL));
    assert(memchr(err, '\0', sizeof err));
    if (m) fuzz_use(m, buf, len);
    pinn_model_free(m);
    free(buf);
    return 0;
}
