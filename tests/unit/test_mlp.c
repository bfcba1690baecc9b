/*
** test_mlp.c: the network kernels: tanh accuracy, the forward-mode tangent
** against finite differences, backprop through primal and tangent against
** finite differences, the generator and Glorot initialisation.
*/
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mlp.h"
#include "unit.h"

/* Distance in units in the last place between two finite doubles. */
static double ulp_diff(double a, double b)
{
    if (a == b) return 0.0;
    double u = nextafter(fabs(b), INFINITY) - fabs(b);
    return fabs(a - b) / u;
}

TEST(mlp_tanh_accuracy)
{
    mlp_rng r;
    mlp_rng_seed(&r, 1);
    enum { N = 20000 };
    static double x[N], y[N];
    for (int i = 0; i < N; i++) {
        /* log-uniform magnitudes 1e-12 .. 30 plus a dense band in [-2, 2] */
        double u = mlp_rng_uniform(&r);
        double m = i % 2 ? pow(10.0, -12.0 + 13.5 * u) : 2.0 * u;
        x[i] = (i % 4 < 2) ? m : -m;
    }
    mlp_tanh(x, y, N);
    double worst = 0.0;
    for (int i = 0; i < N; i++) {
        double d = ulp_diff(y[i], tanh(x[i]));
        if (d > worst) worst = d;
    }
    CHECK_MSG(worst <= 2.5, "worst tanh error %.2f ulp", worst);
    double sp[6] = {0.0, -0.0, INFINITY, -INFINITY, NAN, 1e-310}, so[6];
    mlp_tanh(sp, so, 6);
    CHECK(so[0] == 0.0 && !signbit(so[0]));
    CHECK(so[1] == 0.0 && signbit(so[1]));
    CHECK(so[2] == 1.0 && so[3] == -1.0);
    CHECK(isnan(so[4]));
    CHECK(so[5] == tanh(1e-310));
}

TEST(mlp_rng_deterministic)
{
    mlp_rng a, b;
    mlp_rng_seed(&a, 42);
    mlp_rng_seed(&b, 42);
    for (int i = 0; i < 100; i++) CHECK(mlp_rng_next(&a) == mlp_rng_next(&b));
    mlp_rng_seed(&b, 43);
    CHECK(mlp_rng_next(&a) != mlp_rng_next(&b));
    double lo = 1.0, hi = 0.0, sum = 0.0;
    for (int i = 0; i < 10000; i++) {
        double u = mlp_rng_uniform(&a);
        CHECK(u >= 0.0 && u < 1.0);
        lo = fmin(lo, u);
        hi = fmax(hi, u);
        sum += u;
    }
    CHECK(lo < 0.01 && hi > 0.99 && fabs(sum / 10000 - 0.5) < 0.02);
}

TEST(mlp_glorot_bounds)
{
    int sizes[3] = {3, 50, 4};
    mlp net;
    mlp_rng r;
    CHECK(mlp_init(&net, 2, sizes) == 0);
    CHECK(net.n_params == 3 * 50 + 50 + 50 * 4 + 4);
    mlp_rng_seed(&r, 7);
    mlp_init_glorot(&net, &r);
    double a0 = sqrt(6.0 / 53.0), a1 = sqrt(6.0 / 54.0), m0 = 0.0;
    const double *w0 = net.params + mlp_weight_offset(&net, 0);
    const double *b0 = net.params + mlp_bias_offset(&net, 0);
    const double *w1 = net.params + mlp_weight_offset(&net, 1);
    for (int i = 0; i < 150; i++) {
        CHECK(fabs(w0[i]) <= a0);
        m0 = fmax(m0, fabs(w0[i]));
    }
    CHECK(m0 > 0.8 * a0);
    for (int i = 0; i < 50; i++) CHECK(b0[i] == 0.0);
    for (int i = 0; i < 200; i++) CHECK(fabs(w1[i]) <= a1);
    CHECK(mlp_bias_offset(&net, 1) == net.n_params - 4);
    mlp_free(&net);
}

/* A small random net with non-zero biases: 3 inputs, 2 hidden layers. */
static int small_net(mlp *net, uint64_t seed)
{
    int sizes[4] = {3, 6, 5, 4};
    mlp_rng r;
    if (mlp_init(net, 3, sizes) != 0) return -1;
    mlp_rng_seed(&r, seed);
    mlp_init_glorot(net, &r);
    for (size_t i = 0; i < net->n_params; i++) net->params[i] += 0.3 * (mlp_rng_uniform(&r) - 0.5);
    return 0;
}

/* Inputs u(tau) = [tau, sin 2tau, cos 2tau] and their tau-derivatives, laid
** out [data | colloc | colloc tangent] for n_d data and n_c colloc taus. */
static void fill_inputs(double *x, const double *td, size_t n_d, const double *tc, size_t n_c)
{
    size_t cols = n_d + 2 * n_c;
    for (size_t k = 0; k < n_d + n_c; k++) {
        double t = k < n_d ? td[k] : tc[k - n_d];
        x[0 * cols + k] = t;
        x[1 * cols + k] = sin(2 * t);
        x[2 * cols + k] = cos(2 * t);
    }
    for (size_t k = 0; k < n_c; k++) {
        double t = tc[k];
        x[0 * cols + n_d + n_c + k] = 1.0;
        x[1 * cols + n_d + n_c + k] = 2 * cos(2 * t);
        x[2 * cols + n_d + n_c + k] = -2 * sin(2 * t);
    }
}

