/*
** store.h: the daemon's SQLite database.
**
** One `store` is one SQLite connection, used by one thread at a time: the
** request threads borrow one from a store_pool (a fixed set of connections
** behind a mutex), each training worker opens its own. Every connection
** runs in WAL mode with a busy timeout and foreign keys on, and keeps its
** prepared statements for its whole life.
**
** The schema comes from migrations/NNNN_*.sql compiled into the binary
** (embed.h): store_migrate applies the missing ones in order inside one
** transaction and records the version in PRAGMA user_version. A database
** whose version is newer than the binary's migrations is refused.
**
** Trajectories are stored as little-endian float64 arrays in BLOB columns;
** specs, stats, metrics and progress as JSON text. Functions return a
** store_rc; STORE_BUSY means SQLite stayed locked past the busy timeout
** (HTTP 503, never a crash); STORE_ERROR carries a message in the store
** (store_errmsg), a failed bind included ("cannot bind parameter N ...").
**
** Ownership, for every function below: pointers passed in are borrowed for
** the call only (nothing keeps them); strings and arrays marked "owned" in
** a struct that a function fills are malloc'd for the caller, who releases
** them with the struct's _free function. Lengths are in bytes unless said.
*/
#ifndef STORE_H
#define STORE_H

#include <stddef.h>
#include <stdint.h>

#include "embed.h"
#include "spec.h"

#define STORE_ID_MAX   160 /* ids are "sim_" + 20 hex digits; room for any path segment */
#define STORE_TIME_MAX 32  /* "2024-01-31T12:34:56.789Z" */

typedef enum {
    STORE_OK = 0,
    STORE_NOT_FOUND,
    STORE_CONFLICT, /* unique key or reference in the way (see each function) */
    STORE_BUSY,     /* locked past the busy timeout */
    STORE_ERROR     /* anything else: store_errmsg says what */
} store_rc;

typedef struct store store;

/* Open a connection to the database file at path (created if missing; its
** folder too). Returns the connection (store_close it), or NULL with the
** reason in err[errsize]. The schema is not touched: see store_migrate. */
store *store_open(const char *path, char *err, size_t errsize);
/* Finalize the statements and close; NULL is a no-op. */
void store_close(store *s);

/* Last error message of this connection: owned by s, valid until its next
** call. Meaningful only after a function returned STORE_BUSY or _ERROR. */
const char *store_errmsg(const store *s);

/* Cap the size of any one string or BLOB on this connection (SQLite's
** SQLITE_LIMIT_LENGTH, 1e9 bytes unless lowered) and return the cap it
** had; a negative bytes only reads it. A bind past the cap makes the
** function that binds it return STORE_ERROR. The daemon keeps the default;
** tests lower it to make a bind fail for real. */
int store_limit_length(store *s, int bytes);

/* Highest migration number compiled into the binary. */
int store_latest_version(void);

/* Migration n (1 .. store_latest_version()) as compiled in (its name and
** NUL-terminated SQL, static storage), or NULL when there is none. */
const embed_file *store_migration(int n);

/* Bring the schema up to date in one transaction. *from and *to (may be
** NULL) receive the versions before and after. Returns 0, or -1 with
** err[errsize] filled (including "newer than this binary", when the
** database's version is past store_latest_version: it is left untouched). */
int store_migrate(store *s, int *from, int *to, char *err, size_t errsize);

/* 0 when the database answers and its schema is at store_latest_version,
** else -1. */
int store_ping(store *s);

/* What the last failed call met when it was the disk or the file rather
** than the data: SQLITE_FULL is STORE_FAULT_FULL; an I/O error, a file
** removed or replaced under the connection (SQLite refuses to write it),
** a file that cannot be opened or is corrupt are STORE_FAULT_IO. Meaningful
** after a function returned STORE_ERROR. */
typedef enum { STORE_FAULT_NONE = 0, STORE_FAULT_FULL, STORE_FAULT_IO } store_fault;
store_fault store_last_fault(const store *s);

/* 0 when the path s was opened with still names the file it opened; -1
** (store_errmsg says why) when it is gone or another file took its place,
** which SQLite does not notice on reads. */
int store_file_intact(store *s);

/* A write that changes nothing (the schema version rewritten): STORE_OK
** when the database can be written now; else the failure, with
** store_last_fault and store_errmsg. */
store_rc store_probe_write(store *s);

