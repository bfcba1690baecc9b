/*
** serve.c: `pendulumd serve` (see serve.h).
**
** Start-up order: configuration (flags over environment over defaults),
** database and migrations, the request connection pool, the training
** workers, then the HTTP server: by the time the port answers, everything
** behind it works. Shutdown runs the other way round. Signals are blocked
** in every thread and taken synchronously by the main thread with
** sigwait, so no handler runs in signal context.
*/
#include "serve.h"

#include <errno.h>
#include <limits.h>
#include <malloc.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cblas.h>

#include "api.h"
#include "api_bulk.h"
#include "api_dashboard.h"
#include "api_datasets.h"
#include "api_fits.h"
#include "api_jobs.h"
#include "api_meta.h"
#include "api_models.h"
#include "api_oip.h"
#include "api_presets.h"
#include "api_compare.h"
#include "api_tags.h"
#include "api_versions.h"
#include "api_simulations.h"
#include "api_sweeps.h"
#include "cache.h"
#include "http.h"
#include "jobs.h"

#define SERVE_DRAIN_S       30   /* longest wait for in-flight requests at shutdown */
#define SERVE_CACHE_MODELS  32   /* loaded models kept for predictions */
#define SERVE_FD_RESERVE    256  /* descriptors kept for SQLite, the loops and the log */
#define SERVE_MAX_TOKENS    64   /* lines of --api-token-file */
#define SERVE_FAULT_RETRY_S "5"  /* Retry-After of a 503 for a disk that failed a write */
#define SERVE_QUEUE_RETRY_S "30" /* Retry-After of a 429: training jobs take minutes */

static const http_route serve_routes[] = {
    {"GET", "/healthz", api_meta_healthz, HTTP_OPEN},
    {"GET", "/readyz", api_meta_readyz, HTTP_OPEN},
    {"GET", "/metrics", api_meta_metrics, HTTP_OPEN},
    {"GET", "/openapi.json", api_meta_openapi, HTTP_OPEN},
    {"GET", "/v1/whoami", api_meta_whoami, 0},
    {"GET", "/v1/presets", api_presets_list, 0},
    {"GET", "/", api_dashboard_index, HTTP_OPEN},
    {"GET", "/dashboard/{file}", api_dashboard_file, HTTP_OPEN},
    {"POST", "/v1/simulations", api_simulations_create, HTTP_JSON_BODY},
    {"GET", "/v1/simulations", api_simulations_list, 0},
    {"DELETE", "/v1/simulations", api_simulations_delete_many, 0},     /* by filter: api_bulk.h */
    {"GET", "/v1/simulations/{id}", api_simulations_get, HTTP_SHARED}, /* stored: immutable */
    {"DELETE", "/v1/simulations/{id}", api_simulations_delete, 0},
    {"GET", "/v1/simulations/{id}/events", api_simulations_events, 0},
    {"POST", "/v1/models", api_models_create, HTTP_JSON_BODY},
    {"GET", "/v1/models", api_models_list, 0},
    {"DELETE", "/v1/models", api_models_delete_many, 0},
    {"POST", "/v1/models/import", api_models_import, HTTP_BINARY_BODY},
    {"GET", "/v1/models/{id}", api_models_get, 0},
    {"DELETE", "/v1/models/{id}", api_models_delete, 0},
    {"GET", "/v1/models/{id}/history", api_models_history, 0},
    {"POST", "/v1/models/{id}/cancel", api_models_cancel, 0},
    {"POST", "/v1/models/{id}/predict", api_models_predict, HTTP_JSON_BODY | HTTP_COMPUTES},
    {"GET", "/v1/models/{id}/compare", api_models_compare, 0},
    {"GET", "/v1/models/{id}/export", api_models_export, 0},
    {"PATCH", "/v1/models/{id}", api_models_patch, HTTP_JSON_BODY},
    {"POST", "/v1/models/{id}/versions", api_versions_create, HTTP_JSON_BODY},
    {"GET", "/v1/models/{id}/versions", api_versions_list, 0},
    {"GET", "/v1/models/{id}/aliases", api_aliases_list, 0},
    {"GET", "/v1/models/{id}/aliases/{alias}", api_aliases_get, 0},
    {"PUT", "/v1/models/{id}/aliases/{alias}", api_aliases_put, HTTP_JSON_BODY},
    {"DELETE", "/v1/models/{id}/aliases/{alias}", api_aliases_delete, 0},
    {"POST", "/v1/comparisons", api_comparisons_create, HTTP_JSON_BODY | HTTP_COMPUTES},
    {"PATCH", "/v1/simulations/{id}", api_simulations_patch, HTTP_JSON_BODY},
    {"PATCH", "/v1/datasets/{id}", api_datasets_patch, HTTP_JSON_BODY},
    {"PATCH", "/v1/fits/{id}", api_fits_patch, HTTP_JSON_BODY},
    {"PATCH", "/v1/sweeps/{id}", api_sweeps_patch, HTTP_JSON_BODY},
    {"POST", "/v1/datasets", api_datasets_create, 0}, /* JSON or CSV: the handler checks */
    {"GET", "/v1/datasets", api_datasets_list, 0},
    {"DELETE", "/v1/datasets", api_datasets_delete_many, 0},
    {"GET", "/v1/datasets/{id}", api_datasets_get, 0},
    {"DELETE", "/v1/datasets/{id}", api_datasets_delete, 0},
    {"POST", "/v1/fits", api_fits_create, HTTP_JSON_BODY},
    {"GET", "/v1/fits", api_fits_list, 0},
    {"DELETE", "/v1/fits", api_fits_delete_many, 0},
    {"GET", "/v1/fits/{id}", api_fits_get, 0},
    {"DELETE", "/v1/fits/{id}", api_fits_delete, 0},
    {"POST", "/v1/fits/{id}/cancel", api_fits_cancel, 0},
    {"POST", "/v1/sweeps", api_sweeps_create, HTTP_JSON_BODY},
    {"GET", "/v1/sweeps", api_sweeps_list, 0},
    {"DELETE", "/v1/sweeps", api_sweeps_delete_many, 0},
    {"GET", "/v1/sweeps/{id}", api_sweeps_get, 0},
    {"DELETE", "/v1/sweeps/{id}", api_sweeps_delete, 0},
    {"POST", "/v1/sweeps/{id}/cancel", api_sweeps_cancel, 0},
    {"GET", "/v1/sweeps/{id}/runs/{i}", api_sweeps_run, 0},
    {"GET", "/v1/jobs", api_jobs_list, 0},
    {"GET", "/v2", api_oip_server, HTTP_OPEN},
    {"GET", "/v2/health/live", api_oip_live, HTTP_OPEN},
    {"GET", "/v2/health/ready", api_oip_ready, HTTP_OPEN},
    {"GET", "/v2/models/{name}", api_oip_model, 0},
    {"GET", "/v2/models/{name}/ready", api_oip_model_ready, 0},
    {"POST", "/v2/models/{name}/infer", api_oip_infer, HTTP_JSON_BODY | HTTP_COMPUTES},
    {"GET", "/v2/models/{name}/versions/{version}", api_oip_model, 0},
    {"GET", "/v2/models/{name}/versions/{version}/ready", api_oip_model_ready, 0},
    {"POST", "/v2/models/{name}/versions/{version}/infer", api_oip_infer,
     HTTP_JSON_BODY | HTTP_COMPUTES},
};
#define SERVE_NROUTES ((int)(sizeof serve_routes / sizeof serve_routes[0]))

