/*
** api_simulations.c: the /v1/simulations handlers (see api_simulations.h).
**
** A POST validates the body (spec.c), runs the solver without holding a
** database connection (a long simulation must not starve the pool), stores
** the result, then renders the response from the stored row, so that POST
** and any later GET agree byte for byte.
*/
#include "api_simulations.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api.h"
#include "api_models.h"
#include "render.h"
#include "serve.h"

/* Stored specs were valid when stored: no limits apply when reading them. */
static const spec_limits api_restore_limits = {SIZE_MAX / 64, 0x7fffffffL};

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
    res->stats.nfev = (long)nfev;
    res->stats.naccept = (long)nacc;
    res->stats.nreject = (long)nrej;
    res->status = (ode_status)r->status;
    res->seconds = r->seconds;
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
    res->t = api_copy(r->t, r->n);
    res->y = api_copy(r->y, 4 * r->n);
    res->energy = api_copy(r->e, r->n);
    if (!res->t || !res->y || !res->energy) {
        sim_result_free(res);
        return -1;
    }
    return 0;
}

/* {id, created_at, request_id?, ...the result document, seconds}. */
static json_t *api_sim_document(serve_app *app, const store_sim *r, int with_arrays)
{
    sim_spec spec;
    sim_result res;
    sim_spec_default(&spec);
    int bad = api_sim_view(r, &spec, &res);
    json_t *doc = bad ? NULL : json_pack("{s:s, s:s}", "id", r->id, "created_at", r->created_at);
    json_t *body = bad ? NULL : render_sim_result(&spec, &res, with_arrays);
    sim_spec_free(&spec);
    if (!doc || !body) {
        json_decref(doc);
        json_decref(body);
        return NULL;
    }
    if (r->request_id[0]) json_object_set_new(doc, "request_id", json_string(r->request_id));
    json_object_update(doc, body);
    json_decref(body);
    json_object_set_new(doc, "seconds", json_real(r->seconds));
    metrics_add_nonfinite(app->metrics,
                          (long)json_integer_value(json_object_get(doc, "nonfinite")));
    return doc;
}

static void api_sim_csv(const store_sim *r, http_response *res)
{
    sim_spec spec;
    sim_result view;
    char *buf = NULL;
    size_t len = 0;
    sim_spec_default(&spec);
    int bad = api_sim_view(r, &spec, &view);
    sim_spec_free(&spec);
    FILE *f = bad ? NULL : open_memstream(&buf, &len);
    if (!f) {
        http_problem(res, 500, "cannot render the CSV", NULL);
        return;
    }
    bad = render_sim_csv(&view, f);
    if (fclose(f) || bad) {
        free(buf);
        http_problem(res, 500, "cannot render the CSV", NULL);
        return;
    }
    char disp[256];
    snprintf(disp, sizeof disp, "attachment; filename=\"%s.csv\"", r->id);
    http_reply_body(res, 200, "text/csv; charset=utf-8", buf, len);
    http_set_header(res, "Content-Disposition", disp);
}

/* Reply with stored simulation id in the given view (Location: with its URL). */
static void api_sim_reply(http_request *req, const char *id, spec_view view, int status,
                          int location, http_response *res)
{
    serve_app *app = req->app;
    store_sim r;
    store *s = api_db(req);
    store_rc rc = store_sim_get(s, id, view != SPEC_VIEW_SUMMARY, &r);
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "simulation", s);
        return;
    }
    if (view == SPEC_VIEW_CSV) {
        api_sim_csv(&r, res);
        if (res->status == 200) res->status = status;
    } else {
        http_reply_json(res, status, api_sim_document(app, &r, view == SPEC_VIEW_FULL));
    }
    store_sim_free(&r);
    if (location && res->status == status) {
        char loc[256];
        snprintf(loc, sizeof loc, "/v1/simulations/%s", id);
        http_set_header(res, "Location", loc);
    }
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

