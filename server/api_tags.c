/*
** api_tags.c: tags, notes and list filters (see api_tags.h).
**
** Tags and notes live in their rows' own columns (migration 0007) and are
** read with one small query per document, so the resource modules only
** call api_tags_add on what they already built. A PATCH validates in
** spec_parse_meta, writes both fields in one UPDATE and answers with the
** resource's GET document, so that a client sees the whole row as stored.
*/
#include "api_tags.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_datasets.h"
#include "api_fits.h"
#include "api_models.h"
#include "api_simulations.h"
#include "api_sweeps.h"
#include "serve.h"

void api_tags_add(http_request *req, store_table t, const char *id, json_t *doc)
{
    store_meta m;
    json_t *tags = NULL, *notes = NULL;
    if (!doc) return;
    if (store_meta_get(api_db(req), t, id, &m) == STORE_OK) {
        tags = json_loads(m.tags, 0, NULL);
        notes = m.notes ? json_string(m.notes) : NULL;
        store_meta_free(&m);
    }
    json_object_set_new(doc, "tags", json_is_array(tags) ? tags : json_array());
    if (tags && !json_is_array(tags)) json_decref(tags);
    json_object_set_new(doc, "notes", notes ? notes : json_null());
}

/* The ?tag= values (at most SPEC_TAGS_MAX + 1: one more is refused). */
#define API_TAGS_QUERY_MAX (SPEC_TAGS_MAX + 1)

int api_tags_filter_or_reply(http_request *req, int allowed, spec_filter *f, store_filter *sf,
                             http_response *res)
{
    spec_errors err = {0};
    const char *tags[API_TAGS_QUERY_MAX];
    int n = http_query_all(req, "tag", tags, API_TAGS_QUERY_MAX);
    if (n > API_TAGS_QUERY_MAX) n = API_TAGS_QUERY_MAX;
    spec_status st = spec_parse_filter(
        tags, n, http_query(req, "status"), http_query(req, "name_prefix"),
        http_query(req, "created_after"), http_query(req, "created_before"), allowed, f, &err);
    if (st != SPEC_OK) {
        spec_filter_free(f);
        serve_spec_error(res, st, &err);
        return -1;
    }
    *sf = (store_filter){f->tags,
                         f->created_after[0] ? f->created_after : NULL,
                         f->created_before[0] ? f->created_before : NULL,
                         f->name_prefix[0] ? f->name_prefix : NULL,
                         f->status,
                         f->status_code};
    return 0;
}

/* PATCH row id of table t with the body, then reply as get does. what
** names the resource in errors. */
static void api_tags_patch(http_request *req, store_table t, const char *id, const char *what,
                           http_handler get, http_response *res)
{
    spec_errors err = {0};
    spec_meta m;
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st = root ? spec_parse_meta(root, &m, &err) : SPEC_MALFORMED;
    json_decref(root);
    if (st != SPEC_OK) {
        if (root) spec_meta_free(&m);
        serve_spec_error(res, st, &err);
        return;
    }
    store *s = api_db(req);
    store_rc rc = store_meta_set(s, t, id, m.tags, m.set_notes, m.notes);
    spec_meta_free(&m);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, what, s);
        return;
    }
    get(req, res);
}

void api_simulations_patch(http_request *req, http_response *res)
{
    api_tags_patch(req, STORE_T_SIM, req->param[0], "simulation", api_simulations_get, res);
}

void api_models_patch(http_request *req, http_response *res)
{
    char id[STORE_ID_MAX];
    store *s = api_db(req);
    store_rc rc = store_model_resolve(s, req->param[0], id);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "model", s);
        return;
    }
    snprintf(req->param[0], sizeof req->param[0], "%s", id); /* the GET shows this version */
    api_tags_patch(req, STORE_T_MODEL, id, "model", api_models_get, res);
}

void api_datasets_patch(http_request *req, http_response *res)
{
    api_tags_patch(req, STORE_T_DATASET, req->param[0], "dataset", api_datasets_get, res);
}

void api_fits_patch(http_request *req, http_response *res)
{
    api_tags_patch(req, STORE_T_FIT, req->param[0], "fit", api_fits_get, res);
}

void api_sweeps_patch(http_request *req, http_response *res)
{
    api_tags_patch(req, STORE_T_SWEEP, req->param[0], "sweep", api_sweeps_get, res);
}