/* ---- shared replies ------------------------------------------------------- */

static void serve_disk_fault(serve_app *app, http_response *res, const char *what, const store *s);

void serve_store_error(serve_app *app, http_response *res, store_rc rc, const char *what,
                       const store *s)
{
    char detail[160], q[300];
    switch (rc) {
    case STORE_NOT_FOUND:
        snprintf(detail, sizeof detail, "no such %s", what);
        http_problem(res, 404, detail, NULL);
        return;
    case STORE_CONFLICT:
        snprintf(detail, sizeof detail, "the %s conflicts with the current state", what);
        http_problem(res, 409, detail, NULL);
        return;
    case STORE_BUSY:
        log_event(&app->log, LOG_WARN, "db_busy", "what=%s", what);
        http_problem(res, 503, "the database is busy; retry shortly", NULL);
        http_set_header(res, "Retry-After", "1");
        return;
    default:
        log_event(&app->log, LOG_ERROR, "db_error", "what=%s message=%s", what,
                  log_quote(q, sizeof q, s ? store_errmsg(s) : "?"));
        if (s && store_last_fault(s) != STORE_FAULT_NONE) {
            serve_disk_fault(app, res, what, s);
            return;
        }
        http_problem(res, 500, "internal database error (logged)", NULL);
    }
}

/* The disk under the database failed a write: 507 when full, 503 (try
** again) on an I/O error or a file removed or replaced; /readyz says not
** ready until a write works again (guard.h). */
static void serve_disk_fault(serve_app *app, http_response *res, const char *what, const store *s)
{
    char detail[512];
    store_fault f = store_last_fault(s);
    guard_note(&app->guard, f);
    if (f == STORE_FAULT_FULL) {
        snprintf(detail, sizeof detail,
                 "the disk holding the database is full: the %s was not stored (%.200s); "
                 "free space and retry",
                 what, store_errmsg(s));
        http_problem(res, 507, detail, NULL);
        return;
    }
    snprintf(detail, sizeof detail,
             "the database cannot be written (%.200s): the %s was not stored; retry later",
             store_errmsg(s), what);
    http_problem(res, 503, detail, NULL);
    http_set_header(res, "Retry-After", SERVE_FAULT_RETRY_S);
}

