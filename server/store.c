/*
** store.c: SQLite storage for the daemon (see store.h).
**
** Statements are prepared once per connection, on first use, and kept in a
** table indexed by an enum, so that a request never pays for parsing SQL.
** Writes that must see a consistent state (delete with its reference check)
** run in BEGIN IMMEDIATE transactions: a deferred transaction that later
** tries to write can fail with SQLITE_BUSY without the busy handler ever
** running, which is exactly the "database is locked" error clients must
** never see.
*/
#include "store.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <time.h>

#include "embed.h"

#define STORE_BUSY_MS 10000

enum {
    ST_SIM_INSERT,
    ST_SIM_BY_REQUEST,
    ST_SIM_GET,
    ST_SIM_GET_SUMMARY,
    ST_SIM_LIST,
    ST_SIM_LIST_BEFORE,
    ST_SIM_DELETE,
    ST_SIM_MODELS,
    ST_SIM_MODEL_COUNT,
    ST_SIM_DELETE_MODELS,
    ST_USER_VERSION,
    ST_BEGIN,
    ST_COMMIT,
    ST_ROLLBACK,
    ST_COUNT_SIMS,
    ST_COUNT_MODELS,
    ST_MODEL_INSERT,
    ST_MODEL_IMPORT,
    ST_JOB_INSERT,
    ST_MODEL_BY_REQUEST,
    ST_MODEL_GET,
    ST_MODEL_GET_W,
    ST_MODEL_LIST,
    ST_MODEL_DELETE,
    ST_JOB_CANCEL_QUEUED,
    ST_JOB_CANCEL_FLAG,
    ST_JOB_STATE_OF_MODEL,
    ST_MODEL_SET_STATUS,
    ST_JOB_REQUEUE_ALL,
    ST_MODEL_REQUEUE_ALL,
    ST_JOB_NEXT,
    ST_JOB_START,
    ST_MODEL_STATUS_BY_JOB,
    ST_JOB_PROGRESS,
    ST_JOB_CHECKPOINT,
    ST_JOB_REQUEUE,
    ST_JOB_FINISH,
    ST_MODEL_FINISH,
    ST_JOB_CANCEL_REQ,
    ST_JOB_COUNTS,
    ST_HISTORY_ADD,
    ST_HISTORY_GET,
    ST__N
};

#define SIM_COLS                                                                                   \
    "seq, id, created_at, coalesce(request_id, ''), spec, status, n_points, stats, "               \
    "energy, seconds"

#define MODEL_COLS                                                                                 \
    "m.seq, m.id, coalesce(m.name, ''), m.created_at, m.updated_at,"                               \
    " coalesce(m.request_id, ''), coalesce(m.simulation_id, ''), m.status, m.spec,"                \
    " m.normalisation, m.metrics, m.timings, m.error, coalesce(j.id, ''), coalesce(j.state, ''),"  \
    " j.progress, j.losses, coalesce(j.cancel, 0), coalesce(j.attempts, 0),"                       \
    " coalesce(j.started_at, ''), coalesce(j.finished_at, ''), coalesce(j.checkpoint_epoch, -1)"

