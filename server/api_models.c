/*
** api_models.c: the /v1/models handlers (see api_models.h).
**
** Request threads never train: POST queues a job (jobs.c runs it), and
** predictions run on a model pinned in the cache, so a prediction never
** waits for a training epoch. The only lock a prediction takes is the
** cache's, for a pointer lookup; a prediction by a cached model's id needs
** no database connection at all, and one that loads a model gives its
** connection back before it computes (api_db_done).
*/
#include "api_models.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "api_compare.h"
#include "api_jobs.h"
#include "api_tags.h"
#include "jobs.h"
#include "jtext.h"
#include "model_io.h"
#include "pinn.h"
#include "render.h"
#include "serve.h"

#define API_MODELS_PAGE SPEC_PAGE_MAX

/* ---- documents ------------------------------------------------------------- */

static json_t *api_json_or_null(const char *text)
{
    json_t *v = text ? json_loads(text, JSON_DECODE_ANY, NULL) : NULL;
    return v ? v : json_null();
}

static json_t *api_str_or_null(const char *s) { return s && *s ? json_string(s) : json_null(); }

/* Total epochs planned by a stored training spec (for a queued job). */
static json_int_t api_planned_epochs(const json_t *spec)
{
    const json_t *tr = json_object_get(spec, "training");
    json_int_t per = json_integer_value(json_object_get(tr, "pretrain_epochs")) +
                     json_integer_value(json_object_get(tr, "physics_epochs")) +
                     json_integer_value(json_object_get(tr, "lbfgs_iterations"));
    json_int_t w = json_integer_value(json_object_get(tr, "windows"));
    return per * (w > 0 ? w : 1);
}

static json_t *api_model_progress(serve_app *app, const store_model *m, const json_t *spec)
{
    json_t *p = m->progress ? json_loads(m->progress, 0, NULL) : NULL;
    if (p && json_object_size(p) == 0) { /* nothing reported yet */
        json_decref(p);
        p = NULL;
    }
    if (!p) {
        json_int_t total = api_planned_epochs(spec);
        int done = !strcmp(m->status, "succeeded");
        p = json_pack("{s:n, s:I, s:I, s:f, s:n, s:n}", "phase", "epoch", done ? total : 0,
                      "epochs_total", total, "fraction", done ? 1.0 : 0.0, "epochs_per_s", "eta_s");
    }
    jobs_live live;
    if (p && !strcmp(m->status, "running") && jobs_live_info(app->jobs, m->id, &live) &&
        live.epochs_per_s > 0)
        json_object_set_new(p, "epochs_per_s", json_real(live.epochs_per_s));
    if (p && strcmp(m->status, "running") != 0) {
        json_object_set_new(p, "epochs_per_s", json_null());
        json_object_set_new(p, "eta_s", json_null());
    }
    return p;
}

static json_t *api_model_job(const store_model *m)
{
    if (!m->job_id[0]) return json_null();
    return json_pack("{s:s, s:s, s:i, s:o, s:o, s:o, s:b}", "id", m->job_id, "state", m->job_state,
                     "attempts", m->attempts, "started_at", api_str_or_null(m->started_at),
                     "finished_at", api_str_or_null(m->finished_at), "checkpoint_epoch",
                     m->checkpoint_epoch >= 0 ? json_integer(m->checkpoint_epoch) : json_null(),
                     "cancel_requested", m->cancel);
}

static json_t *api_model_document(serve_app *app, const store_model *m)
{
    json_t *spec = api_json_or_null(m->spec_json);
    json_t *doc =
        json_pack("{s:s, s:o, s:s, s:s, s:s, s:o}", "id", m->id, "name", api_str_or_null(m->name),
                  "created_at", m->created_at, "updated_at", m->updated_at, "status", m->status,
                  "simulation_id", api_str_or_null(m->simulation_id));
    if (!doc) {
        json_decref(spec);
        return NULL;
    }
    json_object_set_new(doc, "progress", api_model_progress(app, m, spec));
    json_object_set_new(doc, "losses", api_json_or_null(m->losses));
    json_object_set_new(doc, "metrics", api_json_or_null(m->metrics));
    json_object_set_new(doc, "timings", api_json_or_null(m->timings));
    json_object_set_new(doc, "error", api_str_or_null(m->error));
    json_object_set_new(doc, "job", api_model_job(m));
    json_object_set_new(doc, "spec", spec);
    return doc;
}

/* {"model_id", "name", "version"} of the model a warm start began from
** (the stored spec's init_from, a resolved id), with "deleted": true
** when it is gone; NULL when the model started from random weights. */
static json_t *api_model_origin(http_request *req, const store_model *m)
{
    json_t *spec = m->spec_json ? json_loads(m->spec_json, 0, NULL) : NULL;
    const char *from = json_string_value(json_object_get(spec, "init_from"));
    json_t *doc = NULL;
    store_model o;
    if (from && store_model_get(api_db(req), from, 0, &o) == STORE_OK) {
        doc = json_pack("{s:s, s:o, s:i}", "model_id", o.id, "name", api_str_or_null(o.name),
                        "version", o.version);
        store_model_free(&o);
    } else if (from) {
        doc = json_pack("{s:s, s:b}", "model_id", from, "deleted", 1);
    }
    json_decref(spec);
    return doc;
}

json_t *api_models_document(http_request *req, const store_model *m)
{
    json_t *doc = api_model_document(req->app, m);
    char *aliases = NULL;
    if (!doc) return NULL;
    json_object_set_new(doc, "version", json_integer(m->version));
    json_t *a = store_model_aliases(api_db(req), m->id, &aliases) == STORE_OK
                    ? json_loads(aliases, 0, NULL)
                    : NULL;
    free(aliases);
    json_object_set_new(doc, "aliases", a ? a : json_array());
    json_t *origin = api_model_origin(req, m);
    json_object_set_new(doc, "init_from", origin ? origin : json_null());
    api_tags_add(req, STORE_T_MODEL, m->id, doc);
    api_jobs_annotate(req, doc, m->id, m->status);
    return doc;
}

static void api_model_location(http_response *res, const char *id)
{
    char loc[256];
    snprintf(loc, sizeof loc, "/v1/models/%s", id);
    http_set_header(res, "Location", loc);
}

/* Load model id_or_name (metadata only) into *m; or -1 with the error in
** res. */
static int api_model_load_or_reply(http_request *req, const char *id_or_name, store_model *m,
                                   http_response *res)
{
    store *s = api_db(req);
    store_rc rc = store_model_get(s, id_or_name, 0, m);
    if (rc == STORE_OK) return 0;
    serve_store_error(req->app, res, rc, "model", s);
    return -1;
}

/* Reply with model id's document (and its URL in Location: when located). */
static void api_reply_model(http_request *req, const char *id, int status, int located,
                            http_response *res)
{
    store_model m;
    if (api_model_load_or_reply(req, id, &m, res)) return;
    http_reply_json(res, status, api_models_document(req, &m));
    store_model_free(&m);
    if (located && res->status == status) api_model_location(res, id);
}

