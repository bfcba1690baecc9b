/*
** api_meta.c: health, readiness, metrics and the OpenAPI document (see
** api_meta.h).
*/
#include "api_meta.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "cache.h"
#include "embed.h"
#include "jobs.h"
#include "serve.h"

void api_meta_healthz(http_request *req, http_response *res)
{
    (void)req;
    http_reply_json(res, 200, json_pack("{s:s}", "status", "ok"));
}

/* 1 when ready, else 0 with why[size] filled. */
static int api_meta_why_not(http_request *req, char *why, size_t size)
{
    serve_app *app = req->app;
    if (atomic_load(&app->draining)) {
        snprintf(why, size, "the daemon is shutting down");
        return 0;
    }
    store *s = api_db(req);
    if (store_ping(s)) {
        snprintf(why, size, "the database is not reachable or its schema is not current");
        return 0;
    }
    return guard_ready(&app->guard, s, why, size);
}

int api_meta_ready(http_request *req)
{
    char why[320];
    return api_meta_why_not(req, why, sizeof why);
}

void api_meta_readyz(http_request *req, http_response *res)
{
    char why[320];
    if (!api_meta_why_not(req, why, sizeof why)) {
        http_problem(res, 503, why, NULL);
        http_set_header(res, "Retry-After", "5");
        return;
    }
    http_reply_json(
        res, 200,
        json_pack("{s:s, s:i}", "status", "ready", "schema_version", store_latest_version()));
}

/* Gauges read from the database at scrape time. */
static int api_meta_store_gauges(http_request *req, FILE *f)
{
    serve_app *app = req->app;
    int64_t sims = 0, models = 0;
    store *s = api_db(req);
    int rc = store_count(s, "simulations", &sims) != STORE_OK ||
             store_count(s, "models", &models) != STORE_OK;
    if (!rc) rc = jobs_write_metrics(app->jobs, s, f);
    rc |= metrics_write_sample(f, "pendulumd_simulations", "gauge", "Stored simulations.", "",
                               (double)sims);
    rc |= metrics_write_sample(f, "pendulumd_models", "gauge", "Models in the registry.", "",
                               (double)models);
    rc |= guard_write_metrics(&app->guard, f);
    rc |= metrics_write_sample(f, "pendulumd_models_cached", "gauge",
                               "Models loaded in memory for predictions.", "",
                               (double)cache_size(app->cache));
    return rc ? -1 : 0;
}

void api_meta_metrics(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f) {
        http_problem(res, 500, "out of memory", NULL);
        return;
    }
    int bad = metrics_write(app->metrics, f);
    bad |= api_meta_store_gauges(req, f);
    if (fclose(f) || bad) {
        free(buf);
        http_problem(res, 500, "cannot collect the metrics", NULL);
        return;
    }
    http_reply_body(res, 200, "text/plain; version=0.0.4; charset=utf-8", buf, len);
}

void api_meta_whoami(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    http_reply_json(res, 200,
                    json_pack("{s:s, s:b}", "scope", http_scope_name(req->scope), "auth",
                              app->cfg.token_file != NULL));
}

void api_meta_openapi(http_request *req, http_response *res)
{
    const embed_file *f = embed_find("server/openapi.json");
    (void)req;
    char *copy = f ? malloc(f->len + 1) : NULL;
    if (!copy) {
        http_problem(res, f ? 500 : 404, f ? "out of memory" : "no OpenAPI document in this build",
                     NULL);
        return;
    }
    memcpy(copy, f->data, f->len + 1);
    http_reply_body(res, 200, "application/json", copy, f->len);
}
