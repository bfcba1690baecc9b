/*
** test_fit.c: the least-squares fit (core/fit.h). The engine on problems
** with closed-form answers (a straight line, exponential decay: estimate,
** covariance, curve_fit's chi2 scaling), rank deficiency, bounds, failure
** modes (divergence, max_iter, cancel); then the pendulum problem on exact
** synthetic data from two runs with gaps, the k1 + k2 degeneracy, and the
** structural identifiability check.
*/
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fit.h"
#include "unit.h"

#define NPTS 40

/* Deterministic "noise" of unit scale with zero mean over the samples. */
static double wiggle(int k) { return sin(12.9898 * k + 0.3) * 1.7; }

typedef struct curve {
    double t[NPTS], y[NPTS], sigma;
    int model; /* 0: a + b t, 1: A exp(-k t), 2: (a + b) exp(-c t), 3: fails off x0 */
} curve;

static void curve_point(const curve *c, const double *x, double t, double *f, double *df)
{
    if (c->model == 0) *f = x[0] + x[1] * t, df[0] = 1.0, df[1] = t;
    if (c->model == 1) *f = x[0] * exp(-x[1] * t), df[0] = *f / x[0], df[1] = -t * *f;
    if (c->model == 2) {
        double e = exp(-x[2] * t);
        *f = (x[0] + x[1]) * e, df[0] = df[1] = e, df[2] = -t * *f;
    }
}

static int curve_eval(const double *x, double *r, double *J, void *ctx)
{
    const curve *c = ctx;
    int n = c->model == 2 ? 3 : 2;
    if (c->model == 3)
        return x[0] == 1.0 ? (r[0] = r[1] = r[2] = 1.0, J[0] = J[1] = J[2] = 1.0, 0) : -1;
    for (int k = 0; k < NPTS; k++) {
        double f, df[3];
        curve_point(c, x, c->t[k], &f, df);
        r[k] = (f - c->y[k]) / c->sigma;
        for (int j = 0; j < n; j++) J[j * NPTS + k] = df[j] / c->sigma;
    }
    return 0;
}

static void curve_data(curve *c, int model, const double *truth, double noise)
{
    double df[3];
    c->model = model;
    c->sigma = noise > 0 ? noise : 1.0;
    for (int k = 0; k < NPTS; k++) {
        c->t[k] = 0.1 * k + 0.01 * (k % 3);
        curve_point(c, truth, c->t[k], &c->y[k], df);
        c->y[k] += noise * wiggle(k);
    }
}

TEST(fit_lm_straight_line_is_the_linear_least_squares_solution)
{
    curve c;
    const double truth[2] = {0.7, -1.3}, x0[2] = {0.0, 0.0};
    curve_data(&c, 0, truth, 0.05);
    fit_lm_problem pb = {NPTS, 2, curve_eval, &c, NULL, NULL, 1};
    fit_result r;
    CHECK(fit_lm_solve(&pb, x0, NULL, NULL, &r) == FIT_SUCCESS);
    /* normal equations of a line, solved by hand */
    double s = 0, st = 0, stt = 0, sy = 0, sty = 0;
    for (int k = 0; k < NPTS; k++)
        s += 1, st += c.t[k], stt += c.t[k] * c.t[k], sy += c.y[k], sty += c.t[k] * c.y[k];
    double det = s * stt - st * st, var = c.sigma * c.sigma;
    /* iterative: as exact as the stopping rule (relative step 1e-10) */
    CHECK_NEAR(r.estimate[0], (stt * sy - st * sty) / det, 1e-9);
    CHECK_NEAR(r.estimate[1], (s * sty - st * sy) / det, 1e-9);
    CHECK_NEAR(r.cov[0], var * stt / det, 1e-12 * var * stt / det);
    CHECK_NEAR(r.cov[1], -var * st / det, 1e-12 * var * st / det);
    CHECK_NEAR(r.cov[3], var * s / det, 1e-12 * var * s / det);
    CHECK(r.rank == 2 && r.identifiable && r.unidentified[0] == 0);
    CHECK_NEAR(r.corr[1], -st / sqrt(s * stt), 1e-12);
    fit_result_free(&r);
}

/* (J^T J)^-1 of the decay model at x, by hand. */
static void decay_cov(const curve *c, const double *x, double cov[4])
{
    double a = 0, b = 0, d = 0, f, df[2];
    for (int k = 0; k < NPTS; k++) {
        curve_point(c, x, c->t[k], &f, df);
        a += df[0] * df[0], b += df[0] * df[1], d += df[1] * df[1];
    }
    double s2 = c->sigma * c->sigma, det = (a * d - b * b) / s2;
    cov[0] = d / det, cov[1] = cov[2] = -b / det, cov[3] = a / det;
}

