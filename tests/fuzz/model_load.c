/*
** model_load.c (fuzz): model files (POST /v1/models/import, --model).
**
** The first input byte picks the mode. Odd: the rest goes to model_load
** as it is (header, length and checksum checks). Even: the rest is a
** payload, wrapped here in a correct header (version 1, or with bit 1 set
** version 2) and CRC-32 so that mutations reach the payload parser instead
** of dying at the checksum. A model that loads must predict and save again
** to the same bytes (a version 1 file: to the same networks in a version 2
** file, which itself saves again to the same bytes).
*/
#include <assert.h>
#include <math.h>

#include "fuzz.h"
#include "model_io.h"

#define FUZZ_INFO_BYTES 252 /* the version 2 info block */

static void fuzz_use(const pinn_model *m, const model_info *info, const unsigned char *buf,
                     size_t len)
{
    double t[3] = {-1e300, 0.5, 1e300}, y[12], dy[12];
    assert(pinn_predict(m, t, 3, y, dy) == 0);
    unsigned char *again = NULL;
    size_t alen = 0;
    assert(model_save_info(m, info, &again, &alen) == MODEL_OK);
    if (info->version == MODEL_VERSION) {
        assert(alen == len && memcmp(again, buf, len) == 0);
    } else { /* version 1: the same networks, then the info block */
        assert(alen == len + FUZZ_INFO_BYTES && memcmp(again + 24, buf + 24, len - 28) == 0);
        pinn_model *back = NULL;
        model_info bi;
        assert(model_load_info(again, alen, &back, &bi, NULL, 0) == MODEL_OK);
        assert(bi.version == MODEL_VERSION && bi.known == 0);
        pinn_model_free(back);
    }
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
        buf[8] = (data[0] & 2) ? 2 : 1;
        for (int i = 0; i < 8; i++) buf[16 + i] = (unsigned char)((uint64_t)payload >> (8 * i));
        memcpy(buf + 24, data + 1, payload);
        uint32_t crc = model_crc32(0, buf, 24 + payload);
        for (int i = 0; i < 4; i++) buf[24 + payload + i] = (unsigned char)(crc >> (8 * i));
    }
    pinn_model *m = NULL;
    char err[256];
    model_info info;
    model_status st = model_load_info(buf, len, &m, &info, err, sizeof err);
    assert((st == MODEL_OK) == (m != NULL));
    assert(memchr(err, '\0', sizeof err));
    if (m) fuzz_use(m, &info, buf, len);
    pinn_model_free(m);
    free(buf);
    return 0;
}
