/*
** api_simulations.c: the /v1/simulations handlers (see api_simulations.h).
**
** A POST validates the body (spec.c), runs the solver without holding a
** database connection (a long simulation must not starve the pool), stores
** the result, then renders the reply from the run in memory. The row holds
** the same numbers (float64 BLOBs, the spec as text that parses back to
** the same spec), and one renderer serves both, so POST and any later GET
** agree byte for byte (tests/http checks it in every view).
*/
#include "api_simulations.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api.h"
#include "api_tags.h"
#include "api_models.h"
#include "jtext.h"
#include "render.h"
#include "serve.h"

/* Stored specs were valid when stored: no limits apply when reading them. */
static const spec_limits api_restore_limits = {.max_points = SIZE_MAX / 64,
                                               .max_steps = 0x7fffffffL};

/* ---- the events BLOB -------------------------------------------------------
** float64 values: n_events, stop_event (-1: none), t_end, then per event
** its count k, k times and k states of PENDULUM_DIM values (the rows of
** ode_event_hits.y), so that a stored run's events are read back without
** copying: the hits point into the row's array. */

/* r's events in that layout into a new array (*n values); NULL when r has
** none (*n = 0) or memory ran out (*n = 1). */
static double *api_sim_events_pack(const sim_result *r, size_t *n)
{
    size_t total = 3;
    *n = 0;
    if (!r->n_events) return NULL;
    for (size_t i = 0; i < r->n_events; i++) total += 1 + r->events[i].count * (1 + PENDULUM_DIM);
    double *v = malloc(total * sizeof *v);
    if (!v) {
        *n = 1;
        return NULL;
    }
    double *p = v + 3;
    v[0] = (double)r->n_events;
    v[1] = (double)r->stop_event;
    v[2] = r->t_end;
    for (size_t i = 0; i < r->n_events; i++) {
        const ode_event_hits *h = &r->events[i];
        *p++ = (double)h->count;
        if (!h->count) continue; /* no arrays to copy (they may be NULL) */
        memcpy(p, h->t, h->count * sizeof *p);
        p += h->count;
        memcpy(p, h->y, h->count * PENDULUM_DIM * sizeof *p);
        p += h->count * PENDULUM_DIM;
    }
    *n = total;
    return v;
}

/* The events of row r into res (hits borrowed from r->events) for a spec
** of n_events events. 0, or -1 when the BLOB does not match the spec. */
static int api_sim_events_view(const store_sim *r, size_t n_events, sim_result *res)
{
    const double *v = r->events;
    res->stop_event = -1;
    res->n_events = 0;
    if (!v) return n_events && r->t ? -1 : 0; /* a summary has no arrays at all */
    const double *end = v + r->n_events_values;
    if (r->n_events_values < 3 || v[0] != (double)n_events || n_events > SIM_MAX_EVENTS) return -1;
    res->stop_event = (long)v[1];
    res->t_end = v[2];
    v += 3;
    for (size_t i = 0; i < n_events; i++) {
        if (v >= end || !(v[0] >= 0) || v[0] > (double)(end - v)) return -1;
        size_t k = (size_t)*v++;
        if ((size_t)(end - v) < k * (1 + PENDULUM_DIM)) return -1;
        res->events[i] = (ode_event_hits){k, (double *)v, (double *)v + k, k};
        v += k * (1 + PENDULUM_DIM);
    }
    res->n_events = n_events;
    return v == end ? 0 : -1;
}

/* ---- the sensitivities BLOB ------------------------------------------------
** float64 values: the status of their run, its nfev, naccept and nreject,
** then sim_result.sens_y (4 columns of n per quantity, the spec's order), so
** that a stored run's sensitivities are read back without copying. */
enum { API_SENS_HEAD = 4 };