/* Run the spec (holding no database connection) and store it; *id
** receives the new (or, for a repeated request_id, the existing) id.
** Returns the HTTP status (201 or 200), or 0 with res filled on failure. */
static int api_sim_run_and_store_or_reply(http_request *req, const sim_spec *spec, const char *rid,
                                          char *id, http_response *res)
{
    serve_app *app = req->app;
    sim_result out;
    struct timespec t0;
    api_db_done(req); /* a long simulation must not hold a connection */
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (sim_run(spec, &out)) {
        http_problem(res, 500, "out of memory running the simulation", NULL);
        return 0;
    }
    store_sim rec = {0};
    json_t *js = render_sim_spec(spec);
    json_t *jst =
        json_pack("{s:I, s:I, s:I}", "nfev", (json_int_t)out.stats.nfev, "naccept",
                  (json_int_t)out.stats.naccept, "nreject", (json_int_t)out.stats.nreject);
    rec.spec_json = js ? json_dumps(js, RENDER_JSON_FLAGS) : NULL;
    rec.stats_json = jst ? json_dumps(jst, RENDER_JSON_FLAGS) : NULL;
    json_decref(js);
    json_decref(jst);
    snprintf(rec.request_id, sizeof rec.request_id, "%s", rid);
    rec.status = (int)out.status;
    rec.n = out.n;
    rec.energy[0] = out.energy_initial;
    rec.energy[1] = out.energy_final;
    rec.energy[2] = out.max_rel_drift;
    rec.seconds = api_seconds_since(&t0);
    rec.t = out.t;
    rec.y = out.y;
    rec.e = out.energy;
    int status = 0;
    if (!rec.spec_json || !rec.stats_json) {
        http_problem(res, 500, "out of memory storing the simulation", NULL);
    } else {
        store *s = api_db(req);
        store_rc rc = store_sim_insert(s, &rec);
        if (rc == STORE_OK || rc == STORE_CONFLICT) {
            snprintf(id, STORE_ID_MAX, "%s", rec.id);
            status = rc == STORE_OK ? 201 : 200;
        } else {
            serve_store_error(app, res, rc, "simulation", s);
        }
    }
    free(rec.spec_json);
    free(rec.stats_json);
    sim_result_free(&out);
    return status;
}

void api_simulations_create(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    sim_spec spec;
    spec_view view;
    char rid[SPEC_REQUEST_ID_MAX + 1] = "", id[STORE_ID_MAX];
    spec_status st = api_sim_view_of(req, &view, &err);
    json_t *root = st == SPEC_OK ? spec_load(req->body, req->body_len, &err) : NULL;
    if (st == SPEC_OK && !root) st = SPEC_MALFORMED;
    sim_spec_default(&spec);
    if (st == SPEC_OK) st = spec_parse_simulation(root, &app->limits, &spec, rid, &err);
    json_decref(root);
    if (st != SPEC_OK) {
        sim_spec_free(&spec);
        serve_spec_error(res, st, &err);
        return;
    }
    int status = 0;
    if (rid[0]) { /* a retry: answer with what the first attempt created */
        store_rc rc = store_sim_by_request(api_db(req), rid, id);
        if (rc == STORE_OK)
            status = 200;
        else if (rc != STORE_NOT_FOUND) {
            sim_spec_free(&spec);
            serve_store_error(app, res, rc, "simulation", NULL);
            return;
        }
    }
    if (!status) status = api_sim_run_and_store_or_reply(req, &spec, rid, id, res);
    sim_spec_free(&spec);
    if (status) api_sim_reply(req, id, view, status, 1, res);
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
    api_sim_reply(req, req->param[0], view, 200, 0, res);
}

void api_simulations_list(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    int limit, count = 0, more = 0;
    long long before;
    store_sim rows[SPEC_PAGE_MAX];
    spec_status st =
        spec_parse_page(http_query(req, "limit"), http_query(req, "cursor"), &limit, &before, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    store *s = api_db(req);
    store_rc rc = store_sim_list(s, before, limit, rows, &count, &more);
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "simulation", s);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < count; i++) {
        json_t *d = api_sim_document(app, &rows[i], 0);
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
static void api_simulations_forget_models(serve_app *app, store *s, const char *sim_id)
{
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
    serve_app *app = req->app;
    spec_errors err = {0};
    int cascade;
    spec_status st = spec_parse_flag("cascade", http_query(req, "cascade"), &cascade, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    store *s = api_db(req);
    if (cascade) api_simulations_forget_models(app, s, req->param[0]);
    store_rc rc = store_sim_delete(s, req->param[0], cascade);
    if (rc == STORE_CONFLICT) {
        char detail[256];
        snprintf(detail, sizeof detail, "%s; delete those models first or pass ?cascade=true",
                 store_errmsg(s));
        http_problem(res, 409, detail, NULL);
    } else if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "simulation", s);
    } else {
        http_reply_body(res, 204, NULL, strdup(""), 0);
    }
}
