/*
** api.c: the request's database connection (see api.h), lent through the
** HTTP layer's loan so that it goes back when the handler returns.
*/
#include "api.h"

#include "serve.h"

static void api_db_give_back(void *app, void *s)
{
    serve_app *a = app;
    store_pool_put(a->pool, s);
}

store *api_db(http_request *req)
{
    store *s = http_loan(req);
    if (s) return s;
    serve_app *app = req->app;
    return http_lend(req, store_pool_get(app->pool), api_db_give_back);
}

void api_db_done(http_request *req) { http_give_back(req); }
