/*
** pinn_ckpt.h: the training checkpoint, a byte buffer holding the complete
** state of a run, for pinn_train.c (not part of the public API).
**
** Layout (little-endian, bytebuf.h):
**
**   "PNDCKPT1" | u32 version (1) | u64 config hash | u64 data hash
**   | u32 window | u32 phase | i64 epoch | 4 x u64 generator state
**   | f64 lambda_physics | 5 x f64 last total, data, physics, ic, lr
**   | u64 n_params | window x n_params f64 finished windows' weights
**   | n_params f64 current weights (the L-BFGS iterate when active)
**   | i64 AdamW step | n_params f64 m | n_params f64 v
**   | u32 L-BFGS active | [u64 n_collocation | f64 collocation | lbfgs_save]
**   | u32 CRC-32 of everything before it
**
** The hashes (pinn_config.h) refuse a resume under another config or other
** reference data.
*/
#ifndef PINN_CKPT_H
#define PINN_CKPT_H

#include <stddef.h>

#include "pinn_config.h"
#include "pinn_wtrain.h"

/* The checkpoint of *w, the window in training, with done holding the
** weights of windows 0..w->window - 1 (w->window x n_params). Returns a
** new buffer (free() it) of *len bytes, or NULL on no memory. */
unsigned char *pinn_ckpt_encode(const pinn_wtrain *w, const double *done, size_t *len);

/* Restore *w (made by pinn_wtrain_init for the same data and config) and
** done (cfg->windows x n_params) from the len bytes at p. Returns PINN_OK,
** PINN_ENOMEM, or PINN_EBADRESUME with a sentence in err (err_size bytes,
** may be NULL); on failure *w holds the position as far as it was read. */
pinn_status pinn_ckpt_decode(pinn_wtrain *w, double *done, const unsigned char *p, size_t len,
                             char *err, size_t err_size);

#endif
