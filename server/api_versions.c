/*
** api_versions.c: versions and aliases (see api_versions.h).
**
** The list's spec differences compare each version with the next older
** one; the oldest of a page reads its predecessor with one more lookup
** (name@v-1), so a page costs its rows plus one.
*/
#include "api_versions.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_models.h"
#include "api_page.h"
#include "serve.h"
#include "store.h"

#define API_VERSIONS_ALIASES_MAX 64

/* ---- spec differences ------------------------------------------------------------ */

/* Every leaf of v under path into flat (path -> value, borrowed refs). */
static void api_flatten(const json_t *v, const char *path, json_t *flat)
{
    char sub[256];
    if (json_is_object(v)) {
        const char *k;
        json_t *x;
        json_object_foreach((json_t *)v, k, x) {
            snprintf(sub, sizeof sub, "%s%s%s", path, *path ? "." : "", k);
            api_flatten(x, sub, flat);
        }
    } else if (json_is_array(v)) {
        size_t i;
        json_t *x;
        json_array_foreach(v, i, x) {
            snprintf(sub, sizeof sub, "%s[%zu]", path, i);
            api_flatten(x, sub, flat);
        }
    } else {
        json_object_set(flat, path, (json_t *)v);
    }
}

static json_t *api_diff_row(const char *field, json_t *from, json_t *to)
{
    return json_pack("{s:s, s:O, s:O}", "field", field, "from", from ? from : json_null(), "to",
                     to ? to : json_null());
}

json_t *api_versions_spec_diff(const json_t *a, const json_t *b)
{
    json_t *fa = json_object(), *fb = json_object(), *out = json_array();
    const char *k;
    json_t *x;
    if (a) api_flatten(a, "", fa);
    if (b) api_flatten(b, "", fb);
    json_object_foreach(fa, k, x) {
        json_t *y = json_object_get(fb, k);
        if (!y || !json_equal(x, y)) json_array_append_new(out, api_diff_row(k, x, y));
    }
    json_object_foreach(fb, k, x) {
        if (!json_object_get(fa, k)) json_array_append_new(out, api_diff_row(k, NULL, x));
    }
    json_decref(fa);
    json_decref(fb);
    return out;
}

/* ---- versions --------------------------------------------------------------------- */

/* The name of the route's model ({id}: any reference) into name; or -1
** with a 404 in res. */
static int api_versions_name_or_reply(http_request *req, char *name, http_response *res)
{
    store_model m;
    store *s = api_db(req);
    store_rc rc = store_model_get(s, req->param[0], 0, &m);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "model", s);
        return -1;
    }
    snprintf(name, STORE_NAME_MAX, "%s", m.name);
    store_model_free(&m);
    if (name[0]) return 0;
    http_problem(res, 409, "the model has no name, so no versions: name it when training", NULL);
    return -1;
}

void api_versions_create(http_request *req, http_response *res)
{
    spec_errors err = {0};
    char name[SPEC_NAME_MAX + 1];
    if (spec_parse_model_name(req->param[0], name, &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        return;
    }
    api_models_submit(req, name, res);
}

/* The spec of version v of name, parsed (NULL when there is none). */
static json_t *api_version_spec(http_request *req, const char *name, int v)
{
    char ref[SPEC_REF_MAX + 1];
    store_model m;
    snprintf(ref, sizeof ref, "%.64s@%d", name, v);
    if (v < 1 || store_model_get(api_db(req), ref, 0, &m) != STORE_OK) return NULL;
    json_t *spec = json_loads(m.spec_json, 0, NULL);
    store_model_free(&m);
    return spec;
}

/* One version's row of the list: version, id, status, created_at,
** metrics, aliases, and changes against the previous spec (prev; NULL
** for the first version, or when the one before was deleted: no changes
** listed). */
static json_t *api_version_item(http_request *req, const store_model *m, const json_t *spec,
                                const json_t *prev)
{
    json_t *doc = api_models_document(req, m);
    json_t *item =
        json_pack("{s:i, s:s, s:s, s:s, s:O, s:O, s:O, s:O, s:O, s:o}", "version", m->version, "id",
                  m->id, "status", m->status, "created_at", m->created_at, "metrics",
                  json_object_get(doc, "metrics"), "timings", json_object_get(doc, "timings"),
                  "aliases", json_object_get(doc, "aliases"), "tags", json_object_get(doc, "tags"),
                  "init_from", json_object_get(doc, "init_from"), "changes",
                  prev ? api_versions_spec_diff(prev, spec) : json_array());
    json_decref(doc);
    return item;
}

void api_versions_list(http_request *req, http_response *res)
{
    char name[STORE_NAME_MAX];
    int limit, count = 0, more = 0;
    long long before;
    store_model rows[SPEC_PAGE_MAX];
    if (api_page_or_reply(req, &limit, &before, res)) return;
    if (api_versions_name_or_reply(req, name, res)) return;
    store *s = api_db(req);
    store_rc rc = store_model_versions(s, name, (int)before, limit, rows, &count, &more);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "model", s);
        return;
    }
    json_t *items = json_array(), *specs[SPEC_PAGE_MAX + 1];
    for (int i = 0; i < count; i++) specs[i] = json_loads(rows[i].spec_json, 0, NULL);
    specs[count] = count ? api_version_spec(req, name, rows[count - 1].version - 1) : NULL;
    for (int i = 0; i < count; i++)
        json_array_append_new(items, api_version_item(req, &rows[i], specs[i], specs[i + 1]));
    for (int i = 0; i <= count; i++) json_decref(specs[i]);
    int last = count ? rows[count - 1].version : 0;
    for (int i = 0; i < count; i++) store_model_free(&rows[i]);
    json_t *doc =
        json_pack("{s:s, s:o, s:o}", "name", name, "items", items, "next_cursor", json_null());
    if (doc && more && count) {
        char cur[32];
        spec_format_cursor(last, cur, sizeof cur);
        json_object_set_new(doc, "next_cursor", json_string(cur));
    }
    http_reply_json(res, 200, doc);
}

