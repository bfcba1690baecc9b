/*
** api_datasets.c: the /v1/datasets handlers (see api_datasets.h).
**
** A dataset's document is rendered from its stored row: a summary (id,
** name, n_points, columns, sigma, t_span, missing samples per column)
** and, unless ?fields=summary, the samples themselves with null for a
** missing one. ?format=csv (or Accept: text/csv) gives the CSV form that
** POST accepts, so a download uploads again unchanged.
*/
#include "api_datasets.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "api.h"
#include "api_tags.h"
#include "api_page.h"
#include "fits.h"
#include "jobs.h"
#include "jtext.h"
#include "render.h"
#include "serve.h"

/* ---- documents ------------------------------------------------------------- */

static json_t *api_ds_columns(const store_dataset *r)
{
    json_t *a = json_array();
    for (int c = 0; c < PENDULUM_DIM; c++)
        if (r->has[c]) json_array_append_new(a, json_string(pendulum_state_names[c]));
    return a;
}

/* The summary, and with the arrays (r has them) t, y and missing counts. */
static json_t *api_ds_document(const store_dataset *r, int with_arrays)
{
    json_t *sigma = json_loads(r->sigma_json, 0, NULL);
    json_t *doc = json_pack("{s:s, s:o, s:s, s:I, s:o, s:o, s:o}", "id", r->id, "name",
                            r->name[0] ? json_string(r->name) : json_null(), "created_at",
                            r->created_at, "n_points", (json_int_t)r->n, "columns",
                            api_ds_columns(r), "sigma", sigma ? sigma : json_object(), "notes",
                            r->notes ? json_string(r->notes) : json_null());
    if (!doc || !with_arrays || !r->t) return doc;
    json_t *y = json_object(), *missing = json_object();
    for (int c = 0; c < PENDULUM_DIM; c++) {
        size_t nan = 0;
        if (!r->has[c]) continue;
        json_object_set_new(y, pendulum_state_names[c], render_array(r->y[c], r->n, &nan));
        json_object_set_new(missing, pendulum_state_names[c], json_integer((json_int_t)nan));
    }
    json_object_set_new(doc, "t_span",
                        json_pack("[f, f]", r->n ? r->t[0] : 0.0, r->n ? r->t[r->n - 1] : 0.0));
    json_object_set_new(doc, "missing", missing);
    json_object_set_new(doc, "t", render_array(r->t, r->n, NULL));
    json_object_set_new(doc, "y", y);
    return doc;
}

/* One CSV cell (render.h: shortest round-trip text), empty when missing. */
static int api_ds_cell(FILE *f, double v, int first)
{
    if (!first && fputc(',', f) == EOF) return -1;
    return render_csv_cell(f, v, "");
}

static int api_ds_write_csv(const store_dataset *r, FILE *f)
{
    int bad = fputc('t', f) == EOF;
    for (int c = 0; c < PENDULUM_DIM; c++)
        if (r->has[c]) bad |= fprintf(f, ",%s", pendulum_state_names[c]) < 0;
    bad |= fputc('\n', f) == EOF;
    for (size_t k = 0; k < r->n && !bad; k++) {
        bad |= api_ds_cell(f, r->t[k], 1);
        for (int c = 0; c < PENDULUM_DIM; c++)
            if (r->has[c]) bad |= api_ds_cell(f, r->y[c][k], 0);
        bad |= fputc('\n', f) == EOF;
    }
    return bad ? -1 : 0;
}

static void api_ds_reply_csv(const store_dataset *r, http_response *res)
{
    char *buf = NULL, disp[256];
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    int bad = !f || api_ds_write_csv(r, f);
    if (f && fclose(f)) bad = 1;
    if (bad) {
        free(buf);
        http_problem(res, 500, "cannot render the CSV", NULL);
        return;
    }
    snprintf(disp, sizeof disp, "attachment; filename=\"%s.csv\"", r->id);
    http_reply_body(res, 200, "text/csv; charset=utf-8", buf, len);
    http_set_header(res, "Content-Disposition", disp);
}

/* Reply with stored dataset id in view (Location when status is 201). */
/* The document with its tags and notes. */
static json_t *api_ds_tagged(http_request *req, const store_dataset *r, int with_arrays)
{
    json_t *doc = api_ds_document(r, with_arrays);
    api_tags_add(req, STORE_T_DATASET, r->id, doc);
    return doc;
}

static void api_ds_reply(http_request *req, const char *id, spec_view view, int status,
                         http_response *res)
{
    store_dataset r;
    store *s = api_db(req);
    store_rc rc = store_dataset_get(s, id, view != SPEC_VIEW_SUMMARY, &r);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "dataset", s);
        return;
    }
    if (view == SPEC_VIEW_CSV)
        api_ds_reply_csv(&r, res);
    else
        http_reply_json(res, status, api_ds_tagged(req, &r, view == SPEC_VIEW_FULL));
    if (status == 201 && res->status == 201) {
        char loc[256];
        snprintf(loc, sizeof loc, "/v1/datasets/%s", r.id);
        http_set_header(res, "Location", loc);
    }
    store_dataset_free(&r);
}

