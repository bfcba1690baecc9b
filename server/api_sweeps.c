/*
** api_sweeps.c: the /v1/sweeps handlers (see api_sweeps.h).
**
** POST validates the body (spec_parse_sweep), stores the request with the
** runs' effective max_steps (so that re-reading it gives the same runs),
** then either computes it here on a team of every core, without holding a
** database connection, and stores the result (201), or queues it for the
** worker pool (202). Every reply is rendered from the stored row, so a
** POST's body and a later GET agree.
*/
#include "api_sweeps.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api.h"
#include "api_jobs.h"
#include "api_page.h"
#include "api_tags.h"
#include "jobs.h"
#include "jtext.h"
#include "render.h"
#include "serve.h"
#include "sweeps.h"

static json_t *api_sweep_text(const char *text)
{
    json_error_t jerr;
    json_t *v = text ? json_loads(text, 0, &jerr) : NULL;
    return v ? v : json_null();
}

static json_t *api_sweep_str(const char *s) { return s && *s ? json_string(s) : json_null(); }

/* The document of row w (with_columns: the result's columns when it has
** them). */
static json_t *api_sweep_document(const store_sweep *w, int with_columns)
{
    json_t *spec = api_sweep_text(w->spec_json), *result = api_sweep_text(w->result);
    const char *mode = json_string_value(json_object_get(spec, "mode"));
    json_t *doc =
        json_pack("{s:s, s:s, s:s, s:s, s:I, s:s, s:o, s:o, s:o}", "id", w->id, "created_at",
                  w->created_at, "updated_at", w->updated_at, "status", w->status, "n_runs",
                  (json_int_t)w->n_runs, "mode", mode ? mode : "grid", "progress",
                  api_sweep_text(w->progress), "error", api_sweep_str(w->error), "job",
                  json_pack("{s:i, s:o, s:o, s:b}", "attempts", w->attempts, "started_at",
                            api_sweep_str(w->started_at), "finished_at",
                            api_sweep_str(w->finished_at), "cancel_requested", w->cancel));
    spec_sweep sw;
    int loaded = !sweeps_load(w->spec_json, &sw);
    if (doc && loaded && sw.mode == SPEC_SWEEP_GRID)
        json_object_set_new(doc, "grid", sweeps_grid(&sw));
    spec_sweep_free(&sw);
    if (doc && json_is_object(result)) {
        if (with_columns) json_object_set(doc, "columns", json_object_get(result, "columns"));
        json_object_set(doc, "nonfinite", json_object_get(result, "nonfinite"));
        json_object_set(doc, "seconds", json_object_get(result, "seconds"));
    }
    if (doc) json_object_set(doc, "spec", spec);
    json_decref(spec);
    json_decref(result);
    return doc;
}

/* Reply with stored sweep id: JSON (status, Location when located), or its
** CSV (409 until it succeeded). */
static void api_sweep_reply(http_request *req, const char *id, int csv, int status, int located,
                            http_response *res)
{
    store_sweep w;
    store *db = api_db(req);
    store_rc rc = store_sweep_get(db, id, 1, &w);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "sweep", db);
        return;
    }
    if (!csv) {
        json_t *doc = api_sweep_document(&w, 1);
        api_jobs_annotate(req, doc, w.id, w.status);
        api_tags_add(req, STORE_T_SWEEP, w.id, doc);
        http_reply_json(res, status, doc);
    } else if (!w.result) {
        http_problem(res, 409, "the sweep has no result yet (see its status)", NULL);
    } else {
        json_t *result = api_sweep_text(w.result);
        char *buf = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&buf, &len);
        int bad = !f || sweeps_columns_csv(json_object_get(result, "columns"), f);
        if ((f && fclose(f)) || bad) {
            free(buf);
            http_problem(res, 500, "cannot render the CSV", NULL);
        } else {
            char disp[256];
            snprintf(disp, sizeof disp, "attachment; filename=\"%s.csv\"", w.id);
            http_reply_body(res, status, "text/csv; charset=utf-8", buf, len);
            http_set_header(res, "Content-Disposition", disp);
        }
        json_decref(result);
    }
    if (located && res->status == status) {
        char loc[256];
        snprintf(loc, sizeof loc, "/v1/sweeps/%s", w.id);
        http_set_header(res, "Location", loc);
    }
    store_sweep_free(&w);
}

