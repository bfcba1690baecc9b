/*
** api.h: what every resource handler (api_*.c) borrows for its request,
** and the cascading DELETE that two of them share.
**
** A handler asks for the database when it first needs it; the connection
** comes from the request pool (serve_app.pool, --db-pool) and stays with
** the request until the handler returns, when the HTTP layer gives it
** back (http_lend), whichever way the handler returned. Handlers and the
** helpers they call never return a connection, and one request never holds
** two: a helper that needs the database asks api_db again and gets the
** same connection.
*/
#ifndef API_H
#define API_H

#include "http.h"
#include "store.h"

/* The database connection of req (req->app is the serve_app): borrowed
** from the pool on the first call (waiting while every connection is out),
** the same one on later calls. Never NULL; owned by the pool. */
store *api_db(http_request *req);

/* Give the connection back now, before long work that needs no database
** (a simulation, a prediction), so that the work does not hold the pool;
** a later api_db borrows again. Optional: the end of the request gives it
** back anyway. */
void api_db_done(http_request *req);

/* A resource that others depend on (a simulation its models, a dataset
** its fits), as DELETE /{resource}/{id}?cascade= sees it. */
typedef struct api_owner {
    const char *what;       /* "simulation": for serve_store_error */
    const char *dependents; /* "models": named in the 409 */
    /* Stop what uses row id before a cascading delete (workers, caches). */
    void (*forget)(http_request *req, store *s, const char *id);
    /* store_sim_delete's contract: STORE_CONFLICT when dependents block it. */
    store_rc (*del)(store *s, const char *id, int cascade);
} api_owner;

/* DELETE of row req->param[0] of o, ?cascade=true|false: 204; 409 when
** dependents block it (the store's count, and how to go on); 422 for a
** bad flag; the store's error else. */
void api_delete_owner(http_request *req, const api_owner *o, http_response *res);

#endif
