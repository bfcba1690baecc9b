/*
** sweeps.c: a sweep's runs across a thread team, their figures as columns
** and CSV, and the sweep job (see sweeps.h).
**
** A team task is a slice of SWEEPS_SLICE consecutive runs (one lock round
** trip per slice, not per run); each run is one sim_run on its own spec
** (spec_sweep_run), reduced to a sweeps_row at once so that only the rows
** stay in memory.
*/
#include "sweeps.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "jtext.h"
#include "render.h"

#define SWEEPS_SLICE 8

/* The figures of one finished run r of spec sp. */
static void sweeps_reduce(const sim_spec *sp, const sim_result *r, sweeps_row *row)
{
    size_t n = r->n;
    row->status = (int)r->status;
    row->drift = r->max_rel_drift;
    /* without damping and forcing W = 0 and the residual is the drift */
    row->balance = r->energy_balance ? r->balance_max_rel : r->max_rel_drift;
    row->t_end = r->status == ODE_EVENT ? r->t_end : n ? r->t[n - 1] : sp->t0;
    for (int c = 0; c < PENDULUM_DIM; c++) {
        double m = n ? 0.0 : NAN;
        for (size_t k = 0; k < n; k++) {
            double a = fabs(r->y[(size_t)c * n + k]);
            if (a > m || isnan(a)) m = a;
        }
        row->max_abs[c] = m;
        row->final[c] = n ? r->y[(size_t)c * n + n - 1] : sp->y0[c];
    }
    if (r->status == ODE_EVENT && r->stop_event >= 0) { /* the state at the stop itself */
        const ode_event_hits *h = &r->events[r->stop_event];
        if (h->count) memcpy(row->final, h->y + (h->count - 1) * PENDULUM_DIM, sizeof row->final);
    }
    for (size_t i = 0; i < SIM_MAX_EVENTS; i++) {
        int has = i < r->n_events;
        row->count[i] = has ? (long)r->events[i].count : 0;
        row->first_t[i] = has && r->events[i].count ? r->events[i].t[0] : NAN;
    }
}

typedef struct sweeps_task {
    const spec_sweep *s;
    sweeps_row *rows;
    size_t from, to; /* the runs of this call */
    atomic_int failed;
} sweeps_task;

static void sweeps_slice(void *arg, int k)
{
    sweeps_task *t = arg;
    size_t a = t->from + (size_t)k * SWEEPS_SLICE;
    size_t b = a + SWEEPS_SLICE < t->to ? a + SWEEPS_SLICE : t->to;
    for (size_t i = a; i < b; i++) {
        sim_spec sp;
        sim_result r;
        spec_sweep_run(t->s, i, &sp);
        if (sim_run(&sp, &r)) {
            atomic_store(&t->failed, 1);
            memset(&t->rows[i], 0, sizeof t->rows[i]);
            t->rows[i].status = (int)ODE_NO_MEMORY;
            continue;
        }
        sweeps_reduce(&sp, &r, &t->rows[i]);
        sim_result_free(&r);
    }
}

int sweeps_compute(const spec_sweep *s, team *t, sweeps_row *rows, size_t batch,
                   sweeps_progress_fn progress, void *ctx)
{
    size_t n = s->n_runs, step = batch ? batch : n;
    sweeps_task task = {s, rows, 0, 0, 0};
    for (size_t from = 0; from < n; from += step) {
        task.from = from;
        task.to = from + step < n ? from + step : n;
        int slices = (int)((task.to - from + SWEEPS_SLICE - 1) / SWEEPS_SLICE);
        if (t)
            team_run(t, slices, sweeps_slice, &task);
        else
            for (int k = 0; k < slices; k++) sweeps_slice(&task, k);
        if (atomic_load(&task.failed)) return -1;
        if (progress && progress(ctx, task.to, n)) return 1;
    }
    return 0;
}

/* ---- documents ---------------------------------------------------------------------- */

/* The real-valued figures of a row: which, and k for the arrays. */
enum { SWEEPS_T_END, SWEEPS_FINAL, SWEEPS_DRIFT, SWEEPS_BALANCE, SWEEPS_MAX_ABS, SWEEPS_FIRST_T };

static double sweeps_figure(const sweeps_row *r, int which, size_t k)
{
    switch (which) {
    case SWEEPS_T_END: return r->t_end;
    case SWEEPS_FINAL: return r->final[k];
    case SWEEPS_DRIFT: return r->drift;
    case SWEEPS_BALANCE: return r->balance;
    case SWEEPS_MAX_ABS: return r->max_abs[k];
    default: return r->first_t[k];
    }
}

/* The column of figure (which, k) over n rows. */
static json_t *sweeps_real_column(const sweeps_row *rows, size_t n, int which, size_t k,
                                  size_t *nonfinite)
{
    json_t *a = json_array();
    for (size_t i = 0; a && i < n; i++)
        json_array_append_new(a, render_real(sweeps_figure(&rows[i], which, k), nonfinite));
    return a;
}

