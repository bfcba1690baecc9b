/*
** ctl_model.c: train, predict, compare, cancel, export, import, and
** following a training to its end (see ctl_model.h).
**
** A wait polls GET /v1/models/ID: the daemon has no push channel, and a
** poll every half second costs it one indexed row read. A 503 (database
** busy, or the daemon draining before a restart) is retried quietly for a
** while, because a job survives a restart and so should the wait.
*/
#include "ctl_model.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "ctl_exp.h"
#include "ctl_render.h"
#include "ctl_sim.h"
#include "ctl_spec.h"

#define CTL_BAR_WIDTH 30

static const ctl_flag ctl_model_no_flags[] = {{NULL, CTL_BOOL, NULL, NULL, NULL}};

/* Print a model document: as it came with --json, else as a summary. */
static int ctl_model_print(ctl *c, const ctl_response *res)
{
    json_t *doc = NULL;
    int rc = CTL_OK;
    if (c->json)
        ctl_render_raw(stdout, res->body, res->len);
    else if (!(rc = ctl_cmd_doc(c, res, &doc)))
        ctl_render_model(stdout, doc);
    json_decref(doc);
    return rc;
}

/* ---- wait ------------------------------------------------------------------------ */

/* Has the job changed phase since last (status, window or phase)? */
static int ctl_model_changed(const json_t *doc, const json_t *last)
{
    const json_t *p = json_object_get(doc, "progress"), *q = json_object_get(last, "progress");
    return !last || !ctl_cmd_same(doc, last, "status") || !ctl_cmd_same(p, q, "window") ||
           !ctl_cmd_same(p, q, "phase");
}

/* Has its epoch moved? */
static int ctl_model_moved(const json_t *doc, const json_t *last)
{
    return !ctl_cmd_same(json_object_get(doc, "progress"), json_object_get(last, "progress"),
                         "epoch");
}

