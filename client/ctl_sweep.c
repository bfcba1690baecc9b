/*
** ctl_sweep.c: the sweep subcommand (see ctl_sweep.h).
**
**   sweep SPEC.json|- [--wait] [--csv]   POST /v1/sweeps (201 done, 202 a job)
**   sweep get|wait|cancel|delete ID      GET, follow, POST .../cancel, DELETE
**   sweep list [--tag T] [--status S]    GET /v1/sweeps, newest first
**   sweep run ID I [--csv]               GET /v1/sweeps/ID/runs/I: one run
**
** A person gets the summary and the columns as a table (the first
** CTL_SWEEP_TABLE_COLS of them: --csv or --json has them all); --csv is
** the server's CSV as it came, one row per run, for pandas or a
** spreadsheet. A wait follows the job with ctl_cmd_follow, the one polling
** loop of models and fits.
*/
#include "ctl_sweep.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_render.h"
#include "ctl_spec.h"

#define CTL_SWEEP_TABLE_COLS 16 /* ctl_render_columns' widest table */
#define CTL_SWEEP_CELL       96

/* ---- showing --------------------------------------------------------------------- */

/* The columns of a sweep as a table, at most CTL_SWEEP_TABLE_COLS wide. */
static void ctl_sweep_columns(FILE *out, const json_t *columns)
{
    const char *names[CTL_SWEEP_TABLE_COLS], *key;
    const json_t *cols[CTL_SWEEP_TABLE_COLS];
    json_t *v;
    int n = 0;
    size_t total = json_object_size(columns);
    json_object_foreach((json_t *)columns, key, v) {
        if (n == CTL_SWEEP_TABLE_COLS) break;
        names[n] = key;
        cols[n++] = v;
    }
    if (!n) return;
    fputc('\n', out);
    if (ctl_render_columns(out, 0, n, names, cols))
        fputs("(the columns are not of one length)\n", out);
    if (total > (size_t)n)
        fprintf(out, "(%zu more columns: --csv or --json shows them all)\n", total - (size_t)n);
}

/* One sweep: "key  value" lines, then its columns when it has them. */
static void ctl_sweep_render(FILE *out, const json_t *doc)
{
    char a[CTL_SWEEP_CELL], b[CTL_SWEEP_CELL], tags[512] = "";
    const json_t *p = json_object_get(doc, "progress"), *grid = json_object_get(doc, "grid");
    const json_t *tag, *axes = json_object_get(grid, "axes"),
                       *shape = json_object_get(grid, "shape");
    size_t i, at = 0;
    fprintf(out, "%-10s %s\n", "id", ctl_render_value(json_object_get(doc, "id"), a, sizeof a));
    fprintf(out, "%-10s %s\n", "status",
            ctl_render_value(json_object_get(doc, "status"), a, sizeof a));
    fprintf(out, "%-10s %s (%s)\n", "runs",
            ctl_render_value(json_object_get(doc, "n_runs"), a, sizeof a),
            ctl_render_value(json_object_get(doc, "mode"), b, sizeof b));
    for (i = 0; i < json_array_size(axes); i++)
        fprintf(out, "%-10s %s x %s\n", i ? "" : "grid",
                ctl_render_value(json_array_get(axes, i), a, sizeof a),
                ctl_render_value(json_array_get(shape, i), b, sizeof b));
    fprintf(out, "%-10s %s of %s\n", "done",
            ctl_render_value(json_object_get(p, "runs_done"), a, sizeof a),
            ctl_render_value(json_object_get(p, "n_runs"), b, sizeof b));
    if (ctl_render_queue_text(doc, a, sizeof a)) fprintf(out, "%-10s %s\n", "queue", a);
    if (json_object_get(doc, "seconds"))
        fprintf(out, "%-10s %s\n", "seconds",
                ctl_render_value(json_object_get(doc, "seconds"), a, sizeof a));
    json_array_foreach(json_object_get(doc, "tags"), i, tag) {
        int w =
            snprintf(tags + at, sizeof tags - at, "%s%s", i ? ", " : "", json_string_value(tag));
        if (w < 0 || (size_t)w >= sizeof tags - at) break;
        at += (size_t)w;
    }
    if (*tags) fprintf(out, "%-10s %s\n", "tags", tags);
    if (json_is_string(json_object_get(doc, "notes")))
        fprintf(out, "%-10s %s\n", "notes", json_string_value(json_object_get(doc, "notes")));
    if (json_is_string(json_object_get(doc, "error")))
        fprintf(out, "%-10s %s\n", "error", json_string_value(json_object_get(doc, "error")));
    ctl_sweep_columns(out, json_object_get(doc, "columns"));
}