/* 409 naming the field: a model called name exists already. */
static void api_reply_name_taken(http_response *res, const char *name)
{
    spec_errors err = {0};
    char detail[200];
    spec_errors_add(&err, "name",
                    "name: a model named %s exists already; train a new version of it with "
                    "POST /v1/models/%s/versions",
                    name, name);
    snprintf(detail, sizeof detail,
             "a model with this name exists already: POST /v1/models/%.64s/versions trains its "
             "next version",
             name);
    http_problem(res, 409, detail, &err);
}

/* ---- create -------------------------------------------------------------------- */

/* The spec of stored simulation id (422 naming simulation_id when there is
** none); NULL with res filled on failure. */
static json_t *api_stored_sim_spec_or_reply(http_request *req, const char *id, http_response *res)
{
    store_sim r;
    store *s = api_db(req);
    store_rc rc = store_sim_get(s, id, 0, &r);
    if (rc == STORE_NOT_FOUND) {
        spec_errors err = {0};
        spec_errors_add(&err, "simulation_id", "simulation_id: no stored simulation %s", id);
        serve_spec_error(res, SPEC_INVALID, &err);
        return NULL;
    }
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "simulation", NULL);
        return NULL;
    }
    json_t *sim = json_loads(r.spec_json, 0, NULL);
    store_sim_free(&r);
    if (!sim) http_problem(res, 500, "out of memory", NULL);
    return sim;
}

/* The training spec to store: the parsed spec with its simulation inline
** (from the body or from the stored simulation), so that the job can run
** it without looking anything else up. NULL with res filled on failure. */
static json_t *api_training_doc_or_reply(http_request *req, const spec_training *t,
                                         http_response *res)
{
    json_t *sim = t->simulation_id[0] ? api_stored_sim_spec_or_reply(req, t->simulation_id, res)
                                      : render_sim_spec(&t->simulation);
    json_t *doc = sim ? spec_training_to_json(t) : NULL;
    if (doc) {
        json_object_del(doc, "simulation_id");
        json_object_set_new(doc, "simulation", sim);
    } else {
        json_decref(sim);
        if (!res->body) http_problem(res, 500, "out of memory", NULL);
    }
    return doc;
}

/* 422 naming init_from with why. */
static int api_init_refused(http_response *res, const char *ref, const char *why)
{
    spec_errors err = {0};
    spec_errors_add(&err, "init_from", "init_from: %.130s: %.200s", ref, why);
    serve_spec_error(res, SPEC_INVALID, &err);
    return -1;
}

/* The warm start of the training spec doc (its simulation inline): the
** model init_from names must have succeeded and have the architecture doc
** asks for (pinn_init_check), else a 422 naming init_from and the
** mismatch; doc's init_from becomes that model's id, so that the job
** starts from the same weights whatever the name points at later. */
static int api_init_from_or_reply(http_request *req, json_t *doc, http_response *res)
{
    serve_app *app = req->app;
    const char *ref = json_string_value(json_object_get(doc, "init_from"));
    store_model m;
    pinn_model *pm = NULL;
    spec_training t;
    spec_errors err = {0};
    char why[256];
    spec_limits lim = app->limits;
    if (!ref) return 0;
    store *s = api_db(req);
    store_rc rc = store_model_get(s, ref, 1, &m);
    if (rc == STORE_NOT_FOUND) return api_init_refused(res, ref, "no such model");
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "model", s);
        return -1;
    }
    int bad = 0;
    lim.max_points = SIZE_MAX / 64; /* checked already */
    if (strcmp(m.status, "succeeded") != 0 || !m.weights) {
        snprintf(why, sizeof why, "the model is %s: a warm start needs a succeeded model",
                 m.status);
        bad = api_init_refused(res, ref, why);
    } else if (model_load(m.weights, m.weights_len, &pm, why, sizeof why) != MODEL_OK) {
        bad = api_init_refused(res, ref, "its model file does not load");
    } else if (spec_parse_training(doc, &lim, 0, &t, &err) != SPEC_OK) {
        bad = api_init_refused(res, ref, "the spec does not read back");
    } else {
        char mismatch[128];
        if (pinn_init_check(pm, &t.config, &t.simulation.params, mismatch, sizeof mismatch)) {
            snprintf(why, sizeof why, "not the same architecture: %s", mismatch);
            bad = api_init_refused(res, ref, why);
        }
        spec_training_free(&t);
    }
    if (!bad) json_object_set_new(doc, "init_from", json_string(m.id));
    pinn_model_free(pm);
    store_model_free(&m);
    return bad;
}

/* The name of a new model: the body's, or for a next version of
** version_of that one (a body naming another is a 422). */
static int api_model_name_or_reply(const char *version_of, spec_training *t, http_response *res)
{
    if (!version_of) return 0;
    if (t->name[0] && strcmp(t->name, version_of) != 0) {
        spec_errors err = {0};
        spec_errors_add(&err, "name", "name: %s is not %s, the model this version belongs to",
                        t->name, version_of);
        serve_spec_error(res, SPEC_INVALID, &err);
        return -1;
    }
    snprintf(t->name, sizeof t->name, "%s", version_of);
    return 0;
}

/* doc (a spec with its simulation inline, from simulation_id) checked as
** an inline spec is, so that the memory check sees the stored simulation's
** points; 0, or -1 with res filled. */
static int api_training_recheck_or_reply(http_request *req, const json_t *doc, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_training t;
    spec_status st = spec_parse_training(doc, &app->limits, 0, &t, &err);
    if (st != SPEC_OK) serve_spec_error(res, st, &err);
    spec_training_free(&t);
    return st == SPEC_OK ? 0 : -1;
}

/* The model to create from the body: name, request_id, simulation_id and
** the training spec as text into *m (zeroed here; free m->spec_json); or
** -1 with res filled. version_of: the name of the model this is the next
** version of, NULL for a new model. */
static int api_model_from_body_or_reply(http_request *req, const char *version_of, store_model *m,
                                        http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_training t;
    memset(m, 0, sizeof *m);
    json_t *root = spec_load(req->body, req->body_len, &err);
    if (!root) {
        serve_spec_error(res, SPEC_MALFORMED, &err);
        return -1;
    }
    spec_status st = spec_parse_training(root, &app->limits, 1, &t, &err);
    json_decref(root);
    json_t *doc = NULL;
    if (st != SPEC_OK)
        serve_spec_error(res, st, &err);
    else if (!api_model_name_or_reply(version_of, &t, res))
        doc = api_training_doc_or_reply(req, &t, res);
    if (doc && t.simulation_id[0] && api_training_recheck_or_reply(req, doc, res)) {
        json_decref(doc); /* the stored simulation makes it too large: as if inline */
        spec_training_free(&t);
        return -1;
    }
    if (doc && api_init_from_or_reply(req, doc, res)) {
        json_decref(doc);
        doc = NULL;
    }
    if (doc) {
        snprintf(m->name, sizeof m->name, "%s", t.name);
        snprintf(m->request_id, sizeof m->request_id, "%s", t.request_id);
        snprintf(m->simulation_id, sizeof m->simulation_id, "%s", t.simulation_id);
        m->spec_json = jtext_dumps(doc, NULL);
        json_decref(doc);
        if (!m->spec_json) http_problem(res, 500, "out of memory", NULL);
    }
    spec_training_free(&t);
    return m->spec_json ? 0 : -1;
}

