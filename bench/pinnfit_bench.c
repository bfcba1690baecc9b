/*
** pinnfit_bench.c: the PINN half of `make bench`'s fit section, and the
** driver of the ablation in docs/PINN.md.
**
** Reads the problem bench/fit_scipy.py wrote (tests/fitref/fit_input.h's
** format) and fits its first dataset by both routes, one after the other:
** fit_solve (least squares, the median of LS_REPEATS runs) and
** pinn_inv_fit (members side by side on THREADS threads, once). Writes
**
**   OUT.txt   "ls_seconds S", a line "ls NAME VALUE STDERR" per free value,
**             "pinn_seconds S status ST", "pinn_cpu_seconds C" (every
**             thread: what an idle machine would need, over the threads), a line "pinn NAME VALUE
*SPREAD"
**             per free value (ensemble mean and seed spread), then the
**             PINN's chi2_reduced and loss terms
**   OUT.grid  the PINN model's prediction at 1201 times over the span:
**             "t x theta v omega" per line, for the report's comparison
**             against solve_ivp at the truth (bench/fit_scipy.py table)
**
** usage: pinnfit_bench PROBLEM.txt OUT [THREADS] [FIELD=VALUE ...] (pinn_inv_fields)
*/
#include <pthread.h>
#include <sys/resource.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../tests/fitref/fit_input.h"
#include "pinn_inv.h"

#define GRID       1201
#define LS_REPEATS 5

typedef struct pool {
    int threads;
    int n, next;
    pinn_task_fn task;
    void *arg;
    pthread_mutex_t mu;
} pool;

static void *pool_worker(void *p)
{
    pool *q = p;
    for (;;) {
        pthread_mutex_lock(&q->mu);
        int i = q->next < q->n ? q->next++ : -1;
        pthread_mutex_unlock(&q->mu);
        if (i < 0) return NULL;
        q->task(q->arg, i);
    }
}

/* pinn_parallel_fn on fresh threads per call (rounds are ~100 epochs). */
static void pool_run(void *ctx, int n, pinn_task_fn task, void *arg)
{
    pool *q = ctx;
    pthread_t th[PINN_INV_MAX_SEEDS];
    int k = q->threads < n ? q->threads : n, made = 0;
    q->n = n, q->next = 0, q->task = task, q->arg = arg;
    for (int i = 1; i < k; i++)
        if (pthread_create(&th[made], NULL, pool_worker, q) == 0) made++;
    pool_worker(q);
    for (int i = 0; i < made; i++) pthread_join(th[i], NULL);
}

static void progress(long done, long total, double loss, void *ctx)
{
    (void)ctx;
    if (getenv("PINNFIT_VERBOSE")) fprintf(stderr, "  %ld/%ld loss %.6e\n", done, total, loss);
}

static int set_field(pinn_inv_config *c, const char *arg)
{
    char name[64];
    const char *eq = strchr(arg, '=');
    size_t n = eq ? (size_t)(eq - arg) : 0;
    if (!eq || n >= sizeof name) return -1;
    memcpy(name, arg, n);
    name[n] = 0;
    size_t nf;
    const pinn_config_field *f = pinn_inv_fields(&nf);
    for (size_t i = 0; i < nf; i++)
        if (!strcmp(f[i].name, name)) {
            pinn_inv_field_set(c, &f[i], atof(eq + 1));
            return 0;
        }
    return -1;
}