/* A new random id "PREFIX_" + 20 hex digits into id[STORE_ID_MAX]. */
void store_new_id(const char *prefix, char *id);
/* The current UTC time as RFC 3339 with milliseconds into buf[STORE_TIME_MAX]. */
void store_now(char *buf);

/* ---- pool of connections for the request threads ---- */

typedef struct store_pool store_pool;

/* n (> 0) connections to path, migrated already by the caller. Returns the
** pool (store_pool_close it), or NULL with err[errsize] filled. */
store_pool *store_pool_open(const char *path, int n, char *err, size_t errsize);
/* Close every connection; all must have been given back. NULL is a no-op. */
void store_pool_close(store_pool *p);
/* Borrow a connection (waits while all are out) and give it back. The
** connection stays the pool's; use it from this thread until the put. */
store *store_pool_get(store_pool *p);
void store_pool_put(store_pool *p, store *s);

/* ---- simulations ---- */

typedef struct store_sim {
    int64_t seq;
    char id[STORE_ID_MAX];
    char created_at[STORE_TIME_MAX];
    char request_id[SPEC_REQUEST_ID_MAX + 1]; /* "" when none */
    char name[SPEC_NAME_MAX + 1];             /* "" when none (migration 0009) */
    char *spec_json;                          /* owned: the spec with defaults filled in */
    char *stats_json;                         /* owned */
    int status;                               /* ode_status */
    size_t n;                                 /* points */
    double energy[4]; /* initial, final, max_rel_drift, balance_max_rel (NaN without damping
                      ** and forcing, and in rows stored before it: they read 3 values) */
    double seconds;
    double *t, *y, *e;      /* owned; NULL in summaries. y holds 4 columns of n */
    double *events;         /* owned: the events' occurrences (api_simulations.c's layout);
                               NULL in summaries and without events */
    size_t n_events_values; /* values in events */
    double *sens;           /* owned: the sensitivities (api_simulations.c's layout);
                               NULL in summaries and without sensitivities */
    size_t n_sens_values;   /* values in sens */
} store_sim;

/* Frees the owned members (and sets them NULL), not r itself. */
void store_sim_free(store_sim *r);

/* Insert r: its strings and arrays (n points) are read, not kept; id,
** created_at and seq are filled in here. When r->request_id is set and
** already used, nothing is inserted, STORE_CONFLICT is returned and r->id
** receives the existing simulation's id. */
store_rc store_sim_insert(store *s, store_sim *r);

/* The id of the simulation created with this request id into
** id[STORE_ID_MAX]; STORE_NOT_FOUND when none was. */
store_rc store_sim_by_request(store *s, const char *request_id, char *id);

/* Load one simulation into *out (cleared first; on STORE_OK the caller
** store_sim_frees it); with_arrays = 0 leaves t, y, e NULL.
** STORE_NOT_FOUND when there is no such id; STORE_ERROR on a corrupt row. */
store_rc store_sim_get(store *s, const char *id, int with_arrays, store_sim *out);

/* Up to limit (>= 0) summaries with seq < before (0: from the newest),
** newest first, into out[limit]. *count receives how many; *more whether
** older ones exist. On STORE_OK free each with store_sim_free; on failure
** nothing is left to free and *count is 0. */
store_rc store_sim_list(store *s, int64_t before, int limit, store_sim *out, int *count, int *more);

/* Delete a simulation, in one transaction. Models trained on it block the
** delete (STORE_CONFLICT, nothing deleted) unless cascade, which deletes
** them (their jobs and history go with them). STORE_NOT_FOUND when there
** is no such id. */
store_rc store_sim_delete(store *s, const char *id, int cascade);

/* Ids of the first max (>= 0) models that reference simulation sim_id,
** oldest first, into ids[max]; *count receives how many. */
store_rc store_sim_models(store *s, const char *sim_id, char (*ids)[STORE_ID_MAX], int max,
                          int *count);

/* Number of rows in a table (for /metrics): "simulations" or "models". */
store_rc store_count(store *s, const char *table, int64_t *n);

/* ---- models and their training jobs ---- */

#define STORE_NAME_MAX  (SPEC_NAME_MAX + 1) /* model names: spec_parse_model_name's */
#define STORE_STATE_MAX 16