/* Whether the model's simulation (id, "" for an inline one) is gone: the
** reference that made store_model_create conflict. */
static int api_sim_gone(http_request *req, const char *id)
{
    store_sim sim;
    if (!id[0]) return 0;
    store_rc rc = store_sim_get(api_db(req), id, 0, &sim);
    if (rc == STORE_OK) store_sim_free(&sim);
    return rc == STORE_NOT_FOUND;
}

/* 409: simulation sim_id went away while a model of it was being created. */
static void api_reply_sim_deleted(http_response *res, const char *sim_id)
{
    char detail[STORE_ID_MAX + 96];
    snprintf(detail, sizeof detail, "simulation %s was deleted while the model was being created",
             sim_id);
    http_problem(res, 409, detail, NULL);
}

void api_models_create(http_request *req, http_response *res) { api_models_submit(req, NULL, res); }

void api_models_submit(http_request *req, const char *version_of, http_response *res)
{
    serve_app *app = req->app;
    store_model m;
    int replay = 0;
    if (serve_queue_full_or_reply(req, res) ||
        api_model_from_body_or_reply(req, version_of, &m, res))
        return;
    store_rc rc = version_of ? store_model_create_version(api_db(req), &m, &replay)
                             : store_model_create(api_db(req), &m, &replay);
    if (rc == STORE_NOT_FOUND) {
        char msg[200];
        snprintf(msg, sizeof msg, "no model named %.64s: POST /v1/models creates its version 1",
                 version_of);
        http_problem(res, 404, msg, NULL);
    } else if (rc == STORE_OK) {
        log_event(&app->log, LOG_INFO, "job_state", "job=%s model=%s state=queued", m.job_id, m.id);
        jobs_notify(app->jobs);
        api_reply_model(req, m.id, 202, 1, res);
        /* A cascading delete of its simulation can take the new model
        ** between the insert and this read: say so, not "no such model". */
        if (res->status == 404 && api_sim_gone(req, m.simulation_id)) {
            free(res->body);
            res->body = NULL;
            res->nheaders = 0;
            api_reply_sim_deleted(res, m.simulation_id);
        }
    } else if (rc == STORE_CONFLICT && replay) {
        api_reply_model(req, m.id, 200, 1, res);
    } else if (rc == STORE_CONFLICT && api_sim_gone(req, m.simulation_id)) {
        api_reply_sim_deleted(res, m.simulation_id);
    } else if (rc == STORE_CONFLICT) {
        api_reply_name_taken(res, m.name);
    } else {
        serve_store_error(app, res, rc, "model", api_db(req));
    }
    free(m.spec_json);
}

/* ---- read, list, history ---------------------------------------------------------- */

void api_models_get(http_request *req, http_response *res)
{
    api_reply_model(req, req->param[0], 200, 0, res);
}

void api_models_list(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    int limit, count = 0, more = 0, compare = 0;
    long long before;
    store_model rows[API_MODELS_PAGE];
    spec_filter f;
    store_filter sf;
    spec_status st =
        spec_parse_page(http_query(req, "limit"), http_query(req, "cursor"), &limit, &before, &err);
    if (api_compare_view_of(req, &compare, &err)) st = SPEC_INVALID;
    spec_view view = SPEC_VIEW_FULL;
    if (spec_parse_sim_view(http_query(req, "format"), NULL,
                            compare ? http_header(req, "Accept") : NULL, &view, &err) != SPEC_OK)
        st = SPEC_INVALID;
    if (st == SPEC_OK && view == SPEC_VIEW_CSV && !compare) {
        spec_errors_add(&err, "format", "format=csv is the compare view's: add view=compare");
        st = SPEC_INVALID;
    }
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    if (api_tags_filter_or_reply(req, SPEC_FILTER_NAME | SPEC_FILTER_STATE, &f, &sf, res)) return;
    store *s = api_db(req);
    store_rc rc = store_model_find(s, &sf, before, limit, rows, &count, &more);
    spec_filter_free(&f);
    if (rc != STORE_OK) {
        serve_store_error(app, res, rc, "model", s);
        return;
    }
    if (compare) {
        api_compare_view(req, rows, count, more, view == SPEC_VIEW_CSV, res);
        for (int i = 0; i < count; i++) store_model_free(&rows[i]);
        return;
    }
    json_t *items = json_array();
    for (int i = 0; i < count; i++) {
        json_t *d = api_models_document(req, &rows[i]);
        json_object_del(d, "spec"); /* lists stay small: GET the model for its spec */
        json_array_append_new(items, d);
    }
    char cur[32];
    if (more && count) spec_format_cursor(rows[count - 1].seq, cur, sizeof cur);
    for (int i = 0; i < count; i++) store_model_free(&rows[i]);
    http_reply_json(res, 200,
                    json_pack("{s:o, s:o}", "items", items, "next_cursor",
                              more && count ? json_string(cur) : json_null()));
}

/* Where each phase of a window starts on the global epoch counter of the
** stored training spec, and the epochs of one window: windows and their
** phases laid end to end (pretrain, physics, L-BFGS) as planned, so the
** counter grows along the history's order whatever stopped early. */
static json_int_t api_phase_offsets(const char *spec_json, json_int_t offset[PINN_N_PHASES])
{
    static const char *const keys[PINN_N_PHASES] = {"pretrain_epochs", "physics_epochs",
                                                    "lbfgs_iterations"};
    json_t *spec = spec_json ? json_loads(spec_json, 0, NULL) : NULL;
    const json_t *tr = json_object_get(spec, "training");
    json_int_t at = 0;
    for (int p = 0; p < PINN_N_PHASES; p++) {
        offset[p] = at;
        at += json_integer_value(json_object_get(tr, keys[p]));
    }
    json_decref(spec);
    return at;
}