int serve_queue_full_or_reply(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    long long n = 0;
    if (app->cfg.max_queued_jobs <= 0 || store_queue_depth(api_db(req), &n) != STORE_OK ||
        n < app->cfg.max_queued_jobs)
        return 0;
    char detail[240];
    snprintf(detail, sizeof detail,
             "%lld jobs (trainings, fits and sweeps) are queued already, the most "
             "--max-queued-jobs allows; retry when some have run (GET /v1/jobs shows the queue)",
             n);
    http_problem(res, 429, detail, NULL);
    http_set_header(res, "Retry-After", SERVE_QUEUE_RETRY_S);
    return 429;
}

/* http_config.guard: a request that would store something new is refused
** with 507 below the --min-free-disk floor, before SQLite runs out of room. */
static int serve_guard(void *ctx, const http_request *req, http_response *res)
{
    serve_app *app = ctx;
    char why[300];
    int st = guard_admit(&app->guard, why, sizeof why);
    if (st) http_error(res, req, st, why);
    if (st == 503) http_set_header(res, "Retry-After", SERVE_FAULT_RETRY_S);
    return st;
}

void serve_spec_error(http_response *res, spec_status st, const spec_errors *err)
{
    if (st == SPEC_MALFORMED) {
        http_problem(res, 400, err->n ? err->e[0].message : "malformed JSON", err);
        return;
    }
    char detail[SPEC_MESSAGE_MAX + 64];
    snprintf(detail, sizeof detail, "%d invalid field%s%s%s", err->n, err->n == 1 ? "" : "s",
             err->n ? ": " : "", err->n ? err->e[0].message : "");
    http_problem(res, 422, detail, err);
}

/* ---- configuration -------------------------------------------------------- */

static void serve_usage(FILE *out)
{
    fputs(
        "usage: pendulumd serve [OPTIONS]\n"
        "  Runs the HTTP/JSON API daemon (RK45 on demand, PINN training jobs, predictions).\n"
        "  Every option can also be set by the environment variable shown; the option wins.\n"
        "  --listen HOST:PORT       address to listen on (PENDULUMD_LISTEN, 127.0.0.1:8080)\n"
        "  --db PATH                SQLite database, created with its folder\n"
        "                           (PENDULUMD_DB, ./var/pendulumd.db)\n"
        "  --workers N              training worker threads (PENDULUMD_WORKERS, 1)\n"
        "  --blas-threads N         OpenBLAS threads of a one-window (paper) network, "
        "process-wide\n"
        "                           (PENDULUMD_BLAS_THREADS, 1)\n"
        "  --train-threads N        cores for training, shared by the workers: each job trains\n"
        "                           up to N / workers windows side by side, one BLAS thread\n"
        "                           each (PENDULUMD_TRAIN_THREADS, 0 = every core)\n"
        "  --max-body BYTES         largest request body; K/M/G suffixes (PENDULUMD_MAX_BODY, 4M)\n"
        "  --max-points N           most output times per simulation or prediction\n"
        "                           (PENDULUMD_MAX_POINTS, 100000)\n"
        "  --max-steps N            most solver steps one simulation may take, also the\n"
        "                           default when a spec gives none (PENDULUMD_MAX_STEPS, 1000000)\n"
        "  --max-sweep-runs N       most runs in one sweep (PENDULUMD_MAX_SWEEP_RUNS, 100000)\n"
        "  --max-sweep-work N       most runs x (max_steps + n_points) in one sweep\n"
        "                           (PENDULUMD_MAX_SWEEP_WORK, 2000000000)\n"
        "  --sweep-sync-runs N      sweeps of up to N runs answer at once (201); larger ones\n"
        "                           are jobs (202) (PENDULUMD_SWEEP_SYNC_RUNS, 1024)\n"
        "  --api-token-file PATH    require 'Authorization: Bearer <token>' on /v1 and "
        "/v2/models;\n"
        "                           one 'TOKEN [read|write|admin]' a line, mode 600\n"
        "                           (PENDULUMD_API_TOKEN_FILE)\n"
        "  --log-level LEVEL        debug, info, warn, error (PENDULUMD_LOG_LEVEL, info)\n"
        "  --http-threads N         event-loop threads that also run handlers, 0 for\n"
        "                           max(2, cores) (PENDULUMD_HTTP_THREADS, 0)\n"
        "  --header-timeout S       deadline for a request's header (PENDULUMD_HEADER_TIMEOUT, "
        "10)\n"
        "  --body-timeout S         inactivity while a body is read or a response sent\n"
        "                           (PENDULUMD_BODY_TIMEOUT, 30)\n"
        "  --idle-timeout S         inactivity between requests (PENDULUMD_IDLE_TIMEOUT, 75)\n"
        "  --conn-timeout S         sets the three timeouts above (PENDULUMD_CONN_TIMEOUT)\n"
        "  --max-conns N            open connections in total (PENDULUMD_MAX_CONNS, 10000)\n"
        "  --max-conns-per-ip N     open connections per client address, 0 for no limit\n"
        "                           (PENDULUMD_MAX_CONNS_PER_IP, 0)\n"
        "  --checkpoint-interval S  seconds between training checkpoints, at most 30\n"
        "                           (PENDULUMD_CHECKPOINT_INTERVAL, 30)\n"
        "  --db-pool N              SQLite connections for request threads (PENDULUMD_DB_POOL, 8)\n"
        "  --max-queued-jobs N      training jobs that may wait; beyond, 429 (0: no limit)\n"
        "                           (PENDULUMD_MAX_QUEUED_JOBS, 100)\n"
        "  --min-free-disk BYTES    free space kept on the database's disk: below it new\n"
        "                           simulations, datasets and jobs get 507; K/M/G (0: no floor)\n"
        "                           (PENDULUMD_MIN_FREE_DISK, 256M)\n"
        "  --store-retry-for S      seconds a finished job's result that cannot be stored is\n"
        "                           kept and retried before the job is stored failed\n"
        "                           (PENDULUMD_STORE_RETRY_FOR, 600)\n"
        "Signals: SIGTERM/SIGINT drain requests, checkpoint jobs and exit 0.\n"
        "Exit status: 0 clean shutdown, 1 start-up failure, 2 usage error.\n",
        out);
}

