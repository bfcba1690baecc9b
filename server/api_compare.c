/*
** api_compare.c: comparisons and the compare view (see api_compare.h).
**
** A comparison loads each model through the prediction cache (pinned for
** the request) and runs its reference once, on a grid inside every
** model's span, so that the trajectories overlay point for point. The
** figures are computed here, over the finite reference samples only, so
** that a dataset's missing samples count as unmeasured, not as errors.
*/
#include "api_compare.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_models.h"
#include "api_versions.h"
#include "render.h"
#include "serve.h"

/* One model of a comparison. */
typedef struct api_cmp_model {
    store_model row;
    cache_entry *e;
    double *y; /* the prediction on the grid, 4 columns of n */
} api_cmp_model;

/* The comparison as it is built. */
typedef struct api_cmp {
    spec_comparison spec;
    int n_models;
    api_cmp_model m[SPEC_COMPARE_MAX];
    double t0, t1; /* the span every model covers */
    size_t n;
    double *t;   /* the grid, n */
    double *ref; /* 4 columns of n, NaN where not measured */
    int has[PENDULUM_DIM];
} api_cmp;

static void api_cmp_free(http_request *req, api_cmp *c)
{
    serve_app *app = req->app;
    for (int i = 0; i < c->n_models; i++) {
        if (c->m[i].e) cache_release(app->cache, c->m[i].e);
        free(c->m[i].y);
        store_model_free(&c->m[i].row);
    }
    free(c->t);
    free(c->ref);
}

/* 422 naming field. */
static int api_cmp_refuse(http_response *res, const char *field, const char *msg)
{
    spec_errors err = {0};
    spec_errors_add(&err, field, "%s: %s", field, msg);
    serve_spec_error(res, SPEC_INVALID, &err);
    return -1;
}

/* Each model: its row, succeeded, loaded and pinned; the common span. */
static int api_cmp_models_or_reply(http_request *req, api_cmp *c, http_response *res)
{
    char field[32], id[STORE_ID_MAX];
    c->t0 = -INFINITY;
    c->t1 = INFINITY;
    for (int i = 0; i < c->spec.n; i++, c->n_models++) {
        api_cmp_model *m = &c->m[i];
        snprintf(field, sizeof field, "models[%d]", i);
        store_rc rc = store_model_get(api_db(req), c->spec.models[i], 0, &m->row);
        if (rc == STORE_NOT_FOUND) return api_cmp_refuse(res, field, "no such model");
        if (rc != STORE_OK) {
            serve_store_error(req->app, res, rc, "model", api_db(req));
            return -1;
        }
        if (strcmp(m->row.status, "succeeded") != 0)
            return api_cmp_refuse(res, field, "the model has not succeeded");
        if (!(m->e = api_models_acquire_ref_or_reply(req, m->row.id, id, res, NULL))) return -1;
        const pinn_model *pm = cache_model(m->e);
        c->t0 = fmax(c->t0, pm->windows[0].t_start);
        c->t1 = fmin(c->t1, pm->windows[pm->n_windows - 1].t_end);
    }
    if (!(c->t1 > c->t0)) return api_cmp_refuse(res, "models", "the models share no time span");
    return 0;
}

/* An even grid of n over [a, b] into c->t. */
static int api_cmp_grid(api_cmp *c, double a, double b, size_t n)
{
    c->n = n;
    c->t = malloc(n * sizeof *c->t);
    if (!c->t) return -1;
    for (size_t k = 0; k < n; k++) c->t[k] = a + (b - a) * (double)k / (double)(n - 1);
    c->t[n - 1] = b;
    return 0;
}

/* The RK run of *spec on the grid inside [spec t0, t1] and the models'
** span into c->t and c->ref. */
static int api_cmp_run_or_reply(api_cmp *c, sim_spec *spec, http_response *res)
{
    double a = fmax(c->t0, spec->t0), b = fmin(c->t1, spec->t1);
    sim_result r;
    if (!(b > a)) return api_cmp_refuse(res, "against", "the reference does not cover the models");
    free(spec->t_eval);
    spec->t_eval = NULL;
    if (api_cmp_grid(c, a, b, c->spec.n_points)) return -1;
    spec->t_eval = malloc(c->n * sizeof(double));
    if (!spec->t_eval) return -1;
    memcpy(spec->t_eval, c->t, c->n * sizeof(double));
    spec->n_points = c->n;
    if (sim_run(spec, &r)) return -1;
    c->ref = r.y; /* 4 columns of n */
    r.y = NULL;
    for (int k = 0; k < PENDULUM_DIM; k++) c->has[k] = 1;
    int bad = r.status != ODE_SUCCESS;
    sim_result_free(&r);
    return bad ? api_cmp_refuse(res, "against", "the reference run stopped early") : 0;
}