/* The history rows as one array per column; counts non-finite reals.
** global_epoch is one counter over phases and windows (api_phase_offsets). */
static json_t *api_history_columns(const store_history_row *rows, size_t n, const char *spec_json,
                                   size_t *nonfinite)
{
    static const char *const cols[] = {"window",  "phase",     "epoch",
                                       "loss",    "loss_data", "loss_physics",
                                       "loss_ic", "lr",        "global_epoch"};
    json_t *c[9];
    json_int_t offset[PINN_N_PHASES], per_window = api_phase_offsets(spec_json, offset);
    for (int k = 0; k < 9; k++) c[k] = json_array();
    for (size_t i = 0; i < n; i++) {
        int ph = rows[i].phase >= 0 && rows[i].phase < PINN_N_PHASES ? rows[i].phase : 0;
        json_array_append_new(c[8], json_integer((json_int_t)rows[i].window * per_window +
                                                 offset[ph] + (json_int_t)rows[i].epoch));
        json_array_append_new(c[0], json_integer(rows[i].window));
        json_array_append_new(c[1], json_string(pinn_phase_name((pinn_phase)rows[i].phase)));
        json_array_append_new(c[2], json_integer(rows[i].epoch));
        json_array_append_new(c[3], render_real(rows[i].loss, nonfinite));
        json_array_append_new(c[4], render_real(rows[i].loss_data, nonfinite));
        json_array_append_new(c[5], render_real(rows[i].loss_physics, nonfinite));
        json_array_append_new(c[6], render_real(rows[i].loss_ic, nonfinite));
        json_array_append_new(c[7], render_real(rows[i].lr, nonfinite));
    }
    json_t *columns = json_object();
    for (int k = 0; k < 9; k++) json_object_set_new(columns, cols[k], c[k]);
    return columns;
}

void api_models_history(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    store_model m;
    store_history_row *rows = NULL;
    size_t n = 0, nonfinite = 0, total = 0, max = SPEC_HISTORY_POINTS;
    spec_errors err = {0};
    spec_status st =
        spec_parse_history_points(http_query(req, "max_points"), &app->limits, &max, &err);
    if (st != SPEC_OK) {
        serve_spec_error(res, st, &err);
        return;
    }
    if (api_model_load_or_reply(req, req->param[0], &m, res)) return;
    store_rc rc = store_history_sample(api_db(req), m.id, max, &rows, &n, &total);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "history", api_db(req));
        store_model_free(&m);
        return;
    }
    json_t *columns = api_history_columns(rows, n, m.spec_json, &nonfinite);
    json_t *origin = api_model_origin(req, &m); /* where a warm start began */
    free(rows);
    http_reply_json(res, 200,
                    json_pack("{s:s, s:s, s:I, s:I, s:o, s:I, s:o}", "model_id", m.id, "status",
                              m.status, "n", (json_int_t)n, "n_total", (json_int_t)total, "columns",
                              columns, "nonfinite", (json_int_t)nonfinite, "init_from",
                              origin ? origin : json_null()));
    store_model_free(&m);
}

/* ---- cancel, delete ------------------------------------------------------------------ */

void api_models_forget(void *ctx, const char *model_id)
{
    serve_app *app = ctx;
    jobs_cancel(app->jobs, model_id);
    cache_evict(app->cache, model_id);
}

void api_models_cancel(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    store_model m;
    int now = 0;
    if (api_model_load_or_reply(req, req->param[0], &m, res)) return;
    store *s = api_db(req);
    store_rc rc = m.job_id[0] ? store_job_cancel(s, m.id, &now) : STORE_CONFLICT;
    if (rc == STORE_CONFLICT) {
        char detail[160];
        snprintf(detail, sizeof detail,
                 "the model is %s: only queued or running jobs can be "
                 "cancelled",
                 m.status);
        http_problem(res, 409, detail, NULL);
    } else if (rc != STORE_OK && !jobs_cancel(app->jobs, m.id) &&
               !api_jobs_cancel_kept(req, JOBS_MODEL, m.id, rc)) {
        serve_store_error(app, res, rc, "model", s);
    } else {
        if (!now && rc == STORE_OK) jobs_cancel(app->jobs, m.id);
        log_event(&app->log, LOG_INFO, now ? "job_state" : "job_cancel_requested",
                  "job=%s model=%s%s", m.job_id, m.id, now ? " state=cancelled" : "");
        api_reply_model(req, m.id, 202, 0, res);
    }
    store_model_free(&m);
}

void api_models_delete(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    store_model m;
    if (api_model_load_or_reply(req, req->param[0], &m, res)) return;
    api_models_forget(app, m.id);
    store_rc rc = store_model_delete(api_db(req), m.id);
    if (rc == STORE_OK) {
        http_reply_body(res, 204, NULL, strdup(""), 0);
        cache_evict(app->cache, m.id); /* a predict may have loaded it meanwhile */
    } else {
        serve_store_error(app, res, rc, "model", api_db(req));
    }
    store_model_free(&m);
}

/* ---- predict, compare --------------------------------------------------------------- */

void api_models_reply_lookup_error(http_request *req, http_response *res, store_rc rc)
{
    char msg[256];
    if (rc == STORE_NOT_FOUND) {
        snprintf(msg, sizeof msg, "no model with id or name '%.100s'", req->param[0]);
        http_error(res, req, 404, msg);
    } else if (http_oip_request(req)) {
        http_error(res, req, 503, "the database is busy or failing");
    } else {
        serve_store_error(req->app, res, rc, "model", NULL);
    }
}

/* Model req->param[0] into *m, with its file unless it is succeeded and
** cached (then *e pins the cached model); or -1 with res filled. */
static int api_model_fetch_or_reply(http_request *req, const char *ref, store_model *m,
                                    cache_entry **e, http_response *res)
{
    serve_app *app = req->app;
    store *s = api_db(req);
    store_rc rc = store_model_get(s, ref, 0, m);
    if (rc == STORE_OK && !strcmp(m->status, "succeeded") &&
        !(*e = cache_acquire(app->cache, m->id))) {
        char id[STORE_ID_MAX];
        snprintf(id, sizeof id, "%s", m->id); /* the same version, whatever ref says now */
        store_model_free(m);
        rc = store_model_get(s, id, 1, m);
    }
    if (rc == STORE_OK) return 0;
    api_models_reply_lookup_error(req, res, rc);
    return -1;
}

/* The succeeded model m loaded from its file into the cache; or NULL with
** res filled. */
static cache_entry *api_model_cache_or_reply(http_request *req, const store_model *m,
                                             unsigned long long generation, http_response *res)
{
    serve_app *app = req->app;
    pinn_model *pm = NULL;
    char err[256];
    cache_entry *e = NULL;
    if (model_load(m->weights, m->weights_len, &pm, err, sizeof err) != MODEL_OK) {
        log_event(&app->log, LOG_ERROR, "model_load_failed", "model=%s message=\"%s\"", m->id, err);
        http_error(res, req, 500, "the stored model file does not load (logged)");
    } else if (!(e = cache_insert(app->cache, m->id, pm, generation))) {
        http_error(res, req, 500, "out of memory loading the model");
    }
    return e;
}

cache_entry *api_models_acquire_or_reply(http_request *req, char *id, http_response *res)
{
    return api_models_acquire_ref_or_reply(req, req->param[0], id, res, NULL);
}