/* ---- create ------------------------------------------------------------------ */

int api_dataset_store_or_reply(http_request *req, const spec_dataset *d, char *id,
                               http_response *res)
{
    store_dataset r;
    memset(&r, 0, sizeof r);
    snprintf(r.name, sizeof r.name, "%s", d->name);
    r.notes = d->notes;
    r.sigma_json = jtext_dumps(fits_sigma_json(d->sigma), NULL);
    r.n = d->n;
    r.t = d->t;
    for (int c = 0; c < PENDULUM_DIM; c++) r.has[c] = d->y[c] != NULL, r.y[c] = d->y[c];
    store *s = api_db(req);
    store_rc rc = r.sigma_json ? store_dataset_insert(s, &r) : STORE_ERROR;
    free(r.sigma_json);
    if (rc == STORE_OK) {
        snprintf(id, STORE_ID_MAX, "%s", r.id);
        return 0;
    }
    serve_store_error(req->app, res, rc, "dataset", s);
    return -1;
}

static int api_ds_is_csv(const char *ct)
{
    return ct && !strncasecmp(ct, "text/csv", 8) && (!ct[8] || ct[8] == ';' || ct[8] == ' ');
}

/* The body as a dataset (JSON or CSV by Content-Type); or -1 with res
** filled (400, 415, 422). */
static int api_ds_parse_or_reply(http_request *req, spec_dataset *d, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    const char *ct = http_header(req, "Content-Type");
    spec_status st;
    memset(d, 0, sizeof *d);
    if (api_ds_is_csv(ct)) {
        const char *sigma[PENDULUM_DIM];
        char key[32];
        for (int c = 0; c < PENDULUM_DIM; c++) {
            snprintf(key, sizeof key, "sigma.%s", pendulum_state_names[c]);
            sigma[c] = http_query(req, key);
        }
        st = spec_parse_dataset_csv(req->body, req->body_len, http_query(req, "name"), sigma,
                                    &app->limits, d, &err);
    } else if (ct && !strncasecmp(ct, "application/json", 16)) {
        json_t *root = spec_load(req->body, req->body_len, &err);
        st = root ? spec_parse_dataset(root, &app->limits, d, &err) : SPEC_MALFORMED;
        json_decref(root);
    } else {
        http_problem(res, 415,
                     "the body must be sent as Content-Type: application/json or text/csv", NULL);
        return -1;
    }
    if (st == SPEC_OK) return 0;
    spec_dataset_free(d);
    serve_spec_error(res, st, &err);
    return -1;
}

void api_datasets_create(http_request *req, http_response *res)
{
    spec_dataset d;
    char id[STORE_ID_MAX];
    if (api_ds_parse_or_reply(req, &d, res)) return;
    if (!api_dataset_store_or_reply(req, &d, id, res))
        api_ds_reply(req, id, SPEC_VIEW_SUMMARY, 201, res);
    spec_dataset_free(&d);
}

/* ---- read, list, delete --------------------------------------------------------- */

void api_datasets_get(http_request *req, http_response *res)
{
    spec_errors err = {0};
    spec_view view;
    spec_status st = spec_parse_sim_view(http_query(req, "format"), http_query(req, "fields"),
                                         http_header(req, "Accept"), &view, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    api_ds_reply(req, req->param[0], view, 200, res);
}

void api_datasets_list(http_request *req, http_response *res)
{
    int limit, count = 0, more = 0;
    long long before;
    store_dataset rows[SPEC_PAGE_MAX];
    spec_filter f;
    store_filter sf;
    if (api_page_or_reply(req, &limit, &before, res)) return;
    if (api_tags_filter_or_reply(req, SPEC_FILTER_NAME, &f, &sf, res)) return;
    store *s = api_db(req);
    store_rc rc = store_dataset_find(s, &sf, before, limit, rows, &count, &more);
    spec_filter_free(&f);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "dataset", s);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < count; i++) {
        json_array_append_new(items, api_ds_tagged(req, &rows[i], 0));
        store_dataset_free(&rows[i]);
    }
    api_page_reply(res, items, more && count, count ? rows[count - 1].seq : 0);
}

/* Stop every fit that uses dataset id (a cascading delete). */
static void api_ds_forget_fits(http_request *req, store *s, const char *id)
{
    serve_app *app = req->app;
    char ids[64][STORE_ID_MAX];
    int n = 0;
    if (store_dataset_fits(s, id, ids, 64, &n) != STORE_OK) return;
    for (int i = 0; i < n; i++) jobs_cancel(app->jobs, ids[i]);
}

void api_datasets_delete(http_request *req, http_response *res)
{
    static const api_owner datasets = {"dataset", "fits", api_ds_forget_fits, store_dataset_delete};
    api_delete_owner(req, &datasets, res);
}
