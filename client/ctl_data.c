/*
** ctl_data.c: dataset and fit (see ctl_data.h).
**
** An upload sends a CSV file as it is (Content-Type text/csv, the name and
** the noise levels in the query, as the API documents), or a JSON file as
** the body with --name and --sigma written into it. The client checks only
** the form of its flags; the server's spec.c judges the data and names the
** field. A fit's wait polls GET /v1/fits/ID as `wait` polls a model.
*/
#include "ctl_data.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_render.h"
#include "ctl_spec.h"

#define CTL_DATA_MAX_FILE (512L << 20) /* larger than any --max-body worth sending */

/* ---- reading a file ------------------------------------------------------------ */

/* The whole of path ("-": standard input) into a new *buf (*len bytes,
** NUL-terminated). 0, or -1 after writing why to err. */
static int ctl_data_read(const char *path, char **buf, size_t *len, char *err, size_t errlen)
{
    FILE *f = strcmp(path, "-") ? fopen(path, "rb") : stdin;
    size_t cap = 1 << 16, n = 0;
    char *b = f ? malloc(cap) : NULL;
    if (!f) {
        snprintf(err, errlen, "cannot open '%s': %s", path, strerror(errno));
        return -1;
    }
    while (b) {
        n += fread(b + n, 1, cap - 1 - n, f);
        if (n < cap - 1 || cap > (size_t)CTL_DATA_MAX_FILE) break;
        char *grown = realloc(b, cap * 2);
        if (!grown) free(b);
        b = grown;
        cap *= 2;
    }
    int bad = !b || ferror(f) || !feof(f);
    if (f != stdin) fclose(f);
    if (bad) {
        free(b);
        snprintf(err, errlen, "cannot read '%s'%s", path, b ? "" : ": out of memory");
        return -1;
    }
    b[n] = '\0';
    *buf = b;
    *len = n;
    return 0;
}

/* ---- dataset ------------------------------------------------------------------- */

/* --sigma "x=0.001,theta=0.002" as {"x": 0.001, "theta": 0.002}; NULL after
** writing to err when a piece is not NAME=NUMBER. */
static json_t *ctl_data_sigma(const char *text, char *err, size_t errlen)
{
    json_t *sigma = json_object();
    const char *p = text;
    while (sigma && *p) {
        const char *eq = strchr(p, '='), *end = strchr(p, ',');
        if (!end) end = p + strlen(p);
        char *stop = NULL;
        double v = eq && eq < end ? strtod(eq + 1, &stop) : 0;
        if (!eq || eq >= end || eq == p || stop != end || eq + 1 == end) {
            snprintf(err, errlen, "--sigma: '%.*s' is not NAME=NUMBER (e.g. x=0.001,theta=0.002)",
                     (int)(end - p), p);
            json_decref(sigma);
            return NULL;
        }
        char name[32];
        snprintf(name, sizeof name, "%.*s", (int)(eq - p), p);
        json_object_set_new(sigma, name, json_real(v));
        p = *end ? end + 1 : end;
    }
    return sigma;
}

/* Append "&key=escaped(value)" (the first one with '?') to path. */
static int ctl_data_query(ctl *c, char *path, size_t len, const char *key, const char *value)
{
    char *esc = ctl_http_escape(&c->http, value);
    size_t used = strlen(path);
    int w =
        esc ? snprintf(path + used, len - used, "%s%s=%s", strchr(path, '?') ? "&" : "?", key, esc)
            : -1;
    curl_free(esc);
    if (w < 0 || (size_t)w >= len - used) return ctl_cmd_usage_error(c, "the request is too long");
    return CTL_OK;
}

/* The query of a CSV upload: ?name=N&sigma.x=...&sigma.theta=... */
static int ctl_data_csv_query(ctl *c, const char *name, const json_t *sigma, char *path, size_t len)
{
    const char *key;
    json_t *v;
    int rc = name ? ctl_data_query(c, path, len, "name", name) : CTL_OK;
    json_object_foreach((json_t *)sigma, key, v) {
        char k[64], num[32];
        snprintf(k, sizeof k, "sigma.%s", key);
        snprintf(num, sizeof num, "%.17g", json_number_value(v));
        if (!rc) rc = ctl_data_query(c, path, len, k, num);
    }
    return rc;
}