/* The request as stored: the body with base.max_steps the runs' limit. */
static char *api_sweep_stored_spec(const json_t *root, const spec_sweep *sw)
{
    json_t *copy = json_deep_copy(root);
    json_t *base = json_object_get(copy, "base");
    if (!base || json_object_set_new(base, "max_steps", json_integer(sw->base.max_steps))) {
        json_decref(copy);
        return NULL;
    }
    char *text = jtext_dumps(copy, NULL);
    json_decref(copy);
    return text;
}

/* Store (and for a small sweep first compute) sw, then reply. */
static void api_sweep_start(http_request *req, const json_t *root, const spec_sweep *sw,
                            http_response *res)
{
    serve_app *app = req->app;
    store_sweep w;
    memset(&w, 0, sizeof w);
    int queue = sw->async || sw->n_runs > app->limits.sweep_sync_runs;
    char *result = NULL, *progress = NULL;
    if (queue && serve_queue_full_or_reply(req, res)) return; /* a queued sweep is a job */
    w.n_runs = sw->n_runs;
    w.spec_json = api_sweep_stored_spec(root, sw);
    if (!queue) { /* here, on every core, without holding a connection */
        long cores = sysconf(_SC_NPROCESSORS_ONLN);
        int stopped;
        api_db_done(req);
        result = sweeps_run(sw, cores > 1 ? (int)(cores > 256 ? 256 : cores) : 1, 0, NULL, NULL,
                            &stopped);
        progress = sweeps_progress_text(sw->n_runs, sw->n_runs);
    }
    if (!w.spec_json || (!queue && (!result || !progress))) {
        http_problem(res, 500, "out of memory running the sweep", NULL);
    } else {
        store *db = api_db(req);
        store_rc rc = store_sweep_create(db, &w, result, progress);
        if (rc != STORE_OK) {
            serve_store_error(app, res, rc, "sweep", db);
        } else {
            log_event(&app->log, LOG_INFO, "sweep_state", "sweep=%s state=%s runs=%zu", w.id,
                      w.status, w.n_runs);
            if (queue) jobs_notify(app->jobs);
            api_sweep_reply(req, w.id, 0, queue ? 202 : 201, 1, res);
        }
    }
    free(result);
    free(progress);
    free(w.spec_json);
}

void api_sweeps_create(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_sweep sw;
    memset(&sw, 0, sizeof sw);
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st = root ? spec_parse_sweep(root, &app->limits, &sw, &err) : SPEC_MALFORMED;
    if (st != SPEC_OK)
        serve_spec_error(res, st, &err);
    else
        api_sweep_start(req, root, &sw, res);
    if (root) spec_sweep_free(&sw);
    json_decref(root);
}

/* ?format=csv or Accept: text/csv: 1; json or absent: 0; -1 with a 422. */
static int api_sweep_csv_or_reply(const http_request *req, http_response *res)
{
    spec_errors err = {0};
    spec_view view;
    if (spec_parse_sim_view(http_query(req, "format"), NULL, http_header(req, "Accept"), &view,
                            &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        return -1;
    }
    return view == SPEC_VIEW_CSV;
}

void api_sweeps_get(http_request *req, http_response *res)
{
    int csv = api_sweep_csv_or_reply(req, res);
    if (csv >= 0) api_sweep_reply(req, req->param[0], csv, 200, 0, res);
}

void api_sweeps_list(http_request *req, http_response *res)
{
    int limit, count = 0, more = 0;
    long long before;
    store_sweep rows[SPEC_PAGE_MAX];
    spec_filter f;
    store_filter sf;
    if (api_page_or_reply(req, &limit, &before, res)) return;
    if (api_tags_filter_or_reply(req, SPEC_FILTER_STATE, &f, &sf, res)) return;
    store *s = api_db(req);
    store_rc rc = store_sweep_find(s, &sf, before, limit, rows, &count, &more);
    spec_filter_free(&f);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "sweep", s);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < count; i++) {
        json_t *d = api_sweep_document(&rows[i], 0);
        api_jobs_annotate(req, d, rows[i].id, rows[i].status);
        api_tags_add(req, STORE_T_SWEEP, rows[i].id, d);
        json_array_append_new(items, d);
        store_sweep_free(&rows[i]);
    }
    api_page_reply(res, items, more && count, count ? rows[count - 1].seq : 0);
}

