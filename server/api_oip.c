/*
** api_oip.c: Open Inference Protocol v2 handlers (see api_oip.h).
**
** A route's model is a reference as everywhere (store_model_resolve); the
** versioned routes address {name}@{v}. Asking for the version number
** always reads the model's row, so infer pays one indexed lookup even for
** a cached model: the reply must name the version that answered.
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

/* The optional output: a flag per time outside the span the model answers
** for (with parameters.extrapolate, or when asked for by name). */
static json_t *api_oip_flags_meta(void)
{
    return json_pack("{s:s, s:s, s:[i]}", "name", "extrapolated", "datatype", "BOOL", "shape", -1);
}

/* The reference of the route: {name}, or {name}@{v} on the versioned
** routes (/v2/models/{name}/versions/{v}/...), into ref[SPEC_REF_MAX + 1]. */
static const char *api_oip_ref(const http_request *req, char *ref)
{
    if (!strstr(req->path, "/versions/")) return req->param[0];
    snprintf(ref, SPEC_REF_MAX + 1, "%.64s@%.64s", req->param[0], req->param[1]);
    return ref;
}

/* The model of the route (metadata) into *m; or -1 with the error in res. */
static int api_oip_lookup_or_reply(http_request *req, const char *ref, http_response *res,
                                   store_model *m)
{
    store_rc rc = store_model_get(api_db(req), ref, 0, m);
    if (rc == STORE_OK) return 0;
    api_models_reply_lookup_error(req, res, rc);
    return -1;
}

/* The versions /v2/models/{name} serves: every succeeded version of the
** name (newest first, as strings), or just the one a reference with a
** version, an alias or an id addresses. */
static json_t *api_oip_versions(http_request *req, const char *ref, const store_model *m)
{
    json_t *list = json_array();
    store_model rows[SPEC_PAGE_MAX];
    int count = 0, more = 0;
    char v[16];
    if (!m->name[0] || strcmp(ref, m->name) != 0 ||
        store_model_versions(api_db(req), m->name, 0, SPEC_PAGE_MAX, rows, &count, &more) !=
            STORE_OK) {
        snprintf(v, sizeof v, "%d", m->version);
        json_array_append_new(list, json_string(v));
        return list;
    }
    for (int i = 0; i < count; i++) {
        snprintf(v, sizeof v, "%d", rows[i].version);
        if (!strcmp(rows[i].status, "succeeded")) json_array_append_new(list, json_string(v));
        store_model_free(&rows[i]);
    }
    return list;
}

void api_oip_model(http_request *req, http_response *res)
{
    store_model m;
    char buf[SPEC_REF_MAX + 1];
    const char *ref = api_oip_ref(req, buf);
    if (api_oip_lookup_or_reply(req, ref, res, &m)) return;
    json_t *doc = json_pack("{s:s, s:o, s:s, s:[o], s:[o, o], s:{s:s, s:s, s:i}}", "name",
                            req->param[0], "versions", api_oip_versions(req, ref, &m), "platform",
                            "pendulumd-pinn", "inputs", api_oip_tensor_meta("t", 1), "outputs",
                            api_oip_tensor_meta("state", 4), api_oip_flags_meta(), "parameters",
                            "id", m.id, "status", m.status, "version", m.version);
    store_model_free(&m);
    http_reply_json(res, 200, doc);
}

void api_oip_model_ready(http_request *req, http_response *res)
{
    store_model m;
    char buf[SPEC_REF_MAX + 1];
    if (api_oip_lookup_or_reply(req, api_oip_ref(req, buf), res, &m)) return;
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

/* outputs "extrapolated": BOOL [n], 1 where t lies outside the span. */
static json_t *api_oip_flags(const unsigned char *flags, size_t n)
{
    json_t *data = json_array();
    for (size_t k = 0; data && k < n; k++) json_array_append_new(data, json_boolean(flags[k]));
    return json_pack("{s:s, s:s, s:[I], s:o}", "name", "extrapolated", "datatype", "BOOL", "shape",
                     (json_int_t)n, "data", data);
}

/* The infer reply: the outputs asked for, and as parameters the span the
** model answers for and whether it is partial (a model in training). */
static json_t *api_oip_reply(http_request *req, const api_models_use *u,
                             const spec_oip_options *opt, const double *y,
                             const unsigned char *flags, size_t n, const char *rid)
{
    serve_app *app = req->app;
    size_t nonfinite = 0;
    char vtext[16];
    snprintf(vtext, sizeof vtext, "%d", u->version);
    json_t *outputs = json_array();
    if (opt->state) json_array_append_new(outputs, api_oip_state(y, n, &nonfinite));
    if (opt->extrapolated) json_array_append_new(outputs, api_oip_flags(flags, n));
    json_t *doc = json_pack("{s:s, s:s, s:o, s:{s:[f, f], s:b}}", "model_name", req->param[0],
                            "model_version", vtext, "outputs", outputs, "parameters", "span",
                            u->span[0], u->span[1], "partial", u->partial != NULL);
    if (doc && rid[0]) json_object_set_new(doc, "id", json_string(rid));
    metrics_add_nonfinite(app->metrics, (long)nonfinite);
    return doc;
}

void api_oip_infer(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_oip_options opt;
    char rid[SPEC_REQUEST_ID_MAX + 1], msg[1024];
    double *t = NULL, *y = NULL;
    unsigned char *flags = NULL;
    size_t n = 0;
    char buf[SPEC_REF_MAX + 1];
    api_models_use u;
    if (api_models_use_or_reply(req, api_oip_ref(req, buf), 1, &u, res)) return;
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st =
        root ? spec_parse_oip_infer(root, &app->limits, &t, &n, rid, &opt, &err) : SPEC_MALFORMED;
    json_decref(root);
    if (st == SPEC_OK && !(flags = malloc(n ? n : 1))) {
        http_oip_error(res, 500, "out of memory");
    } else if (st == SPEC_OK) {
        st = spec_check_predict_span(t, n, opt.extrapolate, u.span[0], u.span[1], u.partial != NULL,
                                     "inputs[0].data", flags, &err);
    }
    if (st != SPEC_OK) {
        spec_errors_format(&err, msg, sizeof msg);
        http_oip_error(res, 400, msg);
    } else if (flags &&
               (y = api_models_predict_or_reply(req, api_models_use_model(&u), t, n, res))) {
        http_reply_json(res, 200, api_oip_reply(req, &u, &opt, y, flags, n, rid));
    }
    api_models_use_release(app, &u);
    free(t);
    free(y);
    free(flags);
}