/* Every setting of `pendulumd serve`, in the order the environment is read
** (conn-timeout before the three timeouts it sets): its flag --NAME (the
** variable is PENDULUMD_NAME, upper case, - as _), its default as the text
** of a flag (NULL: none), applied by serve_set as any value is, and whether
** it is a limit (docs/OPERATIONS.md's Limits table says what happens past
** it). tests/unit/test_ops_doc.c holds the tables of docs/OPERATIONS.md to
** this one. */
static const serve_flag serve_flags[] = {
    {"listen", "127.0.0.1:8080", 0},
    {"db", "./var/pendulumd.db", 0},
    {"workers", "1", 0},
    {"blas-threads", "1", 0},
    {"train-threads", "0", 0}, /* every core */
    {"max-body", "4M", 1},
    {"max-points", "100000", 1},
    {"api-token-file", NULL, 1}, /* who may do what: 401, 403 */
    {"log-level", "info", 0},
    {"conn-timeout", NULL, 0}, /* sets the three below: the one timeout of older releases */
    {"header-timeout", "10", 1},
    {"body-timeout", "30", 1},
    {"idle-timeout", "75",
     1}, /* above nginx's 60 s upstream keepalive_timeout: nginx closes first */
    {"http-threads", "0", 0}, /* max(2, cores) */
    {"max-conns", "10000", 1},
    {"max-conns-per-ip", "0", 1}, /* behind a proxy every client has the proxy's address */
    {"checkpoint-interval", "30", 0},
    {"db-pool", "8", 0},
    {"max-steps", "1000000", 1}, /* ~0.5 s of solver time: bounds one request's work */
    {"max-sweep-runs", "100000", 1},
    {"max-sweep-work", "2000000000", 1},
    {"sweep-sync-runs", "1024", 1},
    {"max-queued-jobs", "100", 1}, /* a day of small jobs; each keeps its spec in the db */
    {"min-free-disk", "256M", 1},  /* room for the running jobs' checkpoints (22 MB a window) */
    {"store-retry-for", "600", 1}, /* ten minutes for an operator to free space */
};
#define SERVE_NFLAGS (sizeof serve_flags / sizeof serve_flags[0])

const serve_flag *serve_flag_table(size_t *n)
{
    *n = SERVE_NFLAGS;
    return serve_flags;
}

static int serve_set(serve_config *c, const char *name, const char *val);

/* The defaults of the table; 0, or -1 when one does not parse (a bug the
** unit tests catch). */
static int serve_defaults(serve_config *c)
{
    memset(c, 0, sizeof *c);
    c->level = LOG_INFO;
    for (size_t i = 0; i < SERVE_NFLAGS; i++)
        if (serve_flags[i].dflt && serve_set(c, serve_flags[i].name, serve_flags[i].dflt))
            return -1;
    return 0;
}

