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
** (store_errmsg).
*/
#ifndef STORE_H
#define STORE_H

#include <stddef.h>
#include <stdint.h>

#include "spec.h"

#define STORE_ID_MAX 32   /* "sim_" + 20 hex digits + NUL fits */
#define STORE_TIME_MAX 32 /* "2024-01-31T12:34:56.789Z" */

typedef enum {
    STORE_OK = 0,
    STORE_NOT_FOUND,
    STORE_CONFLICT, /* unique key or reference in the way (see each function) */
    STORE_BUSY,     /* locked past the busy timeout */
    STORE_ERROR     /* anything else: store_errmsg says what */
} store_rc;

typedef struct store store;

/* Open a connection to the database file at path (created if missing; its
** folder too). Returns NULL with the reason in err. */
store *store_open(const char *path, char *err, size_t errsize);
void store_close(store *s); /* finalizes the statements; NULL is a no-op */

/* Last error message of this connection (static until the next call). */
const char *store_errmsg(const store *s);

/* Highest migration number compiled into the binary. */
int store_latest_version(void);

/* Bring the schema up to date. *from and *to (may be NULL) receive the
** versions before and after. Returns 0, or -1 with err filled (including
** "database is newer than this binary"). */
int store_migrate(store *s, int *from, int *to, char *err, size_t errsize);

/* 0 when the database answers and its schema is at store_latest_version. */
int store_ping(store *s);

/* A new random id "PREFIX_" + 20 hex digits into id[STORE_ID_MAX]. */
void store_new_id(const char *prefix, char *id);
/* The current UTC time as RFC 3339 with milliseconds. */
void store_now(char *buf);

/* ---- pool of connections for the request threads ---- */

typedef struct store_pool store_pool;

/* n connections to path, migrated already by the caller. NULL + err. */
store_pool *store_pool_open(const char *path, int n, char *err, size_t errsize);
void store_pool_close(store_pool *p);
/* Borrow a connection (waits while all are out) and give it back. */
store *store_pool_get(store_pool *p);
void store_pool_put(store_pool *p, store *s);

/* ---- simulations ---- */

typedef struct store_sim {
    int64_t seq;
    char id[STORE_ID_MAX];
    char created_at[STORE_TIME_MAX];
    char request_id[SPEC_REQUEST_ID_MAX + 1]; /* "" when none */
    char *spec_json;        /* owned: the spec with defaults filled in */
    char *stats_json;       /* owned */
    int status;             /* ode_status */
    size_t n;               /* points */
    double energy[3];       /* initial, final, max_rel_drift */
    double seconds;
    double *t, *y, *e;      /* owned; NULL in summaries. y holds 4 columns of n */
} store_sim;

void store_sim_free(store_sim *r); /* frees the owned members, not r */

/* Insert r (id and created_at are filled in here). When r->request_id is
** set and already used, nothing is inserted, STORE_CONFLICT is returned and
** r->id receives the existing simulation's id. */
store_rc store_sim_insert(store *s, store_sim *r);

/* The id of the simulation created with this request id. */
store_rc store_sim_by_request(store *s, const char *request_id, char *id);

/* Load one simulation; with_arrays = 0 leaves t, y, e NULL. */
store_rc store_sim_get(store *s, const char *id, int with_arrays, store_sim *out);

/* Up to limit summaries with seq < before (0: from the newest), newest
** first, into out[limit]. *count receives how many; *more whether older
** ones exist. Free each with store_sim_free. */
store_rc store_sim_list(store *s, int64_t before, int limit, store_sim *out, int *count,
                        int *more);

/* Delete a simulation. Models trained on it block the delete
** (STORE_CONFLICT) unless cascade, which deletes them (their jobs and
** history go with them). */
store_rc store_sim_delete(store *s, const char *id, int cascade);

/* Ids of the models that reference simulation sim_id, into ids[max]. */
store_rc store_sim_models(store *s, const char *sim_id, char (*ids)[STORE_ID_MAX], int max,
                          int *count);

/* Number of rows in a table (for /metrics): "simulations", "models". */
store_rc store_count(store *s, const char *table, int64_t *n);

#endif
