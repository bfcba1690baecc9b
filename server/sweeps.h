/*
** sweeps.h: parameter sweeps, the work behind POST /v1/sweeps: many
** simulations of one base spec with some start-state components and
** parameters varied (spec_parse_sweep), each reduced to one row of figures,
** the rows turned into columns (JSON) or a table (CSV).
**
** The runs are independent, so they spread over a thread team (team.h):
** each task computes a slice of runs into its own rows, and a run's figures
** depend only on its spec, never on the thread or the order. A small
** sweep runs on the request's thread and the cores beside it and answers
** at once; a large one (spec_limits.sweep_sync_runs) is a job of the
** worker pool (jobs.c claims it), run in batches with its progress and
** cancel flag checked between them.
*/
#ifndef SWEEPS_H
#define SWEEPS_H

#include <jansson.h>
#include <stdatomic.h>
#include <stdio.h>

#include "log.h"
#include "spec.h"
#include "store.h"
#include "team.h"

/* The figures of one run. */
typedef struct sweeps_row {
    int status;                     /* ode_status */
    double t_end;                   /* where the run ended (t1, or a terminal event) */
    double final[PENDULUM_DIM];     /* the state at t_end */
    double drift;                   /* max relative energy drift over the output times */
    double balance;                 /* the energy balance residual (sim.h), the drift where W = 0 */
    double max_abs[PENDULUM_DIM];   /* max |component| over the output times */
    long count[SIM_MAX_EVENTS];     /* occurrences per event */
    double first_t[SIM_MAX_EVENTS]; /* the first occurrence, NaN when none */
} sweeps_row;

/* Called between batches with the runs done so far; returning non-zero
** stops the sweep (cancel). */
typedef int (*sweeps_progress_fn)(void *ctx, size_t done, size_t total);

/* Compute every run of s into rows[s->n_runs] across the team (NULL: this
** thread alone), calling progress (may be NULL) after each batch of batch
** runs (0: all in one). Returns 0, 1 when progress stopped it, -1 when
** memory ran out. */
int sweeps_compute(const spec_sweep *s, team *t, sweeps_row *rows, size_t batch,
                   sweeps_progress_fn progress, void *ctx);

/* {"y0.theta": [...], ..., "status": [...], "t_end": [...], "final.x": [...], ...,
** "energy_max_rel_drift": [...], "energy_balance_max_rel": [...], "max_abs.x": [...], ...,
*"events.NAME.count": [...],
** "events.NAME.first_t": [...]}: one entry per run in run order (nulls for
** non-finite values, counted in *nonfinite). */
json_t *sweeps_columns(const spec_sweep *s, const sweeps_row *rows, size_t *nonfinite);

/* {"axes": [...], "shape": [...]} of a grid sweep, NULL for the others. */
json_t *sweeps_grid(const spec_sweep *s);

/* The columns document as CSV: a header of the column names, one row per
** run, reals in the shortest text that reads back (render_csv_cell), empty
** cells for nulls. Returns 0, or -1 when columns
** is not a columns document or writing failed. */
int sweeps_columns_csv(const json_t *columns, FILE *out);

/* {"runs_done", "n_runs", "fraction"} as text (free() it; NULL: no memory). */
char *sweeps_progress_text(size_t done, size_t total);

/* Compute sw on a team of threads (the caller's included; helpers at
** nice) and return its result document as text, {"columns", "nonfinite",
** "seconds"} (free() it). With progress, the runs go in batches and
** progress may stop them (*stopped = 1). NULL when stopped or out of
** memory. */
char *sweeps_run(const spec_sweep *sw, int threads, int nice, sweeps_progress_fn progress,
                 void *ctx, int *stopped);

/* A stored sweep's spec (store_sweep.spec_json) back into *sw (no limits:
** it was valid when stored); 0, or -1 when it does not parse. spec_sweep_free
** *sw either way. */
int sweeps_load(const char *spec_json, spec_sweep *sw);

/* Run claimed sweep job (its stored spec re-read) to its end through s:
** succeeded with its columns, failed, cancelled, or back in the queue when
** the shutdown set cancel. threads: the cores it may use, helpers at nice. */
void sweeps_run_job(store *s, const store_sweep *job, atomic_int *cancel, int threads, int nice,
                    const logger *log);

#endif