/* A model row with its job (when it has one: imported models have none). */
typedef struct store_model {
    int64_t seq;
    char id[STORE_ID_MAX];
    char name[STORE_NAME_MAX]; /* "" when none */
    char created_at[STORE_TIME_MAX], updated_at[STORE_TIME_MAX];
    char request_id[SPEC_REQUEST_ID_MAX + 1];
    char simulation_id[STORE_ID_MAX];                /* "" when trained on an inline simulation */
    char status[STORE_STATE_MAX];                    /* queued running succeeded failed cancelled */
    char *spec_json;                                 /* owned: the training spec */
    char *normalisation, *metrics, *timings, *error; /* owned JSON / text, NULL when unset */
    unsigned char *weights;                          /* owned model file, only when asked for */
    size_t weights_len;
    /* the job */
    char job_id[STORE_ID_MAX]; /* "" when none */
    char job_state[STORE_STATE_MAX];
    char *progress, *losses; /* owned JSON, NULL when unset */
    int cancel, attempts;
    char started_at[STORE_TIME_MAX], finished_at[STORE_TIME_MAX];
    long long checkpoint_epoch; /* -1 when no checkpoint */
    int version;                /* of its name (1 for the first; unnamed models: 1) */
} store_model;

/* Frees the owned members (and sets them NULL), not m itself. */
void store_model_free(store_model *m);

/* Insert a queued model (id, name, request_id, simulation_id, spec_json
** read from *m, not kept; id, created_at, updated_at, status and version
** filled in here) and its queued job (job_id and job_state filled in), in
** one transaction. It is version 1 of its name. STORE_CONFLICT: *replay = 1
** when the request_id was used before (m->id receives that model's id), 0
** when the name is taken (by any version) or simulation_id names no
** simulation. */
store_rc store_model_create(store *s, store_model *m, int *replay);

/* Insert a succeeded model without a job (an imported file: name,
** request_id, spec_json, normalisation, weights, and metrics and timings
** (NULL: unknown) read from *m); the
** rest as store_model_create. */
store_rc store_model_import(store *s, store_model *m, int *replay);

/* The model that ref addresses (store_model_resolve) into *out (cleared
** first; on STORE_OK the caller store_model_frees it); with_weights loads
** the model file too (NULL when the model has none). STORE_NOT_FOUND when
** ref addresses nothing. */
store_rc store_model_get(store *s, const char *ref, int with_weights, store_model *out);

/* Newest first, optionally only one status (NULL: all), without weights;
** paging, out and freeing as store_sim_list (store_model_free each). */
store_rc store_model_list(store *s, const char *status, int64_t before, int limit, store_model *out,
                          int *count, int *more);

/* Delete a model (its job and history go with it). STORE_NOT_FOUND when
** there is no such id. */
store_rc store_model_delete(store *s, const char *id);

/* Cancel the job of model model_id: a queued job becomes cancelled at once,
** with its model (*now = 1); a running one gets its cancel flag (*now = 0)
** for the worker to act on. STORE_CONFLICT when the job already ended or
** there is none. */
store_rc store_job_cancel(store *s, const char *model_id, int *now);

/* At start-up: jobs left running by a crash go back to the queue, with
** their models, and so do fits; *n receives how many (0 on failure). */
store_rc store_job_requeue_running(store *s, int *n);

/* A job taken by a worker. */
typedef struct store_job {
    char id[STORE_ID_MAX], model_id[STORE_ID_MAX];
    char *spec_json;           /* owned */
    unsigned char *checkpoint; /* owned, NULL when starting fresh */
    size_t checkpoint_len;
    long long checkpoint_epoch; /* -1 when no checkpoint was ever saved */
    int attempts;               /* starts so far, this one included */
} store_job;

/* Frees the owned members (and sets them NULL), not j itself. */
void store_job_free(store_job *j);

/* Take the oldest queued job into *out (cleared first; on STORE_OK the
** caller store_job_frees it) and mark it (and its model) running, in one
** transaction. STORE_NOT_FOUND when the queue is empty. */
store_rc store_job_claim(store *s, store_job *out);

