/*
** render.c: JSON and CSV writers for simulation results (see render.h).
*/
#include "render.h"

#include "dtoa.h"
#include "jtext.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

json_t *render_real(double v, size_t *nonfinite)
{
    if (isfinite(v)) return json_real(v);
    if (nonfinite) (*nonfinite)++;
    return json_null();
}

json_t *render_array(const double *v, size_t n, size_t *nonfinite)
{
    json_t *a = json_array();
    for (size_t i = 0; a && i < n; i++) {
        if (json_array_append_new(a, render_real(v[i], nonfinite))) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

int render_csv_cell(FILE *out, double v, const char *sep)
{
    if (isfinite(v)) {
        char buf[DTOA_BUF];
        size_t len = (size_t)dtoa_shortest(v, buf);
        if (fwrite(buf, 1, len, out) != len) return -1;
    }
    return fputs(sep, out) < 0 ? -1 : 0;
}

json_t *render_sim_spec(const sim_spec *s)
{
    json_t *params = json_object(), *y0 = json_object();
    pendulum_params p = s->params;
    for (int i = 0; i < 10; i++)
        json_object_set_new(params, pendulum_param_names[i], json_real(*pendulum_param_ref(&p, i)));
    for (int i = 0; i < PENDULUM_DIM; i++)
        json_object_set_new(y0, pendulum_state_names[i], json_real(s->y0[i]));
    json_t *spec = json_pack("{s:o, s:o, s:[f,f], s:s, s:f, s:o}", "params", params, "y0", y0,
                             "t_span", s->t0, s->t1, "method", ode_method_name(s->method), "rtol",
                             s->rtol, "atol", render_array(s->atol, PENDULUM_DIM, NULL));
    if (!spec) return NULL;
    if (s->t_eval)
        json_object_set_new(spec, "t_eval", render_array(s->t_eval, s->n_points, NULL));
    else
        json_object_set_new(spec, "n_points", json_integer((json_int_t)s->n_points));
    if (s->first_step > 0) json_object_set_new(spec, "first_step", json_real(s->first_step));
    if (s->max_step > 0) json_object_set_new(spec, "max_step", json_real(s->max_step));
    if (s->max_steps > 0) json_object_set_new(spec, "max_steps", json_integer(s->max_steps));
    if (s->n_events) json_object_set_new(spec, "events", render_sim_events_spec(s));
    if (s->n_sens) json_object_set_new(spec, "sensitivities", render_sim_sens_names(s));
    return spec;
}

json_t *render_sim_events_spec(const sim_spec *s)
{
    static const char *const variables[] = {"x", "theta", "v", "omega", "energy"};
    json_t *list = json_array();
    for (size_t i = 0; list && i < s->n_events; i++) {
        const sim_event *e = &s->events[i];
        int q = e->quantity >= 0 && e->quantity <= SIM_EVENT_ENERGY ? e->quantity : 0;
        json_array_append_new(
            list, json_pack("{s:s, s:s, s:f, s:i, s:o}", "name", e->name, "variable", variables[q],
                            "value", e->value, "direction", e->direction, "terminal",
                            e->terminal ? json_integer(e->terminal) : json_false()));
    }
    return list;
}

/* The hits of one event: {"t": [...], "y": {"x": [...], ...}} (the states
** of ode_event_hits are rows of 4: transposed into columns here). */
static json_t *render_event_hits(const ode_event_hits *h, size_t *nonfinite)
{
    json_t *y = json_object();
    for (int c = 0; y && c < PENDULUM_DIM; c++) {
        json_t *col = json_array();
        for (size_t k = 0; col && k < h->count; k++)
            json_array_append_new(col, render_real(h->y[k * PENDULUM_DIM + (size_t)c], nonfinite));
        json_object_set_new(y, pendulum_state_names[c], col);
    }
    return json_pack("{s:o, s:o}", "t", render_array(h->t, h->count, nonfinite), "y", y);
}

json_t *render_sim_events(const sim_spec *s, const sim_result *r, size_t *nonfinite)
{
    json_t *doc = json_object();
    for (size_t i = 0; doc && i < s->n_events && i < r->n_events; i++)
        json_object_set_new(doc, s->events[i].name, render_event_hits(&r->events[i], nonfinite));
    return doc;
}

/* Rows (event, k) of every event in time order (ties: spec order). */
int render_sim_events_csv(const sim_spec *s, const sim_result *r, FILE *out)
{
    size_t next[SIM_MAX_EVENTS] = {0}, n = s->n_events < r->n_events ? s->n_events : r->n_events;
    if (fputs("event,t,x,theta,v,omega\n", out) < 0) return -1;
    for (;;) {
        size_t best = n;
        for (size_t i = 0; i < n; i++)
            if (next[i] < r->events[i].count &&
                (best == n || r->events[i].t[next[i]] < r->events[best].t[next[best]]))
                best = i;
        if (best == n) return 0;
        const ode_event_hits *h = &r->events[best];
        size_t k = next[best]++;
        int bad = fprintf(out, "%s,", s->events[best].name) < 0;
        bad |= render_csv_cell(out, h->t[k], ",");
        for (int c = 0; c < PENDULUM_DIM; c++)
            bad |= render_csv_cell(out, h->y[k * PENDULUM_DIM + (size_t)c],
                                   c + 1 < PENDULUM_DIM ? "," : "\n");
        if (bad) return -1;
    }
}

/* ---- sensitivities ---- */

json_t *render_sim_sens_names(const sim_spec *s)
{
    json_t *list = json_array();
    for (size_t j = 0; list && j < s->n_sens; j++)
        json_array_append_new(list, json_string(sens_quantity_name(s->sens[j])));
    return list;
}

/* {"k1": {"x": [...], "theta": [...], "v": [...], "omega": [...]}, ...} */
static json_t *render_sim_sensitivities(const sim_result *r, size_t *nonfinite)
{
    json_t *doc = json_object();
    for (size_t j = 0; doc && j < r->n_sens; j++)
        json_object_set_new(doc, sens_quantity_name(r->sens[j]),
                            render_columns(r->sens_y + PENDULUM_DIM * j * r->n, r->n, nonfinite));
    return doc;
}

/* "sensitivities" and "sensitivity_stats" into doc (a summary has neither:
** both live with the arrays). */
static void render_sim_result_sens(const sim_result *r, json_t *doc, size_t *nonfinite)
{
    json_object_set_new(doc, "sensitivities", render_sim_sensitivities(r, nonfinite));
    json_object_set_new(doc, "sensitivity_stats",
                        json_pack("{s:s, s:I, s:I, s:I}", "status", ode_status_name(r->sens_status),
                                  "nfev", (json_int_t)r->sens_stats.nfev, "naccept",
                                  (json_int_t)r->sens_stats.naccept, "nreject",
                                  (json_int_t)r->sens_stats.nreject));
}

int render_sens_column_name(const sim_result *r, size_t i, char *buf, size_t size)
{
    if (i >= PENDULUM_DIM * r->n_sens) return -1;
    int w = snprintf(buf, size, "d%s/d%s", pendulum_state_names[i % PENDULUM_DIM],
                     sens_quantity_name(r->sens[i / PENDULUM_DIM]));
    return w < 0 || (size_t)w >= size ? -1 : 0;
}

json_t *render_columns(const double *y, size_t n, size_t *nonfinite)
{
    json_t *cols = json_object();
    for (int c = 0; cols && c < PENDULUM_DIM; c++)
        json_object_set_new(cols, pendulum_state_names[c],
                            render_array(y + (size_t)c * n, n, nonfinite));
    return cols;
}

/* "events" (and after a terminal stop "t_end" and "stop_event") into doc. */
static void render_sim_result_events(const sim_spec *s, const sim_result *r, json_t *doc,
                                     size_t *nonfinite)
{
    json_object_set_new(doc, "events", render_sim_events(s, r, nonfinite));
    if (r->status != ODE_EVENT || r->stop_event < 0 || (size_t)r->stop_event >= s->n_events) return;
    json_object_set_new(doc, "t_end", render_real(r->t_end, nonfinite));
    json_object_set_new(doc, "stop_event", json_string(s->events[r->stop_event].name));
}

json_t *render_sim_result(const sim_spec *s, const sim_result *r, int with_arrays)
{
    size_t nonfinite = 0;
    json_t *energy = json_object(), *doc = json_object();
    if (!energy || !doc) {
        json_decref(energy);
        json_decref(doc);
        return NULL;
    }
    json_object_set_new(energy, "initial", render_real(r->energy_initial, &nonfinite));
    json_object_set_new(energy, "final", render_real(r->energy_final, &nonfinite));
    json_object_set_new(energy, "max_rel_drift", render_real(r->max_rel_drift, &nonfinite));
    /* With damping or forcing the drift is physics; the balance residual
    ** is what says how good the solution is (sim.h). */
    json_object_set_new(energy, "check",
                        json_string(r->energy_balance ? "balance" : "conservation"));
    if (r->energy_balance)
        json_object_set_new(energy, "balance_max_rel", render_real(r->balance_max_rel, &nonfinite));
    json_object_set_new(doc, "status", json_string(ode_status_name(r->status)));
    json_object_set_new(doc, "n_points", json_integer((json_int_t)r->n));
    if (with_arrays) {
        json_object_set_new(doc, "t", render_array(r->t, r->n, &nonfinite));
        json_object_set_new(doc, "y", render_columns(r->y, r->n, &nonfinite));
        json_object_set_new(energy, "values", render_array(r->energy, r->n, &nonfinite));
    }
    json_object_set_new(doc, "energy", energy);
    json_object_set_new(doc, "stats",
                        json_pack("{s:I, s:I, s:I}", "nfev", (json_int_t)r->stats.nfev, "naccept",
                                  (json_int_t)r->stats.naccept, "nreject",
                                  (json_int_t)r->stats.nreject));
    if (with_arrays && s->n_events) render_sim_result_events(s, r, doc, &nonfinite);
    if (with_arrays && r->n_sens) render_sim_result_sens(r, doc, &nonfinite);
    json_object_set_new(doc, "spec", render_sim_spec(s));
    json_object_set_new(doc, "nonfinite", json_integer((json_int_t)nonfinite));
    return doc;
}

int render_trajectory_csv(const double *t, const double *y, const double *energy, size_t n,
                          FILE *out)
{
    if (fputs(energy ? "t,x,theta,v,omega,energy\n" : "t,x,theta,v,omega\n", out) < 0) return -1;
    for (size_t k = 0; k < n; k++) {
        int bad = render_csv_cell(out, t[k], ",");
        for (int c = 0; c < PENDULUM_DIM; c++)
            bad |= render_csv_cell(out, y[(size_t)c * n + k],
                                   c + 1 < PENDULUM_DIM || energy ? "," : "\n");
        if (energy) bad |= render_csv_cell(out, energy[k], "\n");
        if (bad) return -1;
    }
    return 0;
}

/* The trajectory CSV with the sensitivity columns after energy:
** t,x,theta,v,omega,energy,dx/dQ,dtheta/dQ,dv/dQ,domega/dQ,... per quantity Q. */
static int render_sim_sens_csv(const sim_result *r, FILE *out)
{
    size_t n = r->n, cols = PENDULUM_DIM * r->n_sens;
    char name[64];
    if (fputs("t,x,theta,v,omega,energy", out) < 0) return -1;
    for (size_t i = 0; i < cols; i++)
        if (render_sens_column_name(r, i, name, sizeof name) || fprintf(out, ",%s", name) < 0)
            return -1;
    if (fputc('\n', out) == EOF) return -1;
    for (size_t k = 0; k < n; k++) {
        int bad = render_csv_cell(out, r->t[k], ",");
        for (int c = 0; c < PENDULUM_DIM; c++) bad |= render_csv_cell(out, r->y[c * n + k], ",");
        bad |= render_csv_cell(out, r->energy[k], cols ? "," : "\n");
        for (size_t i = 0; i < cols; i++)
            bad |= render_csv_cell(out, r->sens_y[i * n + k], i + 1 < cols ? "," : "\n");
        if (bad) return -1;
    }
    return 0;
}

int render_sim_csv(const sim_result *r, FILE *out)
{
    if (r->n_sens) return render_sim_sens_csv(r, out);
    return render_trajectory_csv(r->t, r->y, r->energy, r->n, out);
}

json_t *render_pinn_metrics(const pinn_metrics *m)
{
    json_t *doc = json_object();
    for (int c = 0; doc && c < PENDULUM_DIM; c++) {
        json_t *comp = json_object();
        json_object_set_new(comp, "mae", render_real(m->mae[c], NULL));
        json_object_set_new(comp, "rmse", render_real(m->rmse[c], NULL));
        json_object_set_new(comp, "max_abs", render_real(m->max_abs[c], NULL));
        json_object_set_new(comp, "rel_l2", render_real(m->rel_l2[c], NULL));
        json_object_set_new(doc, pendulum_state_names[c], comp);
    }
    return doc;
}

json_t *render_pinn_timing(const pinn_report *r)
{
    json_t *doc = json_object();
    double total = 0.0;
    for (int p = 0; doc && p < PINN_N_PHASES; p++) {
        double sec = r->seconds[p];
        json_t *ph = json_object();
        json_object_set_new(ph, p == PINN_LBFGS ? "iterations" : "epochs",
                            json_integer(r->epochs[p]));
        json_object_set_new(ph, "seconds", json_real(sec));
        json_object_set_new(ph, p == PINN_LBFGS ? "iterations_per_s" : "epochs_per_s",
                            render_real(sec > 0 ? (double)r->epochs[p] / sec : 0.0, NULL));
        json_object_set_new(ph, "evaluations", json_integer(r->evaluations[p]));
        json_object_set_new(doc, pinn_phase_name((pinn_phase)p), ph);
        total += sec;
    }
    json_object_set_new(doc, "total_seconds", json_real(total));
    return doc;
}

json_t *render_trajectory(const double *t, const double *y, size_t n)
{
    size_t nonfinite = 0;
    json_t *doc = json_object();
    if (!doc) return NULL;
    json_object_set_new(doc, "t", render_array(t, n, &nonfinite));
    json_object_set_new(doc, "y", render_columns(y, n, &nonfinite));
    json_object_set_new(doc, "nonfinite", json_integer((json_int_t)nonfinite));
    return doc;
}

/* ---- daemon requests ---- */

json_t *render_components(const double *v, size_t *nonfinite)
{
    json_t *o = json_object();
    for (int c = 0; o && c < PENDULUM_DIM; c++)
        json_object_set_new(o, pendulum_state_names[c], render_real(v[c], nonfinite));
    return o;
}

json_t *render_model_normalisation(const pinn_model *m)
{
    json_t *list = json_array();
    for (int w = 0; list && w < m->n_windows; w++) {
        const pinn_window *win = &m->windows[w];
        json_array_append_new(
            list, json_pack("{s:o, s:o, s:o, s:o, s:o, s:o}", "t_start",
                            render_real(win->t_start, NULL), "t_end", render_real(win->t_end, NULL),
                            "mu_t", render_real(win->mu_t, NULL), "s_t",
                            render_real(win->s_t, NULL), "mu_y", render_components(win->mu_y, NULL),
                            "s_y", render_components(win->s_y, NULL)));
    }
    return list;
}

/* ---- direct text for the prediction reply ---- */

/* [v0,v1,...]: each real as the shortest text that reads back to it
** (dtoa.h), null when not finite. Room for the whole array is made once. */
static void render_put_array(jtext_buf *b, const double *v, size_t n, size_t *nonfinite)
{
    char *at = jtext_reserve(b, 2 + n * DTOA_BUF);
    if (!at) return;
    char *p = at;
    *p++ = '[';
    for (size_t k = 0; k < n; k++) {
        if (k) *p++ = ',';
        if (isfinite(v[k])) {
            p += dtoa_shortest(v[k], p);
        } else {
            (*nonfinite)++;
            memcpy(p, "null", 5); /* the NUL fits: each entry has DTOA_BUF bytes */
            p += 4;
        }
    }
    *p++ = ']';
    b->len += (size_t)(p - at);
}

/* The prediction document up to and with "nonfinite", its brace open. */
static void render_prediction_body(jtext_buf *b, const char *model_id, const double *t,
                                   const double *y, size_t n, size_t *nonfinite)
{
    char head[256];
    *nonfinite = 0;
    int hl =
        snprintf(head, sizeof head, "{\"model_id\":\"%s\",\"n_points\":%zu,\"t\":", model_id, n);
    jtext_put(b, head, (size_t)hl);
    render_put_array(b, t, n, nonfinite);
    jtext_put(b, ",\"y\":{", 6);
    for (int c = 0; c < PENDULUM_DIM; c++) {
        const char *name = pendulum_state_names[c];
        jtext_put(b, c ? ",\"" : "\"", c ? 2 : 1);
        jtext_put(b, name, strlen(name));
        jtext_put(b, "\":", 2);
        render_put_array(b, y + (size_t)c * n, n, nonfinite);
    }
    char tail[64];
    int tl = snprintf(tail, sizeof tail, "},\"nonfinite\":%zu", *nonfinite);
    jtext_put(b, tail, (size_t)tl);
}

char *render_prediction_text(const char *model_id, const double *t, const double *y, size_t n,
                             size_t *len, size_t *nonfinite)
{
    jtext_buf b = {0};
    render_prediction_body(&b, model_id, t, y, n, nonfinite);
    jtext_put(&b, "}", 1);
    return jtext_finish(&b, len);
}

char *render_prediction_reply(const char *model_id, const double *t, const double *y, size_t n,
                              const render_prediction_extra *x, size_t *len, size_t *nonfinite)
{
    jtext_buf b = {0};
    size_t spanbad = 0;
    render_prediction_body(&b, model_id, t, y, n, nonfinite);
    jtext_put(&b, ",\"span\":", 8);
    render_put_array(&b, x->span, 2, &spanbad);
    jtext_put(&b, x->partial ? ",\"partial\":true" : ",\"partial\":false", x->partial ? 15 : 16);
    if (x->extrapolated) {
        jtext_put(&b, ",\"extrapolated\":[", 17);
        char *at = jtext_reserve(&b, 1 + 6 * n);
        if (at) {
            char *p = at;
            for (size_t k = 0; k < n; k++) {
                const char *v = x->extrapolated[k] ? "true" : "false";
                size_t vl = x->extrapolated[k] ? 4 : 5;
                if (k) *p++ = ',';
                memcpy(p, v, vl);
                p += vl;
            }
            *p++ = ']';
            b.len += (size_t)(p - at);
        }
    }
    jtext_put(&b, "}", 1);
    return jtext_finish(&b, len);
}

int render_prediction_csv(const double *t, const double *y, size_t n,
                          const unsigned char *extrapolated, FILE *out)
{
    if (fputs(extrapolated ? "t,x,theta,v,omega,extrapolated\n" : "t,x,theta,v,omega\n", out) < 0)
        return -1;
    for (size_t k = 0; k < n; k++) {
        int bad = render_csv_cell(out, t[k], ",");
        for (int c = 0; c < PENDULUM_DIM; c++)
            bad |= render_csv_cell(out, y[(size_t)c * n + k],
                                   c + 1 < PENDULUM_DIM || extrapolated ? "," : "\n");
        if (extrapolated && fputs(extrapolated[k] ? "true\n" : "false\n", out) < 0) bad = -1;
        if (bad) return -1;
    }
    return 0;
}