TEST(mlp_tangent_matches_finite_difference)
{
    mlp net;
    CHECK(small_net(&net, 3) == 0);
    enum { NC = 7 };
    double tc[NC], x[3 * 2 * NC], xp[3 * NC], xm[3 * NC], out[4 * 2 * NC];
    for (int k = 0; k < NC; k++) tc[k] = -1.5 + 0.45 * k;
    mlp_work *w = mlp_work_new(&net, NC, NC);
    CHECK(w != NULL);
    fill_inputs(x, NULL, 0, tc, NC);
    memcpy(out, mlp_forward(&net, w, x, 0, NC), sizeof out);
    double h = 1e-5, worst = 0.0;
    double tp[NC], tm[NC];
    for (int k = 0; k < NC; k++) {
        tp[k] = tc[k] + h;
        tm[k] = tc[k] - h;
    }
    fill_inputs(xp, tp, NC, NULL, 0);
    fill_inputs(xm, tm, NC, NULL, 0);
    double yp[4 * NC], ym[4 * NC];
    memcpy(yp, mlp_forward(&net, w, xp, NC, 0), sizeof yp);
    memcpy(ym, mlp_forward(&net, w, xm, NC, 0), sizeof ym);
    for (int c = 0; c < 4; c++)
        for (int k = 0; k < NC; k++) {
            double fd = (yp[c * NC + k] - ym[c * NC + k]) / (2 * h);
            double ad = out[c * 2 * NC + NC + k];
            double rel = fabs(fd - ad) / fmax(fabs(ad), 1e-3);
            if (rel > worst) worst = rel;
        }
    CHECK_MSG(worst < 1e-7, "tangent vs FD rel err %.3g", worst);
    mlp_work_free(w);
    mlp_free(&net);
}

/* Loss = sum c .* out + 0.5 sum d .* out^2 over every output column. */
static double quad_loss(const double *out, const double *c, const double *d, size_t n, double *g)
{
    double L = 0.0;
    for (size_t i = 0; i < n; i++) {
        L += c[i] * out[i] + 0.5 * d[i] * out[i] * out[i];
        if (g) g[i] = c[i] + d[i] * out[i];
    }
    return L;
}

TEST(mlp_backward_matches_finite_difference)
{
    mlp net;
    CHECK(small_net(&net, 5) == 0);
    enum { ND = 4, NC = 5, COLS = ND + 2 * NC };
    double td[ND] = {-1.2, -0.3, 0.4, 1.1}, tc[NC] = {-1.0, -0.5, 0.1, 0.7, 1.3};
    double x[3 * COLS], c[4 * COLS], d[4 * COLS], g[4 * COLS];
    mlp_rng r;
    mlp_rng_seed(&r, 9);
    for (int i = 0; i < 4 * COLS; i++) {
        c[i] = 2 * mlp_rng_uniform(&r) - 1;
        d[i] = mlp_rng_uniform(&r);
    }
    fill_inputs(x, td, ND, tc, NC);
    mlp_work *w = mlp_work_new(&net, ND, NC);
    CHECK(w != NULL);
    double *grad = calloc(net.n_params, sizeof *grad);
    CHECK(grad != NULL);
    quad_loss(mlp_forward(&net, w, x, ND, NC), c, d, 4 * COLS, g);
    mlp_backward(&net, w, g, grad);
    double h = 1e-6, worst = 0.0, gmax = 0.0;
    for (size_t i = 0; i < net.n_params; i++) gmax = fmax(gmax, fabs(grad[i]));
    for (size_t i = 0; i < net.n_params; i++) {
        double p0 = net.params[i];
        net.params[i] = p0 + h;
        double lp = quad_loss(mlp_forward(&net, w, x, ND, NC), c, d, 4 * COLS, NULL);
        net.params[i] = p0 - h;
        double lm = quad_loss(mlp_forward(&net, w, x, ND, NC), c, d, 4 * COLS, NULL);
        net.params[i] = p0;
        double fd = (lp - lm) / (2 * h);
        double rel = fabs(fd - grad[i]) / fmax(fmax(fabs(fd), fabs(grad[i])), 1e-3 * gmax);
        if (rel > worst) worst = rel;
    }
    free(grad);
    mlp_work_free(w);
    mlp_free(&net);
    CHECK_MSG(worst < 1e-6, "backward vs FD rel err %.3g", worst);
}

TEST(mlp_copy_and_bad_shapes)
{
    mlp a, b;
    int bad[3] = {1, 0, 4};
    CHECK(mlp_init(&a, 2, bad) == -1);
    mlp_free(&a);
    CHECK(mlp_init(&a, 0, bad) == -1);
    CHECK(small_net(&a, 1) == 0);
    CHECK(mlp_copy(&b, &a) == 0);
    CHECK(b.n_params == a.n_params && memcmp(a.params, b.params, a.n_params * 8) == 0);
    mlp_free(&a);
    mlp_free(&b);
}