static const char *const store_sql[ST__N] = {
    [ST_SIM_INSERT] = "INSERT INTO simulations (id, created_at, request_id, spec, status, n_points,"
                      " stats, energy, seconds, t, x, theta, v, omega, energy_values)"
                      " VALUES (?1, ?2, nullif(?3, ''), ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12,"
                      " ?13, ?14, ?15)",
    [ST_SIM_BY_REQUEST] = "SELECT id FROM simulations WHERE request_id = ?1",
    [ST_SIM_GET] = "SELECT " SIM_COLS ", t, x, theta, v, omega, energy_values"
                   " FROM simulations WHERE id = ?1",
    [ST_SIM_GET_SUMMARY] = "SELECT " SIM_COLS " FROM simulations WHERE id = ?1",
    [ST_SIM_LIST] = "SELECT " SIM_COLS " FROM simulations ORDER BY seq DESC LIMIT ?1",
    [ST_SIM_LIST_BEFORE] = "SELECT " SIM_COLS " FROM simulations WHERE seq < ?2"
                           " ORDER BY seq DESC LIMIT ?1",
    [ST_SIM_DELETE] = "DELETE FROM simulations WHERE id = ?1",
    [ST_SIM_MODELS] = "SELECT id FROM models WHERE simulation_id = ?1 ORDER BY seq LIMIT ?2",
    [ST_SIM_MODEL_COUNT] = "SELECT count(*) FROM models WHERE simulation_id = ?1",
    [ST_SIM_DELETE_MODELS] = "DELETE FROM models WHERE simulation_id = ?1",
    [ST_USER_VERSION] = "PRAGMA user_version",
    [ST_BEGIN] = "BEGIN IMMEDIATE",
    [ST_COMMIT] = "COMMIT",
    [ST_ROLLBACK] = "ROLLBACK",
    [ST_COUNT_SIMS] = "SELECT count(*) FROM simulations",
    [ST_COUNT_MODELS] = "SELECT count(*) FROM models",
    [ST_MODEL_INSERT] = "INSERT INTO models (id, name, created_at, updated_at, request_id,"
                        " simulation_id, spec, status) VALUES (?1, nullif(?2, ''), ?3, ?3,"
                        " nullif(?4, ''), nullif(?5, ''), ?6, 'queued')",
    [ST_MODEL_IMPORT] = "INSERT INTO models (id, name, created_at, updated_at, request_id, spec,"
                        " status, normalisation, weights) VALUES (?1, nullif(?2, ''), ?3, ?3,"
                        " nullif(?4, ''), ?5, 'succeeded', ?6, ?7)",
    [ST_JOB_INSERT] =
        "INSERT INTO jobs (id, model_id, state, created_at) VALUES (?1, ?2, 'queued', ?3)",
    [ST_MODEL_BY_REQUEST] = "SELECT id FROM models WHERE request_id = ?1",
    [ST_MODEL_GET] = "SELECT " MODEL_COLS " FROM models m LEFT JOIN jobs j ON j.model_id = m.id"
                     " WHERE m.id = ?1 OR m.name = ?1 ORDER BY m.id = ?1 DESC LIMIT 1",
    [ST_MODEL_GET_W] = "SELECT " MODEL_COLS ", m.weights FROM models m LEFT JOIN jobs j ON"
                       " j.model_id = m.id WHERE m.id = ?1 OR m.name = ?1 ORDER BY m.id = ?1 DESC"
                       " LIMIT 1",
    [ST_MODEL_LIST] = "SELECT " MODEL_COLS " FROM models m LEFT JOIN jobs j ON j.model_id = m.id"
                      " WHERE (?2 IS NULL OR m.status = ?2) AND (?3 = 0 OR m.seq < ?3)"
                      " ORDER BY m.seq DESC LIMIT ?1",
    [ST_MODEL_DELETE] = "DELETE FROM models WHERE id = ?1",
    [ST_JOB_CANCEL_QUEUED] = "UPDATE jobs SET state = 'cancelled', cancel = 1, finished_at = ?2"
                             " WHERE model_id = ?1 AND state = 'queued'",
    [ST_JOB_CANCEL_FLAG] = "UPDATE jobs SET cancel = 1 WHERE model_id = ?1 AND state = 'running'",
    [ST_JOB_STATE_OF_MODEL] = "SELECT state FROM jobs WHERE model_id = ?1",
    [ST_MODEL_SET_STATUS] = "UPDATE models SET status = ?2, updated_at = ?3 WHERE id = ?1",
    [ST_JOB_REQUEUE_ALL] = "UPDATE jobs SET state = 'queued' WHERE state = 'running'",
    [ST_MODEL_REQUEUE_ALL] = "UPDATE models SET status = 'queued' WHERE status = 'running'",
    [ST_JOB_NEXT] =
        "SELECT j.id, j.model_id, m.spec, j.checkpoint, coalesce(j.checkpoint_epoch, -1),"
        " j.attempts FROM jobs j JOIN models m ON m.id = j.model_id"
        " WHERE j.state = 'queued' ORDER BY j.seq LIMIT 1",
    [ST_JOB_START] = "UPDATE jobs SET state = 'running', attempts = attempts + 1,"
                     " started_at = coalesce(started_at, ?2) WHERE id = ?1",
    [ST_MODEL_STATUS_BY_JOB] = "UPDATE models SET status = ?2, updated_at = ?3"
                               " WHERE id = (SELECT model_id FROM jobs WHERE id = ?1)",
    [ST_JOB_PROGRESS] = "UPDATE jobs SET progress = ?2, losses = ?3 WHERE id = ?1",
    [ST_JOB_CHECKPOINT] = "UPDATE jobs SET checkpoint = ?2, checkpoint_epoch = ?3,"
                          " checkpoint_at = ?4 WHERE id = ?1",
    [ST_JOB_REQUEUE] = "UPDATE jobs SET state = 'queued' WHERE id = ?1 AND state = 'running'",
    [ST_JOB_FINISH] = "UPDATE jobs SET state = ?2, error = ?3, finished_at = ?4, checkpoint = NULL"
                      " WHERE id = ?1",
    [ST_MODEL_FINISH] = "UPDATE models SET status = ?2, error = ?3, updated_at = ?4, weights = ?5,"
                        " normalisation = ?6, metrics = ?7, timings = ?8"
                        " WHERE id = (SELECT model_id FROM jobs WHERE id = ?1)",
    [ST_JOB_CANCEL_REQ] = "SELECT cancel FROM jobs WHERE id = ?1",
    [ST_JOB_COUNTS] = "SELECT state, count(*) FROM jobs GROUP BY state",
    [ST_HISTORY_ADD] =
        "INSERT OR REPLACE INTO history (model_id, win, phase, epoch, loss, loss_data,"
        " loss_physics, loss_ic, lr) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
    [ST_HISTORY_GET] = "SELECT win, phase, epoch, loss, loss_data, loss_physics, loss_ic, lr"
                       " FROM history WHERE model_id = ?1 ORDER BY win, phase, epoch",
};

struct store {
    sqlite3 *db;
    sqlite3_stmt *st[ST__N];
    char err[256];
};

/* ---- connection ---------------------------------------------------------- */

const char *store_errmsg(const store *s) { return s->err; }

static store_rc store_fail(store *s, int rc)
{
    snprintf(s->err, sizeof s->err, "%s", sqlite3_errmsg(s->db));
    /* extended result codes are on: SQLITE_BUSY_SNAPSHOT, _RECOVERY, ... */
    if ((rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED) return STORE_BUSY;
    if ((rc & 0xff) == SQLITE_CONSTRAINT) return STORE_CONFLICT;
    return STORE_ERROR;
}

/* mkdir -p of the folder holding path. */
static int store_make_parent(const char *path)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash || slash == dir) return 0;
    *slash = '\0';
    for (char *p = dir + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(dir, 0755) && errno != EEXIST) return -1;
        *p = '/';
    }
    if (mkdir(dir, 0755) && errno != EEXIST) return -1;
    return 0;
}

store *store_open(const char *path, char *err, size_t errsize)
{
    store *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, errsize, "out of memory");
        return NULL;
    }
    if (store_make_parent(path)) {
        snprintf(err, errsize, "cannot create the folder of %s: %s", path, strerror(errno));
        free(s);
        return NULL;
    }
    int rc = sqlite3_open_v2(
        path, &s->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_busy_timeout(s->db, STORE_BUSY_MS);
        sqlite3_extended_result_codes(s->db, 1);
        rc = sqlite3_exec(s->db,
                          "PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;"
                          " PRAGMA foreign_keys = ON;",
                          NULL, NULL, NULL);
    }
    if (rc != SQLITE_OK) {
        snprintf(err, errsize, "cannot open %s: %s", path,
                 s->db ? sqlite3_errmsg(s->db) : sqlite3_errstr(rc));
        sqlite3_close(s->db);
        free(s);
        return NULL;
    }
    return s;
}