TEST(fit_lm_exponential_decay_estimate_and_covariance)
{
    curve c;
    const double truth[2] = {2.0, 0.8}, x0[2] = {1.0, 2.0};
    curve_data(&c, 1, truth, 0.01);
    fit_lm_problem pb = {NPTS, 2, curve_eval, &c, NULL, NULL, 1};
    fit_result r;
    CHECK(fit_lm_solve(&pb, x0, NULL, NULL, &r) == FIT_SUCCESS);
    double cov[4], g[2] = {0, 0};
    decay_cov(&c, r.estimate, cov);
    for (int i = 0; i < 4; i++) CHECK_NEAR(r.cov[i], cov[i], 1e-9 * sqrt(cov[0] * cov[3]));
    /* the optimum: J^T r = 0, and within a few standard errors of the truth */
    double rr[NPTS], J[2 * NPTS];
    curve_eval(r.estimate, rr, J, &c);
    for (int k = 0; k < NPTS; k++) g[0] += J[k] * rr[k], g[1] += J[NPTS + k] * rr[k];
    double rn = sqrt(2 * r.cost), cn0 = 0, cn1 = 0;
    for (int k = 0; k < NPTS; k++) cn0 += J[k] * J[k], cn1 += J[NPTS + k] * J[NPTS + k];
    CHECK(fabs(g[0]) < 1e-9 * sqrt(cn0) * rn && fabs(g[1]) < 1e-9 * sqrt(cn1) * rn);
    for (int j = 0; j < 2; j++) CHECK(fabs(r.estimate[j] - truth[j]) < 4 * r.std_error[j]);
    double cost = 0;
    for (int k = 0; k < NPTS; k++) cost += 0.5 * rr[k] * rr[k];
    CHECK_NEAR(r.cost, cost, 1e-12 * cost);
    CHECK(r.nfev == r.njev && r.iterations >= 2 && r.iterations < 30);
    /* curve_fit's absolute_sigma=False: the same covariance times chi2_reduced */
    fit_result q;
    pb.absolute_sigma = 0;
    CHECK(fit_lm_solve(&pb, x0, NULL, NULL, &q) == FIT_SUCCESS);
    CHECK_NEAR(q.chi2_reduced, 2 * cost / (NPTS - 2), 1e-12);
    for (int i = 0; i < 4; i++)
        CHECK_NEAR(q.cov[i], r.cov[i] * q.chi2_reduced, 1e-9 * fabs(r.cov[i]) * q.chi2_reduced);
    fit_result_free(&r);
    fit_result_free(&q);
}

TEST(fit_lm_rank_deficient_names_the_null_space)
{
    curve c;
    const double truth[3] = {1.0, 0.5, 0.7}, x0[3] = {0.3, 0.3, 1.0};
    curve_data(&c, 2, truth, 0.01);
    fit_lm_problem pb = {NPTS, 3, curve_eval, &c, NULL, NULL, 1};
    fit_result r;
    CHECK(fit_lm_solve(&pb, x0, NULL, NULL, &r) == FIT_SUCCESS);
    CHECK(r.rank == 2 && !r.identifiable);
    CHECK(r.unidentified[0] && r.unidentified[1] && !r.unidentified[2]);
    CHECK(isinf(r.std_error[0]) && isinf(r.std_error[1]) && isfinite(r.std_error[2]));
    CHECK(isnan(r.cov[1]) && isfinite(r.cov[8]));
    CHECK_NEAR(r.estimate[0] + r.estimate[1], 1.5, 0.05);
    CHECK(r.singular[2] <= 1e-12 * r.singular[0]);
    fit_result_free(&r);
}

TEST(fit_lm_bounds_keep_the_iterates_inside)
{
    curve c;
    const double truth[2] = {1.0, -0.4}, x0[2] = {1.0, 0.5};
    const double lo[2] = {-INFINITY, 0.0}, hi[2] = {INFINITY, INFINITY};
    curve_data(&c, 1, truth, 0.0);
    fit_lm_problem pb = {NPTS, 2, curve_eval, &c, lo, hi, 1};
    fit_result r;
    fit_status st = fit_lm_solve(&pb, x0, NULL, NULL, &r);
    CHECK(st == FIT_SUCCESS || st == FIT_NO_PROGRESS || st == FIT_MAX_ITER);
    CHECK(r.estimate[1] >= 0.0 && r.estimate[1] < 1e-3);
    fit_result_free(&r);
    double bad[2] = {1.0, -1.0};
    CHECK(fit_lm_solve(&pb, bad, NULL, NULL, &r) == FIT_BAD_INPUT);
    fit_result_free(&r);
}

