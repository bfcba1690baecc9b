/*
** test_pinn_inv.c: the PINN route of parameter identification
** (core/pinn_inv.h): the joint gradient against central differences
** (network weights and log-parameters, through the continuity and IC
** terms and the masked data term), the config table, the refusals, the
** same result for any task order (thread count), cancellation,
** divergence, and a short fit that moves the parameters to the truth.
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pinn_inv.h"
#include "sim.h"
#include "unit.h"

#define N_SAMPLES 80

/* A damped run (k1 = 5, l = 1, c_x = 0.2, c_theta = 0.05) over 4 s, x and
** theta observed, one x sample missing; k1, l, c_x, y0.x, y0.theta free
** from starts 10% off. */
typedef struct inv_case {
    double t[N_SAMPLES], x[N_SAMPLES], th[N_SAMPLES];
    fit_run run;
    fit_problem pb;
} inv_case;

static int inv_case_init(inv_case *c)
{
    sim_spec s;
    sim_result r;
    sim_spec_default(&s);
    s.params.c_x = 0.2;
    s.params.c_theta = 0.05;
    s.y0[0] = 0.1;
    s.y0[1] = 0.5;
    s.t0 = 0.0;
    s.t1 = 4.0;
    s.n_points = N_SAMPLES;
    s.rtol = 1e-11;
    if (sim_run(&s, &r) != 0) return -1;
    for (int k = 0; k < N_SAMPLES; k++) {
        c->t[k] = r.t[k];
        c->x[k] = r.y[k];
        c->th[k] = r.y[N_SAMPLES + k];
    }
    c->x[7] = NAN;
    sim_result_free(&r);
    fit_problem_init(&c->pb);
    c->pb.params = s.params;
    c->pb.params.k1 = 4.5;
    c->pb.params.l = 1.1;
    c->pb.params.c_x = 0.1;
    c->pb.param_free[2] = c->pb.param_free[3] = c->pb.param_free[6] = 1;
    c->pb.sigma[0] = 1e-3;
    c->pb.sigma[1] = 2e-3;
    c->pb.absolute_sigma = 1;
    memset(&c->run, 0, sizeof c->run);
    c->run.n = N_SAMPLES;
    c->run.t = c->t;
    c->run.obs[0] = c->x;
    c->run.obs[1] = c->th;
    c->run.y0[0] = 0.09;
    c->run.y0[1] = 0.45;
    c->run.y0_free[0] = c->run.y0_free[1] = 1;
    c->pb.runs = &c->run;
    c->pb.n_runs = 1;
    return 0;
}

static void small_config(pinn_inv_config *c)
{
    pinn_inv_config_default(c);
    c->windows = 3;
    c->hidden_layers = 1;
    c->width = 6;
    c->n_collocation = 9;
    c->lambda_physics = 0.7;
    c->lambda_continuity = 1.3;
    c->lambda_ic = 2.1;
}

TEST(pinn_inv_gradient_matches_central_differences)
{
    static inv_case c;
    pinn_inv_config cfg;
    char err[128];
    CHECK(inv_case_init(&c) == 0);
    small_config(&cfg);
    pinn_inv *v = pinn_inv_new(&c.pb, &cfg, 0, err, sizeof err);
    CHECK(v);
    size_t n = pinn_inv_size(v);
    double *x = pinn_inv_vector(v), *g = malloc(n * sizeof *g), f, terms[4];
    mlp_rng rng;
    mlp_rng_seed(&rng, 5);
    /* away from the start: every term (and the parameter part) nonzero */
    for (size_t i = 0; i < n; i++) x[i] += 0.05 * (mlp_rng_uniform(&rng) - 0.5);
    CHECK(g && pinn_inv_loss(v, x, &f, terms, g) == 0);
    CHECK(terms[0] > 0 && terms[1] > 0 && terms[2] > 0 && terms[3] > 0);
    CHECK_NEAR(f, terms[0] + 0.7 * terms[1] + 1.3 * terms[2] + 2.1 * terms[3], 1e-14 * f);
    double gmax = 0.0, worst = 0.0;
    for (size_t i = 0; i < n; i++) gmax = fmax(gmax, fabs(g[i]));
    for (size_t i = 0; i < n; i++) {
        if (i % 5 && i + 3 < n) continue; /* every 5th weight, and the 3 log-parameters */
        double keep = x[i], h = 1e-6 * fmax(1.0, fabs(keep)), fp, fm;
        x[i] = keep + h;
        CHECK(pinn_inv_loss(v, x, &fp, NULL, NULL) == 0);
        x[i] = keep - h;
        CHECK(pinn_inv_loss(v, x, &fm, NULL, NULL) == 0);
        x[i] = keep;
        worst = fmax(worst, fabs((fp - fm) / (2 * h) - g[i]) / gmax);
    }
    CHECK_MSG(worst < 1e-6, "worst gradient error %.3g of max |g| %.3g", worst, gmax);
    free(g);
    pinn_inv_free(v);
}