/* r's sensitivities in that layout into a new array (*n values); NULL when
** r has none (*n = 0) or memory ran out (*n = 1). */
static double *api_sim_sens_pack(const sim_result *r, size_t *n)
{
    size_t m = PENDULUM_DIM * r->n_sens * r->n;
    *n = 0;
    if (!r->n_sens) return NULL;
    double *v = malloc((API_SENS_HEAD + m) * sizeof *v);
    if (!v) {
        *n = 1;
        return NULL;
    }
    v[0] = (double)r->sens_status;
    v[1] = (double)r->sens_stats.nfev;
    v[2] = (double)r->sens_stats.naccept;
    v[3] = (double)r->sens_stats.nreject;
    memcpy(v + API_SENS_HEAD, r->sens_y, m * sizeof *v);
    *n = API_SENS_HEAD + m;
    return v;
}

/* The sensitivities of row r into res (sens_y borrowed from r->sens) for
** spec. 0, or -1 when the BLOB does not match the spec. */
static int api_sim_sens_view(const store_sim *r, const sim_spec *spec, sim_result *res)
{
    res->n_sens = 0;
    if (!spec->n_sens) return r->sens ? -1 : 0;
    if (!r->t) return 0; /* a summary reads no arrays and shows no sensitivities */
    if (!r->sens || r->n_sens_values != API_SENS_HEAD + PENDULUM_DIM * spec->n_sens * r->n)
        return -1;
    const double *v = r->sens;
    res->sens_status = (ode_status)v[0];
    res->sens_stats.nfev = (long)v[1];
    res->sens_stats.naccept = (long)v[2];
    res->sens_stats.nreject = (long)v[3];
    res->sens_y = (double *)v + API_SENS_HEAD;
    res->n_sens = spec->n_sens;
    memcpy(res->sens, spec->sens, spec->n_sens * sizeof *spec->sens);
    return 0;
}

/* The stored spec and stats into spec and res (arrays borrowed from r: do
** not sim_result_free res). */
static int api_sim_view(const store_sim *r, sim_spec *spec, sim_result *res)
{
    spec_errors err = {0};
    json_error_t jerr;
    memset(res, 0, sizeof *res);
    json_t *root = spec_load(r->spec_json, strlen(r->spec_json), &err);
    int bad =
        !root || spec_parse_simulation(root, &api_restore_limits, spec, NULL, &err) != SPEC_OK;
    json_decref(root);
    json_t *stats = json_loads(r->stats_json, 0, &jerr);
    if (!stats) bad = 1;
    json_int_t nfev = 0, nacc = 0, nrej = 0;
    if (stats &&
        json_unpack(stats, "{s:I, s:I, s:I}", "nfev", &nfev, "naccept", &nacc, "nreject", &nrej))
        bad = 1;
    json_decref(stats);
    res->n = r->n;
    res->t = r->t;
    res->y = r->y;
    res->energy = r->e;
    res->energy_initial = r->energy[0];
    res->energy_final = r->energy[1];
    res->max_rel_drift = r->energy[2];
    res->energy_balance = !bad && !sim_energy_conserved(&spec->params);
    res->balance_max_rel = r->energy[3];
    res->stats.nfev = (long)nfev;
    res->stats.naccept = (long)nacc;
    res->stats.nreject = (long)nrej;
    res->status = (ode_status)r->status;
    res->seconds = r->seconds;
    res->t_end = spec->t1;
    if (!bad && api_sim_events_view(r, spec->n_events, res)) bad = 1;
    if (!bad && api_sim_sens_view(r, spec, res)) bad = 1;
    return bad ? -1 : 0;
}

static double *api_copy(const double *v, size_t n)
{
    double *c = malloc((n ? n : 1) * sizeof *c);
    if (c && n) memcpy(c, v, n * sizeof *c);
    return c;
}