/* A whole number in [lo, hi], with an optional K/M/G (1024^k) suffix when
** sized. Returns 0. */
static int serve_parse_count(const char *s, long long lo, long long hi, int sized, long long *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (end == s || errno) return -1;
    if (sized && *end) {
        const char *u = "KMG";
        const char *p = strchr(u, *end >= 'a' ? *end - 32 : *end);
        if (!p || end[1]) return -1;
        for (long k = 0; k <= p - u; k++) {
            if (v > LLONG_MAX / 1024 || v < LLONG_MIN / 1024) return -1; /* would overflow */
            v *= 1024;
        }
        end++;
    }
    if (*end || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

/* Apply one setting (from a flag or the environment). Returns 0, or -1
** after printing why. */
static int serve_set(serve_config *c, const char *name, const char *val)
{
    long long n = 0;
    int ok = 1;
    if (!strcmp(name, "listen"))
        c->listen = val;
    else if (!strcmp(name, "db"))
        c->db = val;
    else if (!strcmp(name, "api-token-file"))
        c->token_file = *val ? val : NULL;
    else if (!strcmp(name, "log-level"))
        ok = log_level_parse(val, &c->level) == 0;
    else if (!strcmp(name, "workers"))
        ok = !serve_parse_count(val, 0, 64, 0, &n), c->workers = (int)n;
    else if (!strcmp(name, "blas-threads"))
        ok = !serve_parse_count(val, 1, 256, 0, &n), c->blas_threads = (int)n;
    else if (!strcmp(name, "train-threads"))
        ok = !serve_parse_count(val, 0, 1024, 0, &n), c->train_threads = (int)n;
    else if (!strcmp(name, "max-body"))
        ok = !serve_parse_count(val, 1024, 1LL << 32, 1, &n), c->max_body = (size_t)n;
    else if (!strcmp(name, "max-points"))
        ok = !serve_parse_count(val, 1, 100000000, 0, &n), c->max_points = (size_t)n;
    else if (!strcmp(name, "max-steps"))
        ok = !serve_parse_count(val, 1000, 100000000, 0, &n), c->max_steps = (long)n;
    else if (!strcmp(name, "max-sweep-runs"))
        ok = !serve_parse_count(val, 1, 10000000, 0, &n), c->max_sweep_runs = (size_t)n;
    else if (!strcmp(name, "max-sweep-work"))
        ok = !serve_parse_count(val, 1000, 1000000000000LL, 0, &n), c->max_sweep_work = (double)n;
    else if (!strcmp(name, "sweep-sync-runs"))
        ok = !serve_parse_count(val, 0, 10000000, 0, &n), c->sweep_sync_runs = (size_t)n;
    else if (!strcmp(name, "conn-timeout")) /* the one timeout of older releases */
        ok = !serve_parse_count(val, 1, 3600, 0, &n),
        c->header_timeout_s = c->body_timeout_s = c->idle_timeout_s = (unsigned)n;
    else if (!strcmp(name, "header-timeout"))
        ok = !serve_parse_count(val, 1, 3600, 0, &n), c->header_timeout_s = (unsigned)n;
    else if (!strcmp(name, "body-timeout"))
        ok = !serve_parse_count(val, 1, 3600, 0, &n), c->body_timeout_s = (unsigned)n;
    else if (!strcmp(name, "idle-timeout"))
        ok = !serve_parse_count(val, 1, 3600, 0, &n), c->idle_timeout_s = (unsigned)n;
    else if (!strcmp(name, "http-threads"))
        ok = !serve_parse_count(val, 0, 256, 0, &n), c->http_threads = (unsigned)n;
    else if (!strcmp(name, "max-conns"))
        ok = !serve_parse_count(val, 1, 1000000, 0, &n), c->max_conns = (unsigned)n;
    else if (!strcmp(name, "max-conns-per-ip"))
        ok = !serve_parse_count(val, 0, 1000000, 0, &n), c->max_conns_per_ip = (unsigned)n;
    else if (!strcmp(name, "db-pool"))
        ok = !serve_parse_count(val, 1, 256, 0, &n), c->pool = (int)n;
    else if (!strcmp(name, "max-queued-jobs"))
        ok = !serve_parse_count(val, 0, 1000000, 0, &n), c->max_queued_jobs = (long)n;
    else if (!strcmp(name, "min-free-disk"))
        ok = !serve_parse_count(val, 0, 1LL << 50, 1, &n), c->min_free_disk = (unsigned long long)n;
    else if (!strcmp(name, "store-retry-for"))
        ok = !serve_parse_count(val, 1, 86400, 0, &n), c->store_retry_s = (double)n;
    else if (!strcmp(name, "checkpoint-interval")) {
        char *end;
        double d = strtod(val, &end);
        ok = end != val && !*end && d > 0 && d <= 30;
        c->checkpoint_s = d;
    } else {
        fprintf(stderr, "pendulumd serve: unknown option '--%s'\n", name);
        return -1;
    }
    if (!ok)
        fprintf(stderr, "pendulumd serve: invalid value '%s' for --%s (see --help)\n", val, name);
    return ok ? 0 : -1;
}

void serve_flag_variable(const char *name, char *buf, size_t size)
{
    size_t o = (size_t)snprintf(buf, size, "PENDULUMD_");
    for (const char *p = name; *p && o + 1 < size; p++)
        buf[o++] = *p == '-' ? '_' : (char)(*p >= 'a' && *p <= 'z' ? *p - 32 : *p);
    if (o < size) buf[o] = '\0';
}

/* PENDULUMD_<NAME with - as _, upper case> for each setting that has one. */
static int serve_from_env(serve_config *c)
{
    for (size_t i = 0; i < SERVE_NFLAGS; i++) {
        char var[64];
        serve_flag_variable(serve_flags[i].name, var, sizeof var);
        const char *v = getenv(var);
        if (v && serve_set(c, serve_flags[i].name, v)) return -1;
    }
    return 0;
}

static int serve_parse_args(int argc, char **argv, serve_config *c)
{
    if (serve_defaults(c) || serve_from_env(c)) return -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            serve_usage(stdout);
            exit(0);
        }
        if (strncmp(a, "--", 2) != 0) {
            fprintf(stderr, "pendulumd serve: unexpected argument '%s'\n", a);
            return -1;
        }
        const char *eq = strchr(a, '=');
        char name[64];
        const char *val;
        if (eq) {
            snprintf(name, sizeof name, "%.*s", (int)(eq - a - 2), a + 2);
            val = eq + 1;
        } else {
            snprintf(name, sizeof name, "%s", a + 2);
            if (i + 1 >= argc) {
                fprintf(stderr, "pendulumd serve: --%s needs a value\n", name);
                return -1;
            }
            val = argv[++i];
        }
        if (serve_set(c, name, val)) return -1;
    }
    /* Checked here, before anything is created on disk: a typo in --listen
    ** should not leave a new database folder behind. */
    char err[300];
    if (http_check_listen(c->listen, err, sizeof err)) {
        fprintf(stderr, "pendulumd serve: %s\n", err);
        return -1;
    }
    return 0;
}

