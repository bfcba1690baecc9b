/*
** mlp.c: forward pass with tangent, backpropagation through primal and
** tangent, Glorot initialisation and the seeded generator (see mlp.h).
**
** Per hidden layer l with input A (rows = features, columns = batch):
**
**   Z  = W A            one dgemm over all columns (primal and tangent)
**   a  = tanh(z + b)    primal columns
**   da = (1 - a^2) dz   tangent columns, a taken from the matching primal column
**
** and backwards, with G the loss gradient with respect to [a | da]:
**
**   gz  = s ga - 2 a da gda   (s = 1 - a^2; uses da = s dz, so dz is not kept)
**   gdz = s gda
**   gW  = [gz | gdz] A^T,  gb = row sums of gz,  G_prev = W^T [gz | gdz]
**
** i.e. one dgemm for the weight gradient and one for the input gradient.
** The elementwise loops are as costly as the GEMMs at width 256, so they are
** written branch-free and compiled per instruction set (x86-64 target
** clones, chosen at load time); every clone performs the same IEEE
** operations in the same order (ISO C mode keeps FP contraction off), so
** results do not depend on the clone.
*/
#include "mlp.h"

#include <cblas.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define MLP_KERNEL __attribute__((target_clones("avx512f", "avx2", "default"), optimize("O3")))
#else
#define MLP_KERNEL
#endif

/* ---------------------------------------------------------------- generator */

static uint64_t mlp_splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

void mlp_rng_seed(mlp_rng *r, uint64_t seed)
{
    for (int i = 0; i < 4; i++) r->s[i] = mlp_splitmix64(&seed);
}

static uint64_t mlp_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t mlp_rng_next(mlp_rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = mlp_rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = mlp_rotl(s[3], 45);
    return result;
}

double mlp_rng_uniform(mlp_rng *r) { return (double)(mlp_rng_next(r) >> 11) * 0x1.0p-53; }

/* ---------------------------------------------------------------- shape */

int mlp_init(mlp *net, int n_layers, const int *sizes)
{
    memset(net, 0, sizeof *net);
    if (n_layers < 1 || n_layers > MLP_MAX_LAYERS) return -1;
    size_t n = 0;
    for (int l = 0; l <= n_layers; l++)
        if (sizes[l] < 1 || sizes[l] > (1 << 20)) return -1;
    for (int l = 0; l < n_layers; l++)
        n += (size_t)sizes[l + 1] * (size_t)sizes[l] + (size_t)sizes[l + 1];
    double *p = calloc(n, sizeof *p);
    if (!p) return -1;
    net->n_layers = n_layers;
    memcpy(net->sizes, sizes, (size_t)(n_layers + 1) * sizeof *sizes);
    net->n_params = n;
    net->params = p;
    return 0;
}

void mlp_free(mlp *net)
{
    free(net->params);
    memset(net, 0, sizeof *net);
}

int mlp_copy(mlp *dst, const mlp *src)
{
    if (mlp_init(dst, src->n_layers, src->sizes) != 0) return -1;
    memcpy(dst->params, src->params, src->n_params * sizeof *src->params);
    return 0;
}

size_t mlp_weight_offset(const mlp *net, int l)
{
    size_t off = 0;
    for (int i = 0; i < l; i++)
        off += (size_t)net->sizes[i + 1] * (size_t)net->sizes[i] + (size_t)net->sizes[i + 1];
    return off;
}

size_t mlp_bias_offset(const mlp *net, int l)
{
    return mlp_weight_offset(net, l) + (size_t)net->sizes[l + 1] * (size_t)net->sizes[l];
}

void mlp_init_glorot(mlp *net, mlp_rng *rng)
{
    for (int l = 0; l < net->n_layers; l++) {
        int in = net->sizes[l], out = net->sizes[l + 1];
        double a = sqrt(6.0 / (double)(in + out));
        double *w = net->params + mlp_weight_offset(net, l);
        for (size_t i = 0; i < (size_t)in * (size_t)out; i++)
            w[i] = a * (2.0 * mlp_rng_uniform(rng) - 1.0);
        memset(w + (size_t)in * (size_t)out, 0, (size_t)out * sizeof *w);
    }
}

/* ---------------------------------------------------------------- kernels */

