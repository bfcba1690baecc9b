/*
** pinn_accuracy.c: trains a preset on the standard cases and measures the
** error against a tight RK reference on a grid twice as fine as the
** training data (bench/pinn/accuracy.sh makes the table from its output).
**
** For each case of data/cases.json: reference data = DOP853 at rtol = atol
** = 1e-12 on the case's n_points; evaluation grid = 2 n_points - 1 points
** over the same span, same tolerance. With --phases, the model is also
** measured at the end of every phase (through checkpoints taken at the
** phase ends and pinn_checkpoint_model), with the training time so far.
**
** Output: one JSON object per line and measurement on stdout; progress on
** stderr.
**
** usage: pinn_accuracy [--preset NAME] [--case NAME]... [--phases]
**                      [--threads N] [--cases FILE] [--set FIELD=VALUE]...
*/
#include <jansson.h>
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

/* ---- config overrides by field name */

typedef struct {
    const char *name;
    char kind; /* 'i' int, 'l' long, 'd' double, 'u' uint64 */
    size_t off;
} field;

#define F(n, k) {#n, k, offsetof(pinn_config, n)}
static const field fields[] = {
    F(hidden_layers, 'i'), F(width, 'i'),          F(time_features, 'i'),  F(pretrain_epochs, 'l'),
    F(physics_epochs, 'l'), F(lbfgs_iterations, 'l'), F(lr, 'd'),          F(physics_lr, 'd'),
    F(lr_decay, 'd'),      F(weight_decay, 'd'),   F(beta1, 'd'),          F(beta2, 'd'),
    F(adam_eps, 'd'),      F(lambda_data, 'd'),    F(lambda_physics, 'd'), F(lambda_ic, 'd'),
    F(n_collocation, 'i'), F(hard_ic, 'i'),        F(windows, 'i'),        F(residual_scaling, 'i'),
    F(grad_balance, 'i'),  F(lbfgs_history, 'i'),  F(seed, 'u'),           F(threads, 'i'),
    F(progress_every, 'l'), F(checkpoint_every, 'l'),
};
#undef F

static int set_field(pinn_config *c, const char *kv)
{
    const char *eq = strchr(kv, '=');
    if (!eq) return -1;
    for (size_t i = 0; i < sizeof fields / sizeof *fields; i++) {
        if (strlen(fields[i].name) != (size_t)(eq - kv) ||
            strncmp(fields[i].name, kv, (size_t)(eq - kv)) != 0)
            continue;
        char *p = (char *)c + fields[i].off;
        const char *v = eq + 1;
        switch (fields[i].kind) {
        case 'i': *(int *)(void *)p = atoi(v); break;
        case 'l': *(long *)(void *)p = atol(v); break;
        case 'd': *(double *)(void *)p = atof(v); break;
        default: *(uint64_t *)(void *)p = strtoull(v, NULL, 10); break;
        }
        return 0;
    }
    return -1;
}

static void print_config(const pinn_config *c)
{
    printf("{");
    for (size_t i = 0; i < sizeof fields / sizeof *fields; i++) {
        const char *p = (const char *)c + fields[i].off;
        printf("%s\"%s\": ", i ? ", " : "", fields[i].name);
        switch (fields[i].kind) {
        case 'i': printf("%d", *(const int *)(const void *)p); break;
        case 'l': printf("%ld", *(const long *)(const void *)p); break;
        case 'd': printf("%.6g", *(const double *)(const void *)p); break;
        default: printf("%llu", (unsigned long long)*(const uint64_t *)(const void *)p); break;
        }
    }
    printf("}");
}

/* ---- one case */

typedef struct {
    const char *preset, *name;
    const pinn_data *data;
    const pinn_config *cfg;
    const double *t_eval, *y_eval;
    size_t n_eval;
    double t_start;
    int phases;
} run_ctx;