TEST(fit_lm_failures_are_never_success)
{
    curve c;
    const double one[2] = {1.0, 1.0}, other[2] = {2.0, 1.0};
    c.model = 3; /* evaluable only at the start point */
    fit_lm_problem pb = {3, 2, curve_eval, &c, NULL, NULL, 1};
    fit_result r;
    CHECK(fit_lm_solve(&pb, one, NULL, NULL, &r) == FIT_DIVERGED);
    CHECK(strstr(r.message, "failed") != NULL);
    fit_result_free(&r);
    CHECK(fit_lm_solve(&pb, other, NULL, NULL, &r) == FIT_BAD_START);
    fit_result_free(&r);
    /* one iteration is not enough for the decay from far away */
    const double truth[2] = {2.0, 0.8}, x0[2] = {0.5, 3.0};
    curve_data(&c, 1, truth, 0.01);
    fit_lm_problem pd = {NPTS, 2, curve_eval, &c, NULL, NULL, 1};
    fit_options o;
    fit_options_default(&o);
    o.max_iter = 1;
    CHECK(fit_lm_solve(&pd, x0, &o, NULL, &r) == FIT_MAX_ITER);
    CHECK(r.iterations == 1 && strstr(r.message, "max_iter"));
    fit_result_free(&r);
}

static void count_progress(int iteration, double cost, void *ctx)
{
    int *calls = ctx;
    (*calls)++;
    if (!(cost >= 0.0) || iteration != *calls) *calls = -1000;
}

TEST(fit_lm_progress_and_cancel)
{
    curve c;
    const double truth[2] = {2.0, 0.8}, x0[2] = {1.0, 2.0};
    curve_data(&c, 1, truth, 0.01);
    fit_lm_problem pb = {NPTS, 2, curve_eval, &c, NULL, NULL, 1};
    atomic_int cancel = 0;
    int calls = 0;
    fit_hooks h = {count_progress, &calls, &cancel};
    fit_result r;
    CHECK(fit_lm_solve(&pb, x0, NULL, &h, &r) == FIT_SUCCESS);
    CHECK(calls >= 1 && calls <= r.iterations);
    fit_result_free(&r);
    atomic_store(&cancel, 1);
    CHECK(fit_lm_solve(&pb, x0, NULL, &h, &r) == FIT_CANCELLED);
    CHECK(r.iterations == 0 && strcmp(fit_status_name(r.status), "cancelled") == 0);
    fit_result_free(&r);
}

/* ---- The pendulum ---------------------------------------------------------- */

#define PN 80

typedef struct synth {
    double t[2][PN], obs[2][2][PN];
    fit_run runs[2];
    fit_problem pb;
} synth;

/* Two runs of exact data (x, theta observed, gaps as NaN) from truth. */
static int synth_make(synth *s, const pendulum_params *truth, const double y0[2][4])
{
    fit_problem_init(&s->pb);
    for (int r = 0; r < 2; r++) {
        double out[4 * PN];
        for (int k = 0; k < PN; k++) s->t[r][k] = 0.05 + 0.075 * k + 0.02 * sin(3.1 * k + r);
        if (sens_solve(truth, 0.0, y0[r], NULL, 0, s->t[r], PN, out, NULL, NULL) != ODE_SUCCESS)
            return -1;
        for (int k = 0; k < PN; k++) {
            s->obs[r][0][k] = k % 7 == 3 ? NAN : out[k];
            s->obs[r][1][k] = k % 5 == 1 ? NAN : out[PN + k];
        }
        fit_run *run = &s->runs[r];
        memset(run, 0, sizeof *run);
        memcpy(run->y0, y0[r], sizeof run->y0);
        run->n = PN, run->t = s->t[r], run->obs[0] = s->obs[r][0], run->obs[1] = s->obs[r][1];
    }
    s->pb.params = *truth;
    s->pb.runs = s->runs;
    s->pb.n_runs = 2;
    s->pb.sigma[0] = 1e-3, s->pb.sigma[1] = 2e-3;
    s->pb.absolute_sigma = 1;
    return 0;
}

