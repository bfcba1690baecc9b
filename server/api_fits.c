/*
** api_fits.c: the /v1/fits handlers (see api_fits.h).
**
** POST validates the request (spec_parse_fit), resolves its datasets (an
** inline one is stored first, so that the queued fit refers only to
** stored rows and survives a restart), checks the data against the free
** values (spec_fit_check_data), stores the request with its dataset_ids
** and queues it. Requests threads never fit: jobs.c does.
*/
#include "api_fits.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_tags.h"
#include "api_datasets.h"
#include "api_jobs.h"
#include "api_page.h"
#include "fits.h"
#include "jobs.h"
#include "jtext.h"
#include "serve.h"

/* ---- documents ------------------------------------------------------------- */

static json_t *api_fit_text(const char *text)
{
    json_t *v = text ? json_loads(text, JSON_DECODE_ANY, NULL) : NULL;
    return v ? v : json_null();
}

static json_t *api_fit_str(const char *s) { return s && *s ? json_string(s) : json_null(); }

static json_t *api_fit_document(const store_fit *f)
{
    json_t *spec = api_fit_text(f->spec_json), *progress = api_fit_text(f->progress);
    json_t *doc =
        json_pack("{s:s, s:s, s:s, s:s, s:O, s:O}", "id", f->id, "created_at", f->created_at,
                  "updated_at", f->updated_at, "status", f->status, "method",
                  json_object_get(spec, "method") ? json_object_get(spec, "method")
                                                  : json_string("least_squares"),
                  "dataset_ids", json_object_get(spec, "dataset_ids"));
    json_t *result = api_fit_text(f->result);
    if (!doc) {
        json_decref(spec), json_decref(progress), json_decref(result);
        return NULL;
    }
    json_object_set_new(doc, "progress", json_object_size(progress) ? progress : json_null());
    if (!json_object_size(progress)) json_decref(progress);
    if (json_is_object(result)) json_object_update(doc, result);
    json_decref(result);
    json_object_set_new(doc, "simulation_id", api_fit_str(f->simulation_id));
    json_object_set_new(doc, "error", api_fit_str(f->error));
    json_object_set_new(doc, "job",
                        json_pack("{s:i, s:o, s:o, s:b}", "attempts", f->attempts, "started_at",
                                  api_fit_str(f->started_at), "finished_at",
                                  api_fit_str(f->finished_at), "cancel_requested", f->cancel));
    if (f->residuals) json_object_set_new(doc, "residuals", api_fit_text(f->residuals));
    json_object_set_new(doc, "spec", spec);
    return doc;
}

/* Reply with fit id's document (Location when located). */
static void api_fit_reply(http_request *req, const char *id, int with_residuals, int status,
                          int located, http_response *res)
{
    store_fit f;
    store *s = api_db(req);
    store_rc rc = store_fit_get(s, id, with_residuals, &f);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "fit", s);
        return;
    }
    json_t *doc = api_fit_document(&f);
    api_tags_add(req, STORE_T_FIT, f.id, doc);
    api_jobs_annotate(req, doc, f.id, f.status);
    http_reply_json(res, status, doc);
    store_fit_free(&f);
    if (located && res->status == status) {
        char loc[256];
        snprintf(loc, sizeof loc, "/v1/fits/%s", id);
        http_set_header(res, "Location", loc);
    }
}

/* ---- create -------------------------------------------------------------------- */

/* The runs' datasets: stored ones loaded into rows (with arrays) and
** viewed in ds; an inline one viewed from f. Or -1 with res filled (422
** naming a dataset that does not exist). *loaded counts the rows. */
static int api_fit_datasets_or_reply(http_request *req, const spec_fit *f, store_dataset *rows,
                                     spec_dataset *ds, int *loaded, http_response *res)
{
    spec_errors err = {0};
    char field[SPEC_FIELD_MAX];
    store *s = api_db(req);
    *loaded = 0;
    if (f->has_dataset) {
        ds[0] = f->dataset;
        return 0;
    }
    for (int r = 0; r < f->n_runs; r++) {
        store_rc rc = store_dataset_get(s, f->dataset_ids[r], 1, &rows[r]);
        if (rc == STORE_NOT_FOUND) {
            snprintf(field, sizeof field, f->n_runs > 1 || r ? "dataset_ids[%d]" : "dataset_id", r);
            spec_errors_add(&err, field, "%s: no dataset %s", field, f->dataset_ids[r]);
            serve_spec_error(res, SPEC_INVALID, &err);
            return -1;
        }
        if (rc != STORE_OK) {
            serve_store_error(req->app, res, rc, "dataset", s);
            return -1;
        }
        fits_dataset_view(&rows[r], &ds[r]);
        (*loaded)++;
    }
    return 0;
}

/* The request to store: the body with its dataset_ids in place of
** dataset / dataset_id. NULL when memory ran out. */
static char *api_fit_stored_spec(json_t *root, const char (*ids)[SPEC_ID_MAX + 1], int n)
{
    json_t *a = json_array();
    for (int r = 0; r < n; r++) json_array_append_new(a, json_string(ids[r]));
    json_object_del(root, "dataset");
    json_object_del(root, "dataset_id");
    json_object_set_new(root, "dataset_ids", a);
    return jtext_dumps(root, NULL);
}