TEST(pinn_inv_config_table_and_refusals)
{
    static inv_case c;
    pinn_inv_config cfg;
    pinn_inv_result r;
    char why[128];
    size_t nf;
    CHECK(inv_case_init(&c) == 0);
    pinn_inv_config_default(&cfg);
    CHECK(pinn_inv_config_validate(&cfg, why, sizeof why) == NULL);
    CHECK(pinn_inv_fields(&nf) && nf >= 10);
    cfg.windows = 0;
    CHECK(pinn_inv_config_validate(&cfg, why, sizeof why) &&
          !strcmp(pinn_inv_config_validate(&cfg, why, sizeof why), "windows"));
    CHECK(pinn_inv_fit(&c.pb, &cfg, NULL, &r) == PINN_EINVAL && strstr(r.message, "pinn.windows"));
    pinn_inv_result_free(&r);
    pinn_inv_config_default(&cfg);
    cfg.seeds = PINN_INV_MAX_SEEDS + 1;
    CHECK(pinn_inv_fit(&c.pb, &cfg, NULL, &r) == PINN_EINVAL && strstr(r.message, "pinn.seeds"));
    pinn_inv_result_free(&r);
    pinn_inv_config_default(&cfg);
    fit_run two[2] = {c.run, c.run};
    c.pb.runs = two;
    c.pb.n_runs = 2;
    CHECK(pinn_inv_fit(&c.pb, &cfg, NULL, &r) == PINN_EINVAL && strstr(r.message, "dataset_ids"));
    pinn_inv_result_free(&r);
}

/* Runs the tasks last first: another thread order. */
static void reversed(void *ctx, int n, pinn_task_fn task, void *arg)
{
    (void)ctx;
    for (int i = n - 1; i >= 0; i--) task(arg, i);
}

static void cancel_now(long done, long total, double loss, void *ctx)
{
    (void)done, (void)total, (void)loss;
    atomic_store((atomic_int *)ctx, 1);
}

TEST(pinn_inv_fit_short_same_for_any_order_and_moves_to_truth)
{
    static inv_case c;
    pinn_inv_config cfg;
    pinn_inv_result a, b;
    CHECK(inv_case_init(&c) == 0);
    pinn_inv_config_default(&cfg);
    cfg.windows = 2;
    cfg.width = 16;
    cfg.pretrain_epochs = 100;
    cfg.adam_epochs = 300;
    cfg.lbfgs_iterations = 300;
    cfg.seeds = 2;
    pinn_inv_hooks h = {.parallel = reversed};
    CHECK(pinn_inv_fit(&c.pb, &cfg, NULL, &a) == PINN_OK);
    CHECK(pinn_inv_fit(&c.pb, &cfg, &h, &b) == PINN_OK);
    CHECK(a.n == 5 && !strcmp(a.names[0], "l") && !strcmp(a.names[4], "y0.theta"));
    for (int i = 0; i < a.n; i++) CHECK(a.value[i] == b.value[i] && a.spread[i] == b.spread[i]);
    CHECK(a.spread[0] > 0 && a.model && a.model->n_windows == 2);
    /* k1 and l: much closer to the truth than the 10% start */
    CHECK_MSG(fabs(a.value[1] / 5.0 - 1) < 0.02 && fabs(a.value[0] - 1) < 0.02, "k1 %g l %g",
              a.value[1], a.value[0]);
    /* the model is the best member's: its y(t0) is that member's y0.x */
    double t0 = 0.0, y[4];
    CHECK(pinn_predict(a.model, &t0, 1, y, NULL) == 0);
    CHECK_NEAR(y[0], a.member[(size_t)a.best * a.n + 3], 1e-12);
    CHECK(a.n_obs[0] == N_SAMPLES - 1 && a.n_obs[2] == 0 && isnan(a.rms[2]));
    pinn_inv_result_free(&a);
    pinn_inv_result_free(&b);
}

TEST(pinn_inv_cancel_and_divergence)
{
    static inv_case c;
    pinn_inv_config cfg;
    pinn_inv_result r;
    atomic_int flag = 0;
    CHECK(inv_case_init(&c) == 0);
    small_config(&cfg);
    cfg.seeds = 1;
    pinn_inv_hooks h = {.progress = cancel_now, .progress_ctx = &flag, .cancel = &flag};
    CHECK(pinn_inv_fit(&c.pb, &cfg, &h, &r) == PINN_CANCELLED && r.model == NULL);
    pinn_inv_result_free(&r);
    /* a learning rate that throws the weights about: no solution of the equations */
    cfg.lr = 0.9;
    cfg.lr_decay = 1.0;
    cfg.pretrain_epochs = 0;
    cfg.adam_epochs = 400;
    cfg.lbfgs_iterations = 0;
    CHECK(pinn_inv_fit(&c.pb, &cfg, NULL, &r) == PINN_EDIVERGED && strstr(r.message, "diverged"));
    CHECK(r.model == NULL);
    pinn_inv_result_free(&r);
}
