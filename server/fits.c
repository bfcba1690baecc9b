/*
** fits.c: fit requests into fit_problems, their outcome into documents, and
** the fit job of the worker pool (see fits.h).
**
** The result document reports what the engine computed and nothing it did
** not: a value whose standard error is infinite (not identifiable) gets
** null error bars and a warning naming it, and a fit the engine did not
** bring to convergence (diverged, bad start, iteration limit) fails with
** the engine's message instead of succeeding with its last iterate.
*/
#include "fits.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fits_pinn.h"
#include "jtext.h"
#include "model_io.h"
#include "render.h"
#include "sim.h"
#include "team.h"

#define FITS_FLUSH_S 0.5 /* progress writes and cancel polls, at most this often */
#define FITS_Z975    1.959963984540054
#define FITS_NICE    10 /* the PINN route's helper threads, as training's (jobs.c) */

/* ---- datasets -------------------------------------------------------------- */

void fits_dataset_view(const store_dataset *r, spec_dataset *d)
{
    json_t *sigma = json_loads(r->sigma_json, 0, NULL);
    memset(d, 0, sizeof *d);
    snprintf(d->name, sizeof d->name, "%s", r->name);
    d->n = r->n;
    d->t = r->t;
    for (int c = 0; c < PENDULUM_DIM; c++) {
        d->y[c] = r->has[c] ? r->y[c] : NULL;
        double v = json_number_value(json_object_get(sigma, pendulum_state_names[c]));
        d->sigma[c] = v > 0 ? v : 0;
    }
    json_decref(sigma);
}

json_t *fits_sigma_json(const double *sigma)
{
    json_t *o = json_object();
    for (int c = 0; o && c < PENDULUM_DIM; c++)
        if (sigma[c] > 0) json_object_set_new(o, pendulum_state_names[c], json_real(sigma[c]));
    return o;
}

/* ---- the problem ---------------------------------------------------------------- */

/* The first measured value of column c of d, or 0. */
static double fits_first_obs(const spec_dataset *d, int c)
{
    for (size_t i = 0; d->y[c] && i < d->n; i++)
        if (isfinite(d->y[c][i])) return d->y[c][i];
    return 0.0;
}

/* sigma per component from the runs (the first that gives one); absolute
** when every observed component has one. Returns 1 when runs disagree. */
static int fits_sigma(const spec_dataset *const *ds, int n_runs, fit_problem *pb)
{
    int disagree = 0, observed = 0, given = 0;
    for (int c = 0; c < PENDULUM_DIM; c++) {
        int obs = 0;
        for (int r = 0; r < n_runs; r++) {
            obs |= ds[r]->y[c] != NULL;
            double s = ds[r]->sigma[c];
            if (s > 0 && pb->sigma[c] > 0 && s != pb->sigma[c]) disagree = 1;
            if (s > 0 && !(pb->sigma[c] > 0)) pb->sigma[c] = s;
        }
        observed += obs;
        given += obs && pb->sigma[c] > 0;
    }
    pb->absolute_sigma = observed > 0 && given == observed;
    return disagree;
}

/* The fit_problem of f over runs ds (runs[] filled, arrays borrowed). */
static int fits_problem(const spec_fit *f, const spec_dataset *const *ds, fit_run *runs,
                        fit_problem *pb)
{
    fit_problem_init(pb);
    pb->params = f->params;
    memcpy(pb->param_free, f->param_free, sizeof pb->param_free);
    memcpy(pb->lower, f->lower, sizeof pb->lower);
    memcpy(pb->upper, f->upper, sizeof pb->upper);
    for (int r = 0; r < f->n_runs; r++) {
        fit_run *run = &runs[r];
        memset(run, 0, sizeof *run);
        run->t0 = ds[r]->t[0];
        run->n = ds[r]->n;
        run->t = ds[r]->t;
        for (int c = 0; c < PENDULUM_DIM; c++) {
            run->obs[c] = ds[r]->y[c];
            run->y0_free[c] = f->y0_free[c];
            run->y0[c] = f->y0_given[r][c] ? f->y0[r][c] : fits_first_obs(ds[r], c);
        }
    }
    pb->n_runs = (size_t)f->n_runs;
    pb->runs = runs;
    return fits_sigma(ds, f->n_runs, pb);
}

