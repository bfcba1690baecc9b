/*
** fits_pinn.c: the result and residual documents of a PINN fit
** (fits_pinn.h).
*/
#include "fits_pinn.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"

#define D                   PENDULUM_DIM
#define FITS_PINN_CHI2_WARN 4.0 /* a residual RMS of 2 sigma */

static json_t *fits_pinn_real(double v) { return render_real(v, NULL); }

/* {"k1": {"value", "stderr": null, "ci95": null, "spread", "members"}, ...} */
static json_t *fits_pinn_estimates(const pinn_inv_result *r)
{
    json_t *o = json_object();
    for (int i = 0; o && i < r->n; i++) {
        json_t *mem = json_array();
        for (int s = 0; s < r->seeds; s++)
            json_array_append_new(mem, fits_pinn_real(r->member[(size_t)s * r->n + i]));
        json_object_set_new(o, r->names[i],
                            json_pack("{s:o, s:n, s:n, s:o, s:o}", "value",
                                      fits_pinn_real(r->value[i]), "stderr", "ci95", "spread",
                                      fits_pinn_real(r->spread[i]), "members", mem));
    }
    return o;
}

static json_t *fits_pinn_uncertainty(const pinn_inv_result *r)
{
    char what[400];
    snprintf(what, sizeof what,
             "spread is the sample standard deviation of the estimates over %d trainings "
             "from different seeds: the optimiser's variability, not a statistical standard "
             "error of the data's noise (stderr and ci95 are null; method least_squares gives "
             "those)",
             r->seeds);
    return json_pack("{s:s, s:i, s:s}", "kind", "seed_ensemble", "members", r->seeds, "description",
                     what);
}

/* residual_rms and n_observed of the observed components. */
static void fits_pinn_rms(const pinn_inv_result *r, json_t *doc)
{
    json_t *rms = json_object(), *cnt = json_object();
    for (int c = 0; c < D; c++) {
        if (!r->n_obs[c]) continue;
        json_object_set_new(rms, pendulum_state_names[c], fits_pinn_real(r->rms[c]));
        json_object_set_new(cnt, pendulum_state_names[c], json_integer((json_int_t)r->n_obs[c]));
    }
    json_object_set_new(doc, "residual_rms", rms);
    json_object_set_new(doc, "n_observed", cnt);
}

static json_t *fits_pinn_settings(const pinn_inv_config *c)
{
    size_t nf;
    const pinn_config_field *f = pinn_inv_fields(&nf);
    json_t *o = json_object();
    for (size_t i = 0; i < nf; i++) {
        double v = pinn_inv_field_get(c, &f[i]);
        json_object_set_new(o, f[i].name,
                            f[i].kind == PINN_FIELD_REAL ? json_real(v)
                                                         : json_integer((json_int_t)v));
    }
    return o;
}

/* What the reader of the estimates should know: structural
** non-identifiability, sigma unknown, a misfit at the noise level. */
static json_t *fits_pinn_warnings(const pinn_inv_result *r, const fit_problem *pb,
                                  const char *structural)
{
    json_t *w = json_array();
    char msg[512];
    if (structural[0]) {
        snprintf(msg, sizeof msg, "not identifiable from these data: %s", structural);
        json_array_append_new(w, json_string(msg));
    }
    if (!pb->absolute_sigma)
        json_array_append_new(w, json_string("sigma is not given for every observed column: "
                                             "the data term weighs the z-scored columns"));
    if (pb->absolute_sigma && r->chi2_reduced > FITS_PINN_CHI2_WARN) {
        snprintf(msg, sizeof msg,
                 "chi2_reduced is %.3g: the model does not fit the data at the given sigma",
                 r->chi2_reduced);
        json_array_append_new(w, json_string(msg));
    }
    return w;
}

