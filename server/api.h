/*
** api.h: what every resource handler (api_*.c) borrows for its request.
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

#endif