/* ---- Student t quantile ------------------------------------------------------ */

/* The continued fraction of the regularized incomplete beta (Lentz). */
static double fits_betacf(double a, double b, double x)
{
    double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0), h;
    d = 1.0 / (fabs(d) < 1e-300 ? 1e-300 : d);
    h = d;
    for (int m = 1; m <= 300; m++) {
        for (int k = 0; k < 2; k++) {
            double num = k == 0 ? m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
                                : -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1));
            d = 1.0 + num * d;
            c = 1.0 + num / c;
            d = 1.0 / (fabs(d) < 1e-300 ? 1e-300 : d);
            c = fabs(c) < 1e-300 ? 1e-300 : c;
            h *= d * c;
        }
    }
    return h;
}

/* I_x(a, b), the regularized incomplete beta function. */
static double fits_ibeta(double a, double b, double x)
{
    if (x <= 0) return 0;
    if (x >= 1) return 1;
    double lbt = lgamma(a + b) - lgamma(a) - lgamma(b) + a * log(x) + b * log1p(-x);
    if (x < (a + 1) / (a + b + 2)) return exp(lbt) * fits_betacf(a, b, x) / a;
    return 1.0 - exp(lbt) * fits_betacf(b, a, 1.0 - x) / b;
}

/* The 0.975 quantile of Student's t with dof degrees of freedom (bisection
** on the two-sided tail I_{dof/(dof+t^2)}(dof/2, 1/2) = 0.05). */
static double fits_t975(double dof)
{
    double lo = 0, hi = 1e3;
    for (int i = 0; i < 200; i++) {
        double t = 0.5 * (lo + hi);
        if (fits_ibeta(0.5 * dof, 0.5, dof / (dof + t * t)) > 0.05)
            lo = t;
        else
            hi = t;
    }
    return 0.5 * (lo + hi);
}

/* ---- documents -------------------------------------------------------------- */

static json_t *fits_real(double v) { return render_real(v, NULL); }

static json_t *fits_estimates(const fit_result *r, double q)
{
    json_t *o = json_object();
    for (int j = 0; o && j < r->n; j++) {
        double v = r->estimate[j], se = r->std_error[j];
        json_object_set_new(o, r->names[j],
                            json_pack("{s:o, s:o, s:[o, o]}", "value", fits_real(v), "stderr",
                                      fits_real(se), "ci95", fits_real(v - q * se),
                                      fits_real(v + q * se)));
    }
    return o;
}

static json_t *fits_correlation(const fit_result *r)
{
    json_t *names = json_array(), *rows = json_array();
    for (int i = 0; i < r->n; i++) {
        json_array_append_new(names, json_string(r->names[i]));
        json_array_append_new(rows, render_array(r->corr + (size_t)i * r->n, (size_t)r->n, NULL));
    }
    return json_pack("{s:o, s:o}", "names", names, "matrix", rows);
}

/* Per observed component: RMS of model - data and the samples counted. */
static json_t *fits_rms(const fit_result *r, json_t **counts)
{
    json_t *o = json_object();
    *counts = json_object();
    for (int c = 0; c < PENDULUM_DIM; c++) {
        if (!r->n_obs[c]) continue;
        json_object_set_new(o, pendulum_state_names[c], fits_real(r->rms[c]));
        json_object_set_new(*counts, pendulum_state_names[c],
                            json_integer((json_int_t)r->n_obs[c]));
    }
    return o;
}

static json_t *fits_params_doc(const fit_result *r, size_t n_runs)
{
    pendulum_params p = r->params;
    json_t *params = json_object(), *y0 = json_array();
    for (int j = 0; j < 10; j++)
        json_object_set_new(params, pendulum_param_names[j], json_real(*pendulum_param_ref(&p, j)));
    for (size_t k = 0; k < n_runs; k++)
        json_array_append_new(y0, render_components(r->y0 + 4 * k, NULL));
    return json_pack("{s:o, s:o}", "params", params, "y0", y0);
}

