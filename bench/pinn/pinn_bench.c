/*
** pinn_bench.c: speed of the PINN trainer per phase, and of the bare DGEMMs
** an epoch is made of, for `make bench` (built and run by bench/pinn.sh;
** it lives in bench/pinn/, apart from the ODE programs that bench/run.sh
** builds generically).
**
** Trains the paper's network (default 4 x 256, 1001 data points of case 4,
** 2000 collocation points, soft IC) for a few epochs of each phase through
** the public pinn_train, timing every epoch with the progress hook, and
** reports the median epoch time per phase. Then times the exact sequence
** of cblas_dgemm calls of one data epoch and one physics epoch (same
** shapes, same transposes, preallocated buffers): that is the DGEMM bound,
** and the achieved GFLOP/s of our epochs is set against it.
**
** The BLAS thread count is set here (openblas_set_num_threads), never in
** core/. Output: one JSON object on stdout; progress on stderr.
**
** usage: pinn_bench [--threads N] [--epochs N] [--width N] [--layers N]
**                   [--colloc N] [--lbfgs N] [--rounds N]
*/
#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pinn.h"
#include "sim.h"

void openblas_set_num_threads(int n);

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    if (n <= 0) return NAN;
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Per-epoch timestamps from the progress hook. */
#define MAX_EPOCHS 4096
typedef struct {
    double t[PINN_N_PHASES][MAX_EPOCHS];
    long epoch[PINN_N_PHASES][MAX_EPOCHS];
    int n[PINN_N_PHASES];
    double phase_start;
} timeline;

static int on_progress(const pinn_progress *p, void *ctx)
{
    timeline *tl = ctx;
    int ph = p->phase;
    if (tl->n[ph] < MAX_EPOCHS) {
        tl->t[ph][tl->n[ph]] = now();
        tl->epoch[ph][tl->n[ph]] = p->epoch;
        tl->n[ph]++;
    }
    return 0;
}

/* Median seconds per epoch of a phase, skipping `skip` warm-up epochs. */
static double phase_median(const timeline *tl, int ph, int skip)
{
    double d[MAX_EPOCHS];
    int n = 0;
    for (int i = skip + 1; i < tl->n[ph]; i++) {
        long de = tl->epoch[ph][i] - tl->epoch[ph][i - 1];
        if (de > 0) d[n++] = (tl->t[ph][i] - tl->t[ph][i - 1]) / (double)de;
    }
    return median(d, n);
}

/* The GEMMs of one epoch: forward (NN), weight gradient (NT), input
** gradient (TN, not for the first layer). Returns the flop count; with
** bufs, runs them. */
typedef struct {
    double *a, *b, *c;
} gemm_bufs;

static double epoch_gemms(const int *sizes, int n_layers, int cols, const gemm_bufs *g)
{
    double flops = 0.0;
    for (int l = 0; l < n_layers; l++) {
        int in = sizes[l], out = sizes[l + 1];
        flops += 2.0 * out * in * cols;
        if (g)
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, out, cols, in, 1.0, g->a, in,
                        g->b, cols, 0.0, g->c, cols);
    }
    for (int l = n_layers - 1; l >= 0; l--) {
        int in = sizes[l], out = sizes[l + 1];
        flops += 2.0 * out * in * cols;
        if (g)
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, out, in, cols, 1.0, g->b, cols,
                        g->c, cols, 0.0, g->a, in);
        if (l > 0) {
            flops += 2.0 * out * in * cols;
            if (g)
                cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, in, cols, out, 1.0, g->a, in,
                            g->b, cols, 0.0, g->c, cols);
        }
    }
    return flops;
}

/* Median seconds of the GEMM sequence over reps runs. */
static double time_gemms(const int *sizes, int n_layers, int cols, int reps)
{
    size_t widest = 0;
    for (int l = 0; l <= n_layers; l++)
        if ((size_t)sizes[l] > widest) widest = (size_t)sizes[l];
    gemm_bufs g;
    g.a = malloc(widest * widest * sizeof(double));
    g.b = malloc(widest * (size_t)cols * sizeof(double));
    g.c = malloc(widest * (size_t)cols * sizeof(double));
    if (!g.a || !g.b || !g.c) return NAN;
    for (size_t i = 0; i < widest * widest; i++) g.a[i] = 1e-3 * (double)(i % 97);
    for (size_t i = 0; i < widest * (size_t)cols; i++) g.b[i] = g.c[i] = 1e-3 * (double)(i % 89);
    double *d = malloc((size_t)reps * sizeof *d);
    epoch_gemms(sizes, n_layers, cols, &g); /* warm-up */
    for (int r = 0; r < reps; r++) {
        double t0 = now();
        epoch_gemms(sizes, n_layers, cols, &g);
        d[r] = now() - t0;
    }
    double m = median(d, reps);
    free(d);
    free(g.a);
    free(g.b);
    free(g.c);
    return m;
}