/* Latest progress and loss terms (JSON; NULL stores NULL) of a running
** job, and its model's updated_at now, in one transaction. An unknown
** job_id changes nothing and is not an error. */
store_rc store_job_progress(store *s, const char *job_id, const char *progress, const char *losses);

/* Save a checkpoint (buf[len], the whole training state) and the epoch it
** is at, replacing the previous one. STORE_ERROR when SQLite cannot hold
** len bytes (see store_limit_length); the previous checkpoint then stays. */
store_rc store_job_checkpoint(store *s, const char *job_id, const unsigned char *buf, size_t len,
                              long long epoch);

/* The checkpoint job job_id saved last into *buf (malloc'd: free it) of
** *len bytes; *buf NULL and STORE_OK when it has none. For partial
** predictions (api_models.c): read only. */
store_rc store_job_checkpoint_get(store *s, const char *job_id, unsigned char **buf, size_t *len);

/* Put a running job back in the queue with its model (shutdown; its
** checkpoint stays). A job that is not running is left as it is. */
store_rc store_job_requeue(store *s, const char *job_id);

/* How a job ended, for store_job_finish. Every pointer is borrowed and
** may be NULL (stored as NULL) except state. */
typedef struct store_job_outcome {
    const char *state;            /* "succeeded", "failed" or "cancelled" */
    const char *error;            /* why it failed */
    const unsigned char *weights; /* the model file (core/model_io.h), weights_len bytes */
    size_t weights_len;
    const char *normalisation, *metrics, *timings; /* JSON documents */
    int keep_checkpoint; /* 1: the job's checkpoint stays (a result that could not be stored) */
} store_job_outcome;

/* End job job_id and its model as *o says, in one transaction; the
** checkpoint is dropped unless o->keep_checkpoint. An unknown job_id
** changes nothing. */
store_rc store_job_finish(store *s, const char *job_id, const store_job_outcome *o);

/* Whether cancellation was requested for this job (polled by workers) into
** *cancel (0 when the job is gone: STORE_NOT_FOUND). */
store_rc store_job_cancel_requested(store *s, const char *job_id, int *cancel);

/* Jobs per state: counts[i] for names[i], i < n (0 for a state without
** jobs). */
store_rc store_job_counts(store *s, const char *const *names, long long *counts, int n);

/* ---- training history ---- */

typedef struct store_history_row {
    int window, phase;
    long long epoch;
    double loss, loss_data, loss_physics, loss_ic, lr; /* NaN when not finite */
} store_history_row;

/* Append rows[n] (n >= 0) of model model_id, in one transaction (a retried
** epoch replaces its row). Non-finite values are stored as NULL and read
** back as NaN. */
store_rc store_history_add(store *s, const char *model_id, const store_history_row *rows, int n);

/* All rows of a model in training order into a new array *rows (free() it;
** NULL on failure) of *n rows. */
store_rc store_history_get(store *s, const char *model_id, store_history_row **rows, size_t *n);
/* At most max (>= 2) rows of the history, in store_history_get's order,
** evenly spaced: every k-th row and the last one; *total is how many the
** history holds. The rows are picked by SQLite, so a history of millions of
** rows costs max rows of memory. Same ownership as store_history_get. */
store_rc store_history_sample(store *s, const char *model_id, size_t max, store_history_row **rows,
                              size_t *n, size_t *total);

/* ---- datasets (measured runs) ---- */

/* A dataset row: n times and up to four observed columns (NaN: missing). */
typedef struct store_dataset {
    int64_t seq;
    char id[STORE_ID_MAX];
    char name[SPEC_NAME_MAX + 1]; /* "" when none */
    char created_at[STORE_TIME_MAX];
    char *notes;      /* owned, NULL when none */
    char *sigma_json; /* owned: {"x": 0.001, ...} */
    size_t n;
    int has[4];   /* which columns were measured (x, theta, v, omega) */
    double *t;    /* owned, n; NULL in summaries */
    double *y[4]; /* owned, n each when has[c] and with arrays; else NULL */
} store_dataset;

/* Frees the owned members (and sets them NULL), not d itself. */
void store_dataset_free(store_dataset *d);

/* Insert *d (its strings and arrays read, not kept); id, created_at and seq
** are filled in here. */
store_rc store_dataset_insert(store *s, store_dataset *d);