/* Print a sweep document as --json, or for a person. */
static int ctl_sweep_print(ctl *c, const json_t *doc)
{
    if (c->json) {
        json_dumpf(doc, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
        fputc('\n', stdout);
    } else {
        ctl_sweep_render(stdout, doc);
    }
    return CTL_OK;
}

int ctl_sweep_show(ctl *c, const char *id)
{
    char path[512];
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/sweeps/", id, c->csv ? "?format=csv" : "");
    return rc ? rc : ctl_cmd_show(c, path, ctl_sweep_render);
}

/* ---- waiting ----------------------------------------------------------------------- */

static void ctl_sweep_progress(ctl *c, const char *id, const json_t *doc, const json_t *last)
{
    const json_t *p = json_object_get(doc, "progress"), *q = json_object_get(last, "progress");
    char st[64], done[64], n[64];
    if (c->json) return;
    int changed = !last || !ctl_cmd_same(doc, last, "status");
    if (!c->tty && !ctl_cmd_line_due(c, changed, !ctl_cmd_same(p, q, "runs_done"))) return;
    /* on stderr, as a fit's: stdout is for the sweep itself (its CSV) */
    fprintf(stderr,
            c->tty ? "\r%s %-9s runs %s of %s   " : "sweep=%s status=%s runs_done=%s n_runs=%s\n",
            id, ctl_render_value(json_object_get(doc, "status"), st, sizeof st),
            ctl_render_value(json_object_get(p, "runs_done"), done, sizeof done),
            ctl_render_value(json_object_get(p, "n_runs"), n, sizeof n));
}

static const ctl_job ctl_sweep_job = {"/v1/sweeps/", "sweep", ctl_sweep_progress};

/* Follow sweep id to its end, then show it (--csv: its CSV); exit 1 unless
** it succeeded. */
int ctl_sweep_follow(ctl *c, const char *id, double interval, double timeout)
{
    json_t *last = NULL;
    int rc = ctl_cmd_follow(c, &ctl_sweep_job, id, interval, timeout, &last);
    const char *status = json_string_value(json_object_get(last, "status"));
    if (!c->json && c->tty && last) fputc('\n', stderr); /* leave the live line */
    if (!rc && c->csv && status && !strcmp(status, "succeeded"))
        rc = ctl_sweep_show(c, id);
    else if (!rc)
        rc = ctl_sweep_print(c, last);
    if (!rc) rc = ctl_cmd_job_outcome(c, "sweep", id, last);
    json_decref(last);
    return rc;
}

/* ---- the subcommands ---------------------------------------------------------------- */

/* POST the sweep in file; print it (201), or its job (202) unless --wait. */
static int ctl_sweep_create(ctl *c, const ctl_args *a, double interval, double timeout)
{
    char err[512];
    ctl_response res;
    json_t *body = ctl_spec_load(a->pos[0], err, sizeof err), *doc = NULL;
    if (!body) return ctl_cmd_usage_error(c, "%s", err);
    if (ctl_args_apply(a, NULL, body, err, sizeof err)) {
        json_decref(body);
        return ctl_cmd_usage_error(c, "%s", err);
    }
    int rc = ctl_cmd_call(c, "POST", "/v1/sweeps", body, &res);
    json_decref(body);
    if (rc) return rc;
    if (!(rc = ctl_cmd_doc(c, &res, &doc))) {
        const char *id = json_string_value(json_object_get(doc, "id"));
        int done = res.status == 201;
        if (!id)
            rc = CTL_EFAIL;
        else if (!done && ctl_args_get(a, "wait"))
            rc = ctl_sweep_follow(c, id, interval, timeout);
        else if (done && c->csv)
            rc = ctl_sweep_show(c, id);
        else
            rc = ctl_sweep_print(c, doc);
    }
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

static void ctl_sweep_render_list(FILE *out, const json_t *items)
{
    static const char *const head[] = {"ID", "CREATED", "STATUS", "RUNS", "MODE", "TAGS"};
    char cells[6][CTL_SWEEP_CELL];
    const char *row[6];
    size_t i;
    json_t *w;
    ctl_table t;
    if (ctl_table_init(&t, 6, head)) return;
    json_array_foreach(items, i, w) {
        const json_t *tags = json_object_get(w, "tags");
        char *joined = json_dumps(tags, JSON_COMPACT);
        row[0] = ctl_render_value(json_object_get(w, "id"), cells[0], CTL_SWEEP_CELL);
        row[1] = ctl_render_value(json_object_get(w, "created_at"), cells[1], CTL_SWEEP_CELL);
        row[2] = ctl_render_value(json_object_get(w, "status"), cells[2], CTL_SWEEP_CELL);
        row[3] = ctl_render_value(json_object_get(w, "n_runs"), cells[3], CTL_SWEEP_CELL);
        row[4] = ctl_render_value(json_object_get(w, "mode"), cells[4], CTL_SWEEP_CELL);
        snprintf(cells[5], CTL_SWEEP_CELL, "%s", json_array_size(tags) && joined ? joined : "-");
        row[5] = cells[5];
        free(joined);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

static int ctl_sweep_list(ctl *c, const ctl_args *a)
{
    char filter[2048];
    long long limit;
    if (a->npos != 1) return ctl_cmd_usage_error(c, "sweep list takes no arguments");
    if (ctl_cmd_limit(c, a, &limit) || ctl_cmd_filters(c, a, CTL_FILTER_ALL, filter, sizeof filter))
        return CTL_EUSAGE;
    return ctl_cmd_list_of(c, "/v1/sweeps", filter, limit, ctl_sweep_render_list);
}

/* POST .../cancel or DELETE one sweep. */
static int ctl_sweep_end(ctl *c, const char *what, const char *id)
{
    char path[512];
    ctl_response res;
    json_t *doc = NULL;
    int cancel = !strcmp(what, "cancel");
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/sweeps/", id, cancel ? "/cancel" : "");
    if (rc || (rc = ctl_cmd_call(c, cancel ? "POST" : "DELETE", path, NULL, &res))) return rc;
    if (!cancel)
        printf(c->json ? "{\"deleted\":[\"%s\"]}\n" : "deleted %s\n", id);
    else if (!(rc = ctl_cmd_doc(c, &res, &doc)))
        rc = ctl_sweep_print(c, doc);
    json_decref(doc);
    ctl_response_free(&res);
    return rc;
}

/* Run i of a sweep: a simulation document (a summary for a person). */
static int ctl_sweep_run_one(ctl *c, const char *id, const char *i)
{
    char suffix[128], path[512];
    int n = snprintf(suffix, sizeof suffix, "/runs/%s%s", i,
                     c->csv    ? "?format=csv"
                     : c->json ? ""
                               : "?fields=summary");
    if (n < 0 || (size_t)n >= sizeof suffix) return ctl_cmd_usage_error(c, "run number too long");
    int rc = ctl_cmd_path(c, path, sizeof path, "/v1/sweeps/", id, suffix);
    return rc ? rc : ctl_cmd_show(c, path, ctl_render_sim);
}

static int ctl_sweep_run(ctl *c, const ctl_args *a)
{
    double interval, timeout;
    const char *what = a->npos ? a->pos[0] : "";
    int rc = ctl_cmd_wait_opts(c, a, &interval, &timeout);
    if (rc) return rc;
    if (!strcmp(what, "list")) return ctl_sweep_list(c, a);
    if (!strcmp(what, "run")) {
        if (a->npos != 3) return ctl_cmd_usage_error(c, "sweep run takes a sweep id and a run");
        return ctl_sweep_run_one(c, a->pos[1], a->pos[2]);
    }
    if (!strcmp(what, "get") || !strcmp(what, "wait") || !strcmp(what, "cancel") ||
        !strcmp(what, "delete")) {
        if (a->npos != 2) return ctl_cmd_usage_error(c, "sweep %s takes one sweep id", what);
        if (!strcmp(what, "get")) return ctl_sweep_show(c, a->pos[1]);
        if (!strcmp(what, "wait")) return ctl_sweep_follow(c, a->pos[1], interval, timeout);
        return ctl_sweep_end(c, what, a->pos[1]);
    }
    if (a->npos != 1)
        return ctl_cmd_usage_error(c, "sweep what? a sweep spec file (or - for stdin), get ID, "
                                      "list, wait ID, cancel ID, delete ID, run ID I");
    return ctl_sweep_create(c, a, interval, timeout);
}

static const ctl_flag ctl_sweep_flags[] = {
    {"wait", CTL_BOOL, NULL, "", "a sweep that became a job: follow it to its end"},
    {"csv", CTL_BOOL, NULL, "", "the columns as CSV, one row per run (run: the trajectory)"},
    {"async", CTL_BOOL, "async", "", "run it as a job even when small"},
    {"set", CTL_SET, NULL, "PATH=VALUE", "any spec field, e.g. base.t_span=[0,5]"},
    {"interval", CTL_REAL, NULL, "S", "waiting: seconds between polls (0.5)"},
    {"timeout", CTL_REAL, NULL, "S", "waiting: give up (exit 1) after S seconds"},
    {"limit", CTL_INT, NULL, "N", "list: at most N (20)"},
    {"all", CTL_BOOL, NULL, "", "list: every one, page after page"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_sweep_sweep = {
    "sweep",
    "SPEC.json|- [--wait] [--csv] | get ID | list | wait ID | cancel ID | delete ID | run ID I",
    "many simulations of one spec with fields varied: run, show (columns, CSV), follow, list",
    ctl_sweep_flags,
    ctl_cmd_filter_flags,
    ctl_sweep_run};