/* The bearer tokens of --api-token-file: one a line, "TOKEN [SCOPE]",
** blank lines and lines starting with # skipped. */
typedef struct serve_tokens {
    http_token t[SERVE_MAX_TOKENS];
    int n;
} serve_tokens;

static void serve_tokens_free(serve_tokens *tk)
{
    for (int i = 0; i < tk->n; i++) free((char *)tk->t[i].token);
    tk->n = 0;
}

/* Refuse a token file others may read or change, as ssh refuses such a
** key: the tokens in it open the API. 0, or -1 after saying why. */
static int serve_token_file_private(FILE *f, const char *path)
{
    struct stat st;
    if (fstat(fileno(f), &st)) {
        fprintf(stderr, "pendulumd serve: cannot stat --api-token-file %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    if (!(st.st_mode & 077)) return 0;
    fprintf(stderr,
            "pendulumd serve: --api-token-file %s has mode %03o: it must not be readable or "
            "writable by group or others (chmod 600 %s)\n",
            path, (unsigned)(st.st_mode & 0777), path);
    return -1;
}

/* One line of the token file into tk (a comment or a blank line adds
** nothing). 0, or -1 after saying why; never prints the token. */
static int serve_token_line(char *line, int lineno, const char *path, serve_tokens *tk)
{
    char *save = NULL, *tok = strtok_r(line, " \t\r\n", &save);
    if (!tok || tok[0] == '#') return 0;
    char *scope = strtok_r(NULL, " \t\r\n", &save), *extra = strtok_r(NULL, " \t\r\n", &save);
    int k = scope ? http_scope_parse(scope) : HTTP_SCOPE_ADMIN; /* no scope: admin, as before */
    const char *why = strlen(tok) < 16            ? "the token must have at least 16 characters"
                      : k == HTTP_SCOPE_NONE      ? "the scope must be read, write or admin"
                      : extra                     ? "a line is TOKEN [SCOPE]"
                      : tk->n >= SERVE_MAX_TOKENS ? "too many tokens (at most 64)"
                                                  : NULL;
    if (why) {
        fprintf(stderr, "pendulumd serve: %s line %d: %s\n", path, lineno, why);
        return -1;
    }
    if (!(tk->t[tk->n].token = strdup(tok))) return -1;
    tk->t[tk->n++].scope = k;
    return 0;
}

/* Read --api-token-file into tk. 0, or -1 after saying why. */
static int serve_read_tokens(const char *path, serve_tokens *tk)
{
    char buf[1024];
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "pendulumd serve: cannot read --api-token-file %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    int rc = serve_token_file_private(f, path);
    for (int lineno = 1; !rc && fgets(buf, sizeof buf, f); lineno++)
        rc = serve_token_line(buf, lineno, path, tk);
    fclose(f);
    if (!rc && tk->n == 0) {
        fprintf(stderr, "pendulumd serve: %s holds no token\n", path);
        rc = -1;
    }
    explicit_bzero(buf, sizeof buf);
    if (rc) serve_tokens_free(tk);
    return rc;
}

/* ---- start and stop --------------------------------------------------------- */

static int serve_open_db(serve_app *app)
{
    char err[512], q[600], path[600];
    int from = 0, to = 0;
    store *s = store_open(app->cfg.db, err, sizeof err);
    if (!s || store_migrate(s, &from, &to, err, sizeof err)) {
        store_close(s);
        log_event(&app->log, LOG_ERROR, "db_open_failed", "db=%s message=%s",
                  log_quote(path, sizeof path, app->cfg.db), log_quote(q, sizeof q, err));
        fprintf(stderr, "pendulumd serve: %s\n", err);
        return -1;
    }
    store_close(s);
    guard_opened(&app->guard);
    log_event(&app->log, LOG_INFO, "db_open", "db=%s schema_from=%d schema_to=%d",
              log_quote(path, sizeof path, app->cfg.db), from, to);
    app->pool = store_pool_open(app->cfg.db, app->cfg.pool, err, sizeof err);
    if (!app->pool) {
        fprintf(stderr, "pendulumd serve: %s\n", err);
        return -1;
    }
    return 0;
}

/* --train-threads, with 0 resolved to the online cores. */
static int serve_train_threads(const serve_config *c)
{
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    if (c->train_threads > 0) return c->train_threads;
    return cores > 0 ? (int)(cores > 1024 ? 1024 : cores) : 1;
}

/* Every connection is a descriptor: raise the soft limit to the hard one
** (no privilege needed) and keep --max-conns below it. Resolves
** --http-threads 0 too: one loop per core, at least two so that a long
** handler never holds every loop. */
static void serve_size_http(serve_app *app)
{
    struct rlimit r;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    if (!app->cfg.http_threads) app->cfg.http_threads = cores > 2 ? (unsigned)cores : 2;
    if (getrlimit(RLIMIT_NOFILE, &r)) return;
    rlim_t was = r.rlim_cur;
    r.rlim_cur = r.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &r)) r.rlim_cur = was; /* e.g. an infinite hard limit */
    rlim_t room =
        r.rlim_cur > 2 * SERVE_FD_RESERVE ? r.rlim_cur - SERVE_FD_RESERVE : SERVE_FD_RESERVE;
    if (app->cfg.max_conns > room) app->cfg.max_conns = (unsigned)room;
    log_event(&app->log, app->cfg.max_conns == room ? LOG_WARN : LOG_INFO, "fd_limit",
              "soft_was=%llu soft=%llu hard=%llu max_conns=%u", (unsigned long long)was,
              (unsigned long long)r.rlim_cur, (unsigned long long)r.rlim_max, app->cfg.max_conns);
}

