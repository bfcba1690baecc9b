/*
** api_jobs.c: the job queue as clients see it (see api_jobs.h).
**
** The queue is read from the database (store_queue_list: every table that
** holds jobs) and its estimates come from the pool (jobs_estimate: the
** running jobs' progress and the rates measured here). A job's place is
** where it is now: a fit queued later still goes before a queued training
** (workers take fits, then sweeps, then trainings), so places can move
** back as well as forward.
*/
#include "api_jobs.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#include <time.h>

#include "api.h"
#include "api_page.h"
#include "serve.h"

#define API_JOBS_SCAN    1000  /* rows read to place one queued job; beyond: null */
#define API_JOBS_LIST    10000 /* GET /v1/jobs pages through this many at most */
#define API_JOBS_RUNNING 64    /* --workers at most: the running rows */

/* RFC 3339 (UTC, milliseconds) of now + sec into buf[STORE_TIME_MAX]. */
static void api_jobs_time_in(double sec, char *buf)
{
    struct timeval tv;
    struct tm tm;
    gettimeofday(&tv, NULL);
    double at = (double)tv.tv_sec + 1e-6 * (double)tv.tv_usec + sec;
    time_t whole = (time_t)floor(at);
    gmtime_r(&whole, &tm);
    size_t n = strftime(buf, STORE_TIME_MAX, "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(buf + n, STORE_TIME_MAX - n, ".%03dZ", (int)((at - (double)whole) * 1000) % 1000);
}

/* Set queue_position, estimated_start and estimated_start_in_s on doc. */
static void api_jobs_place(json_t *doc, long position, double start_s)
{
    char at[STORE_TIME_MAX];
    int known = isfinite(start_s);
    if (known) api_jobs_time_in(start_s, at);
    json_object_set_new(doc, "queue_position", position > 0 ? json_integer(position) : json_null());
    json_object_set_new(doc, "estimated_start", known ? json_string(at) : json_null());
    json_object_set_new(doc, "estimated_start_in_s",
                        known ? json_real(round(start_s * 10) / 10) : json_null());
}

/* The queue's first max rows with their estimated starts into *items,
** *start (both to free: store_queue_free, free). -1 with the error in res
** (when res is not NULL). */
static int api_jobs_read(http_request *req, int max, store_queue_item **items, double **start,
                         int *n, int *more, http_response *res)
{
    serve_app *app = req->app;
    store *s = api_db(req);
    long long queued = 0;
    store_rc rc = store_queue_depth(s, &queued); /* no room for rows that are not there */
    if (rc == STORE_OK && queued + API_JOBS_RUNNING < max) max = (int)queued + API_JOBS_RUNNING;
    if (rc == STORE_OK) rc = store_queue_list(s, max, items, n, more);
    if (rc == STORE_OK && !(*start = calloc((size_t)(*n > 0 ? *n : 1), sizeof **start))) {
        store_queue_free(*items, *n);
        rc = STORE_ERROR;
    }
    if (rc != STORE_OK) {
        if (res) serve_store_error(app, res, rc, "job", s);
        return -1;
    }
    jobs_estimate(app->jobs, *items, *n, *start);
    return 0;
}

/* The list entry of items[i], placed at position (0: running). */
static json_t *api_jobs_entry(serve_app *app, const store_queue_item *it, long position,
                              double start_s)
{
    static const char *const paths[] = {"model",     "/v1/models/", "fit",
                                        "/v1/fits/", "sweep",       "/v1/sweeps/"};
    char href[STORE_ID_MAX + 16] = "";
    for (int k = 0; k < 6; k += 2)
        if (!strcmp(it->kind, paths[k])) snprintf(href, sizeof href, "%s%s", paths[k + 1], it->id);
    json_t *progress = it->progress ? json_loads(it->progress, 0, NULL) : NULL;
    json_t *doc = json_pack(
        "{s:s, s:s, s:o, s:s, s:o, s:s, s:o, s:I, s:s, s:b}", "kind", it->kind, "id", it->id,
        "name", it->name[0] ? json_string(it->name) : json_null(), "state", it->state, "progress",
        json_object_size(progress) ? json_incref(progress) : json_null(), "created_at",
        it->created_at, "started_at", it->started_at[0] ? json_string(it->started_at) : json_null(),
        "work", (json_int_t)it->work, "href", href, "cancel_requested",
        jobs_cancel_pending(app->jobs, it->id));
    json_decref(progress);
    if (doc) api_jobs_place(doc, position, position > 0 ? start_s : NAN);
    return doc;
}

void api_jobs_list(http_request *req, http_response *res)
{
    int limit = 0, n = 0, more = 0;
    long long after = 0; /* the cursor: rows already listed */
    store_queue_item *items = NULL;
    double *start = NULL;
    if (api_page_or_reply(req, &limit, &after, res)) return;
    if (after > API_JOBS_LIST) after = API_JOBS_LIST;
    if (api_jobs_read(req, (int)after + limit, &items, &start, &n, &more, res)) return;
    json_t *list = json_array();
    long position = 0;
    for (int i = 0; i < n; i++) {
        int queued = !strcmp(items[i].state, "queued");
        position += queued;
        if (i >= after)
            json_array_append_new(
                list, api_jobs_entry(req->app, &items[i], queued ? position : 0, start[i]));
    }
    api_page_reply(res, list, more, n);
    store_queue_free(items, n);
    free(start);
}

void api_jobs_annotate(http_request *req, json_t *doc, const char *id, const char *status)
{
    serve_app *app = req->app;
    long position = 0;
    double start_s = NAN;
    if (!doc) return;
    store_queue_item *items = NULL;
    double *start = NULL;
    int n = 0, more = 0;
    if (!strcmp(status, "queued") &&
        !api_jobs_read(req, API_JOBS_SCAN, &items, &start, &n, &more, NULL)) {
        long queued = 0;
        for (int i = 0; i < n && !position; i++) {
            queued += !strcmp(items[i].state, "queued");
            if (!strcmp(items[i].id, id)) {
                position = queued;
                start_s = start[i];
            }
        }
        store_queue_free(items, n);
        free(start);
    }
    api_jobs_place(doc, position, start_s);
    json_t *job = json_object_get(doc, "job");
    if (json_is_object(job) && jobs_cancel_pending(app->jobs, id))
        json_object_set_new(job, "cancel_requested", json_true());
}

int api_jobs_cancel_kept(http_request *req, jobs_kind kind, const char *id, store_rc rc)
{
    serve_app *app = req->app;
    store *s = api_db(req);
    if (rc != STORE_ERROR && rc != STORE_BUSY) return 0;
    if (rc == STORE_ERROR) guard_note(&app->guard, store_last_fault(s));
    if (!jobs_cancel_later(app->jobs, kind, id)) return 0;
    char q[300];
    log_event(&app->log, LOG_WARN, "job_cancel_kept", "id=%s message=%s", id,
              log_quote(q, sizeof q, store_errmsg(s)));
    return 1;
}