/* For |x| > 0.625, tanh(x) = e / (e + 2) with e = expm1(2|x|), sign restored. expm1 by
** Cody-Waite reduction y = k ln2 + r, |r| <= ln2/2, the degree-13 Taylor
** polynomial of expm1(r) (truncation below 1e-17 relative), and
** expm1(y) = 2^k expm1(r) + (2^k - 1), where 2^k is built from the integer
** bits of the rounding shifter. |x| is clamped at 20 (tanh(20) rounds to 1);
** NaN propagates. No branches, no calls: the loops vectorise. */
static inline double mlp_tanh1(double x)
{
    const double shift = 0x1.8p52, log2e = 1.4426950408889634;
    const double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
    double ax = fabs(x);
    ax = ax > 20.0 ? 20.0 : ax;
    double y = ax + ax;
    double kd = y * log2e + shift;
    uint64_t kb;
    memcpy(&kb, &kd, sizeof kb);
    kd -= shift;
    double r = (y - kd * ln2_hi) - kd * ln2_lo;
    double p = 1.0 / 6227020800.0;
    p = p * r + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = r + (r * r) * p;
    uint64_t sb = (kb + 1023u) << 52;
    double s;
    memcpy(&s, &sb, sizeof s);
    double e = s * p + (s - 1.0);
    double big = e / (e + 2.0);
    /* |x| <= 0.625: Cephes' rational x + x^3 P(x^2) / Q(x^2), which keeps
    ** the relative error near 1 ulp where e / (e + 2) loses a few bits.
    ** Both are computed and one selected, so the loop stays branch-free. */
    double z = ax * ax;
    double num =
        (-9.64399179425052238628e-1 * z - 9.92877231001918586564e1) * z - 1.61468768441708447952e3;
    double den = ((z + 1.12811678491632931402e2) * z + 2.23548839060100448583e3) * z +
                 4.84406305325125486048e3;
    double small = ax + ax * z * (num / den);
    return copysign(ax <= 0.625 ? small : big, x);
}

MLP_KERNEL void mlp_tanh(const double *x, double *y, size_t n)
{
    for (size_t i = 0; i < n; i++) y[i] = mlp_tanh1(x[i]);
}

/* z[i] = tanh(z[i] + b) over one row of primal columns. */
MLP_KERNEL static void mlp_k_tanh_bias(double *z, size_t n, double b)
{
    for (size_t i = 0; i < n; i++) z[i] = mlp_tanh1(z[i] + b);
}

/* One column (a single prediction time): z[i] = tanh(z[i] + b[i]) down the
** rows in one call, instead of one call per one-element row. */
MLP_KERNEL static void mlp_k_tanh_bias_column(double *restrict z, const double *restrict b,
                                              size_t n)
{
    for (size_t i = 0; i < n; i++) z[i] = mlp_tanh1(z[i] + b[i]);
}

/* Tangent columns: dz[i] *= 1 - a[i]^2. */
MLP_KERNEL static void mlp_k_tangent(const double *restrict a, double *restrict dz, size_t n)
{
    for (size_t i = 0; i < n; i++) dz[i] *= 1.0 - a[i] * a[i];
}

/* z[i] += b (output layer, primal columns). */
static void mlp_k_bias(double *z, size_t n, double b)
{
    for (size_t i = 0; i < n; i++) z[i] += b;
}

/* Backward through one tanh row: g holds [ga (n_d) | ga (n_c) | gda (n_c)]
** and becomes [gz | gz | gdz]; a is the matching row of [a | a | da]. */
MLP_KERNEL static void mlp_k_backward_row(const double *restrict a, double *restrict g, size_t n_d,
                                          size_t n_c)
{
    const double *ac = a + n_d, *da = a + n_d + n_c;
    double *gc = g + n_d, *gda = g + n_d + n_c;
    for (size_t i = 0; i < n_d; i++) g[i] *= 1.0 - a[i] * a[i];
    for (size_t i = 0; i < n_c; i++) {
        double s = 1.0 - ac[i] * ac[i];
        gc[i] = s * gc[i] - 2.0 * ac[i] * da[i] * gda[i];
        gda[i] = s * gda[i];
    }
}

/* Sum of g[0..n) with 8 interleaved partial sums combined in a fixed order:
** vectorisable and still independent of the instruction set. */
MLP_KERNEL static double mlp_k_rowsum(const double *g, size_t n)
{
    double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (int j = 0; j < 8; j++) acc[j] += g[i + j];
    for (int j = 0; i < n; i++, j++) acc[j] += g[i];
    return ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
}

/* ---------------------------------------------------------------- workspace */

struct mlp_work {
    size_t max_d, max_c;
    size_t n_d, n_c;             /* shape of the last forward */
    const double *x;             /* its input (borrowed until backward) */
    double *act[MLP_MAX_LAYERS]; /* output of layer l: sizes[l+1] x cols */
    double *g[2];                /* backprop ping-pong: max width x cols */
};