void store_close(store *s)
{
    if (!s) return;
    for (int i = 0; i < ST__N; i++) sqlite3_finalize(s->st[i]);
    sqlite3_close(s->db);
    free(s);
}

/* The prepared statement k, reset and unbound, or NULL (s->err says why). */
static sqlite3_stmt *store_stmt(store *s, int k)
{
    if (!s->st[k]) {
        int rc =
            sqlite3_prepare_v3(s->db, store_sql[k], -1, SQLITE_PREPARE_PERSISTENT, &s->st[k], NULL);
        if (rc != SQLITE_OK) {
            snprintf(s->err, sizeof s->err, "prepare: %s", sqlite3_errmsg(s->db));
            return NULL;
        }
    }
    sqlite3_reset(s->st[k]);
    sqlite3_clear_bindings(s->st[k]);
    return s->st[k];
}

/* Run a statement that returns no rows. */
static store_rc store_exec(store *s, sqlite3_stmt *st)
{
    if (!st) return STORE_ERROR;
    int rc = sqlite3_step(st);
    store_rc r = (rc == SQLITE_DONE || rc == SQLITE_ROW) ? STORE_OK : store_fail(s, rc);
    sqlite3_reset(st);
    return r;
}

static store_rc store_begin(store *s) { return store_exec(s, store_stmt(s, ST_BEGIN)); }

static store_rc store_end(store *s, store_rc r)
{
    if (r == STORE_OK) {
        r = store_exec(s, store_stmt(s, ST_COMMIT));
        if (r == STORE_OK) return r;
    }
    if (!sqlite3_get_autocommit(s->db)) store_exec(s, store_stmt(s, ST_ROLLBACK));
    return r;
}

/* ---- migrations ------------------------------------------------------------ */

/* The embedded migration number n ("migrations/NNNN_name.sql"), or NULL. */
static const embed_file *store_migration(int n)
{
    char prefix[32];
    snprintf(prefix, sizeof prefix, "migrations/%04d_", n);
    for (size_t i = 0; i < embed_count; i++) {
        const char *name = embed_files[i].name;
        size_t len = strlen(name);
        if (!strncmp(name, prefix, strlen(prefix)) && len > 4 && !strcmp(name + len - 4, ".sql"))
            return &embed_files[i];
    }
    return NULL;
}

int store_latest_version(void)
{
    int n = 0;
    while (store_migration(n + 1)) n++;
    return n;
}

static int store_user_version(store *s, int *v)
{
    sqlite3_stmt *st = store_stmt(s, ST_USER_VERSION);
    if (!st || sqlite3_step(st) != SQLITE_ROW) return -1;
    *v = sqlite3_column_int(st, 0);
    sqlite3_reset(st);
    return 0;
}

int store_migrate(store *s, int *from, int *to, char *err, size_t errsize)
{
    int latest = store_latest_version(), v = 0;
    char *msg = NULL, sql[64];
    if (store_begin(s) != STORE_OK || store_user_version(s, &v)) {
        snprintf(err, errsize, "cannot read the schema version: %s", sqlite3_errmsg(s->db));
        store_end(s, STORE_ERROR);
        return -1;
    }
    if (from) *from = v;
    if (to) *to = v;
    if (v > latest) {
        snprintf(err, errsize,
                 "the database has schema version %d but this binary knows only "
                 "versions up to %d: it was written by a newer pendulumd; upgrade the binary "
                 "or restore a backup",
                 v, latest);
        store_end(s, STORE_ERROR);
        return -1;
    }
    for (int n = v + 1; n <= latest; n++) {
        const embed_file *f = store_migration(n);
        if (sqlite3_exec(s->db, (const char *)f->data, NULL, NULL, &msg) != SQLITE_OK) {
            snprintf(err, errsize, "migration %s failed: %s", f->name, msg ? msg : "?");
            sqlite3_free(msg);
            store_end(s, STORE_ERROR);
            return -1;
        }
    }
    snprintf(sql, sizeof sql, "PRAGMA user_version = %d", latest);
    if (sqlite3_exec(s->db, sql, NULL, NULL, NULL) != SQLITE_OK || store_end(s, STORE_OK)) {
        snprintf(err, errsize, "cannot commit the migrations: %s", sqlite3_errmsg(s->db));
        store_end(s, STORE_ERROR);
        return -1;
    }
    if (to) *to = latest;
    return 0;
}

int store_ping(store *s)
{
    int v;
    return (store_user_version(s, &v) == 0 && v == store_latest_version()) ? 0 : -1;
}

/* ---- ids and times --------------------------------------------------------- */

void store_new_id(const char *prefix, char *id)
{
    unsigned char r[10];
    size_t got = 0;
    while (got < sizeof r) {
        ssize_t n = getrandom(r + got, sizeof r - got, 0);
        if (n > 0)
            got += (size_t)n;
        else if (errno != EINTR)
            break;
    }
    if (got < sizeof r) { /* no entropy source: time and address still make it unique enough */
        struct timeval tv;
        gettimeofday(&tv, NULL);
        uint64_t x = ((uint64_t)tv.tv_sec * 1000000u + (uint64_t)tv.tv_usec) ^ (uintptr_t)id;
        memcpy(r, &x, 8);
    }
    int o = snprintf(id, STORE_ID_MAX, "%s_", prefix);
    for (size_t i = 0; i < sizeof r && o + 2 < STORE_ID_MAX; i++)
        o += snprintf(id + o, (size_t)(STORE_ID_MAX - o), "%02x", r[i]);
}

