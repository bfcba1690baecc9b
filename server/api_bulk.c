/*
** api_bulk.c: bulk deletes by filter (see api_bulk.h).
**
** The rows are found first (their ids, newest first, through the list's
** own filter statement: store_find_refs), then each goes through the
** resource's single DELETE handler with its id in the path parameter, so
** there is one set of delete rules however many rows go. The handler's
** reply says what happened: 204 deleted, anything else refused with its
** status and detail (a 409 for a simulation that models still use). A dry
** run asks the store what uses each row instead of deleting it.
*/
#include "api_bulk.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_datasets.h"
#include "api_fits.h"
#include "api_models.h"
#include "api_simulations.h"
#include "api_sweeps.h"
#include "api_tags.h"
#include "serve.h"

/* One kind of row a bulk delete walks. */
typedef struct api_bulk_kind {
    store_table table;
    int filters;      /* SPEC_FILTER_*: the list's own */
    http_handler del; /* the single DELETE, of req->param[0] */
    /* A dry run's question: the rows that use row id and so refuse its
    ** delete without ?cascade=true (store_sim_models' contract); NULL
    ** when nothing does. users names them ("model"). */
    store_rc (*used_by)(store *s, const char *id, char (*ids)[STORE_ID_MAX], int max, int *count);
    const char *users;
} api_bulk_kind;

/* What would refuse the delete of row id (what of kind k) into why, ""
** when nothing would. */
static store_rc api_bulk_blocked(store *s, const api_bulk_kind *k, const char *what, const char *id,
                                 char *why, size_t size)
{
    char ids[1][STORE_ID_MAX];
    int n = 0;
    store_rc rc = k->used_by(s, id, ids, 1, &n);
    why[0] = '\0';
    if (rc == STORE_OK && n)
        snprintf(why, size,
                 "%s %s (and any others) uses %s %s; delete those %ss first or pass "
                 "?cascade=true",
                 k->users, ids[0], what, id, k->users);
    return rc;
}

/* The ids of up to API_BULK_MAX rows that sf keeps into *out (malloc'd:
** free it), *n of them, *more when others matched too. */
static store_rc api_bulk_find(store *s, store_table t, const store_filter *sf, store_row_ref **out,
                              int *n, int *more)
{
    store_row_ref *refs = malloc(API_BULK_MAX * sizeof *refs);
    long long before = 0;
    store_rc rc = refs ? STORE_OK : STORE_ERROR;
    *n = *more = 0;
    while (rc == STORE_OK) {
        int count = 0, page_more = 0, want = API_BULK_MAX - *n;
        if (want > SPEC_PAGE_MAX) want = SPEC_PAGE_MAX;
        rc = store_find_refs(s, t, sf, before, want, refs + *n, &count, &page_more);
        if (rc != STORE_OK) break;
        *n += count;
        if (!page_more || !count) break;
        before = refs[*n - 1].seq;
        if (*n == API_BULK_MAX) { /* full: say whether any are left */
            *more = 1;
            break;
        }
    }
    if (rc != STORE_OK) {
        free(refs);
        refs = NULL;
        *n = 0;
    }
    *out = refs;
    return rc;
}

/* {"id", "status", "detail"} of a refused row. */
static json_t *api_bulk_refusal(const char *id, int status, const char *detail)
{
    return json_pack("{s:s, s:i, s:s}", "id", id, "status", status, "detail", detail);
}

/* Delete row id through the kind's handler: appended to deleted or to
** refused (with the handler's status and detail). */
static void api_bulk_delete_one(http_request *req, const api_bulk_kind *k, const char *id,
                                json_t *deleted, json_t *refused)
{
    http_response one = {0};
    snprintf(req->param[0], sizeof req->param[0], "%s", id);
    k->del(req, &one);
    if (one.status == 204) {
        json_array_append_new(deleted, json_string(id));
    } else {
        json_t *doc = one.body ? json_loadb(one.body, one.len, 0, NULL) : NULL;
        const char *detail = json_string_value(json_object_get(doc, "detail"));
        json_array_append_new(refused,
                              api_bulk_refusal(id, one.status, detail ? detail : "not deleted"));
        json_decref(doc);
    }
    free(one.body);
}