/* The result document of a fit the engine finished. */
static json_t *fits_pinn_result_doc(const pinn_inv_result *r, const fit_problem *pb,
                                    const pinn_inv_config *cfg)
{
    char why[256] = "";
    fit_structural_check(pb, NULL, why, sizeof why);
    json_t *params = json_object(), *y0 = json_array(), *loss = json_array();
    pendulum_params p = r->params;
    for (int j = 0; j < 10; j++)
        json_object_set_new(params, pendulum_param_names[j], json_real(*pendulum_param_ref(&p, j)));
    json_array_append_new(y0, render_components(r->y0, NULL));
    for (int s = 0; s < r->seeds; s++)
        json_array_append_new(loss, fits_pinn_real(r->member_loss[s]));
    json_t *doc = json_pack(
        "{s:s, s:s, s:o, s:o, s:o, s:i, s:o, s:{s:o, s:o, s:o, s:o}, s:I, s:I, s:i, s:o, s:o, "
        "s:o}",
        "method", "pinn", "message", r->message, "estimates", fits_pinn_estimates(r), "uncertainty",
        fits_pinn_uncertainty(r), "member_loss", loss, "best_member", r->best, "chi2_reduced",
        fits_pinn_real(r->chi2_reduced), "losses", "data", fits_pinn_real(r->loss_data), "physics",
        fits_pinn_real(r->loss_physics), "continuity", fits_pinn_real(r->loss_continuity), "ic",
        fits_pinn_real(r->loss_ic), "epochs", (json_int_t)r->epochs, "iterations",
        (json_int_t)r->iterations, "n_free", r->n, "pinn", fits_pinn_settings(cfg), "params",
        params, "y0", y0);
    if (!doc) return NULL;
    fits_pinn_rms(r, doc);
    json_object_set_new(doc, "identifiable", json_boolean(why[0] == '\0'));
    json_object_set_new(doc, "warnings", fits_pinn_warnings(r, pb, why));
    return doc;
}

/* {"runs": [{"t", "x": [model - data or null], ...}]} of the best model. */
static json_t *fits_pinn_residuals_doc(const pinn_inv_result *r, const fit_problem *pb)
{
    const fit_run *run = &pb->runs[0];
    double *y = malloc(D * run->n * sizeof(double));
    if (!y || pinn_predict(r->model, run->t, run->n, y, NULL) != 0) {
        free(y);
        return NULL;
    }
    json_t *o = json_pack("{s:o}", "t", render_array(run->t, run->n, NULL));
    for (int c = 0; o && c < D; c++) {
        if (!run->obs[c]) continue;
        json_t *a = json_array();
        for (size_t i = 0; i < run->n; i++)
            json_array_append_new(a, isfinite(run->obs[c][i])
                                         ? fits_pinn_real(y[c * run->n + i] - run->obs[c][i])
                                         : json_null());
        json_object_set_new(o, pendulum_state_names[c], a);
    }
    free(y);
    return json_pack("{s:[o]}", "runs", o);
}

void fits_pinn_outcome_free(fits_pinn_outcome *o)
{
    pinn_inv_result_free(&o->res);
    json_decref(o->result);
    json_decref(o->residuals);
    o->result = o->residuals = NULL;
}

pinn_status fits_pinn_solve(const fit_problem *pb, const pinn_inv_config *cfg,
                            const pinn_inv_hooks *hooks, fits_pinn_outcome *o)
{
    memset(o, 0, sizeof *o);
    pinn_status st = pinn_inv_fit(pb, cfg, hooks, &o->res);
    snprintf(o->error, sizeof o->error, "fit %s: %s", pinn_status_name(st), o->res.message);
    if (st != PINN_OK) return st;
    snprintf(o->res.message, sizeof o->res.message,
             "trained %d members: %ld AdamW epochs and %ld L-BFGS iterations each", o->res.seeds,
             o->res.epochs, o->res.iterations);
    o->result = fits_pinn_result_doc(&o->res, pb, cfg);
    o->residuals = fits_pinn_residuals_doc(&o->res, pb);
    o->ok = o->result && o->residuals;
    if (!o->ok) snprintf(o->error, sizeof o->error, "out of memory rendering the fit");
    return st;
}

json_t *fits_pinn_model_spec(const char *fit_id, const pinn_model *m)
{
    return json_pack("{s:s, s:s, s:s, s:i, s:i, s:i, s:i, s:i}", "source", "fit", "fit_id", fit_id,
                     "method", "pinn", "windows", m->n_windows, "hidden_layers", m->hidden_layers,
                     "width", m->width, "hard_ic", m->hard_ic, "time_frequencies", m->n_freq);
}