static json_t *fits_warnings(const fit_result *r, const fit_problem *pb, int disagree)
{
    json_t *w = json_array();
    char msg[512];
    if (!r->identifiable) {
        snprintf(msg, sizeof msg,
                 "not identifiable from these data: %s (infinite standard errors; fix them or "
                 "add data)",
                 r->unidentified_names);
        json_array_append_new(w, json_string(msg));
    }
    if (r->status == FIT_NO_PROGRESS) {
        snprintf(msg, sizeof msg, "stopped without meeting a tolerance: %s", r->message);
        json_array_append_new(w, json_string(msg));
    }
    if (!pb->absolute_sigma)
        json_array_append_new(w, json_string("sigma is not given for every observed column: "
                                             "the errors are scaled by chi2_reduced"));
    if (disagree)
        json_array_append_new(w, json_string("the runs give different sigma: the first run's "
                                             "are used"));
    return w;
}

/* The result document of a fit the engine finished. */
static json_t *fits_result_doc(const fit_result *r, const fit_problem *pb, int disagree)
{
    double dof = (double)r->m - r->n;
    int normal = pb->absolute_sigma || dof <= 0;
    double q = pb->absolute_sigma ? FITS_Z975 : dof > 0 ? fits_t975(dof) : NAN;
    json_t *counts, *rms = fits_rms(r, &counts);
    json_t *doc = json_pack(
        "{s:s, s:s, s:o, s:{s:s, s:o, s:f}, s:o, s:o, s:o, s:b, s:i, s:i, s:I, s:i, s:o, s:o}",
        "method", "least_squares", "message", r->message, "estimates", fits_estimates(r, q), "ci95",
        "distribution", normal ? "normal" : "student_t", "dof",
        dof > 0 ? json_integer((json_int_t)dof) : json_null(), "quantile", isfinite(q) ? q : 0.0,
        "correlation", fits_correlation(r), "cost", fits_real(r->cost), "chi2_reduced",
        fits_real(r->chi2_reduced), "absolute_sigma", pb->absolute_sigma, "iterations",
        r->iterations, "nfev", r->nfev, "n_residuals", (json_int_t)r->m, "n_free", r->n,
        "residual_rms", rms, "n_observed", counts);
    if (!doc) return NULL;
    json_object_set_new(doc, "identifiable", json_boolean(r->identifiable));
    json_object_set_new(doc, "rank", json_integer(r->rank));
    json_object_set_new(doc, "warnings", fits_warnings(r, pb, disagree));
    json_t *p = fits_params_doc(r, pb->n_runs);
    json_object_update(doc, p);
    json_decref(p);
    return doc;
}

/* {"runs": [{"t": [...], "x": [...], ...}]}: model - data, null where
** nothing was measured, walking the residuals as the engine orders them
** (run, component, sample). */
static json_t *fits_residuals_doc(const fit_result *r, const fit_problem *pb)
{
    json_t *runs = json_array();
    size_t row = 0;
    for (size_t k = 0; k < pb->n_runs; k++) {
        const fit_run *run = &pb->runs[k];
        json_t *o = json_pack("{s:o}", "t", render_array(run->t, run->n, NULL));
        for (int c = 0; c < PENDULUM_DIM; c++) {
            if (!run->obs[c]) continue;
            double w = pb->sigma[c] > 0 ? 1.0 / pb->sigma[c] : 1.0;
            json_t *a = json_array();
            for (size_t i = 0; i < run->n; i++)
                json_array_append_new(
                    a, isfinite(run->obs[c][i]) ? fits_real(r->residuals[row++] / w) : json_null());
            json_object_set_new(o, pendulum_state_names[c], a);
        }
        json_array_append_new(runs, o);
    }
    return json_pack("{s:o}", "runs", runs);
}

void fits_outcome_free(fits_outcome *o)
{
    fit_result_free(&o->res);
    json_decref(o->result);
    json_decref(o->residuals);
    o->result = o->residuals = NULL;
}