/* Data checks, the inline dataset stored, the fit stored and queued. */
static void api_fit_queue(http_request *req, json_t *root, spec_fit *f, http_response *res)
{
    serve_app *app = req->app;
    store_dataset rows[SPEC_FIT_MAX_RUNS];
    spec_dataset ds[SPEC_FIT_MAX_RUNS];
    const spec_dataset *dp[SPEC_FIT_MAX_RUNS];
    spec_errors err = {0};
    int loaded = 0;
    if (serve_queue_full_or_reply(req, res) ||
        api_fit_datasets_or_reply(req, f, rows, ds, &loaded, res))
        goto out;
    for (int r = 0; r < f->n_runs; r++) dp[r] = &ds[r];
    const char *field = f->has_dataset ? "dataset" : f->n_runs > 1 ? "dataset_ids" : "dataset_id";
    if (spec_fit_check_data(f, dp, field, &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        goto out;
    }
    char id[STORE_ID_MAX];
    if (f->has_dataset && api_dataset_store_or_reply(req, &f->dataset, id, res)) goto out;
    if (f->has_dataset) snprintf(f->dataset_ids[0], sizeof f->dataset_ids[0], "%.64s", id);
    store_fit row;
    memset(&row, 0, sizeof row);
    char ids[SPEC_FIT_MAX_RUNS][STORE_ID_MAX];
    for (int r = 0; r < f->n_runs; r++) snprintf(ids[r], sizeof ids[r], "%s", f->dataset_ids[r]);
    row.spec_json = api_fit_stored_spec(root, f->dataset_ids, f->n_runs);
    store_rc rc = row.spec_json ? store_fit_create(api_db(req), &row,
                                                   (const char(*)[STORE_ID_MAX])ids, f->n_runs)
                                : STORE_ERROR;
    free(row.spec_json);
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "fit", api_db(req));
        goto out;
    }
    log_event(&app->log, LOG_INFO, "fit_state", "fit=%s state=queued runs=%d", row.id, f->n_runs);
    jobs_notify(app->jobs);
    api_fit_reply(req, row.id, 0, 202, 1, res);
out:
    for (int r = 0; r < loaded; r++) store_dataset_free(&rows[r]);
}

void api_fits_create(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_fit f;
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st = root ? spec_parse_fit(root, &app->limits, 0, &f, &err) : SPEC_MALFORMED;
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
    } else {
        api_fit_queue(req, root, &f, res);
    }
    if (root) spec_fit_free(&f);
    json_decref(root);
}

/* ---- read, list, cancel, delete ---------------------------------------------------- */

void api_fits_get(http_request *req, http_response *res)
{
    spec_errors err = {0};
    int with = 0;
    if (spec_parse_flag("residuals", http_query(req, "residuals"), &with, &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        return;
    }
    api_fit_reply(req, req->param[0], with, 200, 0, res);
}

void api_fits_list(http_request *req, http_response *res)
{
    int limit, count = 0, more = 0;
    long long before;
    store_fit rows[SPEC_PAGE_MAX];
    spec_filter f;
    store_filter sf;
    if (api_page_or_reply(req, &limit, &before, res)) return;
    if (api_tags_filter_or_reply(req, SPEC_FILTER_STATE, &f, &sf, res)) return;
    store *s = api_db(req);
    store_rc rc = store_fit_find(s, &sf, before, limit, rows, &count, &more);
    spec_filter_free(&f);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "fit", s);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < count; i++) {
        json_t *d = api_fit_document(&rows[i]);
        json_object_del(d, "spec"); /* lists stay small: GET the fit for its spec */
        json_object_del(d, "correlation");
        api_tags_add(req, STORE_T_FIT, rows[i].id, d);
        api_jobs_annotate(req, d, rows[i].id, rows[i].status);
        json_array_append_new(items, d);
        store_fit_free(&rows[i]);
    }
    api_page_reply(res, items, more && count, count ? rows[count - 1].seq : 0);
}

void api_fits_cancel(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    int now = 0;
    store *s = api_db(req);
    store_rc rc = store_fit_cancel(s, req->param[0], &now);
    if (rc == STORE_CONFLICT) {
        http_problem(res, 409, "the fit has ended: only queued or running fits can be cancelled",
                     NULL);
        return;
    }
    if (rc != STORE_OK && !jobs_cancel(app->jobs, req->param[0]) &&
        !api_jobs_cancel_kept(req, JOBS_FIT, req->param[0], rc)) {
        serve_store_error(app, res, rc, "fit", s);
        return;
    }
    if (!now && rc == STORE_OK) jobs_cancel(app->jobs, req->param[0]);
    log_event(&app->log, LOG_INFO, now ? "fit_state" : "fit_cancel_requested", "fit=%s%s",
              req->param[0], now ? " state=cancelled" : "");
    api_fit_reply(req, req->param[0], 0, 202, 0, res);
}

void api_fits_delete(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    jobs_cancel(app->jobs, req->param[0]);
    store_rc rc = store_fit_delete(api_db(req), req->param[0]);
    if (rc == STORE_OK)
        http_reply_body(res, 204, NULL, strdup(""), 0);
    else
        serve_store_error(app, res, rc, "fit", api_db(req));
}