/* The end of a wait: the final document, and the exit code its status means. */
static int ctl_model_outcome(ctl *c, const char *id, const json_t *doc)
{
    if (c->json) {
        json_dumpf(doc, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
        fputc('\n', stdout);
    } else {
        ctl_render_model(stdout, doc);
    }
    return ctl_cmd_job_outcome(c, "model", id, doc);
}

/* A poll's progress: a bar redrawn on a terminal, else a line at each
** change of phase and at most one every CTL_LINE_SECONDS between. */
static void ctl_model_progress(ctl *c, const char *id, const json_t *doc, const json_t *last)
{
    (void)id;
    if (!c->json && c->tty)
        ctl_render_progress_bar(stdout, doc, CTL_BAR_WIDTH);
    else if (!c->json &&
             ctl_cmd_line_due(c, ctl_model_changed(doc, last), ctl_model_moved(doc, last)))
        ctl_render_progress_line(stdout, doc);
}

static const ctl_job ctl_model_job = {"/v1/models/", "model", ctl_model_progress};

int ctl_model_follow(ctl *c, const char *id, double interval, double timeout)
{
    json_t *last = NULL;
    int rc = ctl_cmd_follow(c, &ctl_model_job, id, interval, timeout, &last);
    if (!c->json && c->tty && last) fputc('\n', stdout); /* leave the bar's line */
    if (!rc) rc = ctl_model_outcome(c, id, last);
    json_decref(last);
    return rc;
}

/* ---- train ----------------------------------------------------------------------- */

static const ctl_flag ctl_model_train_flags[] = {
    {"preset", CTL_STR, "preset", "NAME", "paper or accurate (the server's default: accurate)"},
    {"name", CTL_STR, "name", "NAME", "a name to find the model by (A-Z a-z 0-9 . _ -)"},
    {"pretrain-epochs", CTL_INT, "training.pretrain_epochs", "N", "data-only Adam epochs"},
    {"physics-epochs", CTL_INT, "training.physics_epochs", "N", "physics-informed Adam epochs"},
    {"lbfgs-iterations", CTL_INT, "training.lbfgs_iterations", "N", "L-BFGS iterations at the end"},
    {"lr", CTL_REAL, "training.lr", "R", "Adam learning rate (pretraining)"},
    {"physics-lr", CTL_REAL, "training.physics_lr", "R", "Adam learning rate (physics phase)"},
    {"hidden-layers", CTL_INT, "network.hidden_layers", "N", "hidden layers"},
    {"width", CTL_INT, "network.width", "N", "neurons per hidden layer"},
    {"collocation", CTL_INT, "training.n_collocation", "N", "collocation points"},
    {"windows", CTL_INT, "training.windows", "N", "time windows trained one after another"},
    {"seed", CTL_INT, "training.seed", "N", "random seed"},
    {"set", CTL_SET, NULL, "PATH=VALUE", "any spec field, e.g. training.lambda_ic=10"},
    {"request-id", CTL_STR, "request_id", "ID", "idempotency key: a retry returns the same model"},
    {"wait", CTL_BOOL, NULL, "", "then follow the job as 'wait' does"},
    {"interval", CTL_REAL, NULL, "S", "with --wait: seconds between polls (0.5)"},
    {"timeout", CTL_REAL, NULL, "S", "with --wait: give up after S seconds"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

/* A spec file rather than a simulation id? Anything that exists or looks
** like one, so that a mistyped file name is reported as a missing file,
** not as an unknown simulation. */
static int ctl_model_is_file(const char *s)
{
    size_t n = strlen(s);
    return !strcmp(s, "-") || !access(s, F_OK) || (n > 5 && !strcmp(s + n - 5, ".json")) ||
           strchr(s, '/');
}

/* The training body's source: --case, a spec file, or a simulation id. */
static json_t *ctl_model_train_source(ctl *c, const ctl_args *a)
{
    char err[512];
    const char *src = a->npos ? a->pos[0] : NULL;
    json_t *body = NULL;
    if (a->npos > 1 || (src && ctl_args_get(a, "case")) || (!src && !ctl_args_get(a, "case"))) {
        ctl_cmd_usage_error(c, "train on what? one of: a simulation id, a training spec file "
                               "(or - for stdin), --case NAME");
    } else if (!src) {
        json_t *sim = ctl_sim_base(c, a, NULL);
        body = sim ? json_pack("{s:o}", "simulation", sim) : NULL;
    } else if (ctl_model_is_file(src)) {
        if (!(body = ctl_spec_load(src, err, sizeof err))) ctl_cmd_usage_error(c, "%s", err);
    } else {
        body = json_pack("{s:s}", "simulation_id", src);
    }
    return body;
}

static json_t *ctl_model_train_body(ctl *c, const ctl_args *a)
{
    char err[256];
    json_t *body = ctl_model_train_source(c, a);
    if (!body) return NULL;
    json_t *sim = json_object_get(body, "simulation");
    if (ctl_sim_flags_given(a) && !json_is_object(sim)) {
        ctl_cmd_usage_error(c, "simulation flags (--theta0, --t-end, ...) need --case or a spec "
                               "with a simulation, not a simulation id");
    } else if (sim && ctl_args_apply(a, ctl_sim_spec_flags, sim, err, sizeof err)) {
        ctl_cmd_usage_error(c, "%s", err);
    } else if (ctl_args_apply(a, ctl_model_train_flags, body, err, sizeof err)) {
        ctl_cmd_usage_error(c, "%s", err);
    } else {
        return body;
    }
    json_decref(body);
    return NULL;
}

static int ctl_model_train_run(ctl *c, const ctl_args *a)
{
    double interval, timeout;
    int rc = ctl_cmd_wait_opts(c, a, &interval, &timeout);
    json_t *body = rc ? NULL : ctl_model_train_body(c, a), *doc = NULL;
    if (!body) return CTL_EUSAGE;
    ctl_response res;
    rc = ctl_cmd_call(c, "POST", "/v1/models", body, &res);
    json_decref(body);
    if (rc) return rc;
    if (!ctl_args_get(a, "wait")) {
        rc = ctl_model_print(c, &res);
    } else if (!(rc = ctl_cmd_doc(c, &res, &doc))) {
        const char *id = json_string_value(json_object_get(doc, "id"));
        rc = id ? ctl_model_follow(c, id, interval, timeout) : CTL_EFAIL;
    }
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

const ctl_command ctl_model_train = {
    "train",
    "SIM_ID | SPEC.json | - | --case NAME",
    "queue a PINN training job on a stored simulation, a training spec, or a standard case",
    ctl_model_train_flags,
    ctl_sim_spec_flags,
    ctl_model_train_run};

/* ---- predict ----------------------------------------------------------------------- */

/* "0,0.5,1" as a JSON array of numbers, or NULL. */
static json_t *ctl_model_times(const char *s)
{
    json_t *t = json_array();
    while (t && *s) {
        char *end;
        double v = strtod(s, &end);
        if (end == s || !isfinite(v) || (*end && *end != ',')) break;
        json_array_append_new(t, json_real(v));
        s = *end ? end + 1 : end;
    }
    if (t && !*s && json_array_size(t)) return t;
    json_decref(t);
    return NULL;
}

/* The end and grid of the model's training data, for the ones the caller
** passes (non-NULL). CTL_EUSAGE with a message when the model does not
** know them (an imported model has no spec). */
static int ctl_model_span(ctl *c, const char *id, double *t_end, long long *n)
{
    char path[512];
    json_t *doc = NULL;
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", id, "");
    if (rc || (rc = ctl_cmd_fetch(c, path, &doc))) return rc;
    const json_t *sim = json_object_get(json_object_get(doc, "spec"), "simulation");
    const json_t *end = json_array_get(json_object_get(sim, "t_span"), 1);
    const json_t *np = json_object_get(sim, "n_points");
    int known = (!t_end || json_is_number(end)) && (!n || json_is_integer(np));
    if (known && t_end) *t_end = json_number_value(end);
    if (known && n) *n = json_integer_value(np);
    json_decref(doc);
    if (known) return CTL_OK;
    return ctl_cmd_usage_error(c, "the model's training span is unknown (imported?): give "
                                  "--t-end and --n-points");
}

/* The flags that write into the predict body (--extrapolate: predict's
** only flag with a path). */
static int ctl_model_predict_flags_apply(ctl *c, const ctl_args *a, json_t *body)
{
    char err[256];
    if (!ctl_args_apply(a, NULL, body, err, sizeof err)) return CTL_OK;
    return ctl_cmd_usage_error(c, "%s", err);
}

/* The predict body: --t's times, or a grid whose missing ends come from
** the training data. Returns an exit code, *body set when CTL_OK. */
static int ctl_model_predict_body(ctl *c, const ctl_args *a, json_t **body)
{
    char err[256];
    double t0 = 0, t_end = 0;
    long long n = 0;
    const char *list = ctl_args_get(a, "t");
    int end_given = ctl_args_get(a, "t-end") != NULL, n_given = ctl_args_get(a, "n-points") != NULL;
    int rc = CTL_OK;
    *body = NULL;
    if (list) {
        json_t *t = ctl_model_times(list);
        if (!t)
            return ctl_cmd_usage_error(c, "--t wants numbers separated by commas, got '%s'", list);
        *body = json_pack("{s:o}", "t", t);
        return *body ? ctl_model_predict_flags_apply(c, a, *body) : CTL_EFAIL;
    }
    if (ctl_args_real(a, "t0", &t0, err, sizeof err) ||
        ctl_args_real(a, "t-end", &t_end, err, sizeof err) ||
        ctl_args_int(a, "n-points", &n, err, sizeof err))
        return ctl_cmd_usage_error(c, "%s", err);
    if (!end_given || !n_given)
        rc = ctl_model_span(c, a->pos[0], end_given ? NULL : &t_end, n_given ? NULL : &n);
    if (rc) return rc;
    *body = json_pack("{s:[f, f], s:I}", "t_span", t0, t_end, "n_points", (json_int_t)n);
    return *body ? ctl_model_predict_flags_apply(c, a, *body) : CTL_EFAIL;
}

/* t and the four state columns of a {t, y: {x, theta, v, omega}} document,
** and the extrapolated flags when the answer has them. */
static int ctl_model_print_states(ctl *c, const json_t *doc)
{
    static const char *const names[] = {"t", "x", "theta", "v", "omega", "extrapolated"};
    const json_t *y = json_object_get(doc, "y"), *flags = json_object_get(doc, "extrapolated");
    const json_t *cols[6] = {json_object_get(doc, "t"),   json_object_get(y, "x"),
                             json_object_get(y, "theta"), json_object_get(y, "v"),
                             json_object_get(y, "omega"), flags};
    if (!ctl_render_columns(stdout, c->csv, flags ? 6 : 5, names, cols)) return CTL_OK;
    fprintf(stderr, "pendulumctl %s: the answer has no t and y columns\n", c->cmd);
    return CTL_EFAIL;
}

static int ctl_model_predict_run(ctl *c, const ctl_args *a)
{
    char path[512];
    int rc;
    if (a->npos != 1) return ctl_cmd_usage_error(c, "give one model id or name");
    json_t *body = NULL, *doc = NULL;
    if ((rc = ctl_model_predict_body(c, a, &body))) return rc;
    ctl_response res;
    if (!(rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", a->pos[0], "/predict")))
        rc = ctl_cmd_call(c, "POST", path, body, &res);
    json_decref(body);
    if (rc) return rc;
    if (c->json)
        ctl_render_raw(stdout, res.body, res.len);
    else if (!(rc = ctl_cmd_doc(c, &res, &doc)))
        rc = ctl_model_print_states(c, doc);
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

static const ctl_flag ctl_model_predict_flags[] = {
    {"t", CTL_STR, NULL, "T1,T2,...", "these times"},
    {"t0", CTL_REAL, NULL, "S", "start of an evenly spaced grid (0)"},
    {"t-end", CTL_REAL, NULL, "S", "end of the grid (default: the training span's)"},
    {"n-points", CTL_INT, NULL, "N", "points on the grid (default: the training data's)"},
    {"csv", CTL_BOOL, NULL, "", "as CSV: t,x,theta,v,omega"},
    {"extrapolate", CTL_BOOL, "extrapolate", "",
     "allow times outside the trained span (each point then says whether it is)"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_model_predict = {"predict",
                                       "ID",
                                       "evaluate a trained model at times",
                                       ctl_model_predict_flags,
                                       NULL,
                                       ctl_model_predict_run};

/* ---- compare ----------------------------------------------------------------------- */

static int ctl_model_print_compare(ctl *c, const json_t *doc)
{
    static const char *const names[] = {
        "t",      "ref_x",      "ref_theta", "ref_v",     "ref_omega", "pinn_x",   "pinn_theta",
        "pinn_v", "pinn_omega", "err_x",     "err_theta", "err_v",     "err_omega"};
    static const char *const parts[] = {"reference", "pinn", "abs_error"};
    static const char *const comp[] = {"x", "theta", "v", "omega"};
    char a[64];
    const json_t *cols[13] = {json_object_get(doc, "t")};
    if (!c->csv) {
        printf("%-13s %s\n", "model",
               ctl_render_value(json_object_get(doc, "model_id"), a, sizeof a));
        printf("%-13s %s\n", "points",
               ctl_render_value(json_object_get(doc, "n_points"), a, sizeof a));
        printf("%-13s %s\n\n", "reference",
               ctl_render_value(json_object_get(doc, "reference_status"), a, sizeof a));
        ctl_render_metrics(stdout, json_object_get(doc, "metrics"));
        return CTL_OK;
    }
    for (int p = 0; p < 3; p++)
        for (int k = 0; k < 4; k++)
            cols[1 + 4 * p + k] = json_object_get(json_object_get(doc, parts[p]), comp[k]);
    if (!ctl_render_columns(stdout, 1, 13, names, cols)) return CTL_OK;
    fprintf(stderr, "pendulumctl %s: the answer lacks the comparison columns\n", c->cmd);
    return CTL_EFAIL;
}

static int ctl_model_compare_run(ctl *c, const ctl_args *a)
{
    char path[512], q[64] = "/compare", err[256];
    long long n = 0;
    if (!a->npos) return ctl_cmd_usage_error(c, "give the models to compare (ids or names)");
    if (a->npos > 1 || ctl_args_get(a, "against") || ctl_args_get(a, "trajectories"))
        return ctl_exp_compare(c, a); /* several side by side: POST /v1/comparisons */
    if (ctl_args_int(a, "n-points", &n, err, sizeof err)) return ctl_cmd_usage_error(c, "%s", err);
    if (ctl_args_get(a, "n-points")) snprintf(q, sizeof q, "/compare?n_points=%lld", n);
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", a->pos[0], q);
    ctl_response res;
    json_t *doc = NULL;
    if (rc || (rc = ctl_cmd_call(c, "GET", path, NULL, &res))) return rc;
    if (c->json)
        ctl_render_raw(stdout, res.body, res.len);
    else if (!(rc = ctl_cmd_doc(c, &res, &doc)))
        rc = ctl_model_print_compare(c, doc);
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

static const ctl_flag ctl_model_compare_flags[] = {
    {"n-points", CTL_INT, NULL, "N", "grid size (default: twice as fine as the training data)"},
    {"csv", CTL_BOOL, NULL, "",
     "one model: the curves (t, ref_*, pinn_*, err_*); several: the table"},
    {"against", CTL_STR, NULL, "REF",
     "several models against one reference: reference (default), sim_... or ds_..."},
    {"trajectories", CTL_BOOL, NULL, "", "several, with --csv: the curves, not the table"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_model_compare = {"compare",
                                       "ID... [--against REF]",
                                       "trained models against the RK45 reference (or a "
                                       "simulation, a dataset): error metrics, or CSV",
                                       ctl_model_compare_flags,
                                       NULL,
                                       ctl_model_compare_run};

/* ---- cancel ------------------------------------------------------------------------ */

static int ctl_model_cancel_run(ctl *c, const ctl_args *a)
{
    char path[512];
    ctl_response res;
    if (a->npos != 1) return ctl_cmd_usage_error(c, "give one model id or name");
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", a->pos[0], "/cancel");
    if (rc || (rc = ctl_cmd_call(c, "POST", path, NULL, &res))) return rc;
    rc = ctl_model_print(c, &res);
    ctl_response_free(&res);
    return rc;
}

const ctl_command ctl_model_cancel = {
    "cancel",           "ID", "cancel a queued or running training job",
    ctl_model_no_flags, NULL, ctl_model_cancel_run};

/* ---- export, import ---------------------------------------------------------------- */

/* Write data to path ("-": stdout) whole or not at all: a half-written
** model file would only fail later, on import. */
static int ctl_model_write(ctl *c, const char *path, const char *data, size_t len)
{
    char tmp[4096];
    if (!strcmp(path, "-")) return fwrite(data, 1, len, stdout) == len ? CTL_OK : CTL_EFAIL;
    if (snprintf(tmp, sizeof tmp, "%s.part", path) >= (int)sizeof tmp)
        return ctl_cmd_usage_error(c, "output path too long");
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(data, 1, len, f) == len;
    if (f && fclose(f)) ok = 0;
    if (ok && !rename(tmp, path)) return CTL_OK;
    perror(tmp);
    remove(tmp);
    return CTL_EUSAGE;
}

static int ctl_model_export_run(ctl *c, const ctl_args *a)
{
    char path[512], file[512];
    ctl_response res;
    if (a->npos != 1) return ctl_cmd_usage_error(c, "give one model id or name");
    const char *out = ctl_args_get(a, "output");
    if (!out) snprintf(file, sizeof file, "%s.pndmodel", a->pos[0]);
    if (!out) out = file;
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", a->pos[0], "/export");
    if (rc || (rc = ctl_cmd_call(c, "GET", path, NULL, &res))) return rc;
    rc = ctl_model_write(c, out, res.body, res.len);
    if (!rc && strcmp(out, "-") != 0) {
        if (c->json) { /* through jansson: a name or path may need escaping */
            json_t *doc = json_pack("{s:s, s:s, s:I}", "id", a->pos[0], "file", out, "bytes",
                                    (json_int_t)res.len);
            if (doc) {
                json_dumpf(doc, stdout, JSON_COMPACT);
                putchar('\n');
                json_decref(doc);
            } else { /* jansson refuses strings that are not UTF-8, as JSON does */
                fprintf(stderr,
                        "pendulumctl %s: wrote %s, but its name is not UTF-8 and cannot "
                        "be printed as JSON\n",
                        c->cmd, out);
                rc = 1;
            }
        } else
            printf("exported %s to %s (%zu bytes)\n", a->pos[0], out, res.len);
    }
    ctl_response_free(&res);
    return rc;
}

static const ctl_flag ctl_model_export_flags[] = {
    {"output", CTL_STR, NULL, "FILE",
     "where to write the model file (-: stdout; default "
     "ID.pndmodel); -o for short"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_model_export = {"export",
                                      "ID",
                                      "download a trained model's file",
                                      ctl_model_export_flags,
                                      NULL,
                                      ctl_model_export_run};

/* The whole of path ("-": stdin) in a new buffer (caller frees it, even
** on failure). Returns 0, or -1 with errno set. */
static int ctl_model_slurp(const char *path, char **data, size_t *len)
{
    FILE *f = strcmp(path, "-") ? fopen(path, "rb") : stdin;
    size_t cap = 0, n = 0, got;
    int bad = !f;
    *data = NULL;
    while (!bad) {
        if (n == cap) {
            char *p = realloc(*data, cap ? 2 * cap : 65536);
            if (!p) {
                errno = ENOMEM;
                bad = 1;
                break;
            }
            *data = p;
            cap = cap ? 2 * cap : 65536;
        }
        n += got = fread(*data + n, 1, cap - n, f);
        if (!got) break;
    }
    if (f && ferror(f)) bad = 1;
    if (f && f != stdin) fclose(f);
    *len = n;
    return bad ? -1 : 0;
}

static int ctl_model_import_run(ctl *c, const ctl_args *a)
{
    char path[512] = "/v1/models/import";
    char *data = NULL;
    size_t len = 0;
    ctl_response res;
    const char *name = ctl_args_get(a, "name");
    if (a->npos != 1) return ctl_cmd_usage_error(c, "give one model file (or - for stdin)");
    int rc =
        name ? ctl_cmd_path(c, path, sizeof path, "/v1/models/import?name=", name, "") : CTL_OK;
    if (rc) return rc;
    if (ctl_model_slurp(a->pos[0], &data, &len)) {
        free(data);
        perror(a->pos[0]);
        return CTL_EUSAGE;
    }
    rc = ctl_cmd_call_raw(c, "POST", path, "application/octet-stream", data, len, &res);
    free(data);
    if (rc) return rc;
    rc = ctl_model_print(c, &res);
    ctl_response_free(&res);
    return rc;
}

static const ctl_flag ctl_model_import_flags[] = {
    {"name", CTL_STR, NULL, "NAME", "name for the model (A-Z a-z 0-9 . _ -, unique)"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_model_import = {"import",
                                      "MODEL_FILE",
                                      "add a model file trained elsewhere ('pendulumd train "
                                      "--out', or an export)",
                                      ctl_model_import_flags,
                                      NULL,
                                      ctl_model_import_run};