fit_status fits_solve(const spec_fit *f, const spec_dataset *const *ds, const fit_hooks *hooks,
                      fits_outcome *o)
{
    fit_run runs[SPEC_FIT_MAX_RUNS];
    fit_problem pb;
    fit_options opt;
    memset(o, 0, sizeof *o);
    int disagree = fits_problem(f, ds, runs, &pb);
    fit_options_default(&opt);
    if (f->max_iter > 0) opt.max_iter = f->max_iter;
    fit_status st = fit_solve(&pb, &opt, hooks, &o->res);
    snprintf(o->error, sizeof o->error, "fit %s: %s", fit_status_name(st), o->res.message);
    if (st != FIT_SUCCESS && st != FIT_NO_PROGRESS) return st;
    o->result = fits_result_doc(&o->res, &pb, disagree);
    o->residuals = fits_residuals_doc(&o->res, &pb);
    o->ok = o->result && o->residuals;
    if (!o->ok) snprintf(o->error, sizeof o->error, "out of memory rendering the fit");
    return st;
}

void fits_simulation_spec(const spec_fit *f, const fit_result *res, const spec_dataset *d, int r,
                          size_t max_points, sim_spec *out)
{
    (void)f;
    sim_spec_default(out);
    out->params = res->params;
    memcpy(out->y0, res->y0 + 4 * r, sizeof out->y0);
    out->t0 = d->t[0];
    out->t1 = d->t[d->n - 1];
    out->n_points = d->n > 1001 ? d->n : 1001;
    if (out->n_points > max_points) out->n_points = max_points < 2 ? 2 : max_points;
    out->method = ODE_DOP853;
    out->rtol = 1e-10;
    for (int c = 0; c < PENDULUM_DIM; c++) out->atol[c] = 1e-12;
}

/* ---- the job ------------------------------------------------------------------ */

/* What the progress hook of a running fit sees. */
typedef struct fits_job {
    store *s;
    const store_fit *job;
    atomic_int *cancel;
    const logger *log;
    struct timespec t_flush;
    int iteration;
    double cost;
} fits_job;

static double fits_since(const struct timespec *a)
{
    struct timespec b;
    clock_gettime(CLOCK_MONOTONIC, &b);
    return (double)(b.tv_sec - a->tv_sec) + 1e-9 * (double)(b.tv_nsec - a->tv_nsec);
}

static char *fits_progress_text(int iteration, double cost)
{
    json_t *doc = json_pack("{s:i, s:o}", "iteration", iteration, "cost", fits_real(cost));
    char *text = jtext_dumps(doc, NULL);
    json_decref(doc);
    return text;
}

/* Whether FITS_FLUSH_S has passed since the last flush (then restarted). */
static int fits_due(fits_job *j)
{
    if (fits_since(&j->t_flush) < FITS_FLUSH_S) return 0;
    clock_gettime(CLOCK_MONOTONIC, &j->t_flush);
    return 1;
}

/* Write the progress document text (owned, freed here) and poll the
** user's cancel flag. */
static void fits_flush(fits_job *j, char *text)
{
    int cancel = 0;
    if (!text || store_fit_progress(j->s, j->job->id, text) != STORE_OK)
        log_event(j->log, LOG_WARN, "fit_progress_write_failed", "fit=%s", j->job->id);
    free(text);
    if (store_fit_cancel_requested(j->s, j->job->id, &cancel) == STORE_OK && cancel)
        atomic_store(j->cancel, 1);
}

/* Progress at most every FITS_FLUSH_S, and the user's cancel flag. */
static void fits_on_progress(int iteration, double cost, void *ctx)
{
    fits_job *j = ctx;
    j->iteration = iteration;
    j->cost = cost;
    if (fits_due(j)) fits_flush(j, fits_progress_text(iteration, cost));
}