static pendulum_params damped(void)
{
    pendulum_params p;
    pendulum_params_default(&p);
    p.k1 = 6.0, p.k2 = 4.0, p.l = 0.8, p.c_x = 0.3, p.c_theta = 0.05;
    return p;
}

static const double synth_y0[2][4] = {{0.1, 0.4, 0, 0}, {-0.15, -0.2, 0.1, 0.3}};

/* The two standard runs of the damped case. */
static int synth_standard(synth *s)
{
    pendulum_params truth = damped();
    return synth_make(s, &truth, synth_y0);
}

TEST(fit_pendulum_recovers_exact_parameters_from_two_runs)
{
    static synth s;
    CHECK(synth_standard(&s) == 0);
    s.pb.param_free[3] = s.pb.param_free[2] = s.pb.param_free[6] = s.pb.param_free[7] = 1;
    s.pb.params.k1 = 5.0, s.pb.params.l = 0.9, s.pb.params.c_x = 0.1, s.pb.params.c_theta = 0.1;
    s.runs[0].y0_free[0] = s.runs[0].y0_free[1] = s.runs[1].y0_free[1] = 1;
    s.runs[0].y0[0] = 0.08, s.runs[0].y0[1] = 0.45, s.runs[1].y0[1] = -0.25;
    fit_result r;
    fit_status st = fit_solve(&s.pb, NULL, NULL, &r);
    CHECK_MSG(st == FIT_SUCCESS, "%s: %s", fit_status_name(st), r.message);
    CHECK(r.n == 7 && r.identifiable && r.rank == 7 && r.unidentified_names[0] == 0);
    CHECK(strcmp(r.names[0], "l") == 0 && strcmp(r.names[4], "run0.y0.x") == 0 &&
          strcmp(r.names[6], "run1.y0.theta") == 0);
    CHECK_NEAR(r.params.k1, 6.0, 1e-6);
    CHECK_NEAR(r.params.l, 0.8, 1e-7);
    CHECK_NEAR(r.params.c_x, 0.3, 1e-6);
    CHECK_NEAR(r.params.c_theta, 0.05, 1e-7);
    CHECK_NEAR(r.y0[0], 0.1, 1e-8);
    CHECK_NEAR(r.y0[5], -0.2, 1e-8);
    CHECK(r.params.k2 == 4.0 && r.y0[6] == 0.1);
    CHECK(r.rms[0] < 1e-8 && r.rms[1] < 1e-8 && isnan(r.rms[2]));
    CHECK(r.n_obs[0] + r.n_obs[1] == r.m && r.n_obs[0] == 2 * (PN - 11));
    for (int j = 0; j < r.n; j++) CHECK(r.std_error[j] > 0 && isfinite(r.std_error[j]));
    printf("    pendulum fit: %d iterations, %d evaluations, cost %.3g\n", r.iterations, r.nfev,
           r.cost);
    fit_result_free(&r);
}

TEST(fit_pendulum_k1_and_k2_are_not_identifiable)
{
    static synth s;
    CHECK(synth_standard(&s) == 0);
    s.pb.param_free[3] = s.pb.param_free[4] = 1;
    s.pb.params.k1 = 5.5;
    fit_result r;
    fit_status st = fit_solve(&s.pb, NULL, NULL, &r);
    CHECK_MSG(st == FIT_SUCCESS, "%s: %s", fit_status_name(st), r.message);
    CHECK(!r.identifiable && r.rank == 1);
    CHECK(strcmp(r.unidentified_names, "k1, k2") == 0);
    CHECK(strstr(r.message, "k1 + k2") != NULL);
    CHECK_NEAR(r.params.k1 + r.params.k2, 10.0, 1e-6);
    CHECK(isinf(r.std_error[0]) && isinf(r.std_error[1]));
    fit_result_free(&r);
}

TEST(fit_pendulum_scale_symmetry_is_found_numerically_too)
{
    static synth s;
    pendulum_params truth = damped();
    /* M, m, k1, c_x, c_theta free; k2 fixed at 0 */
    truth.k2 = 0.0, truth.k1 = 10.0;
    CHECK(synth_make(&s, &truth, synth_y0) == 0);
    s.pb.params.M = 1.3, s.pb.params.c_x = 0.2;
    s.pb.param_free[0] = s.pb.param_free[1] = s.pb.param_free[3] = 1;
    s.pb.param_free[6] = s.pb.param_free[7] = 1;
    fit_result r;
    fit_solve(&s.pb, NULL, NULL, &r);
    CHECK(!r.identifiable && r.rank == 4);
    CHECK(strcmp(r.unidentified_names, "M, m, k1, c_x, c_theta") == 0);
    fit_result_free(&r);
}