/* against "reference" or "sim_...": the simulation spec into *spec. */
static int api_cmp_sim_spec_or_reply(http_request *req, api_cmp *c, sim_spec *spec,
                                     http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_limits lim = app->limits;
    store_sim r;
    lim.max_points = SIZE_MAX / 64;
    sim_spec_default(spec);
    if (!strcmp(c->spec.against, "reference"))
        return api_models_reference_spec(app, &c->m[0].row, cache_model(c->m[0].e), spec)
                   ? api_cmp_refuse(res, "against", "the first model has no reference")
                   : 0;
    store_rc rc = store_sim_get(api_db(req), c->spec.against, 0, &r);
    if (rc == STORE_NOT_FOUND) return api_cmp_refuse(res, "against", "no such simulation");
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "simulation", NULL);
        return -1;
    }
    json_t *root = json_loads(r.spec_json, 0, NULL);
    store_sim_free(&r);
    int bad = !root || spec_parse_simulation(root, &lim, spec, NULL, &err) != SPEC_OK;
    json_decref(root);
    return bad ? api_cmp_refuse(res, "against", "the stored spec does not read back") : 0;
}

/* against "ds_...": its samples inside the models' span. */
static int api_cmp_dataset_or_reply(http_request *req, api_cmp *c, http_response *res)
{
    store_dataset d;
    store_rc rc = store_dataset_get(api_db(req), c->spec.against, 1, &d);
    if (rc == STORE_NOT_FOUND) return api_cmp_refuse(res, "against", "no such dataset");
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "dataset", NULL);
        return -1;
    }
    size_t n = 0;
    c->t = malloc((d.n ? d.n : 1) * sizeof *c->t);
    c->ref = malloc((d.n ? 4 * d.n : 1) * sizeof *c->ref);
    for (size_t k = 0; c->t && c->ref && k < d.n; k++)
        if (d.t[k] >= c->t0 && d.t[k] <= c->t1) c->t[n++] = d.t[k];
    for (int col = 0; c->t && c->ref && col < PENDULUM_DIM; col++) {
        c->has[col] = d.has[col];
        for (size_t k = 0, j = 0; k < d.n; k++)
            if (d.t[k] >= c->t0 && d.t[k] <= c->t1)
                c->ref[(size_t)col * n + j++] = d.has[col] ? d.y[col][k] : NAN;
    }
    int bad = !c->t || !c->ref;
    store_dataset_free(&d);
    c->n = n;
    if (bad) return -1;
    return n ? 0 : api_cmp_refuse(res, "against", "the dataset has no sample in the models' span");
}

/* MAE, RMSE, max abs and relative L2 of column col of y over the finite
** reference samples. */
static json_t *api_cmp_figures(const api_cmp *c, const double *y, int col)
{
    const double *r = c->ref + (size_t)col * c->n, *p = y + (size_t)col * c->n;
    double sa = 0, s2 = 0, mx = 0, r2 = 0;
    size_t m = 0;
    for (size_t k = 0; k < c->n; k++) {
        if (!isfinite(r[k])) continue;
        double e = fabs(p[k] - r[k]);
        sa += e;
        s2 += e * e;
        r2 += r[k] * r[k];
        mx = fmax(mx, e);
        m++;
    }
    if (!m) return json_null();
    return json_pack("{s:f, s:f, s:f, s:o, s:I}", "mae", sa / (double)m, "rmse",
                     sqrt(s2 / (double)m), "max_abs", mx, "rel_l2",
                     r2 > 0 ? json_real(sqrt(s2 / r2)) : json_null(), "n", (json_int_t)m);
}

/* A number of the stored timings ("total_seconds", or the sum of the
** phases' epochs and iterations for "epochs"). */
static json_t *api_cmp_timing(const store_model *m, const char *what)
{
    json_t *t = m->timings ? json_loads(m->timings, 0, NULL) : NULL, *v = json_null();
    if (t && !strcmp(what, "epochs")) {
        json_int_t sum = 0;
        const char *k;
        json_t *ph;
        json_object_foreach(t, k, ph) {
            sum += json_integer_value(json_object_get(ph, "epochs")) +
                   json_integer_value(json_object_get(ph, "iterations"));
        }
        v = json_integer(sum);
    } else if (t && json_is_number(json_object_get(t, what))) {
        v = json_copy(json_object_get(t, what));
    }
    json_decref(t);
    return v;
}