void store_now(char *buf)
{
    struct timeval tv;
    struct tm tm;
    gettimeofday(&tv, NULL);
    gmtime_r(&tv.tv_sec, &tm);
    size_t n = strftime(buf, STORE_TIME_MAX, "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(buf + n, STORE_TIME_MAX - n, ".%03dZ", (int)(tv.tv_usec / 1000) % 1000);
}

/* ---- float64 arrays as little-endian BLOBs --------------------------------- */

static unsigned char *store_pack(const double *v, size_t n)
{
    unsigned char *b = malloc(n ? n * 8 : 1);
    for (size_t i = 0; b && i < n; i++) {
        uint64_t u;
        memcpy(&u, &v[i], 8);
        for (int k = 0; k < 8; k++) b[i * 8 + (size_t)k] = (unsigned char)(u >> (8 * k));
    }
    return b;
}

/* Column col as n doubles into out; -1 when its size is not n * 8. */
static int store_unpack(sqlite3_stmt *st, int col, double *out, size_t n)
{
    const unsigned char *b = sqlite3_column_blob(st, col);
    if ((size_t)sqlite3_column_bytes(st, col) != n * 8 || (n && !b)) return -1;
    for (size_t i = 0; i < n; i++) {
        uint64_t u = 0;
        for (int k = 0; k < 8; k++) u |= (uint64_t)b[i * 8 + (size_t)k] << (8 * k);
        memcpy(&out[i], &u, 8);
    }
    return 0;
}

static int store_bind_doubles(sqlite3_stmt *st, int idx, const double *v, size_t n)
{
    unsigned char *b = store_pack(v, n);
    if (!b) return SQLITE_NOMEM;
    return sqlite3_bind_blob64(st, idx, b, (sqlite3_uint64)n * 8, free);
}

static char *store_text_dup(sqlite3_stmt *st, int col)
{
    const unsigned char *t = sqlite3_column_text(st, col);
    return strdup(t ? (const char *)t : "");
}

static void store_copy_text(sqlite3_stmt *st, int col, char *dst, size_t size)
{
    const unsigned char *t = sqlite3_column_text(st, col);
    snprintf(dst, size, "%s", t ? (const char *)t : "");
}

/* Step a one-row query: STORE_OK on its row, STORE_NOT_FOUND when empty. */
static store_rc store_step_row(store *s, sqlite3_stmt *st)
{
    int rc = sqlite3_step(st);
    return rc == SQLITE_ROW ? STORE_OK : rc == SQLITE_DONE ? STORE_NOT_FOUND : store_fail(s, rc);
}

/* The id column of the row whose request_id is request_id (statement k). */
static store_rc store_id_by_request(store *s, int k, const char *request_id, char *id)
{
    sqlite3_stmt *st = store_stmt(s, k);
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, request_id, -1, SQLITE_STATIC);
    store_rc r = store_step_row(s, st);
    if (r == STORE_OK) store_copy_text(st, 0, id, STORE_ID_MAX);
    sqlite3_reset(st);
    return r;
}

/* ---- pool -------------------------------------------------------------------- */

struct store_pool {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int n, free_n;
    store **all, **free_list;
};

store_pool *store_pool_open(const char *path, int n, char *err, size_t errsize)
{
    store_pool *p = calloc(1, sizeof *p);
    if (!p || !(p->all = calloc((size_t)n, sizeof(store *))) ||
        !(p->free_list = calloc((size_t)n, sizeof(store *)))) {
        snprintf(err, errsize, "out of memory");
        if (p) free(p->all);
        free(p);
        return NULL;
    }
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, NULL);
    for (int i = 0; i < n; i++) {
        if (!(p->all[i] = store_open(path, err, errsize))) {
            store_pool_close(p);
            return NULL;
        }
        p->free_list[p->free_n++] = p->all[i];
        p->n++;
    }
    return p;
}

void store_pool_close(store_pool *p)
{
    if (!p) return;
    for (int i = 0; i < p->n; i++) store_close(p->all[i]);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->cv);
    free(p->all);
    free(p->free_list);
    free(p);
}

store *store_pool_get(store_pool *p)
{
    pthread_mutex_lock(&p->mu);
    while (p->free_n == 0) pthread_cond_wait(&p->cv, &p->mu);
    store *s = p->free_list[--p->free_n];
    pthread_mutex_unlock(&p->mu);
    return s;
}

void store_pool_put(store_pool *p, store *s)
{
    pthread_mutex_lock(&p->mu);
    p->free_list[p->free_n++] = s;
    pthread_cond_signal(&p->cv);
    pthread_mutex_unlock(&p->mu);
}

/* ---- simulations ----------------------------------------------------------- */

void store_sim_free(store_sim *r)
{
    free(r->spec_json);
    free(r->stats_json);
    free(r->t);
    free(r->y);
    free(r->e);
    r->spec_json = r->stats_json = NULL;
    r->t = r->y = r->e = NULL;
}

store_rc store_sim_insert(store *s, store_sim *r)
{
    sqlite3_stmt *st = store_stmt(s, ST_SIM_INSERT);
    if (!st) return STORE_ERROR;
    store_new_id("sim", r->id);
    store_now(r->created_at);
    size_t n = r->n;
    int rc = sqlite3_bind_text(st, 1, r->id, -1, SQLITE_TRANSIENT);
    rc |= sqlite3_bind_text(st, 2, r->created_at, -1, SQLITE_TRANSIENT);
    rc |= sqlite3_bind_text(st, 3, r->request_id, -1, SQLITE_TRANSIENT);
    rc |= sqlite3_bind_text(st, 4, r->spec_json, -1, SQLITE_TRANSIENT);
    rc |= sqlite3_bind_int(st, 5, r->status);
    rc |= sqlite3_bind_int64(st, 6, (sqlite3_int64)n);
    rc |= sqlite3_bind_text(st, 7, r->stats_json, -1, SQLITE_TRANSIENT);
    rc |= store_bind_doubles(st, 8, r->energy, 3);
    rc |= sqlite3_bind_double(st, 9, r->seconds);
    rc |= store_bind_doubles(st, 10, r->t, n);
    for (int c = 0; c < 4; c++) rc |= store_bind_doubles(st, 11 + c, r->y + (size_t)c * n, n);
    rc |= store_bind_doubles(st, 15, r->e, n);
    if (rc != SQLITE_OK) {
        snprintf(s->err, sizeof s->err, "cannot bind the simulation: out of memory");
        return STORE_ERROR;
    }
    store_rc res = store_exec(s, st);
    sqlite3_clear_bindings(st); /* release the BLOB copies now */
    if (res == STORE_CONFLICT && r->request_id[0])
        return store_sim_by_request(s, r->request_id, r->id) == STORE_OK ? STORE_CONFLICT
                                                                         : STORE_ERROR;
    if (res == STORE_OK) r->seq = sqlite3_last_insert_rowid(s->db);
    return res;
}