int api_simulation_restore(const store_sim *r, sim_spec *spec, sim_result *res)
{
    sim_result view;
    sim_spec_default(spec);
    if (api_sim_view(r, spec, &view) || !r->t) {
        memset(res, 0, sizeof *res);
        return -1;
    }
    *res = view;
    res->n_events = 0; /* the hits stay the row's: training needs the trajectory only */
    res->n_sens = 0;
    res->sens_y = NULL;
    res->t = api_copy(r->t, r->n);
    res->y = api_copy(r->y, 4 * r->n);
    res->energy = api_copy(r->e, r->n);
    if (!res->t || !res->y || !res->energy) {
        sim_result_free(res);
        return -1;
    }
    return 0;
}

/* What a simulation's document is made of: a stored row read back, the
** run that is being stored, or a run that is not kept (id NULL). */
typedef struct api_sim {
    const char *id, *created_at, *request_id; /* request_id "" when none; NULL when unstored */
    const char *name;                         /* "" when none */
    const sim_spec *spec;
    const sim_result *res; /* res->seconds: the run's stored duration */
} api_sim;

/* The view of stored row r into *s: spec (sim_spec_free it, also on error)
** and sr (borrows r's arrays). 0, or -1 when the row does not read back. */
static int api_sim_of_row(const store_sim *r, sim_spec *spec, sim_result *sr, api_sim *s)
{
    sim_spec_default(spec);
    *s = (api_sim){r->id, r->created_at, r->request_id, r->name, spec, sr};
    return api_sim_view(r, spec, sr);
}

/* {id, created_at, name, request_id?, ...the result document, seconds};
** an unstored run has id and created_at null and "stored": false. */
static json_t *api_sim_document(serve_app *app, const api_sim *s, int with_arrays)
{
    json_t *doc = s->id ? json_pack("{s:s, s:s}", "id", s->id, "created_at", s->created_at)
                        : json_pack("{s:n, s:b, s:n}", "id", "stored", 0, "created_at");
    json_t *body = render_sim_result(s->spec, s->res, with_arrays);
    if (!doc || !body) {
        json_decref(doc);
        json_decref(body);
        return NULL;
    }
    json_object_set_new(doc, "name", s->name[0] ? json_string(s->name) : json_null());
    if (s->request_id && s->request_id[0])
        json_object_set_new(doc, "request_id", json_string(s->request_id));
    json_object_update(doc, body);
    json_decref(body);
    json_object_set_new(doc, "seconds", json_real(s->res->seconds));
    metrics_add_nonfinite(app->metrics,
                          (long)json_integer_value(json_object_get(doc, "nonfinite")));
    return doc;
}

/* Reply with the CSV of s: its trajectory, or (events) its events table. */
static void api_sim_csv(const api_sim *s, int events, http_response *res)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f) {
        http_problem(res, 500, "cannot render the CSV", NULL);
        return;
    }
    int bad = events ? render_sim_events_csv(s->spec, s->res, f) : render_sim_csv(s->res, f);
    if (fclose(f) || bad) {
        free(buf);
        http_problem(res, 500, "cannot render the CSV", NULL);
        return;
    }
    char disp[256];
    snprintf(disp, sizeof disp, "attachment; filename=\"%s%s.csv\"",
             s->id        ? s->id
             : s->name[0] ? s->name
                          : "simulation",
             events ? "-events" : "");
    http_reply_body(res, 200, "text/csv; charset=utf-8", buf, len);
    http_set_header(res, "Content-Disposition", disp);
}

/* Reply with simulation s in the given view (Location: its URL when
** located). */
static void api_sim_render(http_request *req, const api_sim *s, spec_view view, int status,
                           int located, http_response *res)
{
    if (view == SPEC_VIEW_CSV) {
        api_sim_csv(s, 0, res);
        if (res->status == 200) res->status = status;
    } else {
        json_t *doc = api_sim_document(req->app, s, view == SPEC_VIEW_FULL);
        if (s->id) api_tags_add(req, STORE_T_SIM, s->id, doc);
        http_reply_json(res, status, doc);
    }
    if (located && s->id && res->status == status) {
        char loc[256];
        snprintf(loc, sizeof loc, "/v1/simulations/%s", s->id);
        http_set_header(res, "Location", loc);
    }
}

