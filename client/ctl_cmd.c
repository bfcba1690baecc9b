/*
** ctl_cmd.c: shared requests and the list and delete subcommands (see
** ctl_cmd.h).
*/
#include "ctl_cmd.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ctl_render.h"

#define CTL_PAGE_MAX 100 /* the server's largest page */

const ctl_flag ctl_cmd_global_flags[] = {
    {"server", CTL_STR, NULL, "URL", "daemon URL (PENDULUMD_URL, http://127.0.0.1:8080)"},
    {"token", CTL_STR, NULL, "TOKEN", "bearer token (PENDULUMD_TOKEN)"},
    {"json", CTL_BOOL, NULL, "", "print the server's JSON documents as they are"},
    {"help", CTL_BOOL, NULL, "", "this help"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

int ctl_cmd_usage_error(const ctl *c, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "pendulumctl %s: ", c->cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\nRun 'pendulumctl %s --help' for its options.\n", c->cmd);
    return CTL_EUSAGE;
}

int ctl_cmd_send(ctl *c, const char *method, const char *path, const char *ctype, const void *data,
                 size_t len, ctl_response *res)
{
    char err[CURL_ERROR_SIZE + 512];
    if (!ctl_http_request(&c->http, method, path, ctype, data, len, res, err, sizeof err))
        return CTL_OK;
    fprintf(stderr, "pendulumctl: cannot reach the server: %s\n", err);
    return CTL_ECONN;
}

int ctl_cmd_report(const ctl *c, const ctl_response *res)
{
    ctl_render_problem(stderr, res->status, res->body, res->len);
    if (c->json && ctl_response_is_json(res)) ctl_render_raw(stdout, res->body, res->len);
    return CTL_EFAIL;
}

int ctl_cmd_call_raw(ctl *c, const char *method, const char *path, const char *ctype,
                     const void *data, size_t len, ctl_response *res)
{
    int rc = ctl_cmd_send(c, method, path, ctype, data, len, res);
    if (rc) return rc;
    if (res->status >= 200 && res->status < 300) return CTL_OK;
    rc = ctl_cmd_report(c, res);
    ctl_response_free(res);
    return rc;
}

int ctl_cmd_call(ctl *c, const char *method, const char *path, const json_t *body,
                 ctl_response *res)
{
    char *text = body ? json_dumps(body, JSON_COMPACT) : NULL;
    if (body && !text) {
        fprintf(stderr, "pendulumctl: out of memory\n");
        return CTL_EFAIL;
    }
    int rc =
        ctl_cmd_call_raw(c, method, path, "application/json", text, text ? strlen(text) : 0, res);
    free(text);
    return rc;
}

int ctl_cmd_doc(const ctl *c, const ctl_response *res, json_t **doc)
{
    json_error_t je;
    *doc = json_loadb(res->body, res->len, 0, &je);
    if (*doc) return CTL_OK;
    fprintf(stderr, "pendulumctl %s: the server's answer is not JSON: %s\n", c->cmd, je.text);
    return CTL_EFAIL;
}

int ctl_cmd_path(ctl *c, char *buf, size_t len, const char *prefix, const char *id,
                 const char *suffix)
{
    char *e = ctl_http_escape(&c->http, id);
    int n = e ? snprintf(buf, len, "%s%s%s", prefix, e, suffix) : -1;
    curl_free(e);
    if (n >= 0 && (size_t)n < len) return CTL_OK;
    return ctl_cmd_usage_error(c, "id too long: '%.40s...'", id);
}

int ctl_cmd_is_simulation(const char *id) { return !strncmp(id, "sim_", 4); }

int ctl_cmd_print(ctl *c, ctl_response *res, void (*render)(FILE *, const json_t *))
{
    json_t *doc = NULL;
    int rc = CTL_OK;
    if (c->json || c->csv)
        ctl_render_raw(stdout, res->body, res->len);
    else if (!(rc = ctl_cmd_doc(c, res, &doc)))
        render(stdout, doc);
    json_decref(doc);
    ctl_response_free(res);
    return rc;
}

int ctl_cmd_show(ctl *c, const char *path, void (*render)(FILE *, const json_t *))
{
    ctl_response res;
    int rc = ctl_cmd_call(c, "GET", path, NULL, &res);
    return rc ? rc : ctl_cmd_print(c, &res, render);
}

int ctl_cmd_job_outcome(const ctl *c, const char *kind, const char *id, const json_t *doc)
{
    const char *status = json_string_value(json_object_get(doc, "status"));
    const char *error = json_string_value(json_object_get(doc, "error"));
    if (status && !strcmp(status, "succeeded")) return CTL_OK;
    fprintf(stderr, "pendulumctl %s: %s %s %s%s%s\n", c->cmd, kind, id,
            status && !strcmp(status, "failed") ? "failed" : "was cancelled", error ? ": " : "",
            error ? error : "");
    return CTL_EFAIL;
}

/* ---- waiting on jobs -------------------------------------------------------- */

#define CTL_BUSY_RETRIES 60 /* 503s in a row before a fetch gives up (~1 s apart) */

void ctl_cmd_sleep(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    while (nanosleep(&ts, &ts)) {
    }
}

double ctl_cmd_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int ctl_cmd_fetch(ctl *c, const char *path, json_t **doc)
{
    for (int tries = 0;; tries++) {
        ctl_response res;
        int rc = ctl_cmd_send(c, "GET", path, NULL, NULL, 0, &res);
        if (rc) return rc;
        if (res.status == 503 && tries < CTL_BUSY_RETRIES) {
            ctl_response_free(&res);
            ctl_cmd_sleep(1.0);
            continue;
        }
        rc = res.status >= 200 && res.status < 300 ? ctl_cmd_doc(c, &res, doc)
                                                   : ctl_cmd_report(c, &res);
        ctl_response_free(&res);
        return rc;
    }
}

int ctl_cmd_job_done(const char *status)
{
    return !strcmp(status, "succeeded") || !strcmp(status, "failed") ||
           !strcmp(status, "cancelled");
}

int ctl_cmd_follow(ctl *c, const ctl_job *job, const char *id, double interval, double timeout,
                   json_t **last)
{
    char path[512];
    json_t *doc = NULL;
    double t0 = ctl_cmd_now();
    int rc = ctl_cmd_path(c, path, sizeof path, job->prefix, id, "");
    *last = NULL;
    while (!rc && !(rc = ctl_cmd_fetch(c, path, &doc))) {
        const char *status = json_string_value(json_object_get(doc, "status"));
        if (!status) status = "?";
        job->progress(c, id, doc, *last);
        json_decref(*last);
        *last = doc;
        doc = NULL;
        if (ctl_cmd_job_done(status)) break;
        if (timeout > 0 && ctl_cmd_now() - t0 >= timeout) {
            fprintf(stderr, "pendulumctl %s: gave up after %gs; %s %s is still %s\n", c->cmd,
                    timeout, job->kind, id, status);
            rc = CTL_EFAIL;
            break;
        }
        ctl_cmd_sleep(interval);
    }
    return rc;
}

int ctl_cmd_wait_opts(ctl *c, const ctl_args *a, double *interval, double *timeout)
{
    char err[256];
    *interval = 0.5;
    *timeout = 0;
    if (ctl_args_real(a, "interval", interval, err, sizeof err) ||
        ctl_args_real(a, "timeout", timeout, err, sizeof err))
        return ctl_cmd_usage_error(c, "%s", err);
    if (*interval < 0.01 || *interval > 3600)
        return ctl_cmd_usage_error(c, "--interval: 0.01 to 3600");
    if (*timeout < 0) return ctl_cmd_usage_error(c, "--timeout must not be negative");
    return CTL_OK;
}

/* ---- list ------------------------------------------------------------------- */

int ctl_cmd_collect(ctl *c, const char *base, const char *filter, long long want, json_t *items)
{
    char path[1024];
    json_t *doc = NULL;
    const char *cursor = NULL;
    int rc = CTL_OK;
    for (;;) {
        long long left = want ? want - (long long)json_array_size(items) : CTL_PAGE_MAX;
        char head[512];
        if (left <= 0) break;
        snprintf(head, sizeof head, "%s?limit=%lld%s%s", base,
                 left < CTL_PAGE_MAX ? left : CTL_PAGE_MAX, filter, cursor ? "&cursor=" : "");
        /* the cursor is opaque: escape it like an id */
        if ((rc = ctl_cmd_path(c, path, sizeof path, head, cursor ? cursor : "", ""))) break;
        ctl_response res;
        json_t *page = NULL;
        if ((rc = ctl_cmd_call(c, "GET", path, NULL, &res))) break;
        rc = ctl_cmd_doc(c, &res, &page);
        ctl_response_free(&res);
        if (rc) break;
        json_array_extend(items, json_object_get(page, "items"));
        json_decref(doc);
        doc = page; /* keeps cursor alive until the next page replaces it */
        cursor = json_string_value(json_object_get(page, "next_cursor"));
        if (!cursor) break;
    }
    json_decref(doc);
    return rc;
}

int ctl_cmd_list_of(ctl *c, const char *base, const char *filter, long long limit,
                    void (*render)(FILE *, const json_t *))
{
    json_t *items = json_array();
    int rc = ctl_cmd_collect(c, base, filter, limit, items);
    if (!rc && c->json) {
        json_t *out = json_pack("{s:O}", "items", items);
        json_dumpf(out, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
        fputc('\n', stdout);
        json_decref(out);
    } else if (!rc) {
        render(stdout, items);
    }
    json_decref(items);
    return rc;
}

/* "&key=escaped(value)" appended to buf (used bytes *at); -1 when it does
** not fit. */
static int ctl_cmd_query(ctl *c, char *buf, size_t len, size_t *at, const char *key,
                         const char *value)
{
    char *e = ctl_http_escape(&c->http, value);
    int n = e ? snprintf(buf + *at, len - *at, "&%s=%s", key, e) : -1;
    curl_free(e);
    if (n < 0 || (size_t)n >= len - *at) return -1;
    *at += (size_t)n;
    return 0;
}

const ctl_flag ctl_cmd_filter_flags[] = {
    {"tag", CTL_STR, NULL, "TAG", "only those carrying TAG (repeat: every one)"},
    {"status", CTL_STR, NULL, "STATUS",
     "only this status: queued, running, succeeded, failed, cancelled (simulations: the solver's, "
     "success, step_limit, ...)"},
    {"name-prefix", CTL_STR, NULL, "P", "only names starting with P"},
    {"created-after", CTL_STR, NULL, "TIME", "created after TIME (RFC 3339, or a date)"},
    {"created-before", CTL_STR, NULL, "TIME", "created before TIME"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

int ctl_cmd_filters(ctl *c, const ctl_args *a, int which, char *buf, size_t len)
{
    static const struct {
        const char *flag, *key;
        int bit;
    } one[] = {{"status", "status", CTL_FILTER_STATUS},
               {"name-prefix", "name_prefix", CTL_FILTER_NAME},
               {"created-after", "created_after", CTL_FILTER_TIME},
               {"created-before", "created_before", CTL_FILTER_TIME}};
    const char *tags[CTL_MAX_SET];
    size_t at = 0;
    int bad = 0, n = (which & CTL_FILTER_TAG) ? ctl_args_all(a, "tag", tags, CTL_MAX_SET) : 0;
    buf[0] = '\0';
    for (int i = 0; i < n && !bad; i++) bad = ctl_cmd_query(c, buf, len, &at, "tag", tags[i]);
    for (size_t k = 0; k < sizeof one / sizeof one[0] && !bad; k++) {
        const char *v = (which & one[k].bit) ? ctl_args_get(a, one[k].flag) : NULL;
        if (v) bad = ctl_cmd_query(c, buf, len, &at, one[k].key, v);
    }
    return bad ? ctl_cmd_usage_error(c, "the filters are too long") : CTL_OK;
}

int ctl_cmd_limit(ctl *c, const ctl_args *a, long long *limit)
{
    char err[256];
    *limit = 20;
    if (ctl_args_int(a, "limit", limit, err, sizeof err) || *limit < 1)
        return ctl_cmd_usage_error(c, "%s", *limit < 1 ? "--limit must be at least 1" : err);
    if (ctl_args_get(a, "all")) *limit = 0;
    return CTL_OK;
}

int ctl_cmd_line_due(ctl *c, int changed, int moved)
{
    double now = ctl_cmd_now();
    if (!changed && !(moved && now - c->line_at >= CTL_LINE_SECONDS)) return 0;
    c->line_at = now;
    return 1;
}

int ctl_cmd_same(const json_t *a, const json_t *b, const char *key)
{
    const json_t *x = json_object_get(a, key), *y = json_object_get(b, key);
    return (!x && !y) || json_equal(x, y);
}

static int ctl_cmd_list_run(ctl *c, const ctl_args *a)
{
    char sfilter[2048], mfilter[2048];
    long long limit;
    const char *kind = a->npos ? a->pos[0] : "all";
    int sims = !strcmp(kind, "all") || !strcmp(kind, "simulations");
    int models = !strcmp(kind, "all") || !strcmp(kind, "models");
    if (a->npos > 1 || (!sims && !models))
        return ctl_cmd_usage_error(c, "list what? simulations, models (default: both)");
    if (ctl_cmd_limit(c, a, &limit)) return CTL_EUSAGE;
    /* both lists: --status and --name-prefix are the models' (a job state, a name) */
    int sim_filters = models ? CTL_FILTER_TAG | CTL_FILTER_TIME : CTL_FILTER_ALL;
    if (ctl_cmd_filters(c, a, sim_filters, sfilter, sizeof sfilter) ||
        ctl_cmd_filters(c, a, CTL_FILTER_ALL, mfilter, sizeof mfilter))
        return CTL_EUSAGE;
    json_t *s = json_array(), *m = json_array();
    int rc = sims ? ctl_cmd_collect(c, "/v1/simulations", sfilter, limit, s) : CTL_OK;
    if (!rc && models) rc = ctl_cmd_collect(c, "/v1/models", mfilter, limit, m);
    if (!rc && c->json) {
        json_t *out = sims && models ? json_pack("{s:O, s:O}", "simulations", s, "models", m)
                                     : json_pack("{s:O}", "items", sims ? s : m);
        json_dumpf(out, stdout, JSON_COMPACT);
        fputc('\n', stdout);
        json_decref(out);
    } else if (!rc) {
        if (sims && models) puts("simulations:");
        if (sims) ctl_render_sim_list(stdout, s);
        if (sims && models) puts("\nmodels:");
        if (models) ctl_render_model_list(stdout, m);
    }
    json_decref(s);
    json_decref(m);
    return rc;
}

static const ctl_flag ctl_cmd_list_flags[] = {
    {"limit", CTL_INT, NULL, "N", "at most N of each (20)"},
    {"all", CTL_BOOL, NULL, "", "every one, page after page"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_cmd_list = {"list",
                                  "[simulations|models]",
                                  "newest first, as tables (of both: --status and --name-prefix "
                                  "filter the models)",
                                  ctl_cmd_list_flags,
                                  ctl_cmd_filter_flags,
                                  ctl_cmd_list_run};

/* ---- delete ----------------------------------------------------------------- */

/* DELETE one simulation or model. The server's 409 for a simulation that
** still has models speaks of ?cascade=true; say what that is here. */
static int ctl_cmd_delete_one(ctl *c, const char *id, int cascade)
{
    char path[512];
    ctl_response res;
    int sim = ctl_cmd_is_simulation(id);
    int rc = ctl_cmd_path(c, path, sizeof path, sim ? "/v1/simulations/" : "/v1/models/", id,
                          sim && cascade ? "?cascade=true" : "");
    if (rc || (rc = ctl_cmd_send(c, "DELETE", path, NULL, NULL, 0, &res))) return rc;
    if (res.status < 200 || res.status >= 300) rc = ctl_cmd_report(c, &res);
    if (rc && sim && res.status == 409)
        fputs("  (pendulumctl: --cascade deletes them too)\n", stderr);
    ctl_response_free(&res);
    return rc;
}

static int ctl_cmd_delete_run(ctl *c, const ctl_args *a)
{
    int cascade = ctl_args_get(a, "cascade") != NULL, rc = CTL_OK;
    if (!a->npos) return ctl_cmd_usage_error(c, "give the ids to delete");
    json_t *done = json_array();
    for (int i = 0; i < a->npos && !rc; i++) {
        if ((rc = ctl_cmd_delete_one(c, a->pos[i], cascade))) break;
        json_array_append_new(done, json_string(a->pos[i]));
        if (!c->json) printf("deleted %s\n", a->pos[i]);
    }
    if (c->json) {
        json_t *out = json_pack("{s:O}", "deleted", done);
        json_dumpf(out, stdout, JSON_COMPACT);
        fputc('\n', stdout);
        json_decref(out);
    }
    json_decref(done);
    return rc;
}

static const ctl_flag ctl_cmd_delete_flags[] = {
    {"cascade", CTL_BOOL, NULL, "", "with a simulation, also the models trained on it"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_cmd_delete = {"delete",
                                    "ID...",
                                    "delete simulations and models (a model's job is cancelled)",
                                    ctl_cmd_delete_flags,
                                    NULL,
                                    ctl_cmd_delete_run};

/* ---- health ----------------------------------------------------------------- */

/* Exit 0 when the daemon answers 200: a probe for HEALTHCHECK lines and
** scripts that wait for a daemon to come up (no token needed). */
static int ctl_cmd_health_run(ctl *c, const ctl_args *a)
{
    ctl_response res;
    if (a->npos) return ctl_cmd_usage_error(c, "no arguments expected");
    int rc = ctl_cmd_call(c, "GET", ctl_args_get(a, "ready") ? "/readyz" : "/healthz", NULL, &res);
    if (rc) return rc;
    if (c->json)
        ctl_render_raw(stdout, res.body, res.len);
    else
        printf("ok\n");
    ctl_response_free(&res);
    return CTL_OK;
}

static const ctl_flag ctl_cmd_health_flags[] = {
    {"ready", CTL_BOOL, NULL, "",
     "readiness instead: database reachable, schema current, not "
     "draining"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_cmd_health = {
    "health",          "", "is the daemon up? (exit 0 if so)", ctl_cmd_health_flags, NULL,
    ctl_cmd_health_run};