store_rc store_sim_by_request(store *s, const char *request_id, char *id)
{
    return store_id_by_request(s, ST_SIM_BY_REQUEST, request_id, id);
}

/* The SIM_COLS of the current row into *out (arrays untouched). */
static int store_sim_row(sqlite3_stmt *st, store_sim *out)
{
    out->seq = sqlite3_column_int64(st, 0);
    store_copy_text(st, 1, out->id, sizeof out->id);
    store_copy_text(st, 2, out->created_at, sizeof out->created_at);
    store_copy_text(st, 3, out->request_id, sizeof out->request_id);
    out->spec_json = store_text_dup(st, 4);
    out->status = sqlite3_column_int(st, 5);
    out->n = (size_t)sqlite3_column_int64(st, 6);
    out->stats_json = store_text_dup(st, 7);
    out->seconds = sqlite3_column_double(st, 9);
    if (!out->spec_json || !out->stats_json) return -1;
    return store_unpack(st, 8, out->energy, 3);
}

static int store_sim_arrays(sqlite3_stmt *st, store_sim *out)
{
    size_t n = out->n;
    out->t = malloc((n ? n : 1) * sizeof(double));
    out->y = malloc((n ? 4 * n : 1) * sizeof(double));
    out->e = malloc((n ? n : 1) * sizeof(double));
    if (!out->t || !out->y || !out->e || store_unpack(st, 10, out->t, n)) return -1;
    for (int c = 0; c < 4; c++)
        if (store_unpack(st, 11 + c, out->y + (size_t)c * n, n)) return -1;
    return store_unpack(st, 15, out->e, n);
}

store_rc store_sim_get(store *s, const char *id, int with_arrays, store_sim *out)
{
    sqlite3_stmt *st = store_stmt(s, with_arrays ? ST_SIM_GET : ST_SIM_GET_SUMMARY);
    memset(out, 0, sizeof *out);
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    store_rc r = store_step_row(s, st);
    if (r == STORE_OK && (store_sim_row(st, out) || (with_arrays && store_sim_arrays(st, out)))) {
        snprintf(s->err, sizeof s->err, "simulation %s: corrupt row or out of memory", id);
        store_sim_free(out);
        r = STORE_ERROR;
    }
    sqlite3_reset(st);
    return r;
}

store_rc store_sim_list(store *s, int64_t before, int limit, store_sim *out, int *count, int *more)
{
    sqlite3_stmt *st = store_stmt(s, before > 0 ? ST_SIM_LIST_BEFORE : ST_SIM_LIST);
    int rc, n = 0;
    *count = 0;
    *more = 0;
    if (!st) return STORE_ERROR;
    sqlite3_bind_int(st, 1, limit + 1); /* one more tells whether there is a next page */
    if (before > 0) sqlite3_bind_int64(st, 2, before);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (n == limit) {
            *more = 1;
            break;
        }
        memset(&out[n], 0, sizeof out[n]);
        if (store_sim_row(st, &out[n])) {
            store_sim_free(&out[n]);
            rc = SQLITE_NOMEM;
            break;
        }
        n++;
    }
    store_rc r = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : store_fail(s, rc);
    sqlite3_reset(st);
    if (r != STORE_OK) {
        for (int i = 0; i < n; i++) store_sim_free(&out[i]);
        return r;
    }
    *count = n;
    return STORE_OK;
}

static store_rc store_count_by_id(store *s, int k, const char *id, int64_t *n)
{
    sqlite3_stmt *st = store_stmt(s, k);
    if (!st) return STORE_ERROR;
    if (id) sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    store_rc r = rc == SQLITE_ROW ? STORE_OK : store_fail(s, rc);
    if (r == STORE_OK) *n = sqlite3_column_int64(st, 0);
    sqlite3_reset(st);
    return r;
}

store_rc store_sim_delete(store *s, const char *id, int cascade)
{
    int64_t refs = 0;
    sqlite3_stmt *st;
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    r = store_count_by_id(s, ST_SIM_MODEL_COUNT, id, &refs);
    if (r == STORE_OK && refs > 0) {
        if (!cascade) {
            snprintf(s->err, sizeof s->err, "%lld model(s) reference simulation %s",
                     (long long)refs, id);
            r = STORE_CONFLICT;
        } else if ((st = store_stmt(s, ST_SIM_DELETE_MODELS))) {
            sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
            r = store_exec(s, st);
        } else {
            r = STORE_ERROR;
        }
    }
    if (r == STORE_OK && (st = store_stmt(s, ST_SIM_DELETE))) {
        sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
        r = store_exec(s, st);
        if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    } else if (r == STORE_OK) {
        r = STORE_ERROR;
    }
    if (r == STORE_NOT_FOUND || r == STORE_CONFLICT) {
        store_end(s, STORE_ERROR); /* roll back; keep the reason */
        return r;
    }
    return store_end(s, r);
}

store_rc store_sim_models(store *s, const char *sim_id, char (*ids)[STORE_ID_MAX], int max,
                          int *count)
{
    sqlite3_stmt *st = store_stmt(s, ST_SIM_MODELS);
    int rc, n = 0;
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, sim_id, -1, SQLITE_STATIC);
    sqlite3_bind_int(st, 2, max);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW && n < max)
        store_copy_text(st, 0, ids[n++], STORE_ID_MAX);
    store_rc r = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : store_fail(s, rc);
    sqlite3_reset(st);
    *count = n;
    return r;
}