/* Reply with stored simulation id in the given view. */
static void api_sim_reply_stored(http_request *req, const char *id, spec_view view, int status,
                                 int located, http_response *res)
{
    store_sim r;
    sim_spec spec;
    sim_result sr;
    api_sim s;
    store *db = api_db(req);
    store_rc rc = store_sim_get(db, id, view != SPEC_VIEW_SUMMARY, &r);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "simulation", db);
        return;
    }
    api_db_done(req); /* rendering 100,000 points needs no database connection */
    if (api_sim_of_row(&r, &spec, &sr, &s))
        http_problem(res, 500, "the stored simulation does not read back", NULL);
    else
        api_sim_render(req, &s, view, status, located, res);
    sim_spec_free(&spec);
    store_sim_free(&r);
}

static spec_status api_sim_view_of(const http_request *req, spec_view *view, spec_errors *err)
{
    return spec_parse_sim_view(http_query(req, "format"), http_query(req, "fields"),
                               http_header(req, "Accept"), view, err);
}

static double api_seconds_since(const struct timespec *a)
{
    struct timespec b;
    clock_gettime(CLOCK_MONOTONIC, &b);
    return (double)(b.tv_sec - a->tv_sec) + 1e-9 * (double)(b.tv_nsec - a->tv_nsec);
}

/* Store the run out of spec as rec (its arrays borrowed from out; id and
** created_at filled in). Returns 201, 200 when a request with the same
** request_id stored first (rec->id is that simulation), or 0 with res
** filled. */
static int api_sim_store_or_reply(http_request *req, const sim_spec *spec,
                                  const spec_sim_request *rq, const sim_result *out, store_sim *rec,
                                  http_response *res)
{
    memset(rec, 0, sizeof *rec);
    json_t *js = render_sim_spec(spec);
    json_t *jst =
        json_pack("{s:I, s:I, s:I}", "nfev", (json_int_t)out->stats.nfev, "naccept",
                  (json_int_t)out->stats.naccept, "nreject", (json_int_t)out->stats.nreject);
    rec->spec_json = jtext_dumps(js, NULL);
    rec->stats_json = jtext_dumps(jst, NULL);
    json_decref(js);
    json_decref(jst);
    snprintf(rec->request_id, sizeof rec->request_id, "%s", rq->request_id);
    snprintf(rec->name, sizeof rec->name, "%s", rq->name);
    rec->status = (int)out->status;
    rec->n = out->n;
    rec->energy[0] = out->energy_initial;
    rec->energy[1] = out->energy_final;
    rec->energy[2] = out->max_rel_drift;
    rec->energy[3] = out->balance_max_rel;
    rec->seconds = out->seconds;
    rec->t = out->t;
    rec->y = out->y;
    rec->e = out->energy;
    rec->events = api_sim_events_pack(out, &rec->n_events_values);
    rec->sens = api_sim_sens_pack(out, &rec->n_sens_values);
    int packed = rec->spec_json && rec->stats_json && (rec->events || !rec->n_events_values) &&
                 (rec->sens || !rec->n_sens_values);
    store *db = api_db(req);
    store_rc rc = packed ? store_sim_insert(db, rec) : STORE_ERROR;
    int status = rc == STORE_OK ? 201 : rc == STORE_CONFLICT ? 200 : 0;
    if (!packed)
        http_problem(res, 500, "out of memory storing the simulation", NULL);
    else if (!status)
        serve_store_error(req->app, res, rc, "simulation", db);
    free(rec->spec_json);
    free(rec->stats_json);
    free(rec->events);
    free(rec->sens);
    rec->spec_json = rec->stats_json = NULL;
    rec->events = rec->sens = NULL;
    return status;
}

