/*
** adamw.c: PyTorch's AdamW step (see adamw.h), in the same order of
** operations as torch/optim/adamw.py's single-tensor path.
*/
#include "adamw.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The update loop is compiled per instruction set (as mlp.c's kernels) and
** without errno for sqrt so that it vectorises; sqrt and division are
** correctly rounded in every clone, so the results are the same bits. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define ADAMW_KERNEL                                                                               \
    __attribute__((target_clones("avx512f", "avx2", "default"), optimize("O3", "no-math-errno")))
#else
#define ADAMW_KERNEL
#endif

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

ADAMW_KERNEL static void adamw_update(size_t n, double *restrict x, const double *restrict g,
                                      double *restrict m, double *restrict v, double decay,
                                      double b1, double b2, double step_size, double bc2_sqrt,
                                      double eps)
{
    double c1 = 1.0 - b1, c2 = 1.0 - b2;
    for (size_t i = 0; i < n; i++) {
        x[i] *= decay;
        m[i] = m[i] * b1 + c1 * g[i];
        v[i] = v[i] * b2 + c2 * (g[i] * g[i]);
        double denom = sqrt(v[i]) / bc2_sqrt + eps;
        x[i] -= step_size * (m[i] / denom);
    }
}

void adamw_step(adamw *a, const adamw_params *p, double *x, const double *g)
{
    a->step++;
    double t = (double)a->step;
    double decay = 1.0 - p->lr * p->weight_decay;
    double step_size = p->lr / (1.0 - pow(p->beta1, t));
    double bc2_sqrt = sqrt(1.0 - pow(p->beta2, t));
    adamw_update(a->n, x, g, a->m, a->v, decay, p->beta1, p->beta2, step_size, bc2_sqrt, p->eps);
}
