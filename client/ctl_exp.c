/*
** ctl_exp.c: model versions and aliases, tags and notes, comparisons (see
** ctl_exp.h).
**
**   model versions NAME                      GET /v1/models/NAME/versions
**   model retrain NAME SIM_ID|SPEC.json      POST /v1/models/NAME/versions
**         [--init-from REF] [--wait]
**   model alias NAME ALIAS VERSION           PUT /v1/models/NAME/aliases/ALIAS
**   model alias NAME ALIAS --delete          DELETE the same
**   model aliases NAME                       GET /v1/models/NAME/aliases
**   tag ID [--add T]... [--remove T]...      PATCH the resource ID names
**       [--notes TEXT | --clear-notes]
**
** tag takes any id as status does (sim_, ds_, fit_, swp_, else a model
** reference): it reads the resource's tags, adds and removes, and sends
** the whole list (PATCH replaces it), so the others stay as they were.
*/
#include "ctl_exp.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_model.h"
#include "ctl_render.h"
#include "ctl_spec.h"

#define CTL_EXP_CELL 96
#define CTL_EXP_TAGS 64 /* --add / --remove values taken */

/* The elements of a JSON array of strings joined by ", " into buf ("-"
** when empty). */
static const char *ctl_exp_join(const json_t *list, char *buf, size_t len)
{
    size_t at = 0, i;
    const json_t *v;
    snprintf(buf, len, "-");
    json_array_foreach(list, i, v) {
        int w = snprintf(buf + at, len - at, "%s%s", i ? ", " : "",
                         json_is_string(v) ? json_string_value(v)
                                           : json_string_value(json_object_get(v, "field")));
        if (w < 0 || (size_t)w >= len - at) break;
        at += (size_t)w;
    }
    return buf;
}