TEST(fit_structural_check_from_the_request)
{
    fit_problem pb;
    unsigned char flags[10];
    char why[256];
    fit_run run;
    double t[3] = {0.1, 0.2, 0.3}, x[3] = {0, 0, 0};
    memset(&run, 0, sizeof run);
    run.n = 3, run.t = t, run.obs[0] = x;
    fit_problem_init(&pb);
    pb.runs = &run, pb.n_runs = 1;
    pb.param_free[3] = pb.param_free[4] = pb.param_free[2] = 1;
    CHECK(fit_structural_check(&pb, flags, why, sizeof why) == 2);
    CHECK(flags[0] == 0 && flags[1] && flags[2] && strstr(why, "k1 and k2"));
    /* the scaling group: free or zero */
    fit_problem_init(&pb);
    pb.runs = &run, pb.n_runs = 1;
    pb.param_free[0] = pb.param_free[1] = pb.param_free[3] = pb.param_free[4] = 1;
    CHECK(fit_structural_check(&pb, flags, why, sizeof why) == 4); /* c_x, c_theta, F0 are 0 */
    CHECK(strstr(why, "M, m, k1, k2 are determined only up to a common factor"));
    pb.param_free[4] = 0; /* only K = k1 + k2 matters: k1 alone carries the scale */
    CHECK(fit_structural_check(&pb, flags, why, sizeof why) == 3);
    CHECK(strstr(why, "M, m, k1 are determined") && flags[2] && !strstr(why, "k1 and k2"));
    pb.param_free[4] = 1;
    pb.params.c_x = 0.2; /* a fixed, non-zero damping breaks the symmetry */
    CHECK(fit_structural_check(&pb, flags, why, sizeof why) == 2);
    pb.param_free[4] = 0; /* k1 alone, with a damping fixed: identifiable */
    CHECK(fit_structural_check(&pb, NULL, NULL, 0) == 0);
    pb.param_free[9] = 1; /* Omega with F0 fixed at 0 */
    CHECK(fit_structural_check(&pb, flags, why, sizeof why) == 1 && flags[3] &&
          strstr(why, "Omega"));
    /* a free start state without observations */
    fit_problem_init(&pb);
    run.obs[0] = NULL, run.y0_free[1] = 1;
    pb.runs = &run, pb.n_runs = 1;
    CHECK(fit_structural_check(&pb, flags, why, sizeof why) == 1 && flags[0]);
}

TEST(fit_solve_refuses_bad_problems)
{
    fit_problem pb;
    fit_run run;
    fit_result r;
    double t[3] = {0.1, 0.2, 0.3}, x[3] = {0.01, NAN, 0.02};
    memset(&run, 0, sizeof run);
    run.n = 3, run.t = t, run.obs[0] = x;
    fit_problem_init(&pb);
    pb.runs = &run, pb.n_runs = 1;
    CHECK(fit_solve(&pb, NULL, NULL, &r) == FIT_BAD_INPUT && strstr(r.message, "nothing"));
    pb.param_free[0] = pb.param_free[1] = pb.param_free[2] = 1;
    CHECK(fit_solve(&pb, NULL, NULL, &r) == FIT_BAD_INPUT && strstr(r.message, "2 observed"));
    pb.param_free[1] = pb.param_free[2] = 0;
    pb.absolute_sigma = 1;
    CHECK(fit_solve(&pb, NULL, NULL, &r) == FIT_BAD_INPUT && strstr(r.message, "sigma.x"));
    pb.absolute_sigma = 0;
    t[2] = 0.15;
    CHECK(fit_solve(&pb, NULL, NULL, &r) == FIT_BAD_INPUT && strstr(r.message, "increasing"));
    t[2] = 0.3;
    pb.params.M = 2.0, pb.upper[0] = 1.0;
    CHECK(fit_solve(&pb, NULL, NULL, &r) == FIT_BAD_INPUT && strstr(r.message, "M:"));
    fit_result_free(&r);
}

TEST(fit_pendulum_solver_failure_is_reported)
{
    static synth s;
    CHECK(synth_standard(&s) == 0);
    s.pb.param_free[3] = 1;
    fit_options o;
    fit_options_default(&o);
    o.ode.max_steps = 5; /* the solver gives up at once */
    fit_result r;
    CHECK(fit_solve(&s.pb, &o, NULL, &r) == FIT_BAD_START);
    CHECK(!r.identifiable && strstr(r.message, "start values"));
    fit_result_free(&r);
}
