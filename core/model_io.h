/*
** model_io.h: the versioned binary file format of a trained PINN model.
**
** A model file is self-describing little-endian binary:
**
**   magic "PNDMODEL" (8 bytes) | u32 version | u32 flags (0) | u64 payload length
**   | payload | u32 CRC-32 (IEEE) of everything before it
**
** The payload holds the physics parameters, the architecture (hidden
** layers, width, inputs, outputs), the time features (frequencies), the
** hard-IC flag and, per window, its span, anchor state, normalisation and
** parameter vector (float64); since version 2 also what the model is (a
** model_info: the preset, the training case, the planned epochs and
** training time, the final metrics), each part flagged known or unknown.
** Version 1 files still load (their info is all unknown). The exact layout
** is documented in model_io.c. Loading checks every length and value before it allocates
** or reads, so a truncated, corrupted or foreign buffer fails with a clear
** message, never a crash.
**
** Pure computation on byte buffers: the caller reads and writes files.
*/
#ifndef MODEL_IO_H
#define MODEL_IO_H

#include <stddef.h>
#include <stdint.h>

#include "pinn.h"

#define MODEL_MAGIC   "PNDMODEL"
#define MODEL_VERSION 2u /* written; 1 and 2 are read */

typedef enum {
    MODEL_OK = 0,
    MODEL_ETRUNCATED, /* shorter than its header says, or than any model */
    MODEL_EMAGIC,     /* not a model file */
    MODEL_EVERSION,   /* a version this build cannot read */
    MODEL_ECHECKSUM,  /* CRC mismatch: corrupted */
    MODEL_EFORMAT,    /* checksum fine but contents inconsistent or out of range */
    MODEL_ENOMEM
} model_status;

/* "ok", "truncated", "bad_magic", "bad_version", "bad_checksum",
** "bad_format", "no_memory". */
const char *model_status_name(model_status s);

/* Which parts of a model_info hold values (the others are zero). */
enum {
    MODEL_INFO_PRESET = 1u,   /* preset */
    MODEL_INFO_CASE = 2u,     /* y0, t0, t1, n_points */
    MODEL_INFO_TRAINING = 4u, /* epochs */
    MODEL_INFO_METRICS = 8u,  /* metrics */
    MODEL_INFO_TIME = 16u,    /* seconds (left out where a file must not depend on the clock) */
    MODEL_INFO_ALL = 31u
};

/* What a model file says about how its model was made, beside the
** networks (whose architecture, physics and trained span the model itself
** holds). */
typedef struct model_info {
    unsigned version;     /* of the file read (model_load_info): 1 or 2 */
    unsigned known;       /* MODEL_INFO_* bits */
    char preset[32];      /* the preset the training config started from */
    double y0[4], t0, t1; /* the training simulation: initial state, span */
    uint64_t n_points;    /* and its output grid (the reference points) */
    uint64_t epochs[3];   /* per window: pretrain, physics epochs, L-BFGS iterations */
    double seconds;       /* training time in all (total_seconds of the timings) */
    pinn_metrics metrics; /* against the RK45 reference when training ended */
} model_info;

/* Serialise *m into a new buffer (*buf, *len; free() it). Returns MODEL_OK
** or MODEL_ENOMEM (then *buf is NULL). */
model_status model_save(const pinn_model *m, unsigned char **buf, size_t *len);

/* model_save with what info says (NULL: nothing known; info->version is
** ignored). Unknown parts are written as zeros. */
model_status model_save_info(const pinn_model *m, const model_info *info, unsigned char **buf,
                             size_t *len);

/* Parse a buffer made by model_save. On MODEL_OK *out is a new model
** (pinn_model_free); otherwise *out is NULL and err (err_size bytes, may be
** NULL) receives a sentence saying what is wrong, e.g. "model file
** truncated: 120 bytes, header says 4242". buf is only read. */
model_status model_load(const unsigned char *buf, size_t len, pinn_model **out, char *err,
                        size_t err_size);

/* model_load that also fills *info (may be NULL; zeroed first): the file's
** version and what it knows (a version 1 file knows nothing). */
model_status model_load_info(const unsigned char *buf, size_t len, pinn_model **out,
                             model_info *info, char *err, size_t err_size);

/* CRC-32 (IEEE 802.3, as zlib's crc32) of n bytes, continuing from crc
** (start with 0). Also used by the training checkpoints. */
uint32_t model_crc32(uint32_t crc, const void *data, size_t n);

#endif