/* One dataset into *out (cleared first; store_dataset_free it on STORE_OK);
** with_arrays = 0 leaves t and y NULL. STORE_NOT_FOUND, or STORE_ERROR on a
** corrupt row. */
store_rc store_dataset_get(store *s, const char *id, int with_arrays, store_dataset *out);

/* Summaries newest first; paging, out and freeing as store_sim_list. */
store_rc store_dataset_list(store *s, int64_t before, int limit, store_dataset *out, int *count,
                            int *more);

/* Delete a dataset in one transaction. Fits that use it block the delete
** (STORE_CONFLICT, store_errmsg says how many) unless cascade, which
** deletes them. STORE_NOT_FOUND when there is no such id. */
store_rc store_dataset_delete(store *s, const char *id, int cascade);

/* Ids of the first max fits that use dataset ds_id into ids[max]. */
store_rc store_dataset_fits(store *s, const char *ds_id, char (*ids)[STORE_ID_MAX], int max,
                            int *count);

/* ---- fits (least-squares jobs: the fits table is their queue) ---- */

typedef struct store_fit {
    int64_t seq;
    char id[STORE_ID_MAX];
    char created_at[STORE_TIME_MAX], updated_at[STORE_TIME_MAX];
    char status[STORE_STATE_MAX];     /* queued running succeeded failed cancelled */
    char simulation_id[STORE_ID_MAX]; /* "" until the best fit is stored */
    char *spec_json;                  /* owned: the request with its dataset_ids */
    char *progress, *result, *error;  /* owned JSON / text, NULL when unset */
    char *residuals;                  /* owned JSON, only when asked for */
    int cancel, attempts;
    char started_at[STORE_TIME_MAX], finished_at[STORE_TIME_MAX]; /* "" when unset */
} store_fit;

/* Frees the owned members (and sets them NULL), not f itself. */
void store_fit_free(store_fit *f);

/* Insert a queued fit (spec_json read from *f; id, times and status filled
** in) using datasets ids[n] as its runs, in one transaction.
** STORE_CONFLICT when a dataset does not exist. */
store_rc store_fit_create(store *s, store_fit *f, const char (*ids)[STORE_ID_MAX], int n);

/* One fit into *out (cleared first; store_fit_free it on STORE_OK);
** with_residuals loads the residual document too. */
store_rc store_fit_get(store *s, const char *id, int with_residuals, store_fit *out);

/* Newest first, without residuals; paging as store_sim_list. */
store_rc store_fit_list(store *s, int64_t before, int limit, store_fit *out, int *count, int *more);

/* Delete a fit. STORE_NOT_FOUND when there is no such id. */
store_rc store_fit_delete(store *s, const char *id);

/* Cancel a fit: a queued one becomes cancelled at once (*now = 1); a
** running one gets its cancel flag (*now = 0). STORE_CONFLICT when it has
** ended. */
store_rc store_fit_cancel(store *s, const char *id, int *now);

/* Take the oldest queued fit (id, spec_json, attempts into *out, cleared
** first; store_fit_free it on STORE_OK) and mark it running. STORE_NOT_FOUND
** when none is queued. */
store_rc store_fit_claim(store *s, store_fit *out);

/* Latest progress (JSON) of a running fit. */
store_rc store_fit_progress(store *s, const char *id, const char *progress);

/* Whether cancellation was requested (0 when the fit is gone). */
store_rc store_fit_cancel_requested(store *s, const char *id, int *cancel);

/* Put a running fit back in the queue (shutdown). */
store_rc store_fit_requeue(store *s, const char *id);

/* How a fit ended; every pointer borrowed, NULL stores NULL, except state. */
typedef struct store_fit_outcome {
    const char *state; /* "succeeded", "failed" or "cancelled" */
    const char *error, *result, *residuals, *progress;
    const char *simulation_id; /* "" or NULL: none */
} store_fit_outcome;

/* End fit id as *o says. An unknown id changes nothing. */
store_rc store_fit_finish(store *s, const char *id, const store_fit_outcome *o);

/* ---- sweeps (many runs of one spec; a large one is a job: its row is its
** queue entry, as fits are) ---- */