/* POST the upload and print the dataset's summary. */
static int ctl_data_post(ctl *c, const char *path, const char *ctype, const char *data, size_t len)
{
    ctl_response res;
    json_t *doc = NULL;
    int rc = ctl_cmd_call_raw(c, "POST", path, ctype, data, len, &res);
    if (rc) return rc;
    if (c->json)
        ctl_render_raw(stdout, res.body, res.len);
    else if (!(rc = ctl_cmd_doc(c, &res, &doc)))
        ctl_render_dataset(stdout, doc);
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

/* A JSON file: the body, with --name and --sigma written into it. */
static int ctl_data_upload_json(ctl *c, const char *file, const char *name, json_t *sigma)
{
    char err[512];
    json_t *body = ctl_spec_load(file, err, sizeof err);
    if (!body) return ctl_cmd_usage_error(c, "%s", err);
    if (name) json_object_set_new(body, "name", json_string(name));
    if (sigma) json_object_set(body, "sigma", sigma);
    char *text = json_dumps(body, JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(body);
    if (!text) return CTL_EFAIL;
    int rc = ctl_data_post(c, "/v1/datasets", "application/json", text, strlen(text));
    free(text);
    return rc;
}

static int ctl_data_upload(ctl *c, const ctl_args *a)
{
    char err[512], path[2048] = "/v1/datasets";
    const char *file = a->pos[1], *name = ctl_args_get(a, "name"), *sg = ctl_args_get(a, "sigma");
    if (a->npos != 2) return ctl_cmd_usage_error(c, "dataset upload takes one file (CSV or JSON)");
    json_t *sigma = sg ? ctl_data_sigma(sg, err, sizeof err) : NULL;
    if (sg && !sigma) return ctl_cmd_usage_error(c, "%s", err);
    size_t n = strlen(file), len = 0;
    char *data = NULL;
    int rc;
    if (n > 5 && !strcmp(file + n - 5, ".json")) {
        rc = ctl_data_upload_json(c, file, name, sigma);
    } else if (ctl_data_read(file, &data, &len, err, sizeof err)) {
        rc = ctl_cmd_usage_error(c, "%s", err);
    } else if (!(rc = ctl_data_csv_query(c, name, sigma, path, sizeof path))) {
        rc = ctl_data_post(c, path, "text/csv", data, len);
    }
    free(data);
    json_decref(sigma);
    return rc;
}

static int ctl_data_list(ctl *c, const ctl_args *a)
{
    char err[256];
    long long limit = 20;
    if (a->npos != 1) return ctl_cmd_usage_error(c, "dataset list takes no arguments");
    if (ctl_args_int(a, "limit", &limit, err, sizeof err) || limit < 1)
        return ctl_cmd_usage_error(c, "%s", limit < 1 ? "--limit must be at least 1" : err);
    if (ctl_args_get(a, "all")) limit = 0;
    return ctl_cmd_list_of(c, "/v1/datasets", "", limit, ctl_render_dataset_list);
}

static int ctl_data_get(ctl *c, const ctl_args *a)
{
    char path[512];
    ctl_response res;
    json_t *doc = NULL;
    if (a->npos != 2) return ctl_cmd_usage_error(c, "dataset get takes one id");
    int rc =
        ctl_cmd_path(c, path, sizeof path, "/v1/datasets/", a->pos[1], c->csv ? "?format=csv" : "");
    if (rc || (rc = ctl_cmd_call(c, "GET", path, NULL, &res))) return rc;
    if (c->csv || c->json)
        ctl_render_raw(stdout, res.body, res.len);
    else if (!(rc = ctl_cmd_doc(c, &res, &doc)))
        ctl_render_dataset(stdout, doc);
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

/* The server's 409 speaks of ?cascade=true; say what that is here. */
static int ctl_data_delete(ctl *c, const ctl_args *a)
{
    char path[512];
    ctl_response res;
    int cascade = ctl_args_get(a, "cascade") != NULL;
    if (a->npos != 2) return ctl_cmd_usage_error(c, "dataset delete takes one id");
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/datasets/", a->pos[1],
                          cascade ? "?cascade=true" : "");
    if (rc || (rc = ctl_cmd_send(c, "DELETE", path, NULL, NULL, 0, &res))) return rc;
    if (res.status < 200 || res.status >= 300) rc = ctl_cmd_report(c, &res);
    if (rc && res.status == 409)
        fputs("  (pendulumctl: --cascade deletes those fits too)\n", stderr);
    ctl_response_free(&res);
    if (!rc) printf(c->json ? "{\"deleted\":[\"%s\"]}\n" : "deleted %s\n", a->pos[1]);
    return rc;
}

static int ctl_data_dataset_run(ctl *c, const ctl_args *a)
{
    const char *what = a->npos ? a->pos[0] : "";
    if (!strcmp(what, "upload")) return ctl_data_upload(c, a);
    if (!strcmp(what, "list")) return ctl_data_list(c, a);
    if (!strcmp(what, "get")) return ctl_data_get(c, a);
    if (!strcmp(what, "delete")) return ctl_data_delete(c, a);
    return ctl_cmd_usage_error(c, "dataset what? upload FILE, list, get ID, delete ID");
}

static const ctl_flag ctl_data_dataset_flags[] = {
    {"name", CTL_STR, NULL, "NAME", "upload: the dataset's name"},
    {"sigma", CTL_STR, NULL, "C=S,...", "upload: noise level per column, e.g. x=0.001,theta=0.002"},
    {"csv", CTL_BOOL, NULL, "", "get: the samples as CSV (the form upload takes)"},
    {"cascade", CTL_BOOL, NULL, "", "delete: also the fits that use it"},
    {"limit", CTL_INT, NULL, "N", "list: at most N (20)"},
    {"all", CTL_BOOL, NULL, "", "list: every one, page after page"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_data_dataset = {
    "dataset",
    "upload FILE.csv|FILE.json | list | get ID | delete ID",
    "measured runs: upload a sensor log, list, show (or export as CSV), delete",
    ctl_data_dataset_flags,
    NULL,
    ctl_data_dataset_run};

/* ---- fit ----------------------------------------------------------------------- */

/* Print a fit document on stdout as JSON (the server's numbers as they came). */
static void ctl_data_fit_print(const json_t *doc)
{
    json_dumpf(doc, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
    fputc('\n', stdout);
}

/* One progress line on stderr when the fit's status changes, and at most
** one every CTL_LINE_SECONDS while its iterations move. */
static void ctl_data_fit_progress(ctl *c, const char *id, const json_t *doc, const json_t *last)
{
    const json_t *p = json_object_get(doc, "progress"), *q = json_object_get(last, "progress");
    char st[64], it[64], cost[64];
    int changed = !last || !ctl_cmd_same(doc, last, "status");
    if (!ctl_cmd_line_due(c, changed, !ctl_cmd_same(p, q, "iteration"))) return;
    fprintf(stderr, "fit=%s status=%s iteration=%s cost=%s\n", id,
            ctl_render_value(json_object_get(doc, "status"), st, sizeof st),
            ctl_render_value(json_object_get(p, "iteration"), it, sizeof it),
            ctl_render_value(json_object_get(p, "cost"), cost, sizeof cost));
}

static const ctl_job ctl_data_fit_job = {"/v1/fits/", "fit", ctl_data_fit_progress};

/* Follow fit id to its end (or timeout seconds, 0: never); the final
** document on stdout, exit 1 unless it succeeded. */
int ctl_data_fit_follow(ctl *c, const char *id, double interval, double timeout)
{
    json_t *last = NULL;
    int rc = ctl_cmd_follow(c, &ctl_data_fit_job, id, interval, timeout, &last);
    if (!rc) {
        ctl_data_fit_print(last);
        rc = ctl_cmd_job_outcome(c, "fit", id, last);
    }
    json_decref(last);
    return rc;
}

/* GET a fit and print its document. */
int ctl_data_fit_get(ctl *c, const char *id)
{
    char path[512];
    json_t *doc = NULL;
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/fits/", id, "");
    if (!rc && !(rc = ctl_cmd_fetch(c, path, &doc))) ctl_data_fit_print(doc);
    json_decref(doc);
    return rc;
}

/* POST a fit request from file; then its 202 document, or with --wait its end. */
static int ctl_data_fit_create(ctl *c, const char *file, int wait, double interval, double timeout)
{
    char err[512];
    ctl_response res;
    json_t *body = ctl_spec_load(file, err, sizeof err), *doc = NULL;
    if (!body) return ctl_cmd_usage_error(c, "%s", err);
    int rc = ctl_cmd_call(c, "POST", "/v1/fits", body, &res);
    json_decref(body);
    if (rc) return rc;
    if (!wait) {
        ctl_render_raw(stdout, res.body, res.len);
    } else if (!(rc = ctl_cmd_doc(c, &res, &doc))) {
        const char *id = json_string_value(json_object_get(doc, "id"));
        rc = id ? ctl_data_fit_follow(c, id, interval, timeout) : CTL_EFAIL;
    }
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

static int ctl_data_fit_run(ctl *c, const ctl_args *a)
{
    double interval, timeout;
    const char *what = a->npos ? a->pos[0] : NULL;
    int rc = ctl_cmd_wait_opts(c, a, &interval, &timeout);
    if (rc) return rc;
    if (what && (!strcmp(what, "get") || !strcmp(what, "wait"))) {
        if (a->npos != 2) return ctl_cmd_usage_error(c, "fit %s takes one fit id", what);
        return !strcmp(what, "get") ? ctl_data_fit_get(c, a->pos[1])
                                    : ctl_data_fit_follow(c, a->pos[1], interval, timeout);
    }
    if (a->npos != 1)
        return ctl_cmd_usage_error(c, "fit what? a fit request file (or - for stdin), get ID, "
                                      "wait ID");
    return ctl_data_fit_create(c, what, ctl_args_get(a, "wait") != NULL, interval, timeout);
}

static const ctl_flag ctl_data_fit_flags[] = {
    {"wait", CTL_BOOL, NULL, "", "then follow the fit as 'fit wait' does"},
    {"interval", CTL_REAL, NULL, "S", "waiting: seconds between polls (0.5)"},
    {"timeout", CTL_REAL, NULL, "S", "waiting: give up (exit 1) after S seconds"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_data_fit = {
    "fit",
    "SPEC.json|- [--wait] | get ID | wait ID",
    "parameter fits (least squares or PINN): queue one (the body of POST /v1/fits), show, follow",
    ctl_data_fit_flags,
    NULL,
    ctl_data_fit_run};