mlp_work *mlp_work_new(const mlp *net, size_t max_d, size_t max_c)
{
    mlp_work *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->max_d = max_d;
    w->max_c = max_c;
    size_t cols = max_d + 2 * max_c, widest = 1;
    if (cols == 0) cols = 1;
    int ok = 1;
    for (int l = 0; l < net->n_layers; l++) {
        size_t rows = (size_t)net->sizes[l + 1];
        if (rows > widest) widest = rows;
        w->act[l] = malloc(rows * cols * sizeof(double));
        ok = ok && w->act[l];
    }
    for (int i = 0; i < 2; i++) {
        w->g[i] = malloc(widest * cols * sizeof(double));
        ok = ok && w->g[i];
    }
    if (!ok) {
        mlp_work_free(w);
        return NULL;
    }
    return w;
}

void mlp_work_free(mlp_work *w)
{
    if (!w) return;
    for (int l = 0; l < MLP_MAX_LAYERS; l++) free(w->act[l]);
    free(w->g[0]);
    free(w->g[1]);
    free(w);
}

/* ---------------------------------------------------------------- passes */

/* Z (rows x cols) = W (rows x k) A (k x cols), all row-major. A few columns
** (a small prediction, spread over its time windows) go through dgemv:
** dgemm would pack W for every call, which costs more than the product. */
#define MLP_GEMV_COLS 4
static void mlp_product(const double *W, int rows, int k, const double *A, size_t cols, double *Z)
{
    if (cols <= MLP_GEMV_COLS) {
        for (size_t j = 0; j < cols; j++)
            cblas_dgemv(CblasRowMajor, CblasNoTrans, rows, k, 1.0, W, k, A + j, (int)cols, 0.0,
                        Z + j, (int)cols);
        return;
    }
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, rows, (int)cols, k, 1.0, W, k, A,
                (int)cols, 0.0, Z, (int)cols);
}

const double *mlp_forward(const mlp *net, mlp_work *w, const double *x, size_t n_d, size_t n_c)
{
    size_t cols = n_d + 2 * n_c, prim = n_d + n_c;
    w->n_d = n_d;
    w->n_c = n_c;
    w->x = x;
    const double *in = x;
    for (int l = 0; l < net->n_layers; l++) {
        int k = net->sizes[l], rows = net->sizes[l + 1];
        const double *W = net->params + mlp_weight_offset(net, l);
        const double *b = W + (size_t)rows * (size_t)k;
        double *z = w->act[l];
        mlp_product(W, rows, k, in, cols, z);
        int hidden = l + 1 < net->n_layers;
        if (cols == 1) { /* one primal column: the rows are contiguous */
            if (hidden)
                mlp_k_tanh_bias_column(z, b, (size_t)rows);
            else
                for (int i = 0; i < rows; i++) z[i] += b[i];
            in = z;
            continue;
        }
        for (int i = 0; i < rows; i++) {
            double *zi = z + (size_t)i * cols;
            if (hidden) {
                mlp_k_tanh_bias(zi, prim, b[i]);
                mlp_k_tangent(zi + n_d, zi + prim, n_c);
            } else {
                mlp_k_bias(zi, prim, b[i]);
            }
        }
        in = z;
    }
    return w->act[net->n_layers - 1];
}

void mlp_backward(const mlp *net, mlp_work *w, const double *g_out, double *grad)
{
    size_t n_d = w->n_d, n_c = w->n_c, cols = n_d + 2 * n_c, prim = n_d + n_c;
    int L = net->n_layers;
    const double *gz = g_out; /* gradient w.r.t. the pre-activation of layer l */
    for (int l = L - 1; l >= 0; l--) {
        int k = net->sizes[l], rows = net->sizes[l + 1];
        const double *W = net->params + mlp_weight_offset(net, l);
        double *gW = grad + mlp_weight_offset(net, l);
        double *gb = gW + (size_t)rows * (size_t)k;
        const double *in = l > 0 ? w->act[l - 1] : w->x;
        if (l == L - 1)
            for (int i = 0; i < rows; i++) gb[i] = mlp_k_rowsum(gz + (size_t)i * cols, prim);
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, rows, k, (int)cols, 1.0, gz, (int)cols,
                    in, (int)cols, 0.0, gW, k);
        if (l == 0) break;
        /* Gradient w.r.t. this layer's input [a | da], then through its tanh. */
        double *gin = w->g[l & 1];
        cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, k, (int)cols, rows, 1.0, W, k, gz,
                    (int)cols, 0.0, gin, (int)cols);
        double *gbp = grad + mlp_bias_offset(net, l - 1);
        for (int i = 0; i < k; i++) {
            double *gi = gin + (size_t)i * cols;
            mlp_k_backward_row(in + (size_t)i * cols, gi, n_d, n_c);
            gbp[i] = mlp_k_rowsum(gi, prim);
        }
        gz = gin;
    }
}
