/*
** api_oip.c: Open Inference Protocol v2 handlers (see api_oip.h).
*/
#include "api_oip.h"

#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_meta.h"
#include "api_models.h"
#include "pinn.h"
#include "render.h"
#include "serve.h"

#define API_OIP_VERSION "1"

void api_oip_server(http_request *req, http_response *res)
{
    (void)req;
    http_reply_json(
        res, 200,
        json_pack("{s:s, s:s, s:[]}", "name", "pendulumd", "version", "0.1.0", "extensions"));
}

void api_oip_live(http_request *req, http_response *res)
{
    (void)req;
    http_reply_json(res, 200, json_pack("{s:b}", "live", 1));
}

void api_oip_ready(http_request *req, http_response *res)
{
    int ready = api_meta_ready(req);
    http_reply_json(res, ready ? 200 : 503, json_pack("{s:b}", "ready", ready));
}

static json_t *api_oip_tensor_meta(const char *name, int width)
{
    return json_pack("{s:s, s:s, s:[i, i]}", "name", name, "datatype", "FP64", "shape", -1, width);
}

/* The model of /v2/models/{name} (metadata) into *m; or -1 with the error
** in res. */
static int api_oip_lookup_or_reply(http_request *req, http_response *res, store_model *m)
{
    store_rc rc = store_model_get(api_db(req), req->param[0], 0, m);
    if (rc == STORE_OK) return 0;
    api_models_reply_lookup_error(req, res, rc);
    return -1;
}

void api_oip_model(http_request *req, http_response *res)
{
    store_model m;
    if (api_oip_lookup_or_reply(req, res, &m)) return;
    json_t *doc = json_pack("{s:s, s:[s], s:s, s:[o], s:[o], s:{s:s, s:s}}", "name", req->param[0],
                            "versions", API_OIP_VERSION, "platform", "pendulumd-pinn", "inputs",
                            api_oip_tensor_meta("t", 1), "outputs", api_oip_tensor_meta("state", 4),
                            "parameters", "id", m.id, "status", m.status);
    store_model_free(&m);
    http_reply_json(res, 200, doc);
}

void api_oip_model_ready(http_request *req, http_response *res)
{
    store_model m;
    if (api_oip_lookup_or_reply(req, res, &m)) return;
    int ready = !strcmp(m.status, "succeeded");
    store_model_free(&m);
    http_reply_json(res, ready ? 200 : 503,
                    json_pack("{s:s, s:b}", "name", req->param[0], "ready", ready));
}

/* outputs[0]: "state", [n, 4], row-major. */
static json_t *api_oip_state(const double *y, size_t n, size_t *nonfinite)
{
    json_t *data = json_array();
    for (size_t k = 0; data && k < n; k++)
        for (int c = 0; c < 4; c++)
            json_array_append_new(data, render_real(y[(size_t)c * n + k], nonfinite));
    return json_pack("{s:s, s:s, s:[I, i], s:o}", "name", "state", "datatype", "FP64", "shape",
                     (json_int_t)n, 4, "data", data);
}

void api_oip_infer(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    char id[STORE_ID_MAX], rid[SPEC_REQUEST_ID_MAX + 1], msg[1024];
    double *t = NULL;
    size_t n = 0;
    cache_entry *e = api_models_acquire_or_reply(req, id, res);
    if (!e) return;
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st =
        root ? spec_parse_oip_infer(root, &app->limits, &t, &n, rid, &err) : SPEC_MALFORMED;
    json_decref(root);
    if (st != SPEC_OK) {
        cache_release(app->cache, e);
        spec_errors_format(&err, msg, sizeof msg);
        http_oip_error(res, 400, msg);
        return;
    }
    double *y = api_models_predict_or_reply(req, cache_model(e), t, n, res);
    cache_release(app->cache, e);
    free(t);
    if (!y) return;
    size_t nonfinite = 0;
    json_t *doc = json_pack("{s:s, s:s, s:[o]}", "model_name", req->param[0], "model_version",
                            API_OIP_VERSION, "outputs", api_oip_state(y, n, &nonfinite));
    free(y);
    if (doc && rid[0]) json_object_set_new(doc, "id", json_string(rid));
    metrics_add_nonfinite(app->metrics, (long)nonfinite);
    http_reply_json(res, 200, doc);
}
