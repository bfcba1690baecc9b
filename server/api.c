/*
** api.c: the request's database connection (see api.h), lent through the
** HTTP layer's loan so that it goes back when the handler returns; and the
** DELETE of a resource others depend on, which simulations and datasets
** share.
*/
#include "api.h"

#include <stdio.h>
#include <string.h>

#include "serve.h"
#include "spec.h"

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

void api_delete_owner(http_request *req, const api_owner *o, http_response *res)
{
    spec_errors err = {0};
    int cascade;
    spec_status st = spec_parse_flag("cascade", http_query(req, "cascade"), &cascade, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    store *s = api_db(req);
    if (cascade) o->forget(req, s, req->param[0]);
    store_rc rc = o->del(s, req->param[0], cascade);
    if (rc == STORE_CONFLICT) {
        char detail[256];
        snprintf(detail, sizeof detail, "%s; delete those %s first or pass ?cascade=true",
                 store_errmsg(s), o->dependents);
        http_problem(res, 409, detail, NULL);
    } else if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, o->what, s);
    } else {
        http_reply_body(res, 204, NULL, strdup(""), 0);
    }
}
