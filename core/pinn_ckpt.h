/*
** pinn_ckpt.h: the training checkpoint, a byte buffer holding the complete
** state of a run, for pinn_train.c (not part of the public API).
**
** Windows train side by side, so a checkpoint holds every window's state:
** pending (nothing to keep), in training (its whole pinn_wtrain state) or
** finished (its weights). Layout (little-endian, bytebuf.h):
**
**   "PNDCKPT1" | u32 version (2) | u64 config hash | u64 data hash
**   | u64 n_params | u32 windows W | W x u32 state (0 pending, 1 training,
**   2 finished) | n_params f64 weights of each finished window, in order
**   | each window in training, in order:
**       u32 window | u32 phase | i64 epoch | 4 x u64 generator state
**       | f64 lambda_physics | 5 x f64 last total, data, physics, ic, lr
**       | n_params f64 weights (the L-BFGS iterate when active)
**       | i64 AdamW step | n_params f64 m | n_params f64 v
**       | u32 L-BFGS active | [u64 n_collocation | f64 collocation | lbfgs_save]
**   | u32 CRC-32 of everything before it
**
** The hashes (pinn_config.h) refuse a resume under another config or other
** reference data; the thread count is not hashed: a run checkpointed with
** two windows in training resumes with one thread, and the other way round.
*/
#ifndef PINN_CKPT_H
#define PINN_CKPT_H

#include <stddef.h>

#include "pinn_config.h"
#include "pinn_wtrain.h"

enum { PINN_WIN_PENDING = 0, PINN_WIN_TRAINING = 1, PINN_WIN_DONE = 2 };

/* The run-wide part of a checkpoint. Pointers are the trainer's. */
typedef struct pinn_ckpt_run {
    const pinn_config *cfg;
    const pinn_data *data;
    size_t n_params;
    unsigned char *state; /* cfg->windows entries, PINN_WIN_* */
    double *done;         /* cfg->windows x n_params: rows of the finished windows */
} pinn_ckpt_run;

/* The checkpoint of *run with the n_training windows in training at
** training[0..n_training) (in increasing window order, one per window of
** state PINN_WIN_TRAINING). Returns a new buffer (free() it) of *len bytes,
** or NULL on no memory. */
unsigned char *pinn_ckpt_encode(const pinn_ckpt_run *run, const pinn_wtrain *const *training,
                                int n_training, size_t *len);

/* First pass over the len bytes at p: frame, version, hashes and the window
** states into run->state; *n_training gets the count of windows in
** training, so that the caller can make that many pinn_wtrain slots.
** Returns PINN_OK or PINN_EBADRESUME with a sentence in err (err_size
** bytes, may be NULL). */
pinn_status pinn_ckpt_peek(pinn_ckpt_run *run, const unsigned char *p, size_t len, int *n_training,
                           char *err, size_t err_size);

/* Second pass over the same bytes, after pinn_ckpt_peek checked them and
** gave n_training (the CRC is not computed again): the finished windows'
** weights into run->done and the windows in training into slots[0..
** n_training) (each made by pinn_wtrain_init for the same data and
** config), in window order. Returns PINN_OK, PINN_ENOMEM, or
** PINN_EBADRESUME with a sentence in err. */
pinn_status pinn_ckpt_decode(pinn_ckpt_run *run, pinn_wtrain *slots, int n_training,
                             const unsigned char *p, size_t len, char *err, size_t err_size);

#endif