static json_int_t api_cmp_parameters(const pinn_model *pm)
{
    json_int_t n = 0;
    for (int w = 0; w < pm->n_windows; w++) n += (json_int_t)pm->windows[w].net.n_params;
    return n;
}

/* The table row of model i. */
static json_t *api_cmp_row(const api_cmp *c, int i)
{
    const api_cmp_model *m = &c->m[i];
    json_t *fig = json_object();
    for (int col = 0; col < PENDULUM_DIM; col++)
        if (c->has[col])
            json_object_set_new(fig, pendulum_state_names[col], api_cmp_figures(c, m->y, col));
    return json_pack(
        "{s:s, s:o, s:i, s:o, s:o, s:o, s:I}", "model_id", m->row.id, "name",
        m->row.name[0] ? json_string(m->row.name) : json_null(), "version", m->row.version,
        "metrics", fig, "training_seconds", api_cmp_timing(&m->row, "total_seconds"), "epochs",
        api_cmp_timing(&m->row, "epochs"), "parameters", api_cmp_parameters(cache_model(m->e)));
}

/* The columns of y (4 x n) that the reference has, as lists. */
static json_t *api_cmp_columns(const api_cmp *c, const double *y, size_t *nonfinite)
{
    json_t *o = json_object();
    for (int col = 0; col < PENDULUM_DIM; col++)
        json_object_set_new(o, pendulum_state_names[col],
                            render_array(y + (size_t)col * c->n, c->n, nonfinite));
    return o;
}

static json_t *api_cmp_document(const api_cmp *c)
{
    size_t nonfinite = 0;
    json_t *table = json_array(), *models = json_array();
    for (int i = 0; i < c->n_models; i++) {
        json_array_append_new(table, api_cmp_row(c, i));
        json_array_append_new(models, json_pack("{s:s, s:i, s:o}", "model_id", c->m[i].row.id,
                                                "version", c->m[i].row.version, "y",
                                                api_cmp_columns(c, c->m[i].y, &nonfinite)));
    }
    json_t *ref = api_cmp_columns(c, c->ref, &nonfinite);
    for (int col = 0; col < PENDULUM_DIM; col++)
        if (!c->has[col]) json_object_del(ref, pendulum_state_names[col]);
    json_t *doc = json_pack("{s:s, s:I, s:o, s:o, s:o, s:o}", "against", c->spec.against,
                            "n_points", (json_int_t)c->n, "t", render_array(c->t, c->n, NULL),
                            "reference", ref, "models", models, "table", table);
    if (doc) json_object_set_new(doc, "nonfinite", json_integer((json_int_t)nonfinite));
    return doc;
}

/* ---- CSV ------------------------------------------------------------------------------ */