/* A 409: model m (status) has nothing to predict with; why: the detail. */
static void api_model_not_ready(http_request *req, const store_model *m, const char *why,
                                http_response *res)
{
    char msg[512];
    snprintf(msg, sizeof msg, "the model is %s: predictions need a succeeded model%s%.300s",
             m->status, why ? ", or a finished window of one in training: " : "", why ? why : "");
    http_error(res, req, 409, msg);
}

/* The finished windows of model m in training, from its job's checkpoint
** ckpt[len] (NULL: none saved yet): the training spec's reference is run
** again, exactly as the job ran it (jobs_prepare), since the checkpoint
** is tied to it by hash. NULL with res filled (409 when no window has
** finished). */
static pinn_model *api_model_partial_or_reply(http_request *req, const store_model *m,
                                              const unsigned char *ckpt, size_t len,
                                              http_response *res)
{
    spec_errors err = {0};
    spec_training t;
    sim_result ref;
    pinn_model *pm = NULL;
    char why[256] = "";
    spec_limits lim = ((serve_app *)req->app)->limits;
    lim.max_points = SIZE_MAX / 64; /* stored specs were checked when accepted */
    memset(&t, 0, sizeof t);
    memset(&ref, 0, sizeof ref);
    if (!ckpt) {
        api_model_not_ready(req, m, "no checkpoint holds a finished window yet", res);
        return NULL;
    }
    json_t *root = spec_load(m->spec_json, strlen(m->spec_json), &err);
    int ok = root && spec_parse_training(root, &lim, 0, &t, &err) == SPEC_OK &&
             sim_run(&t.simulation, &ref) == 0 && ref.status == ODE_SUCCESS;
    json_decref(root);
    pinn_status st = PINN_ENOMEM;
    if (ok) {
        pinn_data data = {.params = t.simulation.params,
                          .t0 = t.simulation.t0,
                          .t1 = t.simulation.t1,
                          .n = ref.n,
                          .t = ref.t,
                          .y = ref.y};
        memcpy(data.y0, t.simulation.y0, sizeof data.y0);
        st = pinn_checkpoint_finished(&data, &t.config, ckpt, len, &pm, why, sizeof why);
    }
    if (st == PINN_EBADRESUME)
        api_model_not_ready(req, m, why, res);
    else if (st != PINN_OK)
        http_error(res, req, 500, "the training's checkpoint does not read back");
    sim_result_free(&ref);
    spec_training_free(&t);
    return pm;
}

/* Whether a model of this status may answer with finished windows. */
static int api_model_in_training(const char *status)
{
    return !strcmp(status, "running") || !strcmp(status, "queued");
}

/* api_models_acquire_ref_or_reply, and with partial (may be NULL) the
** finished windows of a model in training into *partial (then NULL is
** returned and res is empty). */
static cache_entry *api_models_acquire_core(http_request *req, const char *ref, char *id,
                                            http_response *res, int *version, pinn_model **partial)
{
    serve_app *app = req->app;
    cache_entry *e = version ? NULL : cache_acquire(app->cache, ref); /* by id: no database */
    if (e) {
        snprintf(id, STORE_ID_MAX, "%s", ref);
        return e;
    }
    store_model m;
    unsigned char *ckpt = NULL;
    size_t ckpt_len = 0;
    unsigned long long generation = cache_generation(app->cache);
    int bad = api_model_fetch_or_reply(req, ref, &m, &e, res);
    if (!bad && version) *version = m.version;
    int training = !bad && !e && partial && api_model_in_training(m.status) && m.job_id[0];
    if (training && store_job_checkpoint_get(api_db(req), m.job_id, &ckpt, &ckpt_len) != STORE_OK) {
        api_models_reply_lookup_error(req, res, STORE_ERROR);
        bad = 1;
        store_model_free(&m);
    }
    api_db_done(req); /* what follows computes */
    if (bad) return NULL;
    snprintf(id, STORE_ID_MAX, "%s", m.id);
    if (training)
        *partial = api_model_partial_or_reply(req, &m, ckpt, ckpt_len, res);
    else if (!e && strcmp(m.status, "succeeded") != 0)
        api_model_not_ready(req, &m, NULL, res);
    else if (!e)
        e = api_model_cache_or_reply(req, &m, generation, res);
    free(ckpt);
    store_model_free(&m);
    return e;
}

cache_entry *api_models_acquire_ref_or_reply(http_request *req, const char *ref, char *id,
                                             http_response *res, int *version)
{
    return api_models_acquire_core(req, ref, id, res, version, NULL);
}

int api_models_use_or_reply(http_request *req, const char *ref, int want_version, api_models_use *u,
                            http_response *res)
{
    memset(u, 0, sizeof *u);
    u->e = api_models_acquire_core(req, ref, u->id, res, want_version ? &u->version : NULL,
                                   &u->partial);
    const pinn_model *pm = api_models_use_model(u);
    if (!pm) return -1;
    u->span[0] = pm->windows[0].t_start;
    u->span[1] = pm->windows[pm->n_windows - 1].t_end;
    return 0;
}

const pinn_model *api_models_use_model(const api_models_use *u)
{
    return u->e ? cache_model(u->e) : u->partial;
}

void api_models_use_release(serve_app *app, api_models_use *u)
{
    if (u->e) cache_release(app->cache, u->e);
    pinn_model_free(u->partial);
    u->e = NULL;
    u->partial = NULL;
}

double *api_models_predict_or_reply(http_request *req, const pinn_model *pm, const double *t,
                                    size_t n, http_response *res)
{
    double *y = malloc((n ? n : 1) * 4 * sizeof *y);
    if (!y || pinn_predict(pm, t, n, y, NULL)) {
        free(y);
        http_error(res, req, 500, "out of memory predicting");
        return NULL;
    }
    return y;
}

/* ?format=json|csv (or Accept: text/csv) of a prediction or a compare:
** 1 for CSV, 0 for JSON; -1 with a 422 naming format in res. */
static int api_models_csv_or_reply(http_request *req, http_response *res)
{
    spec_errors err = {0};
    spec_view view;
    if (spec_parse_sim_view(http_query(req, "format"), NULL, http_header(req, "Accept"), &view,
                            &err) == SPEC_OK)
        return view == SPEC_VIEW_CSV;
    serve_spec_error(res, SPEC_INVALID, &err);
    return -1;
}

void api_models_reply_csv(FILE *f, char **buf, size_t *len, int bad, const char *id,
                          const char *suffix, http_response *res)
{
    int closed = f && fclose(f) == 0; /* *buf and *len are set by fclose */
    if (!closed || bad) {
        free(*buf);
        http_problem(res, 500, "cannot render the CSV", NULL);
        return;
    }
    char disp[256];
    snprintf(disp, sizeof disp, "attachment; filename=\"%s%s.csv\"", id, suffix);
    http_reply_body(res, 200, "text/csv; charset=utf-8", *buf, *len);
    http_set_header(res, "Content-Disposition", disp);
}