/* Run spec, store it and reply: 201 with the document of the run itself,
** or 200 with the stored one when a request with the same request_id
** stored first. With "store": false, 200 with the run's document and
** nothing kept (no id, no Location). */
static void api_sim_run_reply(http_request *req, const sim_spec *spec, const spec_sim_request *rq,
                              spec_view view, http_response *res)
{
    sim_result out;
    store_sim rec;
    struct timespec t0;
    api_db_done(req); /* a long simulation must not hold a connection */
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (sim_run(spec, &out)) {
        http_problem(res, 500, "out of memory running the simulation", NULL);
        return;
    }
    out.seconds = api_seconds_since(&t0);
    if (!rq->store) {
        api_sim s = {NULL, NULL, NULL, rq->name, spec, &out};
        api_sim_render(req, &s, view, 200, 0, res);
        sim_result_free(&out);
        return;
    }
    int status = api_sim_store_or_reply(req, spec, rq, &out, &rec, res);
    if (status == 201) {
        api_sim s = {rec.id, rec.created_at, rec.request_id, rec.name, spec, &out};
        api_sim_render(req, &s, view, 201, 1, res);
    } else if (status == 200) {
        api_sim_reply_stored(req, rec.id, view, 200, 1, res);
    }
    sim_result_free(&out);
}

/* The body's spec into *spec (sim_spec_free it), the view asked for and
** the request's own fields (name, store, request_id) into *rq; or -1 with
** res filled. */
static int api_sim_parse_or_reply(http_request *req, sim_spec *spec, spec_view *view,
                                  spec_sim_request *rq, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_status st = api_sim_view_of(req, view, &err);
    json_t *root = st == SPEC_OK ? spec_load(req->body, req->body_len, &err) : NULL;
    if (st == SPEC_OK && !root) st = SPEC_MALFORMED;
    sim_spec_default(spec);
    if (st == SPEC_OK) st = spec_parse_sim_request(root, &app->limits, spec, rq, &err);
    json_decref(root);
    if (st == SPEC_OK) return 0;
    sim_spec_free(spec);
    serve_spec_error(res, st, &err);
    return -1;
}

/* A request_id seen before: 200 with *id the simulation it created; 0 when
** new; -1 with res filled when the store fails. */
static int api_sim_retry_or_reply(http_request *req, const char *rid, char *id, http_response *res)
{
    store_rc rc = store_sim_by_request(api_db(req), rid, id);
    if (rc == STORE_OK) return 200;
    if (rc == STORE_NOT_FOUND) return 0;
    serve_store_error(req->app, res, rc, "simulation", NULL);
    return -1;
}

void api_simulations_create(http_request *req, http_response *res)
{
    sim_spec spec;
    spec_view view;
    spec_sim_request rq;
    char id[STORE_ID_MAX];
    if (api_sim_parse_or_reply(req, &spec, &view, &rq, res)) return;
    int retry = rq.request_id[0] ? api_sim_retry_or_reply(req, rq.request_id, id, res) : 0;
    if (retry == 200) /* a retry: answer with what the first attempt created */
        api_sim_reply_stored(req, id, view, 200, 1, res);
    else if (retry == 0)
        api_sim_run_reply(req, &spec, &rq, view, res);
    sim_spec_free(&spec);
}