void api_sweeps_cancel(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    int now = 0;
    store *s = api_db(req);
    store_rc rc = store_sweep_cancel(s, req->param[0], &now);
    if (rc == STORE_CONFLICT) {
        http_problem(res, 409,
                     "the sweep has ended: only queued or running sweeps can be cancelled", NULL);
        return;
    }
    if (rc != STORE_OK && !jobs_cancel(app->jobs, req->param[0]) &&
        !api_jobs_cancel_kept(req, JOBS_SWEEP, req->param[0], rc)) {
        serve_store_error(app, res, rc, "sweep", s);
        return;
    }
    if (!now && rc == STORE_OK) jobs_cancel(app->jobs, req->param[0]);
    api_sweep_reply(req, req->param[0], 0, 202, 0, res);
}

void api_sweeps_delete(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    jobs_cancel(app->jobs, req->param[0]);
    store_rc rc = store_sweep_delete(api_db(req), req->param[0]);
    if (rc == STORE_OK)
        http_reply_body(res, 204, NULL, strdup(""), 0);
    else
        serve_store_error(app, res, rc, "sweep", api_db(req));
}

/* ---- one run as a simulation ------------------------------------------------------- */

/* The run index of the path into *i (< n); or -1 with a 404 in res. */
static int api_sweep_index_or_reply(const char *text, size_t n, size_t *i, http_response *res)
{
    char *end;
    unsigned long long v = strtoull(text, &end, 10);
    if (end == text || *end || text[0] == '-' || v >= n) {
        http_problem(res, 404, "no such run: runs are numbered 0 to n_runs - 1", NULL);
        return -1;
    }
    *i = (size_t)v;
    return 0;
}

/* Run i of sw as {"sweep_id", "run", "values", ...the simulation document}. */
static void api_sweep_run_reply(serve_app *app, const char *id, const spec_sweep *sw, size_t i,
                                spec_view view, http_response *res)
{
    sim_spec sp;
    sim_result r;
    spec_sweep_run(sw, i, &sp);
    if (sim_run(&sp, &r)) {
        http_problem(res, 500, "out of memory running the simulation", NULL);
        return;
    }
    if (view == SPEC_VIEW_CSV) {
        char *buf = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&buf, &len);
        int bad = !f || render_sim_csv(&r, f);
        if ((f && fclose(f)) || bad) {
            free(buf);
            http_problem(res, 500, "cannot render the CSV", NULL);
        } else {
            http_reply_body(res, 200, "text/csv; charset=utf-8", buf, len);
        }
    } else {
        json_t *values = json_object();
        for (int a = 0; a < sw->n_axes; a++)
            json_object_set_new(values, sw->axes[a].name, json_real(spec_sweep_value(sw, i, a)));
        json_t *doc =
            json_pack("{s:s, s:I, s:o}", "sweep_id", id, "run", (json_int_t)i, "values", values);
        json_t *body = render_sim_result(&sp, &r, view == SPEC_VIEW_FULL);
        json_object_update(doc, body);
        json_decref(body);
        metrics_add_nonfinite(app->metrics,
                              (long)json_integer_value(json_object_get(doc, "nonfinite")));
        http_reply_json(res, 200, doc);
    }
    sim_result_free(&r);
}

void api_sweeps_run(http_request *req, http_response *res)
{
    spec_errors err = {0};
    spec_view view;
    store_sweep w;
    spec_sweep sw;
    size_t i;
    if (spec_parse_sim_view(http_query(req, "format"), http_query(req, "fields"),
                            http_header(req, "Accept"), &view, &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        return;
    }
    store *db = api_db(req);
    store_rc rc = store_sweep_get(db, req->param[0], 0, &w);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "sweep", db);
        return;
    }
    api_db_done(req); /* a run must not hold a connection */
    if (sweeps_load(w.spec_json, &sw))
        http_problem(res, 500, "the stored sweep does not read back", NULL);
    else if (!api_sweep_index_or_reply(req->param[1], sw.n_runs, &i, res))
        api_sweep_run_reply(req->app, w.id, &sw, i, view, res);
    spec_sweep_free(&sw);
    store_sweep_free(&w);
}