/* What a dry run says of row id: it would go, or what would refuse it. */
static store_rc api_bulk_try_one(http_request *req, const api_bulk_kind *k, const char *what,
                                 const char *id, int cascade, json_t *deleted, json_t *refused)
{
    char why[2 * STORE_ID_MAX + 128] = "";
    store_rc rc = STORE_OK;
    if (k->used_by && !cascade) rc = api_bulk_blocked(api_db(req), k, what, id, why, sizeof why);
    if (rc != STORE_OK) return rc;
    if (why[0])
        json_array_append_new(refused, api_bulk_refusal(id, 409, why));
    else
        json_array_append_new(deleted, json_string(id));
    return STORE_OK;
}

/* ?dry_run and ?cascade into *dry and *cascade, and the list's filters
** (at least one) into *f and *sf; or -1 with a 422 in res. */
static int api_bulk_parse_or_reply(http_request *req, const api_bulk_kind *k, int *dry,
                                   int *cascade, spec_filter *f, store_filter *sf,
                                   http_response *res)
{
    spec_errors err = {0};
    spec_status st = spec_parse_flag("dry_run", http_query(req, "dry_run"), dry, &err);
    if (st == SPEC_OK) st = spec_parse_flag("cascade", http_query(req, "cascade"), cascade, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return -1;
    }
    if (api_tags_filter_or_reply(req, k->filters, f, sf, res)) return -1;
    if ((st = spec_check_bulk_filter(f, &err)) == SPEC_OK) return 0;
    spec_filter_free(f);
    serve_spec_error(res, st, &err);
    return -1;
}

static void api_bulk_delete(http_request *req, const api_bulk_kind *k, const char *what,
                            http_response *res)
{
    int dry, cascade, n, more;
    spec_filter f;
    store_filter sf;
    store_row_ref *refs;
    if (api_bulk_parse_or_reply(req, k, &dry, &cascade, &f, &sf, res)) return;
    store *s = api_db(req);
    store_rc rc = api_bulk_find(s, k->table, &sf, &refs, &n, &more);
    spec_filter_free(&f);
    json_t *deleted = json_array(), *refused = json_array();
    for (int i = 0; rc == STORE_OK && i < n; i++) {
        if (dry)
            rc = api_bulk_try_one(req, k, what, refs[i].id, cascade, deleted, refused);
        else
            api_bulk_delete_one(req, k, refs[i].id, deleted, refused);
    }
    free(refs);
    if (rc != STORE_OK) {
        json_decref(deleted);
        json_decref(refused);
        serve_store_error(req->app, res, rc, what, api_db(req));
        return;
    }
    http_reply_json(res, 200,
                    json_pack("{s:b, s:i, s:I, s:o, s:I, s:o, s:b}", "dry_run", dry, "matched", n,
                              "deleted_count", (json_int_t)json_array_size(deleted), "deleted",
                              deleted, "refused_count", (json_int_t)json_array_size(refused),
                              "refused", refused, "more", more));
}

void api_simulations_delete_many(http_request *req, http_response *res)
{
    static const api_bulk_kind k = {STORE_T_SIM, SPEC_FILTER_SIM_STATUS | SPEC_FILTER_NAME,
                                    api_simulations_delete, store_sim_models, "model"};
    api_bulk_delete(req, &k, "simulation", res);
}

void api_models_delete_many(http_request *req, http_response *res)
{
    static const api_bulk_kind k = {STORE_T_MODEL, SPEC_FILTER_STATE | SPEC_FILTER_NAME,
                                    api_models_delete, NULL, NULL};
    api_bulk_delete(req, &k, "model", res);
}

void api_datasets_delete_many(http_request *req, http_response *res)
{
    static const api_bulk_kind k = {STORE_T_DATASET, SPEC_FILTER_NAME, api_datasets_delete,
                                    store_dataset_fits, "fit"};
    api_bulk_delete(req, &k, "dataset", res);
}

void api_fits_delete_many(http_request *req, http_response *res)
{
    static const api_bulk_kind k = {STORE_T_FIT, SPEC_FILTER_STATE, api_fits_delete, NULL, NULL};
    api_bulk_delete(req, &k, "fit", res);
}

void api_sweeps_delete_many(http_request *req, http_response *res)
{
    static const api_bulk_kind k = {STORE_T_SWEEP, SPEC_FILTER_STATE, api_sweeps_delete, NULL,
                                    NULL};
    api_bulk_delete(req, &k, "sweep", res);
}