/* The stored request and its datasets (rows[] with arrays, ds[] views of
** them). Returns 0, or -1 with why. */
static int fits_load(store *s, const store_fit *job, const spec_limits *lim, spec_fit *f,
                     store_dataset *rows, spec_dataset *ds, char *why, size_t size)
{
    spec_errors err = {0};
    char msg[600];
    spec_limits big = *lim;
    big.max_points = SIZE_MAX / 64; /* stored requests were checked when accepted */
    json_t *root = spec_load(job->spec_json, strlen(job->spec_json), &err);
    if (!root || spec_parse_fit(root, &big, 0, f, &err) != SPEC_OK) {
        json_decref(root);
        spec_errors_format(&err, msg, sizeof msg);
        snprintf(why, size, "the stored fit request is invalid: %s", msg);
        return -1;
    }
    json_decref(root);
    for (int r = 0; r < f->n_runs; r++) {
        if (store_dataset_get(s, f->dataset_ids[r], 1, &rows[r]) != STORE_OK) {
            snprintf(why, size, "cannot read dataset %s: %s", f->dataset_ids[r], store_errmsg(s));
            while (r-- > 0) store_dataset_free(&rows[r]);
            return -1;
        }
        fits_dataset_view(&rows[r], &ds[r]);
    }
    return 0;
}

/* Run and store the best-fit simulation of run r; id receives its id. */
static int fits_store_simulation(store *s, const spec_fit *f, const fit_result *res,
                                 const spec_dataset *d, int r, const spec_limits *lim, char *id)
{
    sim_spec spec;
    sim_result out;
    fits_simulation_spec(f, res, d, r, lim->max_points, &spec);
    if (sim_run(&spec, &out)) return -1;
    store_sim rec;
    memset(&rec, 0, sizeof rec);
    json_t *js = render_sim_spec(&spec);
    json_t *jst =
        json_pack("{s:I, s:I, s:I}", "nfev", (json_int_t)out.stats.nfev, "naccept",
                  (json_int_t)out.stats.naccept, "nreject", (json_int_t)out.stats.nreject);
    rec.spec_json = jtext_dumps(js, NULL);
    rec.stats_json = jtext_dumps(jst, NULL);
    json_decref(js);
    json_decref(jst);
    rec.status = (int)out.status;
    rec.n = out.n;
    rec.energy[0] = out.energy_initial;
    rec.energy[1] = out.energy_final;
    rec.energy[2] = out.max_rel_drift;
    rec.energy[3] = out.balance_max_rel;
    rec.t = out.t;
    rec.y = out.y;
    rec.e = out.energy;
    int rc = rec.spec_json && rec.stats_json && store_sim_insert(s, &rec) == STORE_OK ? 0 : -1;
    snprintf(id, STORE_ID_MAX, "%s", rec.id);
    free(rec.spec_json);
    free(rec.stats_json);
    sim_result_free(&out);
    sim_spec_free(&spec);
    return rc;
}

/* The best-fit simulations into the result document (simulation_id of
** the first run, simulation_ids of all); first receives the first id. */
static void fits_add_simulations(fits_job *j, const spec_fit *f, fits_outcome *o,
                                 const spec_dataset *ds, const spec_limits *lim, char *first)
{
    json_t *ids = json_array();
    char id[STORE_ID_MAX];
    first[0] = '\0';
    for (int r = 0; r < f->n_runs; r++) {
        if (fits_store_simulation(j->s, f, &o->res, &ds[r], r, lim, id)) {
            log_event(j->log, LOG_WARN, "fit_simulation_failed", "fit=%s run=%d", j->job->id, r);
            json_array_append_new(ids, json_null());
            continue;
        }
        if (!first[0]) snprintf(first, STORE_ID_MAX, "%s", id);
        json_array_append_new(ids, json_string(id));
    }
    json_object_set_new(o->result, "simulation_id", first[0] ? json_string(first) : json_null());
    json_object_set_new(o->result, "simulation_ids", ids);
}

/* Record the end of the fit (retrying while the database is busy). */
static void fits_finish(fits_job *j, const store_fit_outcome *o)
{
    char q[600];
    store_rc rc = store_fit_finish(j->s, j->job->id, o);
    for (int tries = 0; rc == STORE_BUSY && tries < 10; tries++)
        rc = store_fit_finish(j->s, j->job->id, o);
    log_event(j->log, rc == STORE_OK ? LOG_INFO : LOG_ERROR, "fit_state",
              "fit=%s state=%s iterations=%d%s%s stored=%d", j->job->id, o->state, j->iteration,
              o->error ? " error=" : "", o->error ? log_quote(q, sizeof q, o->error) : "",
              rc == STORE_OK);
}