/* CPU seconds of the process (every thread), user + system. */
static double cpu_seconds(void)
{
    struct rusage u;
    if (getrusage(RUSAGE_SELF, &u)) return 0.0;
    return (double)(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * (double)(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The least-squares route: its median time and estimates into f. */
static int run_ls(FILE *f, const fitin *in)
{
    double times[LS_REPEATS];
    fit_result r = {0};
    for (int k = 0; k < LS_REPEATS; k++) {
        fit_result_free(&r);
        double a = now();
        fit_solve(&in->pb, NULL, NULL, &r);
        times[k] = now() - a;
        if (r.status != FIT_SUCCESS) break;
    }
    for (int i = 1; i < LS_REPEATS; i++) /* insertion sort: 5 values */
        for (int j = i; j > 0 && times[j] < times[j - 1]; j--) {
            double tmp = times[j];
            times[j] = times[j - 1], times[j - 1] = tmp;
        }
    fprintf(f, "ls_seconds %.6g status %s\n", times[LS_REPEATS / 2], fit_status_name(r.status));
    for (int i = 0; i < r.n; i++)
        fprintf(f, "ls %s %.12g %.6g\n", r.names[i], r.estimate[i], r.std_error[i]);
    int ok = r.status == FIT_SUCCESS;
    fit_result_free(&r);
    return ok ? 0 : -1;
}

static int write_out(FILE *f, const char *out, const pinn_inv_result *r, const fitin *in,
                     double secs, double cpu)
{
    char path[512];
    fprintf(f, "pinn_seconds %.6g status %s\n", secs, pinn_status_name(r->status));
    fprintf(f, "pinn_cpu_seconds %.6g\n", cpu);
    for (int i = 0; i < r->n; i++)
        fprintf(f, "pinn %s %.12g %.6g\n", r->names[i], r->value[i], r->spread[i]);
    fprintf(f, "chi2_reduced %.6g\n", r->chi2_reduced);
    fprintf(f, "losses data %.4g physics %.4g continuity %.4g ic %.4g\n", r->loss_data,
            r->loss_physics, r->loss_continuity, r->loss_ic);
    if (!r->model) return 0;
    double t[GRID], y[4 * GRID], t0 = in->run.t0, t1 = in->t[in->n - 1];
    for (int k = 0; k < GRID; k++) t[k] = t0 + (t1 - t0) * k / (GRID - 1);
    if (pinn_predict(r->model, t, GRID, y, NULL) != 0) return -1;
    snprintf(path, sizeof path, "%s.grid", out);
    FILE *g = fopen(path, "w");
    if (!g) return -1;
    for (int k = 0; k < GRID; k++)
        fprintf(g, "%.10g %.10g %.10g %.10g %.10g\n", t[k], y[k], y[GRID + k], y[2 * GRID + k],
                y[3 * GRID + k]);
    return fclose(g) ? -1 : 0;
}

int main(int argc, char **argv)
{
    fitin in;
    FILE *f = argc >= 3 ? fopen(argv[1], "r") : NULL;
    if (!f) return fprintf(stderr, "usage: pinnfit_bench PROBLEM.txt OUT [THREADS] [F=V...]\n"), 2;
    int bad = fitin_read(f, &in);
    fclose(f);
    if (bad) return fprintf(stderr, "pinnfit_bench: %s: unreadable problem\n", argv[1]), 1;
    fitin_select(&in, 0);
    pinn_inv_config cfg;
    pinn_inv_config_default(&cfg);
    pool q = {.threads = argc >= 4 ? atoi(argv[3]) : 2};
    pthread_mutex_init(&q.mu, NULL);
    for (int i = 4; i < argc; i++)
        if (set_field(&cfg, argv[i]) != 0) return fprintf(stderr, "bad field %s\n", argv[i]), 2;
    pinn_inv_hooks h = {.progress = progress, .parallel = pool_run, .parallel_ctx = &q};
    char path[512];
    snprintf(path, sizeof path, "%s.txt", argv[2]);
    FILE *out = fopen(path, "w");
    if (!out) return fprintf(stderr, "pinnfit_bench: cannot write %s\n", path), 1;
    int rc = run_ls(out, &in);
    double a = now(), c0 = cpu_seconds();
    pinn_inv_result r;
    pinn_status st = pinn_inv_fit(&in.pb, &cfg, &h, &r);
    double secs = now() - a, cpu = cpu_seconds() - c0;
    if (st != PINN_OK) fprintf(stderr, "pinnfit_bench: %s: %s\n", pinn_status_name(st), r.message);
    rc |= write_out(out, argv[2], &r, &in, secs, cpu);
    rc |= fclose(out);
    pinn_inv_result_free(&r);
    fitin_free(&in);
    return rc != 0 || st != PINN_OK;
}
