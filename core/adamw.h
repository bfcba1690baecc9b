/*
** adamw.h: the AdamW optimiser, exactly as PyTorch's torch.optim.AdamW
** (amsgrad off): decoupled weight decay p *= 1 - lr wd, moments
** m = b1 m + (1 - b1) g, v = b2 v + (1 - b2) g^2, bias corrections
** bc1 = 1 - b1^t, bc2 = 1 - b2^t, and p -= (lr / bc1) m / (sqrt(v) / sqrt(bc2) + eps).
** Weight decay applies to every entry (PyTorch's behaviour when all
** parameters form one group).
**
** The moments and the step count are the whole state, so training
** checkpoints copy them. adamw_init allocates; adamw_step does not.
*/
#ifndef ADAMW_H
#define ADAMW_H

#include <stddef.h>

typedef struct adamw_params {
    double lr;           /* > 0 */
    double beta1, beta2; /* [0, 1) */
    double eps;          /* > 0 */
    double weight_decay; /* >= 0 */
} adamw_params;

typedef struct adamw {
    size_t n;
    long step; /* steps taken (t in the bias corrections) */
    double *m; /* owned, n first moments */
    double *v; /* owned, n second moments */
} adamw;

/* PyTorch's defaults: lr 1e-3, betas (0.9, 0.999), eps 1e-8, weight decay 0.01. */
void adamw_params_default(adamw_params *p);

/* Zeroed state for n parameters. Returns 0, or -1 on no memory (then *a is
** empty and adamw_free on it is safe). */
int adamw_init(adamw *a, size_t n);
void adamw_free(adamw *a);
/* Forget the moments and the step count (a new optimiser on the same n). */
void adamw_reset(adamw *a);

/* One step on the n parameters x with gradient g (not modified). */
void adamw_step(adamw *a, const adamw_params *p, double *x, const double *g);

#endif