static void sweeps_add(json_t *cols, const char *name, json_t *col)
{
    json_object_set_new(cols, name, col ? col : json_null());
}

json_t *sweeps_columns(const spec_sweep *s, const sweeps_row *rows, size_t *nonfinite)
{
    json_t *cols = json_object();
    size_t n = s->n_runs;
    char name[SIM_EVENT_NAME_MAX + 32];
    for (int a = 0; cols && a < s->n_axes; a++) {
        json_t *col = json_array();
        for (size_t i = 0; col && i < n; i++)
            json_array_append_new(col, render_real(spec_sweep_value(s, i, a), nonfinite));
        sweeps_add(cols, s->axes[a].name, col);
    }
    json_t *status = json_array();
    for (size_t i = 0; status && i < n; i++)
        json_array_append_new(status, json_string(ode_status_name((ode_status)rows[i].status)));
    sweeps_add(cols, "status", status);
    sweeps_add(cols, "t_end", sweeps_real_column(rows, n, SWEEPS_T_END, 0, nonfinite));
    for (int c = 0; c < PENDULUM_DIM; c++) {
        snprintf(name, sizeof name, "final.%s", pendulum_state_names[c]);
        sweeps_add(cols, name, sweeps_real_column(rows, n, SWEEPS_FINAL, (size_t)c, nonfinite));
    }
    sweeps_add(cols, "energy_max_rel_drift",
               sweeps_real_column(rows, n, SWEEPS_DRIFT, 0, nonfinite));
    sweeps_add(cols, "energy_balance_max_rel",
               sweeps_real_column(rows, n, SWEEPS_BALANCE, 0, nonfinite));
    for (int c = 0; c < PENDULUM_DIM; c++) {
        snprintf(name, sizeof name, "max_abs.%s", pendulum_state_names[c]);
        sweeps_add(cols, name, sweeps_real_column(rows, n, SWEEPS_MAX_ABS, (size_t)c, nonfinite));
    }
    for (size_t e = 0; e < s->base.n_events; e++) {
        json_t *count = json_array();
        for (size_t i = 0; count && i < n; i++)
            json_array_append_new(count, json_integer((json_int_t)rows[i].count[e]));
        snprintf(name, sizeof name, "events.%s.count", s->base.events[e].name);
        sweeps_add(cols, name, count);
        snprintf(name, sizeof name, "events.%s.first_t", s->base.events[e].name);
        sweeps_add(cols, name, sweeps_real_column(rows, n, SWEEPS_FIRST_T, e, nonfinite));
    }
    return cols;
}

json_t *sweeps_grid(const spec_sweep *s)
{
    if (s->mode != SPEC_SWEEP_GRID) return NULL;
    json_t *axes = json_array(), *shape = json_array();
    for (int a = 0; a < s->n_axes; a++) {
        json_array_append_new(axes, json_string(s->axes[a].name));
        json_array_append_new(shape, json_integer((json_int_t)s->axes[a].n));
    }
    return json_pack("{s:o, s:o}", "axes", axes, "shape", shape);
}

/* One CSV cell of a column value: a real, an integer, a string, or empty. */
static int sweeps_csv_cell(const json_t *v, const char *sep, FILE *out)
{
    int rc;
    if (json_is_integer(v))
        rc = fprintf(out, "%lld%s", (long long)json_integer_value(v), sep);
    else if (json_is_real(v))
        return render_csv_cell(out, json_real_value(v), sep); /* as every CSV: shortest text */
    else if (json_is_string(v))
        rc = fprintf(out, "%s%s", json_string_value(v), sep);
    else
        rc = fprintf(out, "%s", sep);
    return rc < 0 ? -1 : 0;
}

int sweeps_columns_csv(const json_t *columns, FILE *out)
{
    const char *key;
    json_t *col;
    size_t n = 0, nc = json_object_size(columns), c = 0;
    if (!json_is_object(columns) || nc == 0) return -1;
    json_object_foreach((json_t *)columns, key, col) {
        if (!json_is_array(col) || (c && json_array_size(col) != n)) return -1;
        n = json_array_size(col);
        if (fprintf(out, "%s%s", key, ++c < nc ? "," : "\n") < 0) return -1;
    }
    for (size_t i = 0; i < n; i++) {
        c = 0;
        json_object_foreach((json_t *)columns, key, col) {
            if (sweeps_csv_cell(json_array_get(col, i), ++c < nc ? "," : "\n", out)) return -1;
        }
    }
    return 0;
}

/* ---- the job ------------------------------------------------------------------------- */

typedef struct sweeps_job {
    store *db;
    const char *id;
    atomic_int *cancel;
    struct timespec last;
} sweeps_job;

static double sweeps_since(const struct timespec *a)
{
    struct timespec b;
    clock_gettime(CLOCK_MONOTONIC, &b);
    return (double)(b.tv_sec - a->tv_sec) + 1e-9 * (double)(b.tv_nsec - a->tv_nsec);
}

