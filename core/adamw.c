/*
** adamw.c: PyTorch's AdamW step (see adamw.h), in the same order of
** operations as torch/optim/adamw.py's single-tensor path.
*/
#include "adamw.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void adamw_params_default(adamw_params *p)
{
    p->lr = 1e-3;
    p->beta1 = 0.9;
    p->beta2 = 0.999;
    p->eps = 1e-8;
    p->weight_decay = 0.01;
}

int adamw_init(adamw *a, size_t n)
{
    a->n = n;
    a->step = 0;
    a->m = calloc(n ? n : 1, sizeof *a->m);
    a->v = calloc(n ? n : 1, sizeof *a->v);
    if (!a->m || !a->v) {
        adamw_free(a);
        return -1;
    }
    return 0;
}

void adamw_free(adamw *a)
{
    free(a->m);
    free(a->v);
    memset(a, 0, sizeof *a);
}

void adamw_reset(adamw *a)
{
    a->step = 0;
    memset(a->m, 0, a->n * sizeof *a->m);
    memset(a->v, 0, a->n * sizeof *a->v);
}

void adamw_step(adamw *a, const adamw_params *p, double *x, const double *g)
{
    a->step++;
    double t = (double)a->step;
    double decay = 1.0 - p->lr * p->weight_decay;
    double b1 = p->beta1, b2 = p->beta2, c1 = 1.0 - b1, c2 = 1.0 - b2;
    double step_size = p->lr / (1.0 - pow(b1, t));
    double bc2_sqrt = sqrt(1.0 - pow(b2, t));
    double *m = a->m, *v = a->v;
    for (size_t i = 0; i < a->n; i++) {
        x[i] *= decay;
        m[i] = m[i] * b1 + c1 * g[i];
        v[i] = v[i] * b2 + c2 * (g[i] * g[i]);
        double denom = sqrt(v[i]) / bc2_sqrt + p->eps;
        x[i] -= step_size * (m[i] / denom);
    }
}