/* Print doc compact with --json; returns CTL_OK. */
static int ctl_exp_dump(const json_t *doc)
{
    json_dumpf(doc, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
    fputc('\n', stdout);
    return CTL_OK;
}

/* ---- model versions ---------------------------------------------------------------- */

static void ctl_exp_render_versions(FILE *out, const json_t *items)
{
    static const char *const head[] = {"VERSION", "ID", "STATUS", "CREATED", "ALIASES", "CHANGES"};
    char cells[6][CTL_EXP_CELL], changes[512];
    const char *row[6];
    size_t i;
    json_t *v;
    ctl_table t;
    if (ctl_table_init(&t, 6, head)) return;
    json_array_foreach(items, i, v) {
        row[0] = ctl_render_value(json_object_get(v, "version"), cells[0], CTL_EXP_CELL);
        row[1] = ctl_render_value(json_object_get(v, "id"), cells[1], CTL_EXP_CELL);
        row[2] = ctl_render_value(json_object_get(v, "status"), cells[2], CTL_EXP_CELL);
        row[3] = ctl_render_value(json_object_get(v, "created_at"), cells[3], CTL_EXP_CELL);
        row[4] = ctl_exp_join(json_object_get(v, "aliases"), cells[4], CTL_EXP_CELL);
        row[5] = ctl_exp_join(json_object_get(v, "changes"), changes, sizeof changes);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

static int ctl_exp_versions(ctl *c, const ctl_args *a)
{
    char base[512];
    long long limit;
    if (a->npos != 2) return ctl_cmd_usage_error(c, "model versions takes one model name");
    int rc = ctl_cmd_limit(c, a, &limit);
    if (rc || (rc = ctl_cmd_path(c, base, sizeof base, "/v1/models/", a->pos[1], "/versions")))
        return rc;
    json_t *items = json_array();
    if (!(rc = ctl_cmd_collect(c, base, "", limit, items))) {
        if (c->json) {
            json_t *out = json_pack("{s:s, s:O}", "name", a->pos[1], "items", items);
            ctl_exp_dump(out);
            json_decref(out);
        } else {
            ctl_exp_render_versions(stdout, items);
        }
    }
    json_decref(items);
    return rc;
}

/* The body of a retrain: a training spec file, or a stored simulation. */
static json_t *ctl_exp_retrain_body(ctl *c, const ctl_args *a)
{
    char err[512];
    const char *src = a->pos[2];
    json_t *body = NULL;
    size_t n = strlen(src);
    if (!strcmp(src, "-") || strchr(src, '/') || (n > 5 && !strcmp(src + n - 5, ".json"))) {
        if (!(body = ctl_spec_load(src, err, sizeof err))) ctl_cmd_usage_error(c, "%s", err);
    } else {
        body = json_pack("{s:s}", "simulation_id", src);
    }
    if (body && ctl_args_apply(a, NULL, body, err, sizeof err)) {
        ctl_cmd_usage_error(c, "%s", err);
        json_decref(body);
        body = NULL;
    }
    return body;
}

static int ctl_exp_retrain(ctl *c, const ctl_args *a)
{
    char path[512];
    double interval, timeout;
    ctl_response res;
    if (a->npos != 3)
        return ctl_cmd_usage_error(c, "model retrain takes a name and a simulation id or a "
                                      "training spec file");
    int rc = ctl_cmd_wait_opts(c, a, &interval, &timeout);
    if (rc || (rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", a->pos[1], "/versions")))
        return rc;
    json_t *body = ctl_exp_retrain_body(c, a), *doc = NULL;
    if (!body) return CTL_EUSAGE;
    rc = ctl_cmd_call(c, "POST", path, body, &res);
    json_decref(body);
    if (rc) return rc;
    if (!(rc = ctl_cmd_doc(c, &res, &doc))) {
        const char *id = json_string_value(json_object_get(doc, "id"));
        if (ctl_args_get(a, "wait"))
            rc = id ? ctl_model_follow(c, id, interval, timeout) : CTL_EFAIL;
        else if (c->json)
            ctl_render_raw(stdout, res.body, res.len);
        else
            ctl_render_model(stdout, doc);
    }
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

/* "NAME@ALIAS -> version V (mdl_...)", or the document with --json. */
static int ctl_exp_print_alias(ctl *c, const ctl_response *res)
{
    json_t *doc = NULL;
    char name[CTL_EXP_CELL], alias[CTL_EXP_CELL], v[CTL_EXP_CELL], id[CTL_EXP_CELL];
    if (c->json) {
        ctl_render_raw(stdout, res->body, res->len);
        return CTL_OK;
    }
    int rc = ctl_cmd_doc(c, res, &doc);
    if (!rc)
        printf("%s@%s -> version %s (%s)\n",
               ctl_render_value(json_object_get(doc, "name"), name, sizeof name),
               ctl_render_value(json_object_get(doc, "alias"), alias, sizeof alias),
               ctl_render_value(json_object_get(doc, "version"), v, sizeof v),
               ctl_render_value(json_object_get(doc, "model_id"), id, sizeof id));
    json_decref(doc);
    return rc;
}

/* model alias NAME ALIAS VERSION | model alias NAME ALIAS --delete */
static int ctl_exp_alias(ctl *c, const ctl_args *a)
{
    char path[512], head[512], err[256];
    long long version = 0;
    int del = ctl_args_get(a, "delete") != NULL;
    ctl_response res;
    if (a->npos != (del ? 3 : 4))
        return ctl_cmd_usage_error(c, "model alias takes NAME ALIAS VERSION (or NAME ALIAS "
                                      "--delete)");
    int rc = ctl_cmd_path(c, head, sizeof head, "/v1/models/", a->pos[1], "/aliases/");
    if (rc || (rc = ctl_cmd_path(c, path, sizeof path, head, a->pos[2], ""))) return rc;
    if (del) {
        if ((rc = ctl_cmd_call(c, "DELETE", path, NULL, &res))) return rc;
        printf(c->json ? "{\"deleted\":[\"%s@%s\"]}\n" : "deleted %s@%s\n", a->pos[1], a->pos[2]);
        ctl_response_free(&res);
        return CTL_OK;
    }
    char *end;
    version = strtoll(a->pos[3], &end, 10);
    if (end == a->pos[3] || *end) {
        snprintf(err, sizeof err, "VERSION must be a version number, got '%s'", a->pos[3]);
        return ctl_cmd_usage_error(c, "%s", err);
    }
    json_t *body = json_pack("{s:I}", "version", (json_int_t)version);
    rc = ctl_cmd_call(c, "PUT", path, body, &res);
    json_decref(body);
    if (rc) return rc;
    rc = ctl_exp_print_alias(c, &res);
    ctl_response_free(&res);
    return rc;
}

static int ctl_exp_aliases(ctl *c, const ctl_args *a)
{
    char path[512];
    json_t *doc = NULL, *item;
    size_t i;
    if (a->npos != 2) return ctl_cmd_usage_error(c, "model aliases takes one model name");
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/models/", a->pos[1], "/aliases");
    if (rc || (rc = ctl_cmd_fetch(c, path, &doc))) return rc;
    if (c->json) {
        ctl_exp_dump(doc);
    } else {
        static const char *const head[] = {"ALIAS", "VERSION", "MODEL", "SET"};
        char cells[4][CTL_EXP_CELL];
        const char *row[4];
        ctl_table t;
        if (!ctl_table_init(&t, 4, head)) {
            json_array_foreach(json_object_get(doc, "items"), i, item) {
                row[0] = ctl_render_value(json_object_get(item, "alias"), cells[0], CTL_EXP_CELL);
                row[1] = ctl_render_value(json_object_get(item, "version"), cells[1], CTL_EXP_CELL);
                row[2] =
                    ctl_render_value(json_object_get(item, "model_id"), cells[2], CTL_EXP_CELL);
                row[3] = ctl_render_value(json_object_get(item, "set_at"), cells[3], CTL_EXP_CELL);
                if (ctl_table_row(&t, row)) break;
            }
            ctl_table_print(&t, stdout);
            ctl_table_free(&t);
        }
    }
    json_decref(doc);
    return rc;
}

static int ctl_exp_model_run(ctl *c, const ctl_args *a)
{
    const char *what = a->npos ? a->pos[0] : "";
    if (!strcmp(what, "versions")) return ctl_exp_versions(c, a);
    if (!strcmp(what, "retrain")) return ctl_exp_retrain(c, a);
    if (!strcmp(what, "alias")) return ctl_exp_alias(c, a);
    if (!strcmp(what, "aliases")) return ctl_exp_aliases(c, a);
    return ctl_cmd_usage_error(c, "model what? versions NAME, retrain NAME SIM_ID|SPEC.json, "
                                  "alias NAME ALIAS VERSION, alias NAME ALIAS --delete, "
                                  "aliases NAME");
}

static const ctl_flag ctl_exp_model_flags[] = {
    {"init-from", CTL_STR, "init_from", "REF",
     "retrain: start from this model's weights (name, name@2, name@alias, mdl_...)"},
    {"set", CTL_SET, NULL, "PATH=VALUE", "retrain: any spec field, e.g. training.lr=0.002"},
    {"wait", CTL_BOOL, NULL, "", "retrain: then follow the job as 'wait' does"},
    {"interval", CTL_REAL, NULL, "S", "retrain --wait: seconds between polls (0.5)"},
    {"timeout", CTL_REAL, NULL, "S", "retrain --wait: give up (exit 1) after S seconds"},
    {"delete", CTL_BOOL, NULL, "", "alias: delete the alias instead"},
    {"limit", CTL_INT, NULL, "N", "versions: at most N (20)"},
    {"all", CTL_BOOL, NULL, "", "versions: every one"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_exp_model = {
    "model",
    "versions NAME | retrain NAME SIM_ID|SPEC.json [--init-from REF] | alias NAME ALIAS "
    "VERSION|--delete | aliases NAME",
    "a model name's versions (newest first, what changed), the next version, aliases",
    ctl_exp_model_flags,
    NULL,
    ctl_exp_model_run};

/* ---- tag --------------------------------------------------------------------------- */

/* The collection of the resource id names (a model for any other id). */
static const char *ctl_exp_collection(const char *id)
{
    static const struct {
        const char *prefix, *path;
    } kinds[] = {{"sim_", "/v1/simulations/"},
                 {"ds_", "/v1/datasets/"},
                 {"fit_", "/v1/fits/"},
                 {"swp_", "/v1/sweeps/"}};
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
        if (!strncmp(id, kinds[i].prefix, strlen(kinds[i].prefix))) return kinds[i].path;
    return "/v1/models/";
}

/* The tags of doc with --add values appended (when new) and --remove
** values left out. */
static json_t *ctl_exp_new_tags(const ctl_args *a, const json_t *doc)
{
    const char *add[CTL_EXP_TAGS], *rm[CTL_EXP_TAGS];
    int na = ctl_args_all(a, "add", add, CTL_EXP_TAGS),
        nr = ctl_args_all(a, "remove", rm, CTL_EXP_TAGS);
    json_t *tags = json_array(), *v;
    size_t i;
    if (na > CTL_EXP_TAGS) na = CTL_EXP_TAGS;
    if (nr > CTL_EXP_TAGS) nr = CTL_EXP_TAGS;
    json_array_foreach(json_object_get(doc, "tags"), i, v) {
        json_array_append(tags, v);
    }
    for (int k = 0; k < na; k++) {
        int have = 0;
        json_array_foreach(tags, i, v) {
            have |= !strcmp(json_string_value(v), add[k]);
        }
        if (!have) json_array_append_new(tags, json_string(add[k]));
    }
    for (int k = 0; k < nr; k++)
        for (i = json_array_size(tags); i-- > 0;)
            if (!strcmp(json_string_value(json_array_get(tags, i)), rm[k]))
                json_array_remove(tags, i);
    return tags;
}

/* The PATCH body from the flags and the current document (NULL: no
** change asked for). */
static json_t *ctl_exp_tag_body(const ctl_args *a, const json_t *doc)
{
    const char *notes = ctl_args_get(a, "notes");
    json_t *body = json_object();
    if (ctl_args_get(a, "add") || ctl_args_get(a, "remove"))
        json_object_set_new(body, "tags", ctl_exp_new_tags(a, doc));
    if (notes) json_object_set_new(body, "notes", json_string(notes));
    if (ctl_args_get(a, "clear-notes")) json_object_set_new(body, "notes", json_null());
    if (json_object_size(body)) return body;
    json_decref(body);
    return NULL;
}

static void ctl_exp_render_meta(FILE *out, const char *id, const json_t *doc)
{
    char tags[1024];
    const json_t *notes = json_object_get(doc, "notes");
    fprintf(out, "%-6s %s\n%-6s %s\n", "id", id, "tags",
            ctl_exp_join(json_object_get(doc, "tags"), tags, sizeof tags));
    fprintf(out, "%-6s %s\n", "notes", json_is_string(notes) ? json_string_value(notes) : "-");
}

static int ctl_exp_tag_run(ctl *c, const ctl_args *a)
{
    char path[512];
    json_t *doc = NULL, *after = NULL;
    ctl_response res;
    if (a->npos != 1)
        return ctl_cmd_usage_error(c, "give one id (sim_, ds_, fit_, swp_ or a model)");
    if (ctl_args_get(a, "notes") && ctl_args_get(a, "clear-notes"))
        return ctl_cmd_usage_error(c, "--notes or --clear-notes, not both");
    const char *id = a->pos[0], *base = ctl_exp_collection(id);
    /* simulations and datasets: no series needed to read the tags */
    int summary = !strcmp(base, "/v1/simulations/") || !strcmp(base, "/v1/datasets/");
    int rc = ctl_cmd_path(c, path, sizeof path, base, id, summary ? "?fields=summary" : "");
    if (rc || (rc = ctl_cmd_fetch(c, path, &doc))) return rc;
    json_t *body = ctl_exp_tag_body(a, doc);
    if (body && !(rc = ctl_cmd_path(c, path, sizeof path, base, id, "")) &&
        !(rc = ctl_cmd_call(c, "PATCH", path, body, &res))) {
        rc = ctl_cmd_doc(c, &res, &after);
        ctl_response_free(&res);
    }
    const json_t *shown = after ? after : doc;
    if (!rc && c->json)
        ctl_exp_dump(shown);
    else if (!rc)
        ctl_exp_render_meta(stdout, id, shown);
    json_decref(body);
    json_decref(doc);
    json_decref(after);
    return rc;
}

static const ctl_flag ctl_exp_tag_flags[] = {
    {"add", CTL_STR, NULL, "TAG", "add a tag (repeat for more; A-Z a-z 0-9 . _ - : = /)"},
    {"remove", CTL_STR, NULL, "TAG", "remove a tag (repeat for more)"},
    {"notes", CTL_STR, NULL, "TEXT", "set the notes"},
    {"clear-notes", CTL_BOOL, NULL, "", "remove the notes"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_exp_tag = {
    "tag",
    "ID [--add TAG]... [--remove TAG]... [--notes TEXT | --clear-notes]",
    "tags and notes of a simulation, model, dataset, fit or sweep (no flags: show them)",
    ctl_exp_tag_flags,
    NULL,
    ctl_exp_tag_run};

/* ---- comparisons ------------------------------------------------------------------- */

/* The metrics table: one row per model and component, then per model its
** training time, epochs and parameter count. */
static void ctl_exp_render_table(FILE *out, const json_t *table)
{
    static const char *const head[] = {"MODEL", "VERSION", "COMPONENT", "MAE",
                                       "RMSE",  "MAX_ABS", "REL_L2",    "N"};
    static const char *const fig[] = {"mae", "rmse", "max_abs", "rel_l2", "n"};
    static const char *const head2[] = {"MODEL", "VERSION", "SECONDS", "EPOCHS", "PARAMETERS"};
    char cells[8][CTL_EXP_CELL];
    const char *row[8], *comp;
    size_t i;
    json_t *r, *m;
    ctl_table t;
    if (ctl_table_init(&t, 8, head)) return;
    json_array_foreach(table, i, r) {
        json_object_foreach(json_object_get(r, "metrics"), comp, m) {
            row[0] = ctl_render_value(json_object_get(r, "model_id"), cells[0], CTL_EXP_CELL);
            row[1] = ctl_render_value(json_object_get(r, "version"), cells[1], CTL_EXP_CELL);
            row[2] = comp;
            for (int k = 0; k < 5; k++)
                row[3 + k] =
                    ctl_render_value(json_object_get(m, fig[k]), cells[3 + k], CTL_EXP_CELL);
            if (ctl_table_row(&t, row)) break;
        }
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
    if (ctl_table_init(&t, 5, head2)) return;
    json_array_foreach(table, i, r) {
        static const char *const keys[] = {"model_id", "version", "training_seconds", "epochs",
                                           "parameters"};
        for (int k = 0; k < 5; k++)
            row[k] = ctl_render_value(json_object_get(r, keys[k]), cells[k], CTL_EXP_CELL);
        if (ctl_table_row(&t, row)) break;
    }
    fputc('\n', out);
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

int ctl_exp_compare(ctl *c, const ctl_args *a)
{
    char err[256];
    long long n = 0;
    const char *against = ctl_args_get(a, "against");
    int traj = ctl_args_get(a, "trajectories") != NULL;
    if (traj && !c->csv) return ctl_cmd_usage_error(c, "--trajectories goes with --csv");
    if (ctl_args_int(a, "n-points", &n, err, sizeof err)) return ctl_cmd_usage_error(c, "%s", err);
    json_t *models = json_array(), *doc = NULL;
    for (int i = 0; i < a->npos; i++) json_array_append_new(models, json_string(a->pos[i]));
    json_t *body = json_pack("{s:o}", "models", models);
    if (against) json_object_set_new(body, "against", json_string(against));
    if (ctl_args_get(a, "n-points")) json_object_set_new(body, "n_points", json_integer(n));
    ctl_response res;
    int rc = ctl_cmd_call(c, "POST",
                          !c->csv ? "/v1/comparisons"
                          : traj  ? "/v1/comparisons?format=csv&part=trajectories"
                                  : "/v1/comparisons?format=csv",
                          body, &res);
    json_decref(body);
    if (rc) return rc;
    if (c->json || c->csv) {
        ctl_render_raw(stdout, res.body, res.len);
    } else if (!(rc = ctl_cmd_doc(c, &res, &doc))) {
        char v[CTL_EXP_CELL];
        printf("%-10s %s\n", "against",
               ctl_render_value(json_object_get(doc, "against"), v, sizeof v));
        printf("%-10s %s\n\n", "points",
               ctl_render_value(json_object_get(doc, "n_points"), v, sizeof v));
        ctl_exp_render_table(stdout, json_object_get(doc, "table"));
    }
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}