static metrics *serve_metrics_new(const char **methods, const char **patterns)
{
    for (int i = 0; i < SERVE_NROUTES; i++) {
        methods[i] = serve_routes[i].method;
        patterns[i] = serve_routes[i].pattern;
    }
    return metrics_new(SERVE_NROUTES, methods, patterns);
}

/* Wait for SIGTERM or SIGINT; returns the signal. */
static int serve_wait_signal(const sigset_t *set)
{
    int sig = 0;
    while (sigwait(set, &sig) != 0) {
    }
    return sig;
}

static void serve_drain(serve_app *app, http_server *http)
{
    struct timespec t0, now, tick = {0, 10 * 1000 * 1000};
    atomic_store(&app->draining, 1);
    http_drain(http);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    do {
        if (http_inflight(http) == 0) break;
        nanosleep(&tick, NULL);
        clock_gettime(CLOCK_MONOTONIC, &now);
    } while (now.tv_sec - t0.tv_sec < SERVE_DRAIN_S);
    log_event(&app->log, LOG_INFO, "drained", "inflight=%d", http_inflight(http));
}

static int serve_run(serve_app *app, const serve_tokens *tk)
{
    const char *methods[SERVE_NROUTES], *patterns[SERVE_NROUTES];
    char err[512];
    sigset_t set;
    http_server *http = NULL;
    int status = 1;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    pthread_sigmask(SIG_BLOCK, &set, NULL); /* inherited by every thread started below */
    signal(SIGPIPE, SIG_IGN);
    if (!(app->metrics = serve_metrics_new(methods, patterns)) || serve_open_db(app)) goto out;
    /* One process-wide OpenBLAS pool: training gets blas_threads, and with
    ** the default of 1 every BLAS call runs in its caller's thread, so a
    ** training job holds one core and predictions run on the others
    ** instead of queueing behind OpenBLAS's shared workers. */
    openblas_set_num_threads(app->cfg.blas_threads);
    if (!(app->cache = cache_new(SERVE_CACHE_MODELS))) goto out;
    jobs_config jc = {.db = app->cfg.db,
                      .workers = app->cfg.workers,
                      .blas_threads = app->cfg.blas_threads,
                      .train_threads = serve_train_threads(&app->cfg),
                      .checkpoint_s = app->cfg.checkpoint_s,
                      .store_retry_s = app->cfg.store_retry_s,
                      .limits = app->limits,
                      .log = &app->log,
                      .guard = &app->guard};
    if (!(app->jobs = jobs_start(&jc, err, sizeof err))) {
        fprintf(stderr, "pendulumd serve: %s\n", err);
        goto out;
    }
    serve_size_http(app);
    http_config hc = {.listen = app->cfg.listen,
                      .max_body = app->cfg.max_body,
                      .threads = app->cfg.http_threads,
                      .header_timeout_s = app->cfg.header_timeout_s,
                      .body_timeout_s = app->cfg.body_timeout_s,
                      .idle_timeout_s = app->cfg.idle_timeout_s,
                      .max_conns = app->cfg.max_conns,
                      .max_conns_per_ip = app->cfg.max_conns_per_ip,
                      .tokens = tk->t,
                      .ntokens = tk->n,
                      .routes = serve_routes,
                      .nroutes = SERVE_NROUTES,
                      .app = app,
                      .guard = serve_guard,
                      .log = &app->log,
                      .metrics = app->metrics};
    if (!(http = http_start(&hc, err, sizeof err))) {
        fprintf(stderr, "pendulumd serve: %s\n", err);
        log_event(&app->log, LOG_ERROR, "listen_failed", "listen=%s", app->cfg.listen);
        goto out;
    }
    log_event(&app->log, LOG_INFO, "listening",
              "listen=%s pid=%ld workers=%d blas_threads=%d train_threads=%d http_threads=%u "
              "auth=%s tokens=%d max_body=%zu",
              app->cfg.listen, (long)getpid(), app->cfg.workers, app->cfg.blas_threads,
              serve_train_threads(&app->cfg), app->cfg.http_threads, tk->n ? "bearer" : "none",
              tk->n, app->cfg.max_body);
    int sig = serve_wait_signal(&set);
    log_event(&app->log, LOG_INFO, "shutdown", "signal=%s", sig == SIGTERM ? "TERM" : "INT");
    serve_drain(app, http);
    /* No handler may run once the workers are gone: keep-alive connections
    ** outlive the drain (it only stops accepting), and a late request
    ** would reach the freed pool through app->jobs. */
    http_stop(http);
    http = NULL;
    jobs_stop(app->jobs); /* running jobs checkpoint and go back to the queue */
    app->jobs = NULL;
    status = 0;
out:
    http_stop(http);
    jobs_stop(app->jobs);
    cache_free(app->cache);
    store_pool_close(app->pool);
    metrics_free(app->metrics);
    log_event(&app->log, LOG_INFO, "stopped", "status=%d", status);
    return status;
}

