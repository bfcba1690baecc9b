/*
** ctl_jobs.c: jobs, status and wait (see ctl_jobs.h).
**
** The queue's table shows what a person deciding whether to wait needs:
** each job's kind, id, name, state, place, progress and estimated start;
** --json prints the entries as the server sent them.
*/
#include "ctl_jobs.h"

#include <stdio.h>
#include <string.h>

#include "ctl_data.h"
#include "ctl_model.h"
#include "ctl_render.h"
#include "ctl_sweep.h"

#define CTL_JOBS_CELL 96

typedef enum { CTL_ID_MODEL, CTL_ID_SIM, CTL_ID_FIT, CTL_ID_SWEEP } ctl_id_kind;

/* What an id names, by its prefix (a model: anything else). */
static ctl_id_kind ctl_jobs_kind(const char *id)
{
    if (ctl_cmd_is_simulation(id)) return CTL_ID_SIM;
    if (!strncmp(id, "fit_", 4)) return CTL_ID_FIT;
    if (!strncmp(id, "swp_", 4)) return CTL_ID_SWEEP;
    return CTL_ID_MODEL;
}

/* ---- jobs ----------------------------------------------------------------------- */

/* An entry's progress as a cell: the fraction done when it says one. */
static const char *ctl_jobs_progress(const json_t *p, char *buf, size_t len)
{
    const json_t *f = json_object_get(p, "fraction");
    if (json_is_number(f))
        snprintf(buf, len, "%.1f%%", 100 * json_number_value(f));
    else if (json_is_integer(json_object_get(p, "runs_done")))
        snprintf(buf, len, "%lld runs",
                 (long long)json_integer_value(json_object_get(p, "runs_done")));
    else
        snprintf(buf, len, "-");
    return buf;
}

static void ctl_jobs_render(FILE *out, const json_t *items)
{
    static const char *const head[] = {"KIND",     "ID",       "NAME",           "STATE",
                                       "POSITION", "PROGRESS", "ESTIMATED START"};
    char cells[7][CTL_JOBS_CELL];
    const char *row[7];
    static const char *const keys[] = {"kind", "id", "name", "state", "queue_position"};
    size_t i;
    json_t *e;
    ctl_table t;
    if (ctl_table_init(&t, 7, head)) return;
    json_array_foreach(items, i, e) {
        for (int k = 0; k < 5; k++)
            row[k] = ctl_render_value(json_object_get(e, keys[k]), cells[k], CTL_JOBS_CELL);
        row[5] = ctl_jobs_progress(json_object_get(e, "progress"), cells[5], CTL_JOBS_CELL);
        row[6] = ctl_render_value(json_object_get(e, "estimated_start"), cells[6], CTL_JOBS_CELL);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
    if (!json_array_size(items)) fputs("(no job is queued or running)\n", out);
}

static int ctl_jobs_run(ctl *c, const ctl_args *a)
{
    long long limit;
    if (a->npos) return ctl_cmd_usage_error(c, "jobs takes no arguments");
    if (ctl_cmd_limit(c, a, &limit)) return CTL_EUSAGE;
    return ctl_cmd_list_of(c, "/v1/jobs", "", limit, ctl_jobs_render);
}

static const ctl_flag ctl_jobs_flags[] = {
    {"limit", CTL_INT, NULL, "N", "at most N (20)"},
    {"all", CTL_BOOL, NULL, "", "every one, page after page"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_jobs_jobs = {"jobs",
                                   "",
                                   "the job queue: trainings, fits and sweeps running, then "
                                   "queued in the order they will start, with estimated starts",
                                   ctl_jobs_flags,
                                   NULL,
                                   ctl_jobs_run};

/* ---- status --------------------------------------------------------------------- */

static int ctl_jobs_status_run(ctl *c, const ctl_args *a)
{
    char path[512];
    if (a->npos != 1) return ctl_cmd_usage_error(c, "give one id (or a model's name)");
    const char *id = a->pos[0];
    ctl_id_kind kind = ctl_jobs_kind(id);
    if (c->csv && kind != CTL_ID_SIM && kind != CTL_ID_SWEEP)
        return ctl_cmd_usage_error(c, "--csv is for simulations (sim_...) and sweeps (swp_...)");
    if (kind == CTL_ID_FIT) return ctl_data_fit_get(c, id);
    if (kind == CTL_ID_SWEEP) return ctl_sweep_show(c, id);
    /* a person reading a summary needs no 1001-row trajectory */
    int sim = kind == CTL_ID_SIM;
    const char *q = !sim ? "" : c->csv ? "?format=csv" : c->json ? "" : "?fields=summary";
    int rc = ctl_cmd_path(c, path, sizeof path, sim ? "/v1/simulations/" : "/v1/models/", id, q);
    return rc ? rc : ctl_cmd_show(c, path, sim ? ctl_render_sim : ctl_render_model);
}

static const ctl_flag ctl_jobs_status_flags[] = {
    {"csv", CTL_BOOL, NULL, "",
     "a simulation's trajectory as CSV (t,x,theta,v,omega,energy); a sweep's columns"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_jobs_status = {"status",
                                     "ID",
                                     "a simulation (sim_...), fit (fit_...), sweep (swp_...) or "
                                     "model (id or name): status, progress, queue place, results",
                                     ctl_jobs_status_flags,
                                     NULL,
                                     ctl_jobs_status_run};

/* ---- wait ----------------------------------------------------------------------- */

static int ctl_jobs_wait_run(ctl *c, const ctl_args *a)
{
    double interval, timeout;
    if (a->npos != 1) return ctl_cmd_usage_error(c, "give one model (id or name), fit or sweep id");
    int rc = ctl_cmd_wait_opts(c, a, &interval, &timeout);
    if (rc) return rc;
    const char *id = a->pos[0];
    switch (ctl_jobs_kind(id)) {
    case CTL_ID_SIM: return ctl_cmd_usage_error(c, "a simulation is no job: 'status %s'", id);
    case CTL_ID_FIT: return ctl_data_fit_follow(c, id, interval, timeout);
    case CTL_ID_SWEEP: return ctl_sweep_follow(c, id, interval, timeout);
    case CTL_ID_MODEL: break;
    }
    return ctl_model_follow(c, id, interval, timeout);
}

static const ctl_flag ctl_jobs_wait_flags[] = {
    {"interval", CTL_REAL, NULL, "S", "seconds between polls (0.5)"},
    {"timeout", CTL_REAL, NULL, "S", "give up (exit 1) after S seconds (default: never)"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_jobs_wait = {"wait",
                                   "ID",
                                   "follow a training, fit (fit_...) or sweep (swp_...) to its "
                                   "end (exit 1 if it fails or is cancelled)",
                                   ctl_jobs_wait_flags,
                                   NULL,
                                   ctl_jobs_wait_run};