static void fits_succeed(fits_job *j, const spec_fit *f, fits_outcome *o, const spec_dataset *ds,
                         const spec_limits *lim)
{
    char sim_id[STORE_ID_MAX];
    fits_add_simulations(j, f, o, ds, lim, sim_id);
    char *result = jtext_dumps(o->result, NULL), *resid = jtext_dumps(o->residuals, NULL);
    char *prog = fits_progress_text(o->res.iterations, o->res.cost);
    store_fit_outcome out = {.state = "succeeded",
                             .result = result,
                             .residuals = resid,
                             .progress = prog,
                             .simulation_id = sim_id};
    if (!result || !resid) out = (store_fit_outcome){.state = "failed", .error = "out of memory"};
    fits_finish(j, &out);
    free(result);
    free(resid);
    free(prog);
}

/* Cancelled by the user (the database flag), or stopped by the shutdown. */
static void fits_stopped(fits_job *j)
{
    int user = 0;
    if (store_fit_cancel_requested(j->s, j->job->id, &user) == STORE_OK && user) {
        store_fit_outcome o = {.state = "cancelled"};
        fits_finish(j, &o);
        return;
    }
    store_rc rc = store_fit_requeue(j->s, j->job->id);
    log_event(j->log, LOG_INFO, "fit_state", "fit=%s state=queued reason=shutdown stored=%d",
              j->job->id, rc == STORE_OK);
}

/* ---- the PINN route ---------------------------------------------------------- */

pinn_status fits_solve_pinn(const spec_fit *f, const spec_dataset *const *ds,
                            const pinn_inv_hooks *hooks, fits_pinn_outcome *o)
{
    fit_run runs[SPEC_FIT_MAX_RUNS];
    fit_problem pb;
    fits_problem(f, ds, runs, &pb); /* one run: sigma cannot disagree */
    return fits_pinn_solve(&pb, &f->pinn, hooks, o);
}

static char *fits_pinn_progress_text(long done, long total, double loss)
{
    json_t *doc = json_pack("{s:I, s:I, s:o}", "epoch", (json_int_t)done, "epochs_total",
                            (json_int_t)total, "loss", fits_real(loss));
    char *text = jtext_dumps(doc, NULL);
    json_decref(doc);
    return text;
}

/* Progress at most every FITS_FLUSH_S, and the user's cancel flag. */
static void fits_pinn_on_progress(long done, long total, double loss, void *ctx)
{
    fits_job *j = ctx;
    j->iteration = (int)done;
    j->cost = loss;
    if (fits_due(j)) fits_flush(j, fits_pinn_progress_text(done, total, loss));
}

static void fits_pinn_parallel(void *ctx, int n, pinn_task_fn task, void *arg)
{
    team_run(ctx, n, task, arg);
}

/* The fit's network as a normal model (imported: no training job); its id
** into the result document. */
static int fits_pinn_store_model(fits_job *j, fits_pinn_outcome *o, char *id)
{
    store_model m;
    int replay = 0;
    memset(&m, 0, sizeof m);
    json_t *spec = fits_pinn_model_spec(j->job->id, o->res.model);
    json_t *norm = render_model_normalisation(o->res.model);
    m.spec_json = jtext_dumps(spec, NULL);
    m.normalisation = jtext_dumps(norm, NULL);
    json_decref(spec);
    json_decref(norm);
    int rc = -1;
    if (m.spec_json && m.normalisation &&
        model_save(o->res.model, &m.weights, &m.weights_len) == MODEL_OK)
        rc = store_model_import(j->s, &m, &replay) == STORE_OK ? 0 : -1;
    snprintf(id, STORE_ID_MAX, "%s", rc == 0 ? m.id : "");
    store_model_free(&m);
    return rc;
}