store_rc store_count(store *s, const char *table, int64_t *n)
{
    int k = !strcmp(table, "models") ? ST_COUNT_MODELS : ST_COUNT_SIMS;
    return store_count_by_id(s, k, NULL, n);
}

/* ---- models and jobs ------------------------------------------------------- */

static char *store_text_or_null(sqlite3_stmt *st, int col)
{
    return sqlite3_column_type(st, col) == SQLITE_NULL ? NULL : store_text_dup(st, col);
}

void store_model_free(store_model *m)
{
    free(m->spec_json);
    free(m->normalisation);
    free(m->metrics);
    free(m->timings);
    free(m->error);
    free(m->weights);
    free(m->progress);
    free(m->losses);
    m->spec_json = m->normalisation = m->metrics = m->timings = m->error = NULL;
    m->progress = m->losses = NULL;
    m->weights = NULL;
}

static int store_model_row(sqlite3_stmt *st, store_model *m, int with_weights)
{
    memset(m, 0, sizeof *m);
    m->seq = sqlite3_column_int64(st, 0);
    store_copy_text(st, 1, m->id, sizeof m->id);
    store_copy_text(st, 2, m->name, sizeof m->name);
    store_copy_text(st, 3, m->created_at, sizeof m->created_at);
    store_copy_text(st, 4, m->updated_at, sizeof m->updated_at);
    store_copy_text(st, 5, m->request_id, sizeof m->request_id);
    store_copy_text(st, 6, m->simulation_id, sizeof m->simulation_id);
    store_copy_text(st, 7, m->status, sizeof m->status);
    m->spec_json = store_text_dup(st, 8);
    m->normalisation = store_text_or_null(st, 9);
    m->metrics = store_text_or_null(st, 10);
    m->timings = store_text_or_null(st, 11);
    m->error = store_text_or_null(st, 12);
    store_copy_text(st, 13, m->job_id, sizeof m->job_id);
    store_copy_text(st, 14, m->job_state, sizeof m->job_state);
    m->progress = store_text_or_null(st, 15);
    m->losses = store_text_or_null(st, 16);
    m->cancel = sqlite3_column_int(st, 17);
    m->attempts = sqlite3_column_int(st, 18);
    store_copy_text(st, 19, m->started_at, sizeof m->started_at);
    store_copy_text(st, 20, m->finished_at, sizeof m->finished_at);
    m->checkpoint_epoch = sqlite3_column_int64(st, 21);
    if (with_weights && sqlite3_column_type(st, 22) != SQLITE_NULL) {
        size_t n = (size_t)sqlite3_column_bytes(st, 22);
        const void *b = sqlite3_column_blob(st, 22);
        if (!(m->weights = malloc(n ? n : 1))) return -1;
        if (n) memcpy(m->weights, b, n);
        m->weights_len = n;
    }
    return m->spec_json ? 0 : -1;
}

/* Replay check shared by create and import: inside the transaction. */
static store_rc store_model_replay(store *s, store_model *m, int *replay)
{
    *replay = 0;
    if (!m->request_id[0]) return STORE_OK;
    store_rc r = store_id_by_request(s, ST_MODEL_BY_REQUEST, m->request_id, m->id);
    if (r == STORE_OK) {
        *replay = 1;
        return STORE_CONFLICT;
    }
    return r == STORE_NOT_FOUND ? STORE_OK : r;
}

/* The common start of inserting a new model row (create and import): the
** replay check, a fresh id and timestamps, the status, and columns 1-4 (id,
** name, created_at, request_id) bound on statement `which`. NULL with *r
** set when the insert must not go on. Inside the caller's transaction. */
static sqlite3_stmt *store_model_start(store *s, store_model *m, int *replay, int which,
                                       const char *status, store_rc *r)
{
    *r = store_model_replay(s, m, replay);
    if (*r != STORE_OK) return NULL;
    sqlite3_stmt *st = store_stmt(s, which);
    if (!st) {
        *r = STORE_ERROR;
        return NULL;
    }
    store_new_id("mdl", m->id);
    store_now(m->created_at);
    snprintf(m->updated_at, sizeof m->updated_at, "%s", m->created_at);
    snprintf(m->status, sizeof m->status, "%s", status);
    sqlite3_bind_text(st, 1, m->id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, m->name, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, m->created_at, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, m->request_id, -1, SQLITE_STATIC);
    return st;
}

store_rc store_model_create(store *s, store_model *m, int *replay)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    sqlite3_stmt *st = store_model_start(s, m, replay, ST_MODEL_INSERT, "queued", &r);
    if (st) {
        sqlite3_bind_text(st, 5, m->simulation_id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 6, m->spec_json, -1, SQLITE_STATIC);
        r = store_exec(s, st);
    }
    if (r == STORE_OK && (st = store_stmt(s, ST_JOB_INSERT))) {
        store_new_id("job", m->job_id);
        snprintf(m->job_state, sizeof m->job_state, "queued");
        sqlite3_bind_text(st, 1, m->job_id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, m->id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 3, m->created_at, -1, SQLITE_STATIC);
        r = store_exec(s, st);
    }
    return store_end(s, r);
}

store_rc store_model_import(store *s, store_model *m, int *replay)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    sqlite3_stmt *st = store_model_start(s, m, replay, ST_MODEL_IMPORT, "succeeded", &r);
    if (st) {
        sqlite3_bind_text(st, 5, m->spec_json, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 6, m->normalisation, -1, SQLITE_STATIC);
        sqlite3_bind_blob64(st, 7, m->weights, (sqlite3_uint64)m->weights_len, SQLITE_STATIC);
        r = store_exec(s, st);
    }
    return store_end(s, r);
}

store_rc store_model_get(store *s, const char *id_or_name, int with_weights, store_model *out)
{
    sqlite3_stmt *st = store_stmt(s, with_weights ? ST_MODEL_GET_W : ST_MODEL_GET);
    memset(out, 0, sizeof *out);
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, id_or_name, -1, SQLITE_STATIC);
    store_rc r = store_step_row(s, st);
    if (r == STORE_OK && store_model_row(st, out, with_weights)) {
        store_model_free(out);
        snprintf(s->err, sizeof s->err, "out of memory reading model %s", id_or_name);
        r = STORE_ERROR;
    }
    sqlite3_reset(st);
    return r;
}