/* The prediction of u at p's times in JSON or CSV. */
static void api_predict_reply(http_request *req, const api_models_use *u, const spec_predict *p,
                              const unsigned char *flags, int csv, http_response *res)
{
    serve_app *app = req->app;
    double *y = api_models_predict_or_reply(req, api_models_use_model(u), p->t, p->n, res);
    if (!y) return;
    if (csv) {
        char *buf = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&buf, &len);
        int bad = f ? render_prediction_csv(p->t, y, p->n, p->extrapolate ? flags : NULL, f) : -1;
        api_models_reply_csv(f, &buf, &len, bad, u->id, "-prediction", res);
    } else {
        size_t nonfinite = 0, len = 0;
        render_prediction_extra x = {
            {u->span[0], u->span[1]}, u->partial != NULL, p->extrapolate ? flags : NULL};
        char *text = render_prediction_reply(u->id, p->t, y, p->n, &x, &len, &nonfinite);
        metrics_add_nonfinite(app->metrics, (long)nonfinite);
        if (text)
            http_reply_body(res, 200, "application/json", text, len);
        else
            http_problem(res, 500, "out of memory writing the prediction", NULL);
    }
    free(y);
}

void api_models_predict(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    spec_predict p;
    api_models_use u;
    int csv = api_models_csv_or_reply(req, res);
    if (csv < 0 || api_models_use_or_reply(req, req->param[0], 0, &u, res)) return;
    json_t *root = spec_load(req->body, req->body_len, &err);
    spec_status st = root ? spec_parse_predict(root, &app->limits, &p, &err) : SPEC_MALFORMED;
    json_decref(root);
    unsigned char *flags = st == SPEC_OK ? malloc(p.n ? p.n : 1) : NULL;
    if (st == SPEC_OK && !flags) {
        http_problem(res, 500, "out of memory", NULL);
    } else if (st == SPEC_OK) {
        st = spec_check_predict_span(p.t, p.n, p.extrapolate, u.span[0], u.span[1],
                                     u.partial != NULL, "t", flags, &err);
        if (st == SPEC_OK) api_predict_reply(req, &u, &p, flags, csv, res);
    }
    if (st != SPEC_OK) serve_spec_error(res, st, &err);
    if (root) spec_predict_free(&p);
    free(flags);
    api_models_use_release(app, &u);
}

/* The reference simulation for a model: the one it was trained on, else
** (imported models) one built from the file: its physics, the first
** window's anchor and the span of its windows, at tight tolerance. */
int api_models_reference_spec(serve_app *app, const store_model *m, const pinn_model *pm,
                              sim_spec *out)
{
    spec_errors err = {0};
    spec_training t;
    spec_limits lim = app->limits;
    lim.max_points = SIZE_MAX / 64;
    json_t *root = spec_load(m->spec_json, strlen(m->spec_json), &err);
    if (root && json_object_get(root, "simulation") &&
        spec_parse_training(root, &lim, 0, &t, &err) == SPEC_OK) {
        json_decref(root);
        *out = t.simulation;
        t.simulation.t_eval = NULL; /* moved to *out */
        spec_training_free(&t);
        if (!out->max_steps || out->max_steps > app->limits.max_steps)
            out->max_steps = app->limits.max_steps; /* --max-steps may be lower than at training */
        return 0;
    }
    if (root && json_object_get(root, "simulation")) spec_training_free(&t);
    json_decref(root);
    sim_spec_default(out);
    out->params = pm->params;
    out->t0 = pm->windows[0].t_start;
    out->t1 = pm->windows[pm->n_windows - 1].t_end;
    memcpy(out->y0, pm->windows[0].y0, sizeof out->y0);
    out->rtol = 1e-10;
    out->max_steps = app->limits.max_steps; /* bounded like any simulation a client asks */
    return out->t1 > out->t0 ? 0 : -1;
}

/* The reference run of model id for compare: its reference spec at the
** ?n_points asked for (by default twice as fine as its own grid), into
** *spec (sim_spec_free it); or -1 with res filled. */
static int api_compare_spec_or_reply(http_request *req, const char *id, const pinn_model *pm,
                                     sim_spec *spec, http_response *res)
{
    serve_app *app = req->app;
    spec_errors err = {0};
    store_model m;
    if (api_model_load_or_reply(req, id, &m, res)) return -1;
    api_db_done(req); /* the reference run needs no database */
    int bad = api_models_reference_spec(app, &m, pm, spec);
    store_model_free(&m);
    if (bad) {
        http_problem(res, 500, "the model has no usable reference span", NULL);
        return -1;
    }
    size_t n = spec->t_eval ? spec->n_points : 2 * spec->n_points - 1; /* twice as fine */
    if (n > app->limits.max_points) n = app->limits.max_points;
    if (n < 2) n = 2;
    free(spec->t_eval);
    spec->t_eval = NULL;
    if (spec_parse_compare(http_query(req, "n_points"), &app->limits, &n, &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        sim_spec_free(spec);
        return -1;
    }
    spec->n_points = n;
    return 0;
}

static json_t *api_compare_doc(const char *id, const sim_result *ref, const double *y,
                               size_t *nonfinite)
{
    size_t n = ref->n;
    double *err = malloc(4 * n * sizeof *err);
    pinn_metrics mt;
    if (!err) return NULL;
    for (size_t i = 0; i < 4 * n; i++) err[i] = fabs(y[i] - ref->y[i]);
    pinn_metrics_compute(y, ref->y, n, &mt);
    json_t *figures = render_pinn_metrics(&mt); /* as in `pendulumd train` */
    json_t *doc =
        json_pack("{s:s, s:I, s:o, s:o, s:o, s:o, s:o}", "model_id", id, "n_points", (json_int_t)n,
                  "t", render_array(ref->t, n, nonfinite), "reference",
                  render_columns(ref->y, n, nonfinite), "pinn", render_columns(y, n, nonfinite),
                  "abs_error", render_columns(err, n, nonfinite), "metrics", figures);
    free(err);
    if (doc) {
        json_object_set_new(doc, "reference_status", json_string(ode_status_name(ref->status)));
        json_object_set_new(doc, "nonfinite", json_integer((json_int_t)*nonfinite));
    }
    return doc;
}

/* The compare as CSV: t, then reference.Q, pinn.Q and abs_error.Q for
** each state component Q. 0, or -1 on a write error. */
static int api_compare_csv(const sim_result *ref, const double *y, FILE *f)
{
    static const char *const parts[] = {"reference", "pinn", "abs_error"};
    size_t n = ref->n;
    int bad = fputs("t", f) < 0;
    for (int p = 0; p < 3; p++)
        for (int c = 0; c < PENDULUM_DIM; c++)
            bad |= fprintf(f, ",%s.%s", parts[p], pendulum_state_names[c]) < 0;
    bad |= fputs("\n", f) < 0;
    for (size_t k = 0; !bad && k < n; k++) {
        bad |= render_csv_cell(f, ref->t[k], ",");
        for (int p = 0; p < 3; p++)
            for (int c = 0; c < PENDULUM_DIM; c++) {
                size_t i = (size_t)c * n + k;
                double v = p == 0 ? ref->y[i] : p == 1 ? y[i] : fabs(y[i] - ref->y[i]);
                bad |= render_csv_cell(f, v, p == 2 && c == PENDULUM_DIM - 1 ? "\n" : ",");
            }
    }
    return bad ? -1 : 0;
}

/* Predict at the reference's times and reply with both and their gap. */
static void api_compare_reply(http_request *req, const char *id, const pinn_model *pm,
                              const sim_result *ref, int csv, http_response *res)
{
    serve_app *app = req->app;
    size_t nonfinite = 0;
    double *y = api_models_predict_or_reply(req, pm, ref->t, ref->n, res);
    if (!y) return;
    if (csv) {
        char *buf = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&buf, &len);
        int bad = f ? api_compare_csv(ref, y, f) : -1;
        api_models_reply_csv(f, &buf, &len, bad, id, "-compare", res);
        free(y);
        return;
    }
    json_t *doc = api_compare_doc(id, ref, y, &nonfinite);
    free(y);
    metrics_add_nonfinite(app->metrics, (long)nonfinite);
    http_reply_json(res, 200, doc);
}