typedef struct store_sweep {
    int64_t seq;
    char id[STORE_ID_MAX];
    char created_at[STORE_TIME_MAX], updated_at[STORE_TIME_MAX];
    char status[STORE_STATE_MAX]; /* queued running succeeded failed cancelled */
    size_t n_runs;
    char *spec_json;        /* owned: the request as it is re-read */
    char *progress, *error; /* owned JSON / text, NULL when unset */
    char *result;           /* owned JSON, only when asked for and set */
    int cancel, attempts;
    char started_at[STORE_TIME_MAX], finished_at[STORE_TIME_MAX]; /* "" when unset */
} store_sweep;

/* Frees the owned members (and sets them NULL), not w itself. */
void store_sweep_free(store_sweep *w);

/* Insert a sweep (spec_json, n_runs read from *w; id, times and status
** filled in): succeeded with result when result is not NULL (a sweep
** answered at once), else queued. progress may be NULL ("{}"). */
store_rc store_sweep_create(store *s, store_sweep *w, const char *result, const char *progress);

/* One sweep into *out (cleared first; store_sweep_free it on STORE_OK);
** with_result loads the result document too. */
store_rc store_sweep_get(store *s, const char *id, int with_result, store_sweep *out);

/* Newest first, without results; paging as store_sim_list. */
store_rc store_sweep_list(store *s, int64_t before, int limit, store_sweep *out, int *count,
                          int *more);

/* Delete a sweep. STORE_NOT_FOUND when there is no such id. */
store_rc store_sweep_delete(store *s, const char *id);

/* Cancel a sweep: queued ones at once (*now = 1), running ones by flag
** (*now = 0); STORE_CONFLICT when it has ended. */
store_rc store_sweep_cancel(store *s, const char *id, int *now);

/* Take the oldest queued sweep (cleared first; store_sweep_free it on
** STORE_OK) and mark it running. STORE_NOT_FOUND when none is queued. */
store_rc store_sweep_claim(store *s, store_sweep *out);

/* Latest progress (JSON) of a running sweep. */
store_rc store_sweep_progress(store *s, const char *id, const char *progress);

/* Whether cancellation was requested (0 when the sweep is gone). */
store_rc store_sweep_cancel_requested(store *s, const char *id, int *cancel);

/* Put a running sweep back in the queue (shutdown). */
store_rc store_sweep_requeue(store *s, const char *id);

/* End sweep id: state ("succeeded", "failed", "cancelled"), error, result
** and progress (borrowed; NULL stores NULL, a NULL progress keeps it). An
** unknown id changes nothing. */
store_rc store_sweep_finish(store *s, const char *id, const char *state, const char *error,
                            const char *result, const char *progress);

/* ---- versions, aliases, tags and notes, filtered lists ---- */

/* The id of the model that ref addresses into id[STORE_ID_MAX]:
**   "mdl_..."      that model;
**   "name"         its newest succeeded version, else its newest version;
**   "name@3"       version 3 of name;
**   "name@alias"   the version the alias points at (store_alias_set).
** STORE_NOT_FOUND when it addresses nothing. */
store_rc store_model_resolve(store *s, const char *ref, char *id);

/* store_model_create for the next version of m->name (one past its
** newest, in the same transaction): STORE_NOT_FOUND when the name has no
** versions (then nothing is inserted); m->version receives the number. */
store_rc store_model_create_version(store *s, store_model *m, int *replay);

/* The versions of name below before_version (0: from the newest), newest
** first, as store_model_list (seq is the row's: page on version instead). */
store_rc store_model_versions(store *s, const char *name, int before_version, int limit,
                              store_model *out, int *count, int *more);

typedef struct store_alias {
    char alias[STORE_NAME_MAX];
    char model_id[STORE_ID_MAX];
    int version;
    char set_at[STORE_TIME_MAX];
} store_alias;

/* Point name@alias at model model_id (a version of name: the caller
** checks), replacing where it pointed before. */
store_rc store_alias_set(store *s, const char *name, const char *alias, const char *model_id);
/* STORE_NOT_FOUND when name has no such alias. */
store_rc store_alias_delete(store *s, const char *name, const char *alias);
/* The aliases of name (only alias, when not NULL), by alias, into
** out[max]; *count receives how many. An alias goes with its version. */
store_rc store_alias_list(store *s, const char *name, const char *alias, store_alias *out, int max,
                          int *count);
/* The aliases pointing at model_id as a JSON array of strings into *json
** (malloc'd: free it). */
store_rc store_model_aliases(store *s, const char *model_id, char **json);