void api_simulations_get(http_request *req, http_response *res)
{
    spec_errors err = {0};
    spec_view view;
    spec_status st = api_sim_view_of(req, &view, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    api_sim_reply_stored(req, req->param[0], view, 200, 0, res);
}

/* {"simulation_id", "status", "events": {...}, "nonfinite"} (plus "t_end"
** and "stop_event" after a terminal stop). */
static json_t *api_sim_events_document(serve_app *app, const api_sim *s)
{
    const sim_result *r = s->res;
    size_t nonfinite = 0;
    json_t *doc =
        json_pack("{s:s, s:s, s:o}", "simulation_id", s->id, "status", ode_status_name(r->status),
                  "events", render_sim_events(s->spec, r, &nonfinite));
    if (doc && r->status == ODE_EVENT && r->stop_event >= 0 &&
        (size_t)r->stop_event < s->spec->n_events) {
        json_object_set_new(doc, "t_end", render_real(r->t_end, &nonfinite));
        json_object_set_new(doc, "stop_event", json_string(s->spec->events[r->stop_event].name));
    }
    if (doc) json_object_set_new(doc, "nonfinite", json_integer((json_int_t)nonfinite));
    metrics_add_nonfinite(app->metrics, (long)nonfinite);
    return doc;
}

void api_simulations_events(http_request *req, http_response *res)
{
    spec_errors err = {0};
    spec_view view;
    store_sim r;
    sim_spec spec;
    sim_result sr;
    api_sim s;
    spec_status st = api_sim_view_of(req, &view, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    store *db = api_db(req);
    store_rc rc = store_sim_get(db, req->param[0], 1, &r);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "simulation", db);
        return;
    }
    if (api_sim_of_row(&r, &spec, &sr, &s))
        http_problem(res, 500, "the stored simulation does not read back", NULL);
    else if (view == SPEC_VIEW_CSV)
        api_sim_csv(&s, 1, res);
    else
        http_reply_json(res, 200, api_sim_events_document(req->app, &s));
    sim_spec_free(&spec);
    store_sim_free(&r);
}

/* The summary document of stored row r, or NULL when it does not read
** back (a list skips it). */
static json_t *api_sim_row_document(http_request *req, const store_sim *r)
{
    sim_spec spec;
    sim_result sr;
    api_sim s;
    json_t *doc = api_sim_of_row(r, &spec, &sr, &s) ? NULL : api_sim_document(req->app, &s, 0);
    sim_spec_free(&spec);
    api_tags_add(req, STORE_T_SIM, r->id, doc);
    return doc;
}

void api_simulations_list(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    int limit, count = 0, more = 0;
    long long before;
    store_sim rows[SPEC_PAGE_MAX];
    spec_filter f;
    store_filter sf;
    spec_status st =
        spec_parse_page(http_query(req, "limit"), http_query(req, "cursor"), &limit, &before, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    if (api_tags_filter_or_reply(req, SPEC_FILTER_SIM_STATUS | SPEC_FILTER_NAME, &f, &sf, res))
        return;
    store *s = api_db(req);
    store_rc rc = store_sim_find(s, &sf, before, limit, rows, &count, &more);
    spec_filter_free(&f);
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "simulation", s);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < count; i++) {
        json_t *d = api_sim_row_document(req, &rows[i]);
        if (d) json_array_append_new(items, d);
        store_sim_free(&rows[i]);
    }
    char cur[32];
    if (more && count) spec_format_cursor(rows[count - 1].seq, cur, sizeof cur);
    json_t *doc = json_pack("{s:o, s:o}", "items", items, "next_cursor",
                            more && count ? json_string(cur) : json_null());
    http_reply_json(res, 200, doc);
}

/* Stop and unload every model trained on simulation sim_id (a cascading
** delete): all of them, however many, in a buffer that grows. */
static void api_simulations_forget_models(http_request *req, store *s, const char *sim_id)
{
    serve_app *app = req->app;
    int cap = 64, n = 0;
    char(*ids)[STORE_ID_MAX] = NULL;
    for (;;) {
        char(*grown)[STORE_ID_MAX] = realloc(ids, (size_t)cap * sizeof *ids);
        if (!grown || store_sim_models(s, sim_id, grown, cap, &n) != STORE_OK) {
            ids = grown ? grown : ids;
            n = 0;
            break;
        }
        ids = grown;
        if (n < cap) break;
        cap *= 2;
    }
    for (int i = 0; i < n; i++) api_models_forget(app, ids[i]);
    free(ids);
}

void api_simulations_delete(http_request *req, http_response *res)
{
    static const api_owner simulations = {"simulation", "models", api_simulations_forget_models,
                                          store_sim_delete};
    api_delete_owner(req, &simulations, res);
}