store_rc store_model_list(store *s, const char *status, int64_t before, int limit, store_model *out,
                          int *count, int *more)
{
    sqlite3_stmt *st = store_stmt(s, ST_MODEL_LIST);
    int rc, n = 0;
    *count = *more = 0;
    if (!st) return STORE_ERROR;
    sqlite3_bind_int(st, 1, limit + 1);
    if (status) sqlite3_bind_text(st, 2, status, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 3, before);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (n == limit) {
            *more = 1;
            break;
        }
        if (store_model_row(st, &out[n], 0)) {
            store_model_free(&out[n]);
            rc = SQLITE_NOMEM;
            break;
        }
        n++;
    }
    store_rc r = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : store_fail(s, rc);
    sqlite3_reset(st);
    if (r != STORE_OK) {
        for (int i = 0; i < n; i++) store_model_free(&out[i]);
        return r;
    }
    *count = n;
    return STORE_OK;
}

static store_rc store_exec_id(store *s, int k, const char *id)
{
    sqlite3_stmt *st = store_stmt(s, k);
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    return store_exec(s, st);
}

store_rc store_model_delete(store *s, const char *id)
{
    store_rc r = store_exec_id(s, ST_MODEL_DELETE, id);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return r;
}

/* UPDATE models SET status = ? for a model id (or, by_job, a job id). */
static store_rc store_set_model_status(store *s, const char *id, int by_job, const char *status)
{
    char now[STORE_TIME_MAX];
    sqlite3_stmt *st = store_stmt(s, by_job ? ST_MODEL_STATUS_BY_JOB : ST_MODEL_SET_STATUS);
    if (!st) return STORE_ERROR;
    store_now(now);
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, status, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, now, -1, SQLITE_TRANSIENT);
    return store_exec(s, st);
}

store_rc store_job_cancel(store *s, const char *model_id, int *now)
{
    char ts[STORE_TIME_MAX];
    store_rc r = store_begin(s);
    sqlite3_stmt *st;
    *now = 0;
    if (r != STORE_OK) return r;
    if (!(st = store_stmt(s, ST_JOB_CANCEL_QUEUED))) return store_end(s, STORE_ERROR);
    store_now(ts);
    sqlite3_bind_text(st, 1, model_id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, ts, -1, SQLITE_TRANSIENT);
    r = store_exec(s, st);
    if (r == STORE_OK && sqlite3_changes(s->db) == 1) {
        *now = 1;
        r = store_set_model_status(s, model_id, 0, "cancelled");
    } else if (r == STORE_OK) {
        r = store_exec_id(s, ST_JOB_CANCEL_FLAG, model_id);
        if (r == STORE_OK && sqlite3_changes(s->db) == 0) {
            snprintf(s->err, sizeof s->err, "the job has already ended");
            r = STORE_CONFLICT;
        }
    }
    return store_end(s, r);
}

store_rc store_job_requeue_running(store *s, int *n)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    r = store_exec(s, store_stmt(s, ST_JOB_REQUEUE_ALL));
    *n = r == STORE_OK ? sqlite3_changes(s->db) : 0;
    if (r == STORE_OK) r = store_exec(s, store_stmt(s, ST_MODEL_REQUEUE_ALL));
    return store_end(s, r);
}

void store_job_free(store_job *j)
{
    free(j->spec_json);
    free(j->checkpoint);
    j->spec_json = NULL;
    j->checkpoint = NULL;
}

store_rc store_job_claim(store *s, store_job *out)
{
    char now[STORE_TIME_MAX];
    memset(out, 0, sizeof *out);
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    sqlite3_stmt *st = store_stmt(s, ST_JOB_NEXT);
    r = st ? store_step_row(s, st) : STORE_ERROR;
    if (r == STORE_OK) {
        store_copy_text(st, 0, out->id, sizeof out->id);
        store_copy_text(st, 1, out->model_id, sizeof out->model_id);
        out->spec_json = store_text_dup(st, 2);
        size_t n = (size_t)sqlite3_column_bytes(st, 3);
        if (sqlite3_column_type(st, 3) != SQLITE_NULL && n) {
            out->checkpoint = malloc(n);
            if (out->checkpoint) memcpy(out->checkpoint, sqlite3_column_blob(st, 3), n);
            out->checkpoint_len = n;
        }
        out->checkpoint_epoch = sqlite3_column_int64(st, 4);
        out->attempts = sqlite3_column_int(st, 5) + 1;
        if (!out->spec_json || (n && !out->checkpoint)) r = STORE_ERROR;
    }
    if (st) sqlite3_reset(st);
    if (r == STORE_OK && (st = store_stmt(s, ST_JOB_START))) {
        store_now(now);
        sqlite3_bind_text(st, 1, out->id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, now, -1, SQLITE_STATIC);
        r = store_exec(s, st);
    }
    if (r == STORE_OK) r = store_set_model_status(s, out->id, 1, "running");
    r = store_end(s, r);
    if (r != STORE_OK) store_job_free(out);
    return r;
}

store_rc store_job_progress(store *s, const char *job_id, const char *progress, const char *losses)
{
    sqlite3_stmt *st = store_stmt(s, ST_JOB_PROGRESS);
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, job_id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, progress, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, losses, -1, SQLITE_STATIC);
    return store_exec(s, st);
}

store_rc store_job_checkpoint(store *s, const char *job_id, const unsigned char *buf, size_t len,
                              long long epoch)
{
    char now[STORE_TIME_MAX];
    sqlite3_stmt *st = store_stmt(s, ST_JOB_CHECKPOINT);
    if (!st) return STORE_ERROR;
    store_now(now);
    sqlite3_bind_text(st, 1, job_id, -1, SQLITE_STATIC);
    sqlite3_bind_blob64(st, 2, buf, (sqlite3_uint64)len, SQLITE_STATIC);
    sqlite3_bind_int64(st, 3, epoch);
    sqlite3_bind_text(st, 4, now, -1, SQLITE_STATIC);
    return store_exec(s, st);
}