/* Predictions allocate scratch of a few hundred KiB per call. With glibc's
** defaults such blocks are mmap'ed and unmapped (or trimmed with madvise)
** on every request, and the page faults cost more than the prediction:
** measured 1500 -> 4200 small predictions/s on one connection. Keep them
** on the heap instead. */
static void serve_tune_malloc(void)
{
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    mallopt(M_TOP_PAD, 16 << 20);
}

int serve_main(int argc, char **argv)
{
    serve_app app;
    serve_tune_malloc();
    memset(&app, 0, sizeof app);
    if (serve_parse_args(argc, argv, &app.cfg)) return 2;
    app.log.min = app.cfg.level;
    app.log.fd = 2;
    spec_limits_default(&app.limits);
    app.limits.max_points = app.cfg.max_points;
    app.limits.max_steps = app.cfg.max_steps;
    app.limits.max_sweep_runs = app.cfg.max_sweep_runs;
    app.limits.max_sweep_work = app.cfg.max_sweep_work;
    app.limits.sweep_sync_runs = app.cfg.sweep_sync_runs;
    guard_init(&app.guard, app.cfg.db, app.cfg.min_free_disk);
    serve_tokens tk = {.n = 0};
    if (app.cfg.token_file && serve_read_tokens(app.cfg.token_file, &tk)) return 1;
    int status = serve_run(&app, &tk);
    serve_tokens_free(&tk);
    return status;
}