static void print_metrics(const run_ctx *r, const pinn_model *m, const char *stage, double secs,
                          const pinn_report *rep)
{
    pinn_metrics mt;
    if (pinn_evaluate(m, r->t_eval, r->y_eval, r->n_eval, &mt) != 0) {
        fprintf(stderr, "pinn_accuracy: out of memory\n");
        exit(1);
    }
    printf("{\"preset\": \"%s\", \"case\": \"%s\", \"stage\": \"%s\", \"seconds\": %.3f", r->preset,
           r->name, stage, secs);
    if (rep) {
        printf(", \"timing\": {");
        for (int p = 0; p < PINN_N_PHASES; p++)
            printf("%s\"%s\": {\"epochs\": %ld, \"seconds\": %.3f, \"evaluations\": %ld}", p ? ", " : "",
                   pinn_phase_name((pinn_phase)p), rep->epochs[p], rep->seconds[p],
                   rep->evaluations[p]);
        printf("}, \"final_loss\": %.6g", rep->last.loss);
    }
    printf(", \"metrics\": {");
    for (int c = 0; c < 4; c++)
        printf("%s\"%s\": {\"mae\": %.4e, \"rmse\": %.4e, \"max_abs\": %.4e, \"rel_l2\": %.4e}",
               c ? ", " : "", pendulum_state_names[c], mt.mae[c], mt.rmse[c], mt.max_abs[c],
               mt.rel_l2[c]);
    printf("}, \"config\": ");
    print_config(r->cfg);
    printf("}\n");
    fflush(stdout);
    fprintf(stderr, "  %s %-8s %6.1fs  max abs x %.2e theta %.2e v %.2e omega %.2e\n", r->name,
            stage, secs, mt.max_abs[0], mt.max_abs[1], mt.max_abs[2], mt.max_abs[3]);
}

/* Checkpoint hook: at each phase end, measure the model so far. */
static int on_checkpoint(const unsigned char *state, size_t len, const pinn_progress *p, void *ctx)
{
    run_ctx *r = ctx;
    if (p->epoch != p->epochs_total || p->window + 1 != p->n_windows) return 0;
    pinn_model *m = NULL;
    char err[200];
    double secs = now() - r->t_start;
    if (pinn_checkpoint_model(r->data, r->cfg, state, len, &m, err, sizeof err) != PINN_OK) {
        fprintf(stderr, "pinn_accuracy: %s\n", err);
        return 1;
    }
    print_metrics(r, m, pinn_phase_name(p->phase), secs, NULL);
    pinn_model_free(m);
    return 0;
}

static int on_progress(const pinn_progress *p, void *ctx)
{
    run_ctx *r = ctx;
    fprintf(stderr, "    %s w%d %s %ld/%ld loss %.3e (data %.2e phys %.2e ic %.2e) lr %.2e %.0fs\n",
            r->name, p->window, pinn_phase_name(p->phase), p->epoch, p->epochs_total, p->loss,
            p->loss_data, p->loss_physics, p->loss_ic, p->lr, now() - r->t_start);
    return 0;
}

static long gcd(long a, long b)
{
    while (b) {
        long t = a % b;
        a = b;
        b = t;
    }
    return a;
}

static int sim_tight(const pendulum_params *p, const double *y0, double t0, double t1, size_t n,
                     sim_result *r)
{
    sim_spec s;
    sim_spec_default(&s);
    s.params = *p;
    memcpy(s.y0, y0, sizeof s.y0);
    s.t0 = t0;
    s.t1 = t1;
    s.n_points = n;
    s.method = ODE_DOP853;
    s.rtol = 1e-12;
    for (int i = 0; i < 4; i++) s.atol[i] = 1e-12;
    int rc = sim_run(&s, r);
    sim_spec_free(&s);
    return rc == 0 && r->status == ODE_SUCCESS ? 0 : -1;
}