/* The tables that carry tags and notes. */
typedef enum {
    STORE_T_SIM,
    STORE_T_MODEL,
    STORE_T_DATASET,
    STORE_T_FIT,
    STORE_T_SWEEP,
    STORE_N_TABLES
} store_table;

typedef struct store_meta {
    char *tags;  /* owned: a JSON array of strings, "[]" when none */
    char *notes; /* owned, NULL when none */
} store_meta;

void store_meta_free(store_meta *m);
/* Tags and notes of row id of table t into *out (store_meta_free it on
** STORE_OK). */
store_rc store_meta_get(store *s, store_table t, const char *id, store_meta *out);
/* Set the tags (a JSON array as text, validated by spec_parse_meta; NULL
** keeps them) and, when set_notes, the notes (NULL clears them) of row id.
** STORE_NOT_FOUND when there is no such row. */
store_rc store_meta_set(store *s, store_table t, const char *id, const char *tags, int set_notes,
                        const char *notes);

/* What a list keeps; NULL members keep everything. Each is borrowed. */
typedef struct store_filter {
    const char *tags;           /* JSON array: rows carrying every one of them */
    const char *created_after;  /* exclusive bounds in store_now's format */
    const char *created_before; /* (it orders as text) */
    const char *name_prefix;    /* simulations, models, datasets */
    const char *status;         /* models, fits, sweeps: a state name */
    int status_code;            /* simulations: an ode_status, or -1 for any */
} store_filter;

/* Filtered lists: as store_sim_list (etc.) with f (NULL: no filter). */
store_rc store_sim_find(store *s, const store_filter *f, int64_t before, int limit, store_sim *out,
                        int *count, int *more);
store_rc store_model_find(store *s, const store_filter *f, int64_t before, int limit,
                          store_model *out, int *count, int *more);
store_rc store_dataset_find(store *s, const store_filter *f, int64_t before, int limit,
                            store_dataset *out, int *count, int *more);
store_rc store_fit_find(store *s, const store_filter *f, int64_t before, int limit, store_fit *out,
                        int *count, int *more);
store_rc store_sweep_find(store *s, const store_filter *f, int64_t before, int limit,
                          store_sweep *out, int *count, int *more);

/* ---- the job queue across kinds ---- */

/* A queued or running job of any kind: a training (kind "model", id the
** model's, name its name or ""), a fit or a sweep (name ""). */
typedef struct store_queue_item {
    char kind[8];
    char id[STORE_ID_MAX];
    char name[STORE_NAME_MAX];
    char state[STORE_STATE_MAX]; /* queued or running */
    char created_at[STORE_TIME_MAX];
    char started_at[STORE_TIME_MAX]; /* "" when it has not started */
    char *progress;                  /* the stored progress JSON, owned; NULL when none */
    long long work; /* planned: epochs over all windows, runs of a sweep, 1 for a fit */
} store_queue_item;

/* Jobs waiting for a worker, trainings, fits and sweeps together (the
** count --max-queued-jobs bounds) into *n. */
store_rc store_queue_depth(store *s, long long *n);

/* The same count per kind: counts[i] for kinds[i] ("model": trainings,
** "fit", "sweep"), i < n, 0 for a kind that is not one of those. Their
** sum is what store_queue_depth counts. */
store_rc store_queue_kinds(store *s, const char *const *kinds, long long *counts, int n);

/* Up to max (>= 1) jobs into a new array *items (store_queue_free it) of
** *n: the running ones, then the queued ones in the order the workers will
** claim them (fits, sweeps, trainings, oldest first each); *more = 1 when
** there were more than max. */
store_rc store_queue_list(store *s, int max, store_queue_item **items, int *n, int *more);

/* Release items[n] (NULL is fine). */
void store_queue_free(store_queue_item *items, int n);

/* Where a row of a filtered list is: what a bulk delete walks. */
typedef struct store_row_ref {
    int64_t seq;
    char id[STORE_ID_MAX];
} store_row_ref;

/* The seq and id of the rows of table t that f keeps, paged as
** store_sim_find (nothing to free). */
store_rc store_find_refs(store *s, store_table t, const store_filter *f, int64_t before, int limit,
                         store_row_ref *out, int *count, int *more);

#endif