/* ",v" in the shortest round-trip text (render_csv_cell), "," for a null. */
static void api_cmp_csv_real(FILE *f, const json_t *v)
{
    fputs(",", f);
    if (json_is_integer(v))
        fprintf(f, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
    else if (json_is_number(v))
        render_csv_cell(f, json_number_value(v), "");
}

/* A text cell, quoted as RFC 4180 asks when it holds a comma, a quote or
** a line break. */
static void api_cmp_csv_text(FILE *f, const char *s)
{
    if (!strpbrk(s, ",\"\r\n")) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"') fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

/* The table: one row per model and component. */
static void api_cmp_csv_table(const json_t *doc, FILE *f)
{
    static const char *const figs[] = {"mae", "rmse", "max_abs", "rel_l2"};
    size_t i;
    json_t *row;
    fputs("model_id,name,version,component,mae,rmse,max_abs,rel_l2,training_seconds,epochs,"
          "parameters\n",
          f);
    json_array_foreach(json_object_get(doc, "table"), i, row) {
        const char *k;
        json_t *fig;
        json_object_foreach(json_object_get(row, "metrics"), k, fig) {
            const char *name = json_string_value(json_object_get(row, "name"));
            fprintf(f, "%s,", json_string_value(json_object_get(row, "model_id")));
            api_cmp_csv_text(f, name ? name : "");
            fprintf(f, ",%lld,%s", (long long)json_integer_value(json_object_get(row, "version")),
                    k);
            for (int j = 0; j < 4; j++) api_cmp_csv_real(f, json_object_get(fig, figs[j]));
            api_cmp_csv_real(f, json_object_get(row, "training_seconds"));
            api_cmp_csv_real(f, json_object_get(row, "epochs"));
            api_cmp_csv_real(f, json_object_get(row, "parameters"));
            fputs("\n", f);
        }
    }
}

/* The trajectories: t, the reference's columns, then each model's
** (named model_id.x, ...). */
static void api_cmp_csv_trajectories(const api_cmp *c, FILE *f)
{
    fputs("t", f);
    for (int col = 0; col < PENDULUM_DIM; col++)
        if (c->has[col]) fprintf(f, ",reference.%s", pendulum_state_names[col]);
    for (int i = 0; i < c->n_models; i++)
        for (int col = 0; col < PENDULUM_DIM; col++)
            fprintf(f, ",%s.%s", c->m[i].row.id, pendulum_state_names[col]);
    fputs("\n", f);
    for (size_t k = 0; k < c->n; k++) {
        render_csv_cell(f, c->t[k], "");
        for (int col = 0; col < PENDULUM_DIM; col++) {
            if (!c->has[col]) continue;
            fputs(",", f);
            render_csv_cell(f, c->ref[(size_t)col * c->n + k], "");
        }
        for (int i = 0; i < c->n_models; i++)
            for (int col = 0; col < PENDULUM_DIM; col++) {
                fputs(",", f);
                render_csv_cell(f, c->m[i].y[(size_t)col * c->n + k], "");
            }
        fputs("\n", f);
    }
}

/* ?format=json|csv (or Accept: text/csv) and ?part=table|trajectories:
** *csv 0 (JSON), 1 (the table) or 2 (trajectories); -1 with a 422. */
static int api_cmp_format_or_reply(http_request *req, int *csv, http_response *res)
{
    const char *fmt = http_query(req, "format"), *part = http_query(req, "part");
    const char *accept = http_header(req, "Accept");
    *csv = fmt ? !strcmp(fmt, "csv") : (accept && strstr(accept, "text/csv") != NULL);
    if (fmt && strcmp(fmt, "csv") != 0 && strcmp(fmt, "json") != 0)
        return api_cmp_refuse(res, "format", "format must be json or csv");
    if (part && strcmp(part, "table") != 0 && strcmp(part, "trajectories") != 0)
        return api_cmp_refuse(res, "part", "part must be table or trajectories");
    if (*csv && part && !strcmp(part, "trajectories")) *csv = 2;
    return 0;
}

static void api_cmp_reply(const api_cmp *c, int csv, http_response *res)
{
    json_t *doc = csv == 2 ? NULL : api_cmp_document(c);
    if (!csv) {
        http_reply_json(res, 200, doc);
        return;
    }
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (f && csv == 2)
        api_cmp_csv_trajectories(c, f);
    else if (f)
        api_cmp_csv_table(doc, f);
    json_decref(doc);
    api_models_reply_csv(f, &buf, &len, 0, "comparison", csv == 2 ? "-trajectories" : "", res);
}

/* The parsed body into c->spec; or -1 with res filled. */
static int api_cmp_parse_or_reply(http_request *req, api_cmp *c, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st =
        root ? spec_parse_comparison(root, &app->limits, &c->spec, &err) : SPEC_MALFORMED;
    json_decref(root);
    if (st == SPEC_OK) return 0;
    serve_spec_error(res, st, &err);
    return -1;
}

/* The reference on the grid: a simulation run or a dataset's samples. */
static int api_cmp_reference_or_reply(http_request *req, api_cmp *c, http_response *res)
{
    if (!strncmp(c->spec.against, "ds_", 3)) return api_cmp_dataset_or_reply(req, c, res);
    sim_spec spec;
    int bad = api_cmp_sim_spec_or_reply(req, c, &spec, res);
    api_db_done(req); /* what follows computes */
    if (!bad) bad = api_cmp_run_or_reply(c, &spec, res);
    sim_spec_free(&spec);
    return bad;
}

void api_comparisons_create(http_request *req, http_response *res)
{
    api_cmp c;
    int csv = 0;
    memset(&c, 0, sizeof c);
    int bad = api_cmp_format_or_reply(req, &csv, res) || api_cmp_parse_or_reply(req, &c, res) ||
              api_cmp_models_or_reply(req, &c, res) || api_cmp_reference_or_reply(req, &c, res);
    for (int i = 0; !bad && i < c.n_models; i++)
        bad = !(c.m[i].y = api_models_predict_or_reply(req, cache_model(c.m[i].e), c.t, c.n, res));
    if (!bad)
        api_cmp_reply(&c, csv, res);
    else if (!res->body)
        http_problem(res, 500, "out of memory comparing", NULL);
    api_cmp_free(req, &c);
}

/* ---- the compare view of a model list ---------------------------------------------- */

int api_compare_view_of(const http_request *req, int *compare, spec_errors *err)
{
    const char *v = http_query(req, "view");
    *compare = v && !strcmp(v, "compare");
    if (!v || *compare || !strcmp(v, "list")) return 0;
    spec_errors_add(err, "view", "view must be list or compare");
    return -1;
}

/* The leaves of each row's spec (flattened by api_versions_spec_diff
** against nothing) whose values are not the same in every row. */
static json_t *api_view_differing(json_t *const *flat, int n)
{
    json_t *keys = json_object();
    for (int i = 0; i < n; i++) {
        const char *k;
        json_t *v;
        json_object_foreach(flat[i], k, v) {
            for (int j = 0; j < n; j++) {
                json_t *w = json_object_get(flat[j], k);
                if (!w || !json_equal(v, w)) {
                    json_object_set_new(keys, k, json_true());
                    break;
                }
            }
        }
    }
    return keys;
}

/* Row m's spec as {path: value} (the "to" side of a diff against nothing). */
static json_t *api_view_flat(const store_model *m)
{
    json_t *spec = json_loads(m->spec_json, 0, NULL), *flat = json_object();
    json_t *diff = api_versions_spec_diff(NULL, spec);
    size_t i;
    json_t *d;
    json_array_foreach(diff, i, d) {
        const char *f = json_string_value(json_object_get(d, "field"));
        if (strcmp(f, "request_id") != 0) json_object_set(flat, f, json_object_get(d, "to"));
    }
    json_decref(diff);
    json_decref(spec);
    return flat;
}

static json_t *api_view_row(const store_model *m, const json_t *flat, const json_t *keys)
{
    json_t *params = json_object(), *mt = m->metrics ? json_loads(m->metrics, 0, NULL) : NULL;
    const char *k;
    json_t *v;
    json_object_foreach((json_t *)keys, k, v) {
        json_t *x = json_object_get(flat, k);
        json_object_set_new(params, k, x ? json_incref(x) : json_null());
    }
    return json_pack("{s:s, s:o, s:i, s:s, s:s, s:o, s:o, s:o, s:o}", "model_id", m->id, "name",
                     m->name[0] ? json_string(m->name) : json_null(), "version", m->version,
                     "status", m->status, "created_at", m->created_at, "params", params, "metrics",
                     mt ? mt : json_null(), "training_seconds", api_cmp_timing(m, "total_seconds"),
                     "epochs", api_cmp_timing(m, "epochs"));
}

/* The value a sort key names in a row: metrics.STAT.COMP (or
** metrics.COMP.STAT), params.FIELD, or a top-level field. */
static const json_t *api_view_key(const json_t *row, const char *key)
{
    char a[64], b[64];
    if (!strncmp(key, "params.", 7))
        return json_object_get(json_object_get(row, "params"), key + 7);
    if (sscanf(key, "metrics.%63[^.].%63s", a, b) == 2) {
        const json_t *mt = json_object_get(row, "metrics");
        const json_t *v = json_object_get(json_object_get(mt, b), a);
        return v ? v : json_object_get(json_object_get(mt, a), b);
    }
    return json_object_get(row, key);
}

/* -1, 0, 1 ordering two values: numbers, then strings; nulls last. */
static int api_view_cmp(const json_t *x, const json_t *y)
{
    int nx = !x || json_is_null(x), ny = !y || json_is_null(y);
    if (nx || ny) return nx - ny;
    if (json_is_number(x) && json_is_number(y)) {
        double d = json_number_value(x) - json_number_value(y);
        return d < 0 ? -1 : d > 0;
    }
    const char *sx = json_string_value(x), *sy = json_string_value(y);
    return sx && sy ? strcmp(sx, sy) : 0;
}

/* Insertion sort of rows (a page: at most SPEC_PAGE_MAX) by key. */
static void api_view_sort(json_t *rows, const char *key, int desc)
{
    size_t n = json_array_size(rows);
    for (size_t i = 1; i < n; i++) {
        json_t *r = json_incref(json_array_get(rows, i));
        size_t j = i;
        for (; j > 0; j--) {
            const json_t *p = json_array_get(rows, j - 1);
            const json_t *a = api_view_key(r, key), *b = api_view_key(p, key);
            int c = api_view_cmp(a, b);
            int nulls = !a || json_is_null(a) || !b || json_is_null(b);
            if (!(desc && !nulls ? c > 0 : c < 0)) break;
            json_array_set(rows, j, json_array_get(rows, j - 1));
        }
        json_array_set_new(rows, j, r);
    }
}

/* One cell of the view's CSV from a JSON value, after its comma: numbers
** short, strings quoted when they must be, booleans as true/false, null
** (and anything else) empty. */
static void api_view_csv_cell(FILE *f, const json_t *v)
{
    if (json_is_number(v)) {
        api_cmp_csv_real(f, v); /* writes the comma */
        return;
    }
    fputs(",", f);
    if (json_is_string(v))
        api_cmp_csv_text(f, json_string_value(v));
    else if (json_is_boolean(v))
        fputs(json_is_true(v) ? "true" : "false", f);
}

/* The view's table in f: a header, then one row per model. */
static void api_view_csv(const json_t *doc, FILE *f)
{
    static const char *const head[] = {"model_id",   "name",   "version",         "status",
                                       "created_at", "epochs", "training_seconds"};
    static const char *const stats[] = {"mae", "rmse", "max_abs", "rel_l2"};
    const json_t *params = json_object_get(doc, "params");
    size_t i, j;
    json_t *row, *p;
    for (int k = 0; k < 7; k++) fprintf(f, k ? ",%s" : "%s", head[k]);
    json_array_foreach(params, j, p) {
        fprintf(f, ",params.%s", json_string_value(p));
    }
    for (int c = 0; c < PENDULUM_DIM; c++)
        for (int k = 0; k < 4; k++) fprintf(f, ",metrics.%s.%s", pendulum_state_names[c], stats[k]);
    fputs("\n", f);
    json_array_foreach(json_object_get(doc, "items"), i, row) {
        const json_t *mt = json_object_get(row, "metrics");
        api_cmp_csv_text(f, json_string_value(json_object_get(row, "model_id")));
        for (int k = 1; k < 7; k++) api_view_csv_cell(f, json_object_get(row, head[k]));
        json_array_foreach(params, j, p) {
            api_view_csv_cell(
                f, json_object_get(json_object_get(row, "params"), json_string_value(p)));
        }
        for (int c = 0; c < PENDULUM_DIM; c++)
            for (int k = 0; k < 4; k++)
                api_view_csv_cell(
                    f, json_object_get(json_object_get(mt, pendulum_state_names[c]), stats[k]));
        fputs("\n", f);
    }
}

/* Reply with the compare view doc (released here) as CSV. */
static void api_view_reply_csv(json_t *doc, http_response *res)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = doc ? open_memstream(&buf, &len) : NULL;
    if (f) api_view_csv(doc, f);
    json_decref(doc);
    api_models_reply_csv(f, &buf, &len, 0, "models", "-compare", res);
}

void api_compare_view(http_request *req, const store_model *rows, int n, int more, int csv,
                      http_response *res)
{
    json_t *flat[SPEC_PAGE_MAX], *items = json_array();
    const char *sort = http_query(req, "sort");
    for (int i = 0; i < n; i++) flat[i] = api_view_flat(&rows[i]);
    json_t *keys = api_view_differing(flat, n);
    for (int i = 0; i < n; i++) json_array_append_new(items, api_view_row(&rows[i], flat[i], keys));
    if (sort && *sort) api_view_sort(items, sort + (*sort == '-'), *sort == '-');
    json_t *params = json_array();
    const char *k;
    json_t *v;
    json_object_foreach(keys, k, v) {
        json_array_append_new(params, json_string(k));
    }
    for (int i = 0; i < n; i++) json_decref(flat[i]);
    json_decref(keys);
    json_t *doc = json_pack("{s:s, s:o, s:o, s:o}", "view", "compare", "params", params, "items",
                            items, "next_cursor", json_null());
    if (doc && more && n) {
        char cur[32];
        spec_format_cursor(rows[n - 1].seq, cur, sizeof cur);
        json_object_set_new(doc, "next_cursor", json_string(cur));
    }
    if (doc && sort) json_object_set_new(doc, "sort", json_string(sort));
    if (csv)
        api_view_reply_csv(doc, res);
    else
        http_reply_json(res, 200, doc);
}