/* ---- aliases ------------------------------------------------------------------------ */

static json_t *api_alias_doc(const char *name, const store_alias *a)
{
    return json_pack("{s:s, s:s, s:i, s:s, s:s}", "name", name, "alias", a->alias, "version",
                     a->version, "model_id", a->model_id, "set_at", a->set_at);
}

/* The route's {name} (param 0) and, with_alias, {alias} (param 1). */
static int api_alias_route_or_reply(http_request *req, char *name, char *alias, int with_alias,
                                    http_response *res)
{
    spec_errors err = {0};
    int bad = spec_parse_model_name(req->param[0], name, &err) != SPEC_OK;
    if (with_alias && spec_parse_alias(req->param[1], alias, &err) != SPEC_OK) bad = 1;
    if (bad) serve_spec_error(res, SPEC_INVALID, &err);
    return bad ? -1 : 0;
}

void api_aliases_list(http_request *req, http_response *res)
{
    char name[SPEC_NAME_MAX + 1], none[SPEC_NAME_MAX + 1];
    store_alias rows[API_VERSIONS_ALIASES_MAX];
    int n = 0;
    if (api_alias_route_or_reply(req, name, none, 0, res)) return;
    store *s = api_db(req);
    store_rc rc = store_alias_list(s, name, NULL, rows, API_VERSIONS_ALIASES_MAX, &n);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "alias", s);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(items, api_alias_doc(name, &rows[i]));
    http_reply_json(res, 200, json_pack("{s:s, s:o}", "name", name, "items", items));
}

/* Reply with alias of name (status on success). */
static void api_alias_reply(http_request *req, const char *name, const char *alias, int status,
                            http_response *res)
{
    store_alias a;
    int n = 0;
    store *s = api_db(req);
    store_rc rc = store_alias_list(s, name, alias, &a, 1, &n);
    if (rc == STORE_OK && n == 0) rc = STORE_NOT_FOUND;
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "alias", s);
        return;
    }
    http_reply_json(res, status, api_alias_doc(name, &a));
}

void api_aliases_get(http_request *req, http_response *res)
{
    char name[SPEC_NAME_MAX + 1], alias[SPEC_NAME_MAX + 1];
    if (api_alias_route_or_reply(req, name, alias, 1, res)) return;
    api_alias_reply(req, name, alias, 200, res);
}

/* {"version": N} of a PUT into *v; or -1 with a 422 naming version. */
static int api_alias_version_or_reply(http_request *req, int *v, http_response *res)
{
    spec_errors err = {0};
    json_t *root = spec_load(req->body, req->body_len, &err);
    if (!root) {
        serve_spec_error(res, SPEC_MALFORMED, &err);
        return -1;
    }
    const json_t *jv = json_object_get(root, "version");
    double d = json_number_value(jv);
    int bad = !json_is_object(root) || json_object_size(root) != 1 || !json_is_number(jv) ||
              d != (double)(int)d || d < 1;
    json_decref(root);
    if (bad) {
        spec_errors_add(&err, "version", "the body must be {\"version\": N}, N a version number");
        serve_spec_error(res, SPEC_INVALID, &err);
        return -1;
    }
    *v = (int)d;
    return 0;
}

void api_aliases_put(http_request *req, http_response *res)
{
    char name[SPEC_NAME_MAX + 1], alias[SPEC_NAME_MAX + 1], ref[SPEC_REF_MAX + 1], id[STORE_ID_MAX];
    int v;
    if (api_alias_route_or_reply(req, name, alias, 1, res)) return;
    if (api_alias_version_or_reply(req, &v, res)) return;
    store *s = api_db(req);
    snprintf(ref, sizeof ref, "%.64s@%d", name, v);
    store_rc rc = store_model_resolve(s, ref, id);
    if (rc == STORE_NOT_FOUND) {
        spec_errors err = {0};
        spec_errors_add(&err, "version", "version: %s has no version %d", name, v);
        serve_spec_error(res, SPEC_INVALID, &err);
        return;
    }
    if (rc == STORE_OK) rc = store_alias_set(s, name, alias, id);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "alias", s);
        return;
    }
    api_alias_reply(req, name, alias, 200, res);
}

void api_aliases_delete(http_request *req, http_response *res)
{
    char name[SPEC_NAME_MAX + 1], alias[SPEC_NAME_MAX + 1];
    if (api_alias_route_or_reply(req, name, alias, 1, res)) return;
    store *s = api_db(req);
    store_rc rc = store_alias_delete(s, name, alias);
    if (rc != STORE_OK)
        serve_store_error(req->app, res, rc, "alias", s);
    else
        http_reply_body(res, 204, NULL, strdup(""), 0);
}