char *sweeps_progress_text(size_t done, size_t total)
{
    json_t *p =
        json_pack("{s:I, s:I, s:f}", "runs_done", (json_int_t)done, "n_runs", (json_int_t)total,
                  "fraction", total ? (double)done / (double)total : 1.0);
    char *text = jtext_dumps(p, NULL);
    json_decref(p);
    return text;
}

/* Between batches: progress about once a second, and the cancel flags
** (the shutdown's in memory, a user's in the row). */
static int sweeps_on_progress(void *ctx, size_t done, size_t total)
{
    sweeps_job *j = ctx;
    int user = 0;
    if (atomic_load(j->cancel)) return 1;
    if (sweeps_since(&j->last) < 1.0 && done < total) return 0;
    clock_gettime(CLOCK_MONOTONIC, &j->last);
    char *text = sweeps_progress_text(done, total);
    if (text) store_sweep_progress(j->db, j->id, text);
    free(text);
    if (store_sweep_cancel_requested(j->db, j->id, &user) == STORE_NOT_FOUND) return 1;
    return user;
}

char *sweeps_run(const spec_sweep *sw, int threads, int nice, sweeps_progress_fn progress,
                 void *ctx, int *stopped)
{
    struct timespec t0;
    size_t nonfinite = 0;
    *stopped = 0;
    sweeps_row *rows = calloc(sw->n_runs ? sw->n_runs : 1, sizeof *rows);
    if (!rows) return NULL;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    team *t = threads > 1 ? team_new(threads - 1, nice) : NULL;
    size_t batch = progress ? (size_t)(threads > 1 ? threads : 1) * SWEEPS_SLICE * 16 : 0;
    int rc = sweeps_compute(sw, t, rows, batch, progress, ctx);
    team_free(t);
    double seconds = sweeps_since(&t0);
    json_t *cols = rc ? NULL : sweeps_columns(sw, rows, &nonfinite);
    json_t *doc = cols ? json_pack("{s:o, s:I, s:f}", "columns", cols, "nonfinite",
                                   (json_int_t)nonfinite, "seconds", seconds)
                       : NULL;
    char *text = doc ? jtext_dumps(doc, NULL) : NULL;
    json_decref(doc);
    free(rows);
    *stopped = rc == 1;
    return text;
}

int sweeps_load(const char *spec_json, spec_sweep *sw)
{
    /* the stored spec was valid when stored: no limits apply to it now */
    static const spec_limits any = {.max_points = (size_t)-1 / 64,
                                    .max_steps = 0x7fffffffL,
                                    .max_sweep_runs = (size_t)-1 / 64,
                                    .max_sweep_work = 1e300,
                                    .sweep_sync_runs = (size_t)-1 / 64};
    spec_errors err = {0};
    memset(sw, 0, sizeof *sw);
    sim_spec_default(&sw->base);
    json_t *root = spec_json ? spec_load(spec_json, strlen(spec_json), &err) : NULL;
    spec_status st = root ? spec_parse_sweep(root, &any, sw, &err) : SPEC_MALFORMED;
    json_decref(root);
    return st == SPEC_OK ? 0 : -1;
}

void sweeps_run_job(store *s, const store_sweep *job, atomic_int *cancel, int threads, int nice,
                    const logger *log)
{
    spec_sweep sw;
    int stopped = 0, user = 0;
    sweeps_job j = {s, job->id, cancel, {0, 0}};
    log_event(log, LOG_INFO, "sweep_state", "sweep=%s state=running runs=%zu attempt=%d", job->id,
              job->n_runs, job->attempts);
    if (sweeps_load(job->spec_json, &sw)) {
        store_sweep_finish(s, job->id, "failed", "the stored sweep does not read back", NULL, NULL);
        spec_sweep_free(&sw);
        return;
    }
    char *result = sweeps_run(&sw, threads, nice, sweeps_on_progress, &j, &stopped);
    if (stopped && atomic_load(cancel) &&
        !(store_sweep_cancel_requested(s, job->id, &user) == STORE_OK && user)) {
        store_sweep_requeue(s, job->id); /* the shutdown: again after the restart */
        log_event(log, LOG_INFO, "sweep_state", "sweep=%s state=queued reason=shutdown", job->id);
    } else if (stopped) {
        store_sweep_finish(s, job->id, "cancelled", NULL, NULL, NULL);
        log_event(log, LOG_INFO, "sweep_state", "sweep=%s state=cancelled", job->id);
    } else {
        char *progress = sweeps_progress_text(sw.n_runs, sw.n_runs);
        store_sweep_finish(s, job->id, result ? "succeeded" : "failed",
                           result ? NULL : "out of memory computing the sweep", result, progress);
        log_event(log, LOG_INFO, "sweep_state", "sweep=%s state=%s", job->id,
                  result ? "succeeded" : "failed");
        free(progress);
    }
    free(result);
    spec_sweep_free(&sw);
}
