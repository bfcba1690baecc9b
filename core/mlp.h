/*
** mlp.h: the fully connected network of the PINN, with forward-mode time
** derivative and backpropagation through both the primal and the tangent.
**
** n_in inputs -> hidden tanh layers -> linear outputs. All weights and
** biases live in one contiguous parameter vector (layer by layer: W_l row-
** major out x in, then b_l), so that optimisers, checkpoints and the model
** file see a flat array. A batch is laid out along the columns: each
** layer's activations are one row-major matrix (features x columns) whose
** columns are
**
**     [ n_d data primal | n_c collocation primal | n_c collocation tangent ]
**
** so that ONE cblas_dgemm per layer carries the primal and the tangent
** (z = W a + b, dz = W da). The tangent columns hold d/dtau of the
** collocation columns; the input tangent (d input / d tau) is supplied by
** the caller, so extra inputs such as sin/cos time features work unchanged.
** Backprop takes the loss gradient with respect to every output column
** (primal and tangent) and returns the parameter gradient, again with one
** dgemm per layer for the weight gradient and one for the input gradient.
**
** Pure computation. mlp_init/mlp_work_new allocate; the rest uses the
** buffers they made. A workspace is per thread; the network itself is only
** read by forward/backward, so one mlp may be shared by concurrent readers
** that each have their own workspace.
*/
#ifndef MLP_H
#define MLP_H

#include <stddef.h>
#include <stdint.h>

#define MLP_MAX_LAYERS 16 /* weight layers (hidden layers + 1) */

typedef struct mlp {
    int n_layers;                  /* weight layers = hidden layers + 1, 1..MLP_MAX_LAYERS */
    int sizes[MLP_MAX_LAYERS + 1]; /* sizes[0] = n_in, ..., sizes[n_layers] = n_out */
    size_t n_params;               /* length of params */
    double *params;                /* owned; W_0, b_0, W_1, b_1, ... */
} mlp;

/* A small seeded generator (xoshiro256**, seeded through splitmix64). Its
** four words are the whole state, so training checkpoints copy it. */
typedef struct mlp_rng {
    uint64_t s[4];
} mlp_rng;

void mlp_rng_seed(mlp_rng *r, uint64_t seed);
uint64_t mlp_rng_next(mlp_rng *r);
/* Uniform double in [0, 1) with 53 random bits. */
double mlp_rng_uniform(mlp_rng *r);

/* Shape a network: sizes has n_layers + 1 entries (all >= 1). Allocates
** params (zeroed). Returns 0, or -1 on bad shape / no memory (then *net is
** left empty and mlp_free on it is safe). */
int mlp_init(mlp *net, int n_layers, const int *sizes);
void mlp_free(mlp *net);
/* Deep copy (dst must be empty or freed). Returns 0 or -1 on no memory. */
int mlp_copy(mlp *dst, const mlp *src);

/* Glorot-uniform weights U(-a, a), a = sqrt(6 / (in + out)), zero biases,
** drawn from *rng in parameter order. */
void mlp_init_glorot(mlp *net, mlp_rng *rng);

/* Offsets of layer l's weight matrix and bias vector inside params. */
size_t mlp_weight_offset(const mlp *net, int l);
size_t mlp_bias_offset(const mlp *net, int l);

/* Scratch for batches of up to max_d data and max_c collocation columns. */
typedef struct mlp_work mlp_work;

mlp_work *mlp_work_new(const mlp *net, size_t max_d, size_t max_c);
void mlp_work_free(mlp_work *w);

/* Forward pass with tangent. x is the input matrix, row-major
** n_in x (n_d + 2 n_c) with the column layout above (the last n_c columns
** are d input / d tau at the collocation points). Returns a pointer into
** the workspace: the output matrix n_out x (n_d + 2 n_c), same layout,
** valid until the next call on w. n_d <= max_d, n_c <= max_c,
** n_d + n_c >= 1. x is borrowed: it must stay unchanged until mlp_backward. */
const double *mlp_forward(const mlp *net, mlp_work *w, const double *x, size_t n_d, size_t n_c);

/* Backpropagation after mlp_forward on the same w, n_d, n_c: g_out is the
** loss gradient with respect to the output matrix (same shape and layout,
** tangent columns included; it is not modified). Writes the parameter
** gradient (n_params values, overwritten, not accumulated) into grad. */
void mlp_backward(const mlp *net, mlp_work *w, const double *g_out, double *grad);

/* Vector tanh: y[i] = tanh(x[i]), branch-free on exp, within a few ulp of
** libm's tanh (tests check it). y may equal x. */
void mlp_tanh(const double *x, double *y, size_t n);

#endif