/* The simulation at the estimates (the ODE, not the network), the model,
** then the outcome. */
static void fits_pinn_succeed(fits_job *j, const spec_fit *f, fits_pinn_outcome *o,
                              const spec_dataset *ds, const spec_limits *lim)
{
    char sim_id[STORE_ID_MAX], model_id[STORE_ID_MAX];
    fit_result at = {0};
    at.params = o->res.params;
    at.y0 = o->res.y0;
    if (fits_store_simulation(j->s, f, &at, &ds[0], 0, lim, sim_id)) sim_id[0] = '\0';
    json_object_set_new(o->result, "simulation_id", sim_id[0] ? json_string(sim_id) : json_null());
    if (fits_pinn_store_model(j, o, model_id))
        log_event(j->log, LOG_WARN, "fit_model_failed", "fit=%s", j->job->id);
    json_object_set_new(o->result, "model_id", model_id[0] ? json_string(model_id) : json_null());
    char *result = jtext_dumps(o->result, NULL), *resid = jtext_dumps(o->residuals, NULL);
    char *prog = fits_pinn_progress_text(j->iteration, j->iteration, j->cost);
    store_fit_outcome out = {.state = "succeeded",
                             .result = result,
                             .residuals = resid,
                             .progress = prog,
                             .simulation_id = sim_id};
    if (!result || !resid || !model_id[0])
        out = (store_fit_outcome){
            .state = "failed", .error = model_id[0] ? "out of memory" : "cannot store the model"};
    fits_finish(j, &out);
    free(result);
    free(resid);
    free(prog);
}

/* The PINN route on the job's share of the training threads (members side
** by side). */
static void fits_run_pinn(fits_job *j, const spec_fit *f, const spec_dataset *const *dp,
                          const spec_dataset *ds, const spec_limits *lim, int threads)
{
    fits_pinn_outcome o;
    int width = threads < f->pinn.seeds ? threads : f->pinn.seeds;
    team *tm = width > 1 ? team_new(width - 1, FITS_NICE) : NULL;
    pinn_inv_hooks h = {.progress = fits_pinn_on_progress,
                        .progress_ctx = j,
                        .cancel = j->cancel,
                        .parallel = tm ? fits_pinn_parallel : NULL,
                        .parallel_ctx = tm};
    pinn_status st = fits_solve_pinn(f, dp, &h, &o);
    team_free(tm);
    if (st == PINN_CANCELLED) {
        fits_stopped(j);
    } else if (o.ok) {
        fits_pinn_succeed(j, f, &o, ds, lim);
    } else {
        store_fit_outcome out = {.state = "failed", .error = o.error};
        fits_finish(j, &out);
    }
    fits_pinn_outcome_free(&o);
}

void fits_run(store *s, const store_fit *job, atomic_int *cancel, const spec_limits *lim,
              const logger *log, int threads)
{
    spec_fit f;
    store_dataset rows[SPEC_FIT_MAX_RUNS];
    spec_dataset ds[SPEC_FIT_MAX_RUNS];
    const spec_dataset *dp[SPEC_FIT_MAX_RUNS];
    fits_outcome o;
    char why[1024];
    fits_job j = {s, job, cancel, log, {0, 0}, 0, NAN};
    clock_gettime(CLOCK_MONOTONIC, &j.t_flush);
    log_event(log, LOG_INFO, "fit_state", "fit=%s state=running attempt=%d", job->id,
              job->attempts);
    if (fits_load(s, job, lim, &f, rows, ds, why, sizeof why)) {
        store_fit_outcome out = {.state = "failed", .error = why};
        fits_finish(&j, &out);
        spec_fit_free(&f);
        return;
    }
    for (int r = 0; r < f.n_runs; r++) dp[r] = &ds[r];
    if (f.method == SPEC_FIT_PINN) {
        fits_run_pinn(&j, &f, dp, ds, lim, threads);
    } else {
        fit_hooks hooks = {fits_on_progress, &j, cancel};
        fit_status st = fits_solve(&f, dp, &hooks, &o);
        if (st == FIT_CANCELLED) {
            fits_stopped(&j);
        } else if (o.ok) {
            fits_succeed(&j, &f, &o, ds, lim);
        } else {
            store_fit_outcome out = {.state = "failed", .error = o.error};
            fits_finish(&j, &out);
        }
        fits_outcome_free(&o);
    }
    for (int r = 0; r < f.n_runs; r++) store_dataset_free(&rows[r]);
    spec_fit_free(&f);
}