int main(int argc, char **argv)
{
    int threads = 2, epochs = 10, rounds = 5, width = 256, layers = 4, colloc = 2000, lbfgs_its = 8;
    for (int i = 1; i + 1 < argc; i += 2) {
        int v = atoi(argv[i + 1]);
        if (strcmp(argv[i], "--threads") == 0) threads = v;
        else if (strcmp(argv[i], "--epochs") == 0) epochs = v;
        else if (strcmp(argv[i], "--width") == 0) width = v;
        else if (strcmp(argv[i], "--layers") == 0) layers = v;
        else if (strcmp(argv[i], "--colloc") == 0) colloc = v;
        else if (strcmp(argv[i], "--lbfgs") == 0) lbfgs_its = v;
        else if (strcmp(argv[i], "--rounds") == 0) rounds = v;
        else {
            fprintf(stderr, "pinn_bench: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (epochs < 4 || epochs > MAX_EPOCHS - 8) epochs = 10;
    if (rounds < 1 || rounds > 64) rounds = 5;
    openblas_set_num_threads(threads);

    /* reference data: case 4, tight tolerance, 1001 points over [0, 10] */
    sim_spec s;
    sim_result r;
    sim_spec_default(&s);
    s.method = ODE_DOP853;
    s.rtol = 1e-12;
    s.y0[0] = 0.3;
    s.y0[1] = 1.0;
    if (sim_run(&s, &r) != 0 || r.status != ODE_SUCCESS) {
        fprintf(stderr, "pinn_bench: reference simulation failed\n");
        return 1;
    }
    pinn_data d = {s.params, s.t0, s.t1, {0}, r.n, r.t, r.y};
    memcpy(d.y0, s.y0, sizeof d.y0);

    pinn_config c;
    pinn_config_preset("paper", &c);
    c.hidden_layers = layers;
    c.width = width;
    c.n_collocation = colloc;
    c.pretrain_epochs = epochs + 2;
    c.physics_epochs = epochs + 2;
    c.lbfgs_iterations = lbfgs_its;
    c.lbfgs_history = 10;
    c.progress_every = 1;
    c.threads = threads;
    int sizes[MLP_MAX_LAYERS + 1];
    sizes[0] = 1;
    for (int l = 1; l <= layers; l++) sizes[l] = width;
    sizes[layers + 1] = 4;
    int cols_data = (int)r.n, cols_phys = (int)r.n + 1 + 2 * colloc;
    double f_data = epoch_gemms(sizes, layers + 1, cols_data, NULL);
    double f_phys = epoch_gemms(sizes, layers + 1, cols_phys, NULL);
    fprintf(stderr, "pinn_bench: %d x %d, %zu data, %d colloc, %d threads, %d rounds of %d epochs/phase\n",
            layers, width, r.n, colloc, threads, rounds, epochs);
    /* Rounds alternate training and the bare GEMM sequences, so that load
    ** from other processes on a shared machine hits both alike; medians over
    ** all rounds. */
    double md[64], mp[64], ml[64], gd[64], gp[64], ev = 0, its = 0, wall = 0;
    int nl = 0;
    timeline *tl = calloc(1, sizeof *tl);
    if (!tl) return 1;
    for (int k = 0; k < rounds; k++) {
        memset(tl, 0, sizeof *tl);
        pinn_hooks hk = {on_progress, tl, NULL, NULL, NULL};
        pinn_model *m = NULL;
        pinn_report rep;
        char err[256];
        c.seed = (uint64_t)k;
        double t0 = now();
        pinn_status st = pinn_train(&d, &c, &hk, NULL, 0, &m, &rep, err, sizeof err);
        wall += now() - t0;
        if (st != PINN_OK) {
            fprintf(stderr, "pinn_bench: training failed: %s\n", err);
            return 1;
        }
        pinn_model_free(m);
        md[k] = phase_median(tl, PINN_PRETRAIN, 2);
        mp[k] = phase_median(tl, PINN_PHYSICS, 2);
        if (tl->n[PINN_LBFGS] > 2) ml[nl++] = phase_median(tl, PINN_LBFGS, 1);
        ev += (double)rep.evaluations[PINN_LBFGS];
        its += (double)rep.epochs[PINN_LBFGS];
        gd[k] = time_gemms(sizes, layers + 1, cols_data, epochs);
        gp[k] = time_gemms(sizes, layers + 1, cols_phys, epochs);
        fprintf(stderr, "  round %d: data %.1f ms (dgemm %.1f), physics %.1f ms (dgemm %.1f)\n", k,
                1e3 * md[k], 1e3 * gd[k], 1e3 * mp[k], 1e3 * gp[k]);
    }
    double t_data = median(md, rounds), t_phys = median(mp, rounds), t_lbfgs = median(ml, nl);
    double g_data = median(gd, rounds), g_phys = median(gp, rounds);
    double evals_per_it = its > 0 ? ev / its : NAN;

    printf("{\"threads\": %d, \"layers\": %d, \"width\": %d, \"n_data\": %zu, \"n_colloc\": %d,\n",
           threads, layers, width, r.n, colloc);
    printf(" \"epochs\": %d, \"rounds\": %d, \"train_wall_s\": %.3f,\n", epochs, rounds, wall);
    printf(" \"data_epoch_s\": %.6g, \"data_epochs_per_s\": %.6g,\n", t_data, 1.0 / t_data);
    printf(" \"physics_epoch_s\": %.6g, \"physics_epochs_per_s\": %.6g,\n", t_phys, 1.0 / t_phys);
    printf(" \"lbfgs_iteration_s\": %.6g, \"lbfgs_evals_per_iteration\": %.3g,\n", t_lbfgs,
           evals_per_it);
    printf(" \"data_gflop\": %.6g, \"data_gflops\": %.6g, \"dgemm_data_s\": %.6g, "
           "\"dgemm_data_gflops\": %.6g,\n",
           f_data * 1e-9, f_data * 1e-9 / t_data, g_data, f_data * 1e-9 / g_data);
    printf(" \"physics_gflop\": %.6g, \"physics_gflops\": %.6g, \"dgemm_physics_s\": %.6g, "
           "\"dgemm_physics_gflops\": %.6g,\n",
           f_phys * 1e-9, f_phys * 1e-9 / t_phys, g_phys, f_phys * 1e-9 / g_phys);
    printf(" \"physics_fraction_of_dgemm_bound\": %.4f, \"data_fraction_of_dgemm_bound\": %.4f}\n",
           g_phys / t_phys, g_data / t_data);
    free(tl);
    sim_result_free(&r);
    sim_spec_free(&s);
    return 0;
}