store_rc store_job_requeue(store *s, const char *job_id)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    r = store_exec_id(s, ST_JOB_REQUEUE, job_id);
    if (r == STORE_OK) r = store_set_model_status(s, job_id, 1, "queued");
    return store_end(s, r);
}

store_rc store_job_finish(store *s, const char *job_id, const char *state, const char *error,
                          const unsigned char *weights, size_t weights_len,
                          const char *normalisation, const char *figures, const char *timings)
{
    char now[STORE_TIME_MAX];
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_now(now);
    sqlite3_stmt *st = store_stmt(s, ST_JOB_FINISH);
    if (!st) return store_end(s, STORE_ERROR);
    sqlite3_bind_text(st, 1, job_id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, state, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, error, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, now, -1, SQLITE_STATIC);
    r = store_exec(s, st);
    if (r == STORE_OK && (st = store_stmt(s, ST_MODEL_FINISH))) {
        sqlite3_bind_text(st, 1, job_id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, state, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 3, error, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 4, now, -1, SQLITE_STATIC);
        if (weights)
            sqlite3_bind_blob64(st, 5, weights, (sqlite3_uint64)weights_len, SQLITE_STATIC);
        sqlite3_bind_text(st, 6, normalisation, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 7, figures, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 8, timings, -1, SQLITE_STATIC);
        r = store_exec(s, st);
    } else if (r == STORE_OK) {
        r = STORE_ERROR;
    }
    return store_end(s, r);
}

store_rc store_job_cancel_requested(store *s, const char *job_id, int *cancel)
{
    sqlite3_stmt *st = store_stmt(s, ST_JOB_CANCEL_REQ);
    if (!st) return STORE_ERROR;
    sqlite3_bind_text(st, 1, job_id, -1, SQLITE_STATIC);
    store_rc r = store_step_row(s, st);
    *cancel = r == STORE_OK ? sqlite3_column_int(st, 0) : 0;
    sqlite3_reset(st);
    return r;
}

store_rc store_job_counts(store *s, const char *const *names, long long *counts, int n)
{
    sqlite3_stmt *st = store_stmt(s, ST_JOB_COUNTS);
    int rc;
    for (int i = 0; i < n; i++) counts[i] = 0;
    if (!st) return STORE_ERROR;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *state = (const char *)sqlite3_column_text(st, 0);
        for (int i = 0; i < n && state; i++)
            if (!strcmp(state, names[i])) counts[i] = sqlite3_column_int64(st, 1);
    }
    store_rc r = rc == SQLITE_DONE ? STORE_OK : store_fail(s, rc);
    sqlite3_reset(st);
    return r;
}

/* ---- history --------------------------------------------------------------------- */

static void store_bind_real_or_null(sqlite3_stmt *st, int idx, double v)
{
    if (v == v && v - v == 0.0)
        sqlite3_bind_double(st, idx, v); /* finite */
    else
        sqlite3_bind_null(st, idx);
}

static double store_real_or_nan(sqlite3_stmt *st, int col)
{
    return sqlite3_column_type(st, col) == SQLITE_NULL ? (double)NAN
                                                       : sqlite3_column_double(st, col);
}

store_rc store_history_add(store *s, const char *model_id, const store_history_row *rows, int n)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    for (int i = 0; i < n && r == STORE_OK; i++) {
        sqlite3_stmt *st = store_stmt(s, ST_HISTORY_ADD);
        if (!st) {
            r = STORE_ERROR;
            break;
        }
        sqlite3_bind_text(st, 1, model_id, -1, SQLITE_STATIC);
        sqlite3_bind_int(st, 2, rows[i].window);
        sqlite3_bind_int(st, 3, rows[i].phase);
        sqlite3_bind_int64(st, 4, rows[i].epoch);
        store_bind_real_or_null(st, 5, rows[i].loss);
        store_bind_real_or_null(st, 6, rows[i].loss_data);
        store_bind_real_or_null(st, 7, rows[i].loss_physics);
        store_bind_real_or_null(st, 8, rows[i].loss_ic);
        store_bind_real_or_null(st, 9, rows[i].lr);
        r = store_exec(s, st);
    }
    return store_end(s, r);
}

store_rc store_history_get(store *s, const char *model_id, store_history_row **rows, size_t *n)
{
    sqlite3_stmt *st = store_stmt(s, ST_HISTORY_GET);
    size_t cap = 256, k = 0;
    int rc;
    *rows = NULL;
    *n = 0;
    if (!st) return STORE_ERROR;
    store_history_row *v = malloc(cap * sizeof *v);
    if (!v) return STORE_ERROR;
    sqlite3_bind_text(st, 1, model_id, -1, SQLITE_STATIC);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (k == cap) {
            store_history_row *nv = realloc(v, 2 * cap * sizeof *v);
            if (!nv) {
                rc = SQLITE_NOMEM;
                break;
            }
            v = nv;
            cap *= 2;
        }
        v[k].window = sqlite3_column_int(st, 0);
        v[k].phase = sqlite3_column_int(st, 1);
        v[k].epoch = sqlite3_column_int64(st, 2);
        v[k].loss = store_real_or_nan(st, 3);
        v[k].loss_data = store_real_or_nan(st, 4);
        v[k].loss_physics = store_real_or_nan(st, 5);
        v[k].loss_ic = store_real_or_nan(st, 6);
        v[k].lr = store_real_or_nan(st, 7);
        k++;
    }
    store_rc r = rc == SQLITE_DONE ? STORE_OK : store_fail(s, rc);
    sqlite3_reset(st);
    if (r != STORE_OK) {
        free(v);
        return r;
    }
    *rows = v;
    *n = k;
    return STORE_OK;
}