void api_models_compare(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    char id[STORE_ID_MAX];
    sim_spec spec;
    sim_result ref;
    int csv = api_models_csv_or_reply(req, res);
    if (csv < 0) return;
    cache_entry *e = api_models_acquire_or_reply(req, id, res);
    if (!e) return;
    if (!api_compare_spec_or_reply(req, id, cache_model(e), &spec, res)) {
        int bad = sim_run(&spec, &ref);
        sim_spec_free(&spec);
        if (bad) {
            http_problem(res, 500, "out of memory running the reference", NULL);
        } else {
            api_compare_reply(req, id, cache_model(e), &ref, csv, res);
            sim_result_free(&ref);
        }
    }
    cache_release(app->cache, e);
}

/* ---- export, import -------------------------------------------------------------------- */

/* The metrics document of a row (render_pinn_metrics' form) into *mt; 0,
** or -1 when a figure is missing. */
static int api_model_metrics_of(const char *text, pinn_metrics *mt)
{
    json_t *doc = text ? json_loads(text, 0, NULL) : NULL;
    int bad = !doc;
    for (int c = 0; !bad && c < PENDULUM_DIM; c++) {
        const json_t *o = json_object_get(doc, pendulum_state_names[c]);
        const json_t *v[4] = {json_object_get(o, "mae"), json_object_get(o, "rmse"),
                              json_object_get(o, "max_abs"), json_object_get(o, "rel_l2")};
        for (int k = 0; k < 4; k++) bad |= !json_is_number(v[k]);
        if (bad) break;
        mt->mae[c] = json_number_value(v[0]);
        mt->rmse[c] = json_number_value(v[1]);
        mt->max_abs[c] = json_number_value(v[2]);
        mt->rel_l2[c] = json_number_value(v[3]);
    }
    json_decref(doc);
    return bad ? -1 : 0;
}

/* What the row of a model trained here knows for its file (model_info):
** the training spec's preset, case and epochs, the training time and the
** final metrics. 0, or -1 when the row is not a training's (an import, a
** fit's model). */
static int api_model_row_info(serve_app *app, const store_model *m, model_info *info)
{
    spec_errors err = {0};
    spec_training t;
    spec_limits lim = app->limits;
    lim.max_points = SIZE_MAX / 64;
    memset(&t, 0, sizeof t);
    json_t *root = m->spec_json ? json_loads(m->spec_json, 0, NULL) : NULL;
    int ok = root && spec_parse_training(root, &lim, 0, &t, &err) == SPEC_OK;
    json_decref(root);
    if (ok) spec_training_model_info(&t, info);
    spec_training_free(&t);
    if (!ok) return -1;
    json_t *tim = m->timings ? json_loads(m->timings, 0, NULL) : NULL;
    const json_t *secs = json_object_get(tim, "total_seconds");
    if (json_is_number(secs) && json_number_value(secs) >= 0) {
        info->seconds = json_number_value(secs);
        info->known |= MODEL_INFO_TIME;
    }
    json_decref(tim);
    if (!api_model_metrics_of(m->metrics, &info->metrics)) info->known |= MODEL_INFO_METRICS;
    return 0;
}

/* The file to export for model m: its stored file, with what the row
** knows added when the file itself knows nothing (a model trained here,
** or a version 1 file); NULL (500) when it does not load. *len: its
** size. */
static unsigned char *api_model_file(serve_app *app, store_model *m, size_t *len)
{
    pinn_model *pm = NULL;
    model_info info, row;
    unsigned char *buf = NULL;
    char why[256];
    if (model_load_info(m->weights, m->weights_len, &pm, &info, why, sizeof why) != MODEL_OK)
        return NULL;
    if (info.known == 0 && !api_model_row_info(app, m, &row)) info = row; /* version 0 */
    if (info.version == MODEL_VERSION) { /* as it is: nothing to add */
        buf = m->weights;
        *len = m->weights_len;
        m->weights = NULL;
    } else if (model_save_info(pm, &info, &buf, len) != MODEL_OK) {
        buf = NULL;
    }
    pinn_model_free(pm);
    return buf;
}

void api_models_export(http_request *req, http_response *res)
{
    store_model m;
    store *s = api_db(req);
    store_rc rc = store_model_get(s, req->param[0], 1, &m);
    if (rc != STORE_OK) {
        serve_store_error(req->app, res, rc, "model", s);
        return;
    }
    api_db_done(req); /* a re-encode needs no database */
    size_t len = 0;
    unsigned char *file = NULL;
    if (strcmp(m.status, "succeeded") != 0 || !m.weights) {
        char detail[128];
        snprintf(detail, sizeof detail, "the model is %s: only succeeded models have a file",
                 m.status);
        http_problem(res, 409, detail, NULL);
    } else if (!(file = api_model_file(req->app, &m, &len))) {
        http_problem(res, 500, "the stored model file does not load", NULL);
    } else {
        char disp[256];
        snprintf(disp, sizeof disp, "attachment; filename=\"%s.pndmodel\"",
                 m.name[0] ? m.name : m.id);
        http_reply_body(res, 200, "application/octet-stream", (char *)file, len);
        http_set_header(res, "Content-Disposition", disp);
    }
    store_model_free(&m);
}