int main(int argc, char **argv)
{
    const char *preset = "accurate", *cases_file = "data/cases.json";
    const char *only[16];
    int n_only = 0, phases = 0, threads = 2, verbose = 0;
    const char *sets[64];
    int n_sets = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--phases") == 0) phases = 1;
        else if (strcmp(argv[i], "--verbose") == 0) verbose = 1;
        else if (i + 1 < argc && strcmp(argv[i], "--preset") == 0) preset = argv[++i];
        else if (i + 1 < argc && strcmp(argv[i], "--cases") == 0) cases_file = argv[++i];
        else if (i + 1 < argc && strcmp(argv[i], "--case") == 0 && n_only < 16) only[n_only++] = argv[++i];
        else if (i + 1 < argc && strcmp(argv[i], "--threads") == 0) threads = atoi(argv[++i]);
        else if (i + 1 < argc && strcmp(argv[i], "--set") == 0 && n_sets < 64) sets[n_sets++] = argv[++i];
        else {
            fprintf(stderr, "pinn_accuracy: bad argument %s\n", argv[i]);
            return 2;
        }
    }
    openblas_set_num_threads(threads);
    pinn_config cfg;
    if (pinn_config_preset(preset, &cfg) != 0) {
        fprintf(stderr, "pinn_accuracy: unknown preset %s\n", preset);
        return 2;
    }
    for (int i = 0; i < n_sets; i++)
        if (set_field(&cfg, sets[i]) != 0) {
            fprintf(stderr, "pinn_accuracy: bad --set %s\n", sets[i]);
            return 2;
        }
    cfg.threads = threads;
    const char *why = NULL, *bad = pinn_config_validate(&cfg, &why);
    if (bad) {
        fprintf(stderr, "pinn_accuracy: %s %s\n", bad, why);
        return 2;
    }
    json_error_t jerr;
    json_t *root = json_load_file(cases_file, 0, &jerr);
    if (!root) {
        fprintf(stderr, "pinn_accuracy: %s: %s\n", cases_file, jerr.text);
        return 1;
    }
    pendulum_params p;
    pendulum_params_default(&p);
    json_t *jp = json_object_get(root, "params");
    for (int i = 0; i < 10; i++) {
        json_t *v = json_object_get(jp, pendulum_param_names[i]);
        if (json_is_number(v)) *pendulum_param_ref(&p, i) = json_number_value(v);
    }
    json_t *span = json_object_get(root, "t_span");
    double t0 = json_number_value(json_array_get(span, 0)), t1 = json_number_value(json_array_get(span, 1));
    size_t n = (size_t)json_integer_value(json_object_get(root, "n_points"));
    json_t *cases = json_object_get(root, "cases");
    size_t ci;
    json_t *jc;
    json_array_foreach(cases, ci, jc)
    {
        const char *name = json_string_value(json_object_get(jc, "name"));
        int wanted = n_only == 0;
        for (int k = 0; k < n_only; k++) wanted |= strcmp(only[k], name) == 0;
        if (!wanted) continue;
        double y0[4];
        for (int k = 0; k < 4; k++) y0[k] = json_number_value(json_array_get(json_object_get(jc, "y0"), (size_t)k));
        sim_result tr, ev;
        if (sim_tight(&p, y0, t0, t1, n, &tr) != 0 || sim_tight(&p, y0, t0, t1, 2 * n - 1, &ev) != 0) {
            fprintf(stderr, "pinn_accuracy: reference for %s failed\n", name);
            return 1;
        }
        pinn_data d = {p, t0, t1, {y0[0], y0[1], y0[2], y0[3]}, tr.n, tr.t, tr.y};
        pinn_config c = cfg;
        run_ctx r = {preset, name, &d, &c, ev.t, ev.y, ev.n, 0, phases};
        if (phases) {
            long g = 0;
            for (int ph = 0; ph < PINN_N_PHASES; ph++) {
                long e = ph == 0 ? c.pretrain_epochs : ph == 1 ? c.physics_epochs : c.lbfgs_iterations;
                if (e > 0) g = gcd(g, e);
            }
            c.checkpoint_every = g;
        }
        if (!verbose) c.progress_every = 0;
        pinn_hooks hk = {verbose ? on_progress : NULL, &r, phases ? on_checkpoint : NULL, &r, NULL};
        pinn_model *m = NULL;
        pinn_report rep;
        char err[256];
        fprintf(stderr, "pinn_accuracy: %s %s\n", preset, name);
        r.t_start = now();
        pinn_status st = pinn_train(&d, &c, &hk, NULL, 0, &m, &rep, err, sizeof err);
        double secs = now() - r.t_start;
        if (st != PINN_OK) {
            fprintf(stderr, "pinn_accuracy: %s: %s (%s)\n", name, pinn_status_name(st), err);
            return 1;
        }
        print_metrics(&r, m, "final", secs, &rep);
        pinn_model_free(m);
        sim_result_free(&tr);
        sim_result_free(&ev);
    }
    json_decref(root);
    return 0;
}
