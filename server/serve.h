/*
** serve.h: `pendulumd serve`, the daemon: configuration from flags and
** environment variables, start-up (database, migrations, workers, HTTP),
** and the orderly shutdown on SIGTERM/SIGINT (stop accepting, finish the
** requests in flight, checkpoint the running jobs, close the database).
**
** serve_app is the state every handler sees (req->app): created and owned
** by serve_main, alive for the whole life of the HTTP server.
*/
#ifndef SERVE_H
#define SERVE_H

#include <stdatomic.h>
#include <stddef.h>

#include "guard.h"
#include "http.h"
#include "log.h"
#include "metrics.h"
#include "spec.h"
#include "store.h"

struct jobs;
struct cache;

typedef struct serve_config {
    const char *listen;               /* --listen, PENDULUMD_LISTEN */
    const char *db;                   /* --db, PENDULUMD_DB */
    int workers;                      /* --workers: training threads */
    int blas_threads;                 /* --blas-threads: OpenBLAS threads of a one-window network */
    int train_threads;                /* --train-threads: training cores in all; 0 = every core */
    size_t max_body;                  /* --max-body: bytes */
    size_t max_points;                /* --max-points */
    long max_steps;                   /* --max-steps */
    const char *token_file;           /* --api-token-file */
    log_level level;                  /* --log-level */
    unsigned http_threads;            /* --http-threads: event loops; 0 = max(2, cores) */
    unsigned header_timeout_s;        /* --header-timeout (--conn-timeout sets the three) */
    unsigned body_timeout_s;          /* --body-timeout */
    unsigned idle_timeout_s;          /* --idle-timeout */
    unsigned max_conns;               /* --max-conns */
    unsigned max_conns_per_ip;        /* --max-conns-per-ip: 0 = no limit */
    double checkpoint_s;              /* --checkpoint-interval */
    int pool;                         /* --db-pool: SQLite connections for requests */
    long max_queued_jobs;             /* --max-queued-jobs: training jobs waiting, beyond: 429 */
    unsigned long long min_free_disk; /* --min-free-disk: bytes; below: 507 for new data */
    size_t max_sweep_runs;            /* --max-sweep-runs */
    double max_sweep_work;            /* --max-sweep-work */
    size_t sweep_sync_runs;           /* --sweep-sync-runs */
    double store_retry_s;             /* --store-retry-for: keep and retry a result, seconds */
} serve_config;

typedef struct serve_app {
    serve_config cfg;
    logger log;
    spec_limits limits;
    store_pool *pool;
    metrics *metrics;
    struct jobs *jobs;
    struct cache *cache;
    atomic_int draining; /* set at shutdown: /readyz answers 503 */
    guard guard;         /* free-space floor, disk faults, readiness of writes */
} serve_app;

/* Answer a failed store call: 404 (what names the resource), 409, 503
** with Retry-After on SQLITE_BUSY; a disk fault (store_last_fault) 507
** when the disk is full, 503 with Retry-After on an I/O error or a
** database file removed or replaced, both counted by the guard; 500
** (logged) otherwise. s may be NULL. */
void serve_store_error(serve_app *app, http_response *res, store_rc rc, const char *what,
                       const store *s);

/* 0 when another job (a training, a fit or a queued sweep) may be queued;
** else 429 with Retry-After and res filled (--max-queued-jobs jobs of any
** kind are waiting already). */
int serve_queue_full_or_reply(http_request *req, http_response *res);

/* The problem document of a failed spec_load / spec_parse_*: 400 for
** SPEC_MALFORMED, 422 for SPEC_INVALID. */
void serve_spec_error(http_response *res, spec_status st, const spec_errors *err);

/* One setting of `pendulumd serve` (see serve_flag_table). */
typedef struct serve_flag {
    const char *name; /* the flag without its "--" */
    const char *dflt; /* the default as a flag's text; NULL: none */
    int limit;        /* 1: a bound on what clients can make the daemon do or hold */
} serve_flag;

/* The table of every setting, *n of them (static storage): flags, the
** environment and the defaults all come from it. */
const serve_flag *serve_flag_table(size_t *n);

/* The environment variable of flag name (PENDULUMD_ + NAME upper case, -
** as _) into buf[size]. */
void serve_flag_variable(const char *name, char *buf, size_t size);

/* `pendulumd serve` with its argv (argv[0] = "serve"). Returns the exit
** status: 0 after a clean shutdown, 1 when start-up failed, 2 on usage. */
int serve_main(int argc, char **argv);

#endif