/* The simulation an imported file describes: its case when it knows it,
** else what the file shows (the physics, window 0's anchor state, the span
** of the windows); derived and unknown receive the names of what it did
** not say. */
static json_t *api_import_case(const pinn_model *p, const model_info *info, json_t *derived,
                               json_t *unknown)
{
    int known = (info->known & MODEL_INFO_CASE) != 0;
    double t0 = known ? info->t0 : p->windows[0].t_start;
    double t1 = known ? info->t1 : p->windows[p->n_windows - 1].t_end;
    json_t *params = json_object();
    pendulum_params pp = p->params;
    for (int i = 0; i < 10; i++)
        json_object_set_new(params, pendulum_param_names[i],
                            json_real(*pendulum_param_ref(&pp, i)));
    json_t *sim =
        json_pack("{s:o, s:o, s:[f, f]}", "params", params, "y0",
                  render_components(known ? info->y0 : p->windows[0].y0, NULL), "t_span", t0, t1);
    if (sim && known)
        json_object_set_new(sim, "n_points", json_integer((json_int_t)info->n_points));
    if (!known) {
        json_array_append_new(derived, json_string("simulation.y0"));
        json_array_append_new(derived, json_string("simulation.t_span"));
        json_array_append_new(unknown, json_string("simulation.n_points"));
    }
    return sim;
}

/* The spec document of an imported file: its shape as before (source,
** bytes, windows, hidden_layers, width, hard_ic, time_frequencies) and,
** as a trained model's spec shows them, preset, network, training (epochs
** per window) and simulation, with "derived" and "unknown" naming what
** the file did not carry. */
static json_t *api_import_spec(const pinn_model *p, const model_info *info, size_t bytes)
{
    json_t *derived = json_array(), *unknown = json_array();
    json_t *spec = json_pack("{s:s, s:I, s:i, s:i, s:i, s:i, s:i, s:i}", "source", "import",
                             "bytes", (json_int_t)bytes, "file_version", (int)info->version,
                             "windows", p->n_windows, "hidden_layers", p->hidden_layers, "width",
                             p->width, "hard_ic", p->hard_ic, "time_frequencies", p->n_freq);
    json_t *tr = json_pack("{s:i}", "windows", p->n_windows);
    if (!spec || !tr) {
        json_decref(spec);
        json_decref(tr);
        json_decref(derived);
        json_decref(unknown);
        return NULL;
    }
    if (info->known & MODEL_INFO_TRAINING) {
        json_object_set_new(tr, "pretrain_epochs", json_integer((json_int_t)info->epochs[0]));
        json_object_set_new(tr, "physics_epochs", json_integer((json_int_t)info->epochs[1]));
        json_object_set_new(tr, "lbfgs_iterations", json_integer((json_int_t)info->epochs[2]));
    } else {
        json_array_append_new(unknown, json_string("training"));
    }
    if (!(info->known & MODEL_INFO_TIME)) json_array_append_new(unknown, json_string("timings"));
    if (info->known & MODEL_INFO_PRESET)
        json_object_set_new(spec, "preset", json_string(info->preset));
    else
        json_array_append_new(unknown, json_string("preset"));
    if (!(info->known & MODEL_INFO_METRICS)) json_array_append_new(unknown, json_string("metrics"));
    json_object_set_new(
        spec, "network",
        json_pack("{s:i, s:i}", "hidden_layers", p->hidden_layers, "width", p->width));
    json_object_set_new(spec, "training", tr);
    json_object_set_new(spec, "simulation", api_import_case(p, info, derived, unknown));
    json_object_set_new(spec, "derived", derived);
    json_object_set_new(spec, "unknown", unknown);
    return spec;
}

/* The metrics and timings documents of an imported file into m (left
** NULL when it does not know them). */
static void api_import_figures(const model_info *info, store_model *m)
{
    if (info->known & MODEL_INFO_METRICS) {
        json_t *mt = render_pinn_metrics(&info->metrics);
        if (mt && (info->known & MODEL_INFO_CASE))
            json_object_set_new(mt, "reference_points", json_integer((json_int_t)info->n_points));
        m->metrics = jtext_dumps(mt, NULL);
        json_decref(mt);
    }
    if (info->known & MODEL_INFO_TIME) {
        json_t *tm = json_pack("{s:f}", "total_seconds", info->seconds);
        m->timings = jtext_dumps(tm, NULL);
        json_decref(tm);
    }
}

/* The imported file's model m: name from ?name, its spec (source, shape)
** and normalisation as text; pm receives the loaded file (pinn_model_free
** it). m is zeroed here; 0, or -1 with res filled. */
static int api_import_model_or_reply(http_request *req, store_model *m, pinn_model **pm,
                                     http_response *res)
{
    spec_errors err = {0};
    char why[256];
    memset(m, 0, sizeof *m);
    *pm = NULL;
    if (spec_parse_model_name(http_query(req, "name"), m->name, &err) != SPEC_OK) {
        serve_spec_error(res, SPEC_INVALID, &err);
        return -1;
    }
    model_info info;
    model_status ms = model_load_info((const unsigned char *)req->body, req->body_len, pm, &info,
                                      why, sizeof why);
    if (ms != MODEL_OK) {
        spec_errors_add(&err, "body", "body: not a usable model file (%s): %s",
                        model_status_name(ms), why);
        serve_spec_error(res, SPEC_INVALID, &err);
        return -1;
    }
    const pinn_model *p = *pm;
    json_t *spec = api_import_spec(p, &info, req->body_len);
    json_t *norm = render_model_normalisation(p);
    api_import_figures(&info, m);
    m->spec_json = jtext_dumps(spec, NULL);
    m->normalisation = jtext_dumps(norm, NULL);
    json_decref(spec);
    json_decref(norm);
    if (m->spec_json && m->normalisation) return 0;
    http_problem(res, 500, "out of memory", NULL);
    return -1;
}

void api_models_import(http_request *req, http_response *res)
{
    serve_app *app = req->app;
    store_model m;
    pinn_model *pm;
    int replay = 0;
    unsigned long long generation = cache_generation(app->cache);
    if (api_import_model_or_reply(req, &m, &pm, res)) {
        pinn_model_free(pm);
        store_model_free(&m);
        return;
    }
    m.weights = (unsigned char *)req->body; /* borrowed for the insert */
    m.weights_len = req->body_len;
    store_rc rc = store_model_import(api_db(req), &m, &replay);
    m.weights = NULL;
    if (rc == STORE_OK) {
        cache_entry *e = cache_insert(app->cache, m.id, pm, generation); /* ready to predict */
        pm = NULL;
        if (e) cache_release(app->cache, e);
        api_reply_model(req, m.id, 201, 1, res);
    } else if (rc == STORE_CONFLICT) {
        api_reply_name_taken(res, m.name);
    } else {
        serve_store_error(app, res, rc, "model", api_db(req));
    }
    pinn_model_free(pm);
    store_model_free(&m);
}
