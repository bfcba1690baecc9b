/*
** store.c: SQLite storage for the daemon (see store.h).
**
** Tuned for many small reads from the request threads beside one writer
** at a time (a worker or a request), on a database that stays small apart
** from its BLOBs:
**
** - Statements are prepared once per connection, on first use, and kept in
**   a table indexed by an enum, so that a request never pays for parsing
**   SQL. Each SELECT names its result columns in an enum next to its column
**   list, and the column count is asserted when it is prepared.
** - Lists page on seq (the rowid) with "seq < ?" and a LIMIT one past the
**   page, so a page costs its own rows whatever the table's size.
** - Trajectories are written once and read whole: one row per simulation,
**   one little-endian float64 BLOB per component (core/bytebuf), no rows
**   per point.
** - WAL lets readers go on while a worker writes; synchronous = NORMAL can
**   lose the last commits on power loss (never consistency) so that a
**   commit does not wait on fsync.
** - Writes that must see a consistent state (delete with its reference
**   check, claim) run in BEGIN IMMEDIATE transactions: a deferred
**   transaction that later tries to write can fail with SQLITE_BUSY without
**   the busy handler ever running, which is exactly the "database is
**   locked" error clients must never see.
**
** Every sqlite3_bind_* result goes into one accumulator (store_q): the
** first failure is kept, later binds are skipped, and the step that would
** run the statement reports it instead (store_step). No statement keeps a
** binding or an open read past the call that used it (store_done), so a
** finished SELECT never holds back a WAL checkpoint and no statement points
** into the caller's memory afterwards.
*/
#include "store.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <time.h>

#include "bytebuf.h"
#include "embed.h"

#define STORE_BUSY_MS 10000

enum {
    ST_SIM_INSERT,
    ST_SIM_BY_REQUEST,
    ST_SIM_GET,
    ST_SIM_GET_SUMMARY,
    ST_SIM_LIST,
    ST_SIM_DELETE,
    ST_SIM_MODELS,
    ST_SIM_MODEL_COUNT,
    ST_SIM_DELETE_MODELS,
    ST_USER_VERSION,
    ST_BEGIN,
    ST_COMMIT,
    ST_ROLLBACK,
    ST_COUNT_SIMS,
    ST_COUNT_MODELS,
    ST_MODEL_INSERT,
    ST_MODEL_IMPORT,
    ST_JOB_INSERT,
    ST_MODEL_BY_REQUEST,
    ST_MODEL_GET,
    ST_MODEL_GET_W,
    ST_MODEL_LIST,
    ST_MODEL_DELETE,
    ST_JOB_CANCEL_QUEUED,
    ST_JOB_CANCEL_FLAG,
    ST_MODEL_SET_STATUS,
    ST_JOB_REQUEUE_ALL,
    ST_MODEL_REQUEUE_ALL,
    ST_JOB_NEXT,
    ST_JOB_START,
    ST_MODEL_STATUS_BY_JOB,
    ST_JOB_PROGRESS,
    ST_JOB_CHECKPOINT,
    ST_JOB_REQUEUE,
    ST_JOB_FINISH,
    ST_JOB_CHECKPOINT_AT,
    ST_JOB_CHECKPOINT_DROP,
    ST_JOB_CHECKPOINT_GET,
    ST_MODEL_FINISH,
    ST_JOB_CANCEL_REQ,
    ST_JOB_COUNTS,
    ST_HISTORY_ADD,
    ST_HISTORY_GET,
    ST_HISTORY_COUNT,
    ST_HISTORY_SAMPLE,
    ST_DS_INSERT,
    ST_DS_GET,
    ST_DS_GET_SUMMARY,
    ST_DS_LIST,
    ST_DS_DELETE,
    ST_DS_FITS,
    ST_DS_FIT_COUNT,
    ST_DS_DELETE_FITS,
    ST_FIT_INSERT,
    ST_FIT_RUN_INSERT,
    ST_FIT_GET,
    ST_FIT_GET_R,
    ST_FIT_LIST,
    ST_FIT_DELETE,
    ST_FIT_CANCEL_QUEUED,
    ST_FIT_CANCEL_FLAG,
    ST_FIT_REQUEUE_ALL,
    ST_FIT_NEXT,
    ST_FIT_START,
    ST_FIT_PROGRESS,
    ST_FIT_CANCEL_REQ,
    ST_FIT_REQUEUE,
    ST_FIT_FINISH,
    ST_SWEEP_INSERT,
    ST_SWEEP_GET,
    ST_SWEEP_GET_R,
    ST_SWEEP_LIST,
    ST_SWEEP_DELETE,
    ST_SWEEP_CANCEL_QUEUED,
    ST_SWEEP_CANCEL_FLAG,
    ST_SWEEP_REQUEUE_ALL,
    ST_SWEEP_NEXT,
    ST_SWEEP_START,
    ST_SWEEP_PROGRESS,
    ST_SWEEP_CANCEL_REQ,
    ST_SWEEP_REQUEUE,
    ST_SWEEP_FINISH,
    /* versions, aliases, tags and filtered lists (see their section) */
    ST_MODEL_RESOLVE,
    ST_MODEL_RESOLVE_VERSION,
    ST_MODEL_RESOLVE_ALIAS,
    ST_MODEL_NAME_USED,
    ST_MODEL_VERSIONS,
    ST_ALIAS_SET,
    ST_ALIAS_DELETE,
    ST_ALIAS_LIST,
    ST_MODEL_ALIASES,
    ST_META_GET_SIM,
    ST_META_GET_MODEL,
    ST_META_GET_DS,
    ST_META_GET_FIT,
    ST_META_SET_SIM,
    ST_META_SET_MODEL,
    ST_META_SET_DS,
    ST_META_SET_FIT,
    ST_SIM_FIND,
    ST_MODEL_FIND,
    ST_DS_FIND,
    ST_FIT_FIND,
    ST_META_GET_SWEEP,
    ST_META_SET_SWEEP,
    ST_SWEEP_FIND,
    ST_FK_CHECK,
    /* the job queue across trainings, fits and sweeps (see its section) */
    ST_QUEUE_DEPTH,
    ST_QUEUE_LIST,
    ST_QUEUE_KINDS,
    ST_MODEL_TOUCH_BY_JOB,
    ST__N
};

/* ---- result columns, one enum per SELECT ----------------------------------- */

/* Every one-value SELECT (an id, a count, a flag, the schema version). */
enum { VALUE_COL, VALUE_COL__N };

/* ST_SIM_GET_SUMMARY and ST_SIM_LIST read SIM_COLS; ST_SIM_GET adds the
** arrays after them. */
#define SIM_COLS                                                                                   \
    "seq, id, created_at, coalesce(request_id, ''), spec, status, n_points, stats, "               \
    "energy, seconds, coalesce(name, '')"
#define SIM_ARRAY_COLS ", t, x, theta, v, omega, energy_values, events, sensitivities"
enum {
    SIM_COL_SEQ,
    SIM_COL_ID,
    SIM_COL_CREATED_AT,
    SIM_COL_REQUEST_ID,
    SIM_COL_SPEC,
    SIM_COL_STATUS,
    SIM_COL_N_POINTS,
    SIM_COL_STATS,
    SIM_COL_ENERGY,
    SIM_COL_SECONDS,
    SIM_COL_NAME,
    SIM_COL__SUMMARY,
    SIM_COL_T = SIM_COL__SUMMARY,
    SIM_COL_X, /* x, theta, v, omega: the 4 columns of store_sim.y, in order */
    SIM_COL_THETA,
    SIM_COL_V,
    SIM_COL_OMEGA,
    SIM_COL_ENERGY_VALUES,
    SIM_COL_EVENTS,
    SIM_COL_SENS,
    SIM_COL__N
};

/* ST_MODEL_GET and ST_MODEL_LIST read MODEL_COLS; ST_MODEL_GET_W adds the
** weights after them. */
#define MODEL_COLS                                                                                 \
    "m.seq, m.id, coalesce(m.name, ''), m.created_at, m.updated_at,"                               \
    " coalesce(m.request_id, ''), coalesce(m.simulation_id, ''), m.status, m.spec,"                \
    " m.normalisation, m.metrics, m.timings, m.error, coalesce(j.id, ''), coalesce(j.state, ''),"  \
    " j.progress, j.losses, coalesce(j.cancel, 0), coalesce(j.attempts, 0),"                       \
    " coalesce(j.started_at, ''), coalesce(j.finished_at, ''), coalesce(j.checkpoint_epoch, -1),"  \
    " m.version"
#define MODEL_FROM  " FROM models m LEFT JOIN jobs j ON j.model_id = m.id"
#define MODEL_BY_ID " WHERE m.id = ?1"
enum {
    MODEL_COL_SEQ,
    MODEL_COL_ID,
    MODEL_COL_NAME,
    MODEL_COL_CREATED_AT,
    MODEL_COL_UPDATED_AT,
    MODEL_COL_REQUEST_ID,
    MODEL_COL_SIMULATION_ID,
    MODEL_COL_STATUS,
    MODEL_COL_SPEC,
    MODEL_COL_NORMALISATION,
    MODEL_COL_METRICS,
    MODEL_COL_TIMINGS,
    MODEL_COL_ERROR,
    MODEL_COL_JOB_ID,
    MODEL_COL_JOB_STATE,
    MODEL_COL_PROGRESS,
    MODEL_COL_LOSSES,
    MODEL_COL_CANCEL,
    MODEL_COL_ATTEMPTS,
    MODEL_COL_STARTED_AT,
    MODEL_COL_FINISHED_AT,
    MODEL_COL_CHECKPOINT_EPOCH,
    MODEL_COL_VERSION,
    MODEL_COL__SUMMARY,
    MODEL_COL_WEIGHTS = MODEL_COL__SUMMARY,
    MODEL_COL__N
};

/* ST_JOB_NEXT: the oldest queued job with its model's spec. */
#define NEXT_COLS                                                                                  \
    "j.id, j.model_id, m.spec, (SELECT c.state FROM checkpoints c WHERE c.job_id = j.id),"         \
    " coalesce(j.checkpoint_epoch, -1), j.attempts"
enum {
    NEXT_COL_ID,
    NEXT_COL_MODEL_ID,
    NEXT_COL_SPEC,
    NEXT_COL_CHECKPOINT,
    NEXT_COL_CHECKPOINT_EPOCH,
    NEXT_COL_ATTEMPTS,
    NEXT_COL__N
};

/* ST_JOB_COUNTS: jobs per state. */
#define COUNTS_COLS "state, count(*)"
enum { COUNTS_COL_STATE, COUNTS_COL_COUNT, COUNTS_COL__N };

/* ST_HISTORY_GET: one history row. */
#define HIST_COLS "win, phase, epoch, loss, loss_data, loss_physics, loss_ic, lr"
enum {
    HIST_COL_WIN,
    HIST_COL_PHASE,
    HIST_COL_EPOCH,
    HIST_COL_LOSS,
    HIST_COL_LOSS_DATA,
    HIST_COL_LOSS_PHYSICS,
    HIST_COL_LOSS_IC,
    HIST_COL_LR,
    HIST_COL__N
};
/* loss .. lr: the reals of a row, bound (?5 .. ?9) and read in this order */
#define HIST_N_REALS (HIST_COL__N - HIST_COL_LOSS)

/* ST_DS_GET_SUMMARY and ST_DS_LIST read DS_COLS; ST_DS_GET adds the arrays. */
#define DS_COLS                                                                                    \
    "seq, id, coalesce(name, ''), created_at, notes, n_points, sigma, x IS NOT NULL,"              \
    " theta IS NOT NULL, v IS NOT NULL, omega IS NOT NULL"
#define DS_ARRAY_COLS ", t, x, theta, v, omega"
enum {
    DS_COL_SEQ,
    DS_COL_ID,
    DS_COL_NAME,
    DS_COL_CREATED_AT,
    DS_COL_NOTES,
    DS_COL_N_POINTS,
    DS_COL_SIGMA,
    DS_COL_HAS_X, /* the 4 has flags, x .. omega */
    DS_COL_HAS_THETA,
    DS_COL_HAS_V,
    DS_COL_HAS_OMEGA,
    DS_COL__SUMMARY,
    DS_COL_T = DS_COL__SUMMARY,
    DS_COL_X, /* x .. omega: the 4 columns of store_dataset.y, in order */
    DS_COL_THETA,
    DS_COL_V,
    DS_COL_OMEGA,
    DS_COL__N
};

/* ST_FIT_GET and ST_FIT_LIST read FIT_COLS; ST_FIT_GET_R adds the residuals. */
#define FIT_COLS                                                                                   \
    "seq, id, created_at, updated_at, status, coalesce(simulation_id, ''), spec, progress,"        \
    " result, error, cancel, attempts, coalesce(started_at, ''), coalesce(finished_at, '')"
enum {
    FIT_COL_SEQ,
    FIT_COL_ID,
    FIT_COL_CREATED_AT,
    FIT_COL_UPDATED_AT,
    FIT_COL_STATUS,
    FIT_COL_SIMULATION_ID,
    FIT_COL_SPEC,
    FIT_COL_PROGRESS,
    FIT_COL_RESULT,
    FIT_COL_ERROR,
    FIT_COL_CANCEL,
    FIT_COL_ATTEMPTS,
    FIT_COL_STARTED_AT,
    FIT_COL_FINISHED_AT,
    FIT_COL__SUMMARY,
    FIT_COL_RESIDUALS = FIT_COL__SUMMARY,
    FIT_COL__N
};

/* ST_SWEEP_GET, _LIST and _NEXT read SWEEP_COLS; ST_SWEEP_GET_R adds the
** result. */
#define SWEEP_COLS                                                                                 \
    "seq, id, created_at, updated_at, status, n_runs, spec, progress, error, cancel, attempts,"    \
    " coalesce(started_at, ''), coalesce(finished_at, '')"
enum {
    SWEEP_COL_SEQ,
    SWEEP_COL_ID,
    SWEEP_COL_CREATED_AT,
    SWEEP_COL_UPDATED_AT,
    SWEEP_COL_STATUS,
    SWEEP_COL_N_RUNS,
    SWEEP_COL_SPEC,
    SWEEP_COL_PROGRESS,
    SWEEP_COL_ERROR,
    SWEEP_COL_CANCEL,
    SWEEP_COL_ATTEMPTS,
    SWEEP_COL_STARTED_AT,
    SWEEP_COL_FINISHED_AT,
    SWEEP_COL__SUMMARY,
    SWEEP_COL_RESULT = SWEEP_COL__SUMMARY,
    SWEEP_COL__N
};

/* ST_QUEUE_LIST: one row per queued or running job of any kind; planned
** work: a training's epochs over its windows, a sweep's runs, 1 for a fit. */
#define QUEUE_COLS "kind, id, name, state, created_at, started_at, progress, work"
enum {
    QUEUE_COL_KIND,
    QUEUE_COL_ID,
    QUEUE_COL_NAME,
    QUEUE_COL_STATE,
    QUEUE_COL_CREATED_AT,
    QUEUE_COL_STARTED_AT,
    QUEUE_COL_PROGRESS,
    QUEUE_COL_WORK,
    QUEUE_COL__N
};
/* The epochs a stored training spec plans (its sections are complete:
** spec_parse_training stored them with the preset's values filled in). */
#define QUEUE_EPOCHS(spec)                                                                         \
    "(coalesce(json_extract(" spec ", '$.training.pretrain_epochs'), 0)"                           \
    " + coalesce(json_extract(" spec ", '$.training.physics_epochs'), 0)"                          \
    " + coalesce(json_extract(" spec ", '$.training.lbfgs_iterations'), 0))"                       \
    " * max(1, coalesce(json_extract(" spec ", '$.training.windows'), 1))"
/* The version a new row of name ?2 gets: one past the newest it has had
** (1 for a new name, and for unnamed models). A deleted version's number
** stays taken: migration 0008 keeps the newest one deleted in
** model_version_marks while the name has versions. */
#define MODEL_NEXT_VERSION                                                                         \
    "(SELECT max(coalesce((SELECT max(version) FROM models WHERE name = ?2), 0),"                  \
    " coalesce((SELECT last FROM model_version_marks WHERE name = ?2), 0)) + 1)"

/* The filters of a list (store_filter), bound as ?3 .. ?7 after the page:
** ?3 tags (a JSON array: the row must carry all), ?4 / ?5 created after /
** before (exclusive, store_now's format, which orders as text), ?6 a name
** prefix, ?7 a status. NAME and STATUS are the table's columns, or a
** constant for a table without one (the parser refuses such a filter). */
#define FILTER(T, NAME, STATUS)                                                                    \
    " AND (?3 IS NULL OR NOT EXISTS (SELECT 1 FROM json_each(?3) w WHERE w.value NOT IN"           \
    " (SELECT value FROM json_each(" T ".tags))))"                                                 \
    " AND (?4 IS NULL OR " T ".created_at > ?4) AND (?5 IS NULL OR " T ".created_at < ?5)"         \
    " AND (?6 IS NULL OR substr(" NAME ", 1, length(?6)) = ?6)"                                    \
    " AND (?7 IS NULL OR " STATUS " = ?7)"
/* tags and notes of one row: ST_META_GET_* */
enum { META_COL_TAGS, META_COL_NOTES, META_COL__N };
/* ST_MODEL_VERSIONS and ST_MODEL_RESOLVE read one id. ST_ALIAS_LIST: */
enum { ALIAS_COL_ALIAS, ALIAS_COL_VERSION, ALIAS_COL_MODEL_ID, ALIAS_COL_SET_AT, ALIAS_COL__N };

/* ---- statements ------------------------------------------------------------- */

/* Lists bind ?1 = page size + 1 and ?2 = the seq to stay below (store_list). */
static const struct {
    const char *sql;
    int cols; /* result columns: the SELECT's enum size, 0 for the rest */
} store_sql[ST__N] = {
    [ST_SIM_INSERT] = {"INSERT INTO simulations (id, created_at, request_id, spec, status,"
                       " n_points, stats, energy, seconds, t, x, theta, v, omega, energy_values,"
                       " events, sensitivities, name)"
                       " VALUES (?1, ?2, nullif(?3, ''), ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12,"
                       " ?13, ?14, ?15, ?16, ?17, nullif(?18, ''))",
                       0},
    [ST_SIM_BY_REQUEST] = {"SELECT id FROM simulations WHERE request_id = ?1", VALUE_COL__N},
    [ST_SIM_GET] = {"SELECT " SIM_COLS SIM_ARRAY_COLS " FROM simulations WHERE id = ?1",
                    SIM_COL__N},
    [ST_SIM_GET_SUMMARY] = {"SELECT " SIM_COLS " FROM simulations WHERE id = ?1", SIM_COL__SUMMARY},
    [ST_SIM_LIST] = {"SELECT " SIM_COLS " FROM simulations WHERE seq < ?2"
                     " ORDER BY seq DESC LIMIT ?1",
                     SIM_COL__SUMMARY},
    [ST_SIM_DELETE] = {"DELETE FROM simulations WHERE id = ?1", 0},
    [ST_SIM_MODELS] = {"SELECT id FROM models WHERE simulation_id = ?1 ORDER BY seq LIMIT ?2",
                       VALUE_COL__N},
    [ST_SIM_MODEL_COUNT] = {"SELECT count(*) FROM models WHERE simulation_id = ?1", VALUE_COL__N},
    [ST_SIM_DELETE_MODELS] = {"DELETE FROM models WHERE simulation_id = ?1", 0},
    [ST_USER_VERSION] = {"PRAGMA user_version", VALUE_COL__N},
    [ST_BEGIN] = {"BEGIN IMMEDIATE", 0},
    [ST_COMMIT] = {"COMMIT", 0},
    [ST_ROLLBACK] = {"ROLLBACK", 0},
    [ST_COUNT_SIMS] = {"SELECT count(*) FROM simulations", VALUE_COL__N},
    [ST_COUNT_MODELS] = {"SELECT count(*) FROM models", VALUE_COL__N},
    [ST_MODEL_INSERT] =
        {"INSERT INTO models (id, name, version, created_at, updated_at, request_id,"
         " simulation_id, spec, status) VALUES (?1, nullif(?2, ''), " MODEL_NEXT_VERSION
         ", ?3, ?3, nullif(?4, ''), nullif(?5, ''), ?6, 'queued')",
         0},
    [ST_MODEL_IMPORT] =
        {"INSERT INTO models (id, name, version, created_at, updated_at, request_id,"
         " spec, status, normalisation, weights, metrics, timings) VALUES (?1, nullif(?2, "
         "''), " MODEL_NEXT_VERSION ", ?3, ?3, nullif(?4, ''), ?5, 'succeeded', ?6, ?7, ?8, ?9)",
         0},
    [ST_JOB_INSERT] = {"INSERT INTO jobs (id, model_id, state, created_at)"
                       " VALUES (?1, ?2, 'queued', ?3)",
                       0},
    [ST_MODEL_BY_REQUEST] = {"SELECT id FROM models WHERE request_id = ?1", VALUE_COL__N},
    [ST_MODEL_GET] = {"SELECT " MODEL_COLS MODEL_FROM MODEL_BY_ID, MODEL_COL__SUMMARY},
    [ST_MODEL_GET_W] = {"SELECT " MODEL_COLS ", m.weights" MODEL_FROM MODEL_BY_ID, MODEL_COL__N},
    [ST_MODEL_LIST] = {"SELECT " MODEL_COLS MODEL_FROM
                       " WHERE m.seq < ?2 AND (?3 IS NULL OR m.status = ?3)"
                       " ORDER BY m.seq DESC LIMIT ?1",
                       MODEL_COL__SUMMARY},
    [ST_MODEL_DELETE] = {"DELETE FROM models WHERE id = ?1", 0},
    [ST_JOB_CANCEL_QUEUED] = {"UPDATE jobs SET state = 'cancelled', cancel = 1, finished_at = ?2"
                              " WHERE model_id = ?1 AND state = 'queued'",
                              0},
    [ST_JOB_CANCEL_FLAG] = {"UPDATE jobs SET cancel = 1 WHERE model_id = ?1 AND state = 'running'",
                            0},
    [ST_MODEL_SET_STATUS] = {"UPDATE models SET status = ?2, updated_at = ?3 WHERE id = ?1", 0},
    [ST_JOB_REQUEUE_ALL] = {"UPDATE jobs SET state = 'queued' WHERE state = 'running'", 0},
    [ST_MODEL_REQUEUE_ALL] = {"UPDATE models SET status = 'queued' WHERE status = 'running'", 0},
    [ST_JOB_NEXT] = {"SELECT " NEXT_COLS " FROM jobs j JOIN models m ON m.id = j.model_id"
                     " WHERE j.state = 'queued' ORDER BY j.seq LIMIT 1",
                     NEXT_COL__N},
    [ST_JOB_START] = {"UPDATE jobs SET state = 'running', attempts = attempts + 1,"
                      " started_at = coalesce(started_at, ?2) WHERE id = ?1",
                      0},
    [ST_MODEL_STATUS_BY_JOB] = {"UPDATE models SET status = ?2, updated_at = ?3"
                                " WHERE id = (SELECT model_id FROM jobs WHERE id = ?1)",
                                0},
    [ST_JOB_PROGRESS] = {"UPDATE jobs SET progress = ?2, losses = ?3 WHERE id = ?1", 0},
    [ST_JOB_CHECKPOINT] = {"INSERT INTO checkpoints (job_id, state) VALUES (?1, ?2)"
                           " ON CONFLICT (job_id) DO UPDATE SET state = excluded.state",
                           0},
    [ST_JOB_CHECKPOINT_AT] = {"UPDATE jobs SET checkpoint_epoch = ?2, checkpoint_at = ?3"
                              " WHERE id = ?1",
                              0},
    [ST_JOB_CHECKPOINT_DROP] = {"DELETE FROM checkpoints WHERE job_id = ?1", 0},
    [ST_JOB_CHECKPOINT_GET] = {"SELECT state FROM checkpoints WHERE job_id = ?1", VALUE_COL__N},
    [ST_JOB_REQUEUE] = {"UPDATE jobs SET state = 'queued' WHERE id = ?1 AND state = 'running'", 0},
    [ST_JOB_FINISH] = {"UPDATE jobs SET state = ?2, error = ?3, finished_at = ?4 WHERE id = ?1", 0},
    [ST_MODEL_FINISH] = {"UPDATE models SET status = ?2, error = ?3, updated_at = ?4,"
                         " weights = ?5, normalisation = ?6, metrics = ?7, timings = ?8"
                         " WHERE id = (SELECT model_id FROM jobs WHERE id = ?1)",
                         0},
    [ST_JOB_CANCEL_REQ] = {"SELECT cancel FROM jobs WHERE id = ?1", VALUE_COL__N},
    [ST_JOB_COUNTS] = {"SELECT " COUNTS_COLS " FROM jobs GROUP BY state", COUNTS_COL__N},
    [ST_HISTORY_ADD] = {"INSERT OR REPLACE INTO history (model_id, win, phase, epoch, loss,"
                        " loss_data, loss_physics, loss_ic, lr)"
                        " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                        0},
    [ST_HISTORY_GET] = {"SELECT " HIST_COLS " FROM history WHERE model_id = ?1"
                        " ORDER BY win, phase, epoch",
                        HIST_COL__N},
    [ST_HISTORY_COUNT] = {"SELECT count(*) FROM history WHERE model_id = ?1", VALUE_COL__N},
    /* every ?2-th row in ST_HISTORY_GET's order, and the last (row ?3) */
    [ST_HISTORY_SAMPLE] = {"SELECT " HIST_COLS " FROM (SELECT " HIST_COLS ", row_number() OVER"
                           " (ORDER BY win, phase, epoch) - 1 AS k FROM history"
                           " WHERE model_id = ?1) WHERE k % ?2 = 0 OR k = ?3 ORDER BY k",
                           HIST_COL__N},
    [ST_DS_INSERT] = {"INSERT INTO datasets (id, name, created_at, notes, n_points, sigma, t, x,"
                      " theta, v, omega) VALUES (?1, nullif(?2, ''), ?3, ?4, ?5, ?6, ?7, ?8, ?9,"
                      " ?10, ?11)",
                      0},
    [ST_DS_GET] = {"SELECT " DS_COLS DS_ARRAY_COLS " FROM datasets WHERE id = ?1", DS_COL__N},
    [ST_DS_GET_SUMMARY] = {"SELECT " DS_COLS " FROM datasets WHERE id = ?1", DS_COL__SUMMARY},
    [ST_DS_LIST] = {"SELECT " DS_COLS " FROM datasets WHERE seq < ?2 ORDER BY seq DESC LIMIT ?1",
                    DS_COL__SUMMARY},
    [ST_DS_DELETE] = {"DELETE FROM datasets WHERE id = ?1", 0},
    [ST_DS_FITS] = {"SELECT DISTINCT f.id FROM fits f JOIN fit_datasets r ON r.fit_id = f.id"
                    " WHERE r.dataset_id = ?1 ORDER BY f.seq LIMIT ?2",
                    VALUE_COL__N},
    [ST_DS_FIT_COUNT] = {"SELECT count(DISTINCT fit_id) FROM fit_datasets WHERE dataset_id = ?1",
                         VALUE_COL__N},
    [ST_DS_DELETE_FITS] = {"DELETE FROM fits WHERE id IN"
                           " (SELECT fit_id FROM fit_datasets WHERE dataset_id = ?1)",
                           0},
    [ST_FIT_INSERT] = {"INSERT INTO fits (id, created_at, updated_at, spec, status)"
                       " VALUES (?1, ?2, ?2, ?3, 'queued')",
                       0},
    [ST_FIT_RUN_INSERT] = {"INSERT INTO fit_datasets (fit_id, run, dataset_id) VALUES (?1, ?2, ?3)",
                           0},
    [ST_FIT_GET] = {"SELECT " FIT_COLS " FROM fits WHERE id = ?1", FIT_COL__SUMMARY},
    [ST_FIT_GET_R] = {"SELECT " FIT_COLS ", residuals FROM fits WHERE id = ?1", FIT_COL__N},
    [ST_FIT_LIST] = {"SELECT " FIT_COLS " FROM fits WHERE seq < ?2 ORDER BY seq DESC LIMIT ?1",
                     FIT_COL__SUMMARY},
    [ST_FIT_DELETE] = {"DELETE FROM fits WHERE id = ?1", 0},
    [ST_FIT_CANCEL_QUEUED] = {"UPDATE fits SET status = 'cancelled', cancel = 1, finished_at = ?2,"
                              " updated_at = ?2 WHERE id = ?1 AND status = 'queued'",
                              0},
    [ST_FIT_CANCEL_FLAG] = {"UPDATE fits SET cancel = 1 WHERE id = ?1 AND status = 'running'", 0},
    [ST_FIT_REQUEUE_ALL] = {"UPDATE fits SET status = 'queued' WHERE status = 'running'", 0},
    [ST_FIT_NEXT] = {"SELECT " FIT_COLS " FROM fits WHERE status = 'queued' ORDER BY seq LIMIT 1",
                     FIT_COL__SUMMARY},
    [ST_FIT_START] = {"UPDATE fits SET status = 'running', attempts = attempts + 1,"
                      " started_at = coalesce(started_at, ?2), updated_at = ?2 WHERE id = ?1",
                      0},
    [ST_FIT_PROGRESS] = {"UPDATE fits SET progress = ?2 WHERE id = ?1", 0},
    [ST_FIT_CANCEL_REQ] = {"SELECT cancel FROM fits WHERE id = ?1", VALUE_COL__N},
    [ST_FIT_REQUEUE] = {"UPDATE fits SET status = 'queued' WHERE id = ?1 AND status = 'running'",
                        0},
    [ST_FIT_FINISH] = {"UPDATE fits SET status = ?2, error = ?3, finished_at = ?4, updated_at = ?4,"
                       " result = ?5, residuals = ?6, progress = coalesce(?7, progress),"
                       " simulation_id = nullif(?8, '') WHERE id = ?1",
                       0},
    [ST_SWEEP_INSERT] = {"INSERT INTO sweeps (id, created_at, updated_at, spec, status, n_runs,"
                         " progress, result, started_at, finished_at) VALUES (?1, ?2, ?2, ?3, ?4,"
                         " ?5, ?6, ?7, CASE WHEN ?7 IS NULL THEN NULL ELSE ?2 END,"
                         " CASE WHEN ?7 IS NULL THEN NULL ELSE ?2 END)",
                         0},
    [ST_SWEEP_GET] = {"SELECT " SWEEP_COLS " FROM sweeps WHERE id = ?1", SWEEP_COL__SUMMARY},
    [ST_SWEEP_GET_R] = {"SELECT " SWEEP_COLS ", result FROM sweeps WHERE id = ?1", SWEEP_COL__N},
    [ST_SWEEP_LIST] = {"SELECT " SWEEP_COLS " FROM sweeps WHERE seq < ?2 ORDER BY seq DESC"
                       " LIMIT ?1",
                       SWEEP_COL__SUMMARY},
    [ST_SWEEP_DELETE] = {"DELETE FROM sweeps WHERE id = ?1", 0},
    [ST_SWEEP_CANCEL_QUEUED] = {"UPDATE sweeps SET status = 'cancelled', cancel = 1,"
                                " finished_at = ?2, updated_at = ?2 WHERE id = ?1"
                                " AND status = 'queued'",
                                0},
    [ST_SWEEP_CANCEL_FLAG] = {"UPDATE sweeps SET cancel = 1 WHERE id = ?1 AND status = 'running'",
                              0},
    [ST_SWEEP_REQUEUE_ALL] = {"UPDATE sweeps SET status = 'queued' WHERE status = 'running'", 0},
    [ST_SWEEP_NEXT] = {"SELECT " SWEEP_COLS " FROM sweeps WHERE status = 'queued' ORDER BY seq"
                       " LIMIT 1",
                       SWEEP_COL__SUMMARY},
    [ST_SWEEP_START] = {"UPDATE sweeps SET status = 'running', attempts = attempts + 1,"
                        " started_at = coalesce(started_at, ?2), updated_at = ?2 WHERE id = ?1",
                        0},
    [ST_SWEEP_PROGRESS] = {"UPDATE sweeps SET progress = ?2, updated_at = ?3 WHERE id = ?1", 0},
    [ST_SWEEP_CANCEL_REQ] = {"SELECT cancel FROM sweeps WHERE id = ?1", VALUE_COL__N},
    [ST_SWEEP_REQUEUE] = {"UPDATE sweeps SET status = 'queued' WHERE id = ?1"
                          " AND status = 'running'",
                          0},
    [ST_SWEEP_FINISH] = {"UPDATE sweeps SET status = ?2, error = ?3, finished_at = ?4,"
                         " updated_at = ?4, result = ?5, progress = coalesce(?6, progress)"
                         " WHERE id = ?1",
                         0},
    /* a name alone: the newest succeeded version, else the newest */
    [ST_MODEL_RESOLVE] = {"SELECT id FROM models WHERE id = ?1 OR name = ?1"
                          " ORDER BY id = ?1 DESC, status = 'succeeded' DESC, version DESC LIMIT 1",
                          VALUE_COL__N},
    [ST_MODEL_RESOLVE_VERSION] = {"SELECT id FROM models WHERE name = ?1 AND version = ?2",
                                  VALUE_COL__N},
    [ST_MODEL_RESOLVE_ALIAS] = {"SELECT model_id FROM model_aliases WHERE name = ?1 AND alias = ?2",
                                VALUE_COL__N},
    [ST_MODEL_NAME_USED] = {"SELECT count(*) FROM models WHERE name = ?1", VALUE_COL__N},
    [ST_MODEL_VERSIONS] = {"SELECT " MODEL_COLS MODEL_FROM " WHERE m.name = ?3 AND m.version < ?2"
                           " ORDER BY m.version DESC LIMIT ?1",
                           MODEL_COL__SUMMARY},
    [ST_ALIAS_SET] = {"INSERT INTO model_aliases (name, alias, model_id, set_at)"
                      " VALUES (?1, ?2, ?3, ?4) ON CONFLICT (name, alias) DO UPDATE"
                      " SET model_id = excluded.model_id, set_at = excluded.set_at",
                      0},
    [ST_ALIAS_DELETE] = {"DELETE FROM model_aliases WHERE name = ?1 AND alias = ?2", 0},
    [ST_ALIAS_LIST] = {"SELECT a.alias, m.version, a.model_id, a.set_at FROM model_aliases a"
                       " JOIN models m ON m.id = a.model_id WHERE a.name = ?1"
                       " AND (?2 IS NULL OR a.alias = ?2) ORDER BY a.alias",
                       ALIAS_COL__N},
    [ST_MODEL_ALIASES] = {"SELECT coalesce(json_group_array(alias), '[]') FROM"
                          " (SELECT alias FROM model_aliases WHERE model_id = ?1 ORDER BY alias)",
                          VALUE_COL__N},
    [ST_META_GET_SIM] = {"SELECT tags, notes FROM simulations WHERE id = ?1", META_COL__N},
    [ST_META_GET_MODEL] = {"SELECT tags, notes FROM models WHERE id = ?1", META_COL__N},
    [ST_META_GET_DS] = {"SELECT tags, notes FROM datasets WHERE id = ?1", META_COL__N},
    [ST_META_GET_FIT] = {"SELECT tags, notes FROM fits WHERE id = ?1", META_COL__N},
#define META_SET(T)                                                                                \
    "UPDATE " T " SET tags = coalesce(?2, tags), notes = CASE WHEN ?4 THEN ?3 ELSE notes END"      \
    " WHERE id = ?1"
    [ST_META_SET_SIM] = {META_SET("simulations"), 0},
    [ST_META_SET_MODEL] = {META_SET("models"), 0},
    [ST_META_SET_DS] = {META_SET("datasets"), 0},
    [ST_META_SET_FIT] = {META_SET("fits"), 0},
    [ST_SIM_FIND] = {"SELECT " SIM_COLS " FROM simulations s WHERE seq < ?2" FILTER(
                         "s", "s.name", "s.status") " ORDER BY seq DESC LIMIT ?1",
                     SIM_COL__SUMMARY},
    [ST_MODEL_FIND] = {"SELECT " MODEL_COLS MODEL_FROM " WHERE m.seq < ?2" FILTER(
                           "m", "m.name", "m.status") " ORDER BY m.seq DESC LIMIT ?1",
                       MODEL_COL__SUMMARY},
    [ST_DS_FIND] = {"SELECT " DS_COLS " FROM datasets d WHERE seq < ?2" FILTER(
                        "d", "d.name", "NULL") " ORDER BY seq DESC LIMIT ?1",
                    DS_COL__SUMMARY},
    [ST_FIT_FIND] = {"SELECT " FIT_COLS " FROM fits f WHERE seq < ?2" FILTER(
                         "f", "''", "f.status") " ORDER BY seq DESC LIMIT ?1",
                     FIT_COL__SUMMARY},
    [ST_META_GET_SWEEP] = {"SELECT tags, notes FROM sweeps WHERE id = ?1", META_COL__N},
    [ST_META_SET_SWEEP] = {META_SET("sweeps"), 0},
    [ST_SWEEP_FIND] = {"SELECT " SWEEP_COLS " FROM sweeps w WHERE seq < ?2" FILTER(
                           "w", "''", "w.status") " ORDER BY seq DESC LIMIT ?1",
                       SWEEP_COL__SUMMARY},
    [ST_FK_CHECK] = {"SELECT count(*) FROM pragma_foreign_key_check", VALUE_COL__N},
    [ST_QUEUE_DEPTH] = {"SELECT (SELECT count(*) FROM jobs WHERE state = 'queued')"
                        " + (SELECT count(*) FROM fits WHERE status = 'queued')"
                        " + (SELECT count(*) FROM sweeps WHERE status = 'queued')",
                        VALUE_COL__N},
    /* the same count per kind, as COUNTS_COLS (kind, count) */
    [ST_QUEUE_KINDS] = {"SELECT 'model', count(*) FROM jobs WHERE state = 'queued'"
                        " UNION ALL SELECT 'fit', count(*) FROM fits WHERE status = 'queued'"
                        " UNION ALL SELECT 'sweep', count(*) FROM sweeps WHERE status = 'queued'",
                        COUNTS_COL__N},
    /* running first, then the queue in the order workers claim it (fits,
    ** then sweeps, then trainings, each oldest first: jobs.c); ?2 is
    ** store_list's bound, unused (every row is read) */
    [ST_QUEUE_LIST] = {"SELECT " QUEUE_COLS " FROM ("
                       "SELECT 0 AS grp, seq, 'fit' AS kind, id, '' AS name, status AS state,"
                       " created_at, coalesce(started_at, '') AS started_at, progress, 1 AS work"
                       " FROM fits WHERE status IN ('queued', 'running')"
                       " UNION ALL SELECT 1, seq, 'sweep', id, '', status, created_at,"
                       " coalesce(started_at, ''), progress, n_runs FROM sweeps"
                       " WHERE status IN ('queued', 'running')"
                       " UNION ALL SELECT 2, j.seq, 'model', m.id, coalesce(m.name, ''), j.state,"
                       " j.created_at, coalesce(j.started_at, ''), j.progress, " QUEUE_EPOCHS(
                           "m.spec") " FROM jobs j JOIN models m ON m.id = j.model_id"
                                     " WHERE j.state IN ('queued', 'running'))"
                                     " WHERE ?2 > 0 ORDER BY state = 'queued', grp, seq LIMIT ?1",
                       QUEUE_COL__N},
    [ST_MODEL_TOUCH_BY_JOB] = {"UPDATE models SET updated_at = ?2"
                               " WHERE id = (SELECT model_id FROM jobs WHERE id = ?1)",
                               0},
};

struct store {
    sqlite3 *db;
    sqlite3_stmt *st[ST__N];
    char err[256];
    int last_rc;     /* SQLite's (extended) code of the last failure */
    char path[1024]; /* the file opened, "" when too long to keep */
    dev_t dev;       /* and its identity then, to notice a replaced file */
    ino_t ino;
};

/* ---- connection ---------------------------------------------------------- */

const char *store_errmsg(const store *s) { return s->err; }

store_fault store_last_fault(const store *s)
{
    switch (s->last_rc & 0xff) {
    case SQLITE_FULL: return STORE_FAULT_FULL;
    case SQLITE_IOERR:
    case SQLITE_READONLY: /* _DBMOVED: the file was removed or replaced under us */
    case SQLITE_CANTOPEN:
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB: return STORE_FAULT_IO;
    default: return STORE_FAULT_NONE;
    }
}

/* The store_rc of an SQLite result code (extended codes are on:
** SQLITE_BUSY_SNAPSHOT, _RECOVERY, ... count as their primary code). */
static store_rc store_code(int rc)
{
    switch (rc & 0xff) {
    case SQLITE_OK:
    case SQLITE_ROW:
    case SQLITE_DONE: return STORE_OK;
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return STORE_BUSY;
    case SQLITE_CONSTRAINT: return STORE_CONFLICT;
    default: return STORE_ERROR;
    }
}

/* mkdir -p of the folder holding path. */
static int store_make_parent(const char *path)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash || slash == dir) return 0;
    *slash = '\0';
    for (char *p = dir + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(dir, 0755) && errno != EEXIST) return -1;
        *p = '/';
    }
    if (mkdir(dir, 0755) && errno != EEXIST) return -1;
    return 0;
}

store *store_open(const char *path, char *err, size_t errsize)
{
    store *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, errsize, "out of memory");
        return NULL;
    }
    if (store_make_parent(path)) {
        snprintf(err, errsize, "cannot create the folder of %s: %s", path, strerror(errno));
        free(s);
        return NULL;
    }
    int rc = sqlite3_open_v2(
        path, &s->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc == SQLITE_OK) rc = sqlite3_busy_timeout(s->db, STORE_BUSY_MS);
    if (rc == SQLITE_OK) rc = sqlite3_extended_result_codes(s->db, 1);
    if (rc == SQLITE_OK)
        rc = sqlite3_exec(s->db,
                          "PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;"
                          " PRAGMA foreign_keys = ON;",
                          NULL, NULL, NULL);
    struct stat st;
    if (rc == SQLITE_OK && stat(path, &st) == 0 && strlen(path) < sizeof s->path) {
        snprintf(s->path, sizeof s->path, "%s", path);
        s->dev = st.st_dev;
        s->ino = st.st_ino;
    }
    if (rc != SQLITE_OK) {
        snprintf(err, errsize, "cannot open %s: %s", path,
                 s->db ? sqlite3_errmsg(s->db) : sqlite3_errstr(rc));
        sqlite3_close(s->db);
        free(s);
        return NULL;
    }
    return s;
}

void store_close(store *s)
{
    if (!s) return;
    /* finalize returns the statement's last step error, already reported */
    for (int i = 0; i < ST__N; i++) (void)sqlite3_finalize(s->st[i]);
    int rc = sqlite3_close(s->db); /* SQLITE_BUSY only while a statement is open */
    assert(rc == SQLITE_OK);
    (void)rc;
    free(s);
}

int store_limit_length(store *s, int bytes)
{
    return sqlite3_limit(s->db, SQLITE_LIMIT_LENGTH, bytes);
}

/* ---- statements in use: the bind accumulator ------------------------------- */

/* A statement being bound and run. rc keeps the first failing bind (param
** says which); later binds are skipped and store_step reports it. */
typedef struct store_q {
    sqlite3_stmt *st; /* NULL when it could not be prepared (s->err says why) */
    int rc, param;
} store_q;

/* Statement k, reset and unbound, ready for its binds. */
static store_q store_query(store *s, int k)
{
    store_q q = {NULL, SQLITE_OK, 0};
    assert(k >= 0 && k < ST__N);
    if (!s->st[k]) {
        int rc = sqlite3_prepare_v3(s->db, store_sql[k].sql, -1, SQLITE_PREPARE_PERSISTENT,
                                    &s->st[k], NULL);
        if (rc != SQLITE_OK) {
            snprintf(s->err, sizeof s->err, "prepare: %s", sqlite3_errmsg(s->db));
            s->last_rc = sqlite3_extended_errcode(s->db);
            q.rc = rc;
            return q;
        }
        assert(sqlite3_column_count(s->st[k]) == store_sql[k].cols);
    }
    q.st = s->st[k];
    return q;
}

/* Whether binds should go on: prepared, and no bind has failed yet. */
static int store_q_ok(const store_q *q) { return q->st && q->rc == SQLITE_OK; }

/* Record the result of binding parameter param (the first failure stays). */
static void store_q_bound(store_q *q, int param, int rc)
{
    if (q->rc != SQLITE_OK || rc == SQLITE_OK) return;
    q->rc = rc;
    q->param = param;
}

/* The binds. Pointers are bound SQLITE_STATIC: they must outlive the step,
** which they do, since every statement runs inside the call that binds it
** and store_done clears the bindings. A NULL text or BLOB binds NULL. */

static void store_bind_text(store_q *q, int i, const char *v)
{
    if (store_q_ok(q)) store_q_bound(q, i, sqlite3_bind_text(q->st, i, v, -1, SQLITE_STATIC));
}

static void store_bind_int64(store_q *q, int i, int64_t v)
{
    if (store_q_ok(q)) store_q_bound(q, i, sqlite3_bind_int64(q->st, i, (sqlite3_int64)v));
}

static void store_bind_double(store_q *q, int i, double v)
{
    if (store_q_ok(q)) store_q_bound(q, i, sqlite3_bind_double(q->st, i, v));
}

/* A finite double, or NULL (a history loss that overflowed). */
static void store_bind_real_or_null(store_q *q, int i, double v)
{
    if (isfinite(v))
        store_bind_double(q, i, v);
    else if (store_q_ok(q))
        store_q_bound(q, i, sqlite3_bind_null(q->st, i));
}

static void store_bind_blob(store_q *q, int i, const void *p, size_t len)
{
    if (store_q_ok(q))
        store_q_bound(q, i, sqlite3_bind_blob64(q->st, i, p, (sqlite3_uint64)len, SQLITE_STATIC));
}

/* n doubles as one little-endian BLOB (core/bytebuf); SQLite owns the
** encoded copy (freed when the bindings are cleared, or by a failing bind).
** n = 0 binds an empty BLOB, not NULL. */
static void store_bind_doubles(store_q *q, int i, const double *v, size_t n)
{
    bytebuf b;
    size_t len;
    if (!store_q_ok(q)) return;
    bytebuf_init(&b);
    bytebuf_f64s(&b, v, n);
    unsigned char *p = bytebuf_take(&b, &len);
    if (p)
        store_q_bound(q, i, sqlite3_bind_blob64(q->st, i, p, (sqlite3_uint64)len, free));
    else
        store_q_bound(q, i, n ? SQLITE_NOMEM : sqlite3_bind_zeroblob(q->st, i, 0));
}

/* Step q's statement: SQLITE_ROW, SQLITE_DONE, or an error code with s->err
** filled in. A failed bind (or prepare) is that error, and nothing runs. */
static int store_step(store *s, const store_q *q)
{
    if (!q->st) return q->rc; /* s->err was written by store_query */
    if (q->rc != SQLITE_OK) {
        snprintf(s->err, sizeof s->err, "cannot bind parameter %d of \"%.40s...\": %s", q->param,
                 sqlite3_sql(q->st), sqlite3_errstr(q->rc));
        return q->rc;
    }
    int rc = sqlite3_step(q->st);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
        snprintf(s->err, sizeof s->err, "%s", sqlite3_errmsg(s->db));
        s->last_rc = sqlite3_extended_errcode(s->db);
    }
    return rc;
}

/* End the use of q: close its read and drop its bindings (and the BLOB
** copies they own). sqlite3_reset returns the last step's error, which
** store_step has reported already; clear_bindings cannot fail. */
static void store_done(const store_q *q)
{
    if (!q->st) return;
    (void)sqlite3_reset(q->st);
    (void)sqlite3_clear_bindings(q->st);
}

/* Run a statement that returns no rows (or whose rows do not matter). */
static store_rc store_run(store *s, const store_q *q)
{
    store_rc r = store_code(store_step(s, q));
    store_done(q);
    return r;
}

/* Step a one-row query: STORE_OK on its row (read it, then store_done),
** STORE_NOT_FOUND when empty. */
static store_rc store_row(store *s, const store_q *q)
{
    int rc = store_step(s, q);
    return rc == SQLITE_DONE ? STORE_NOT_FOUND : store_code(rc);
}

/* Run statement k with ?1 = id. */
static store_rc store_run_id(store *s, int k, const char *id)
{
    store_q q = store_query(s, k);
    store_bind_text(&q, 1, id);
    return store_run(s, &q);
}

/* The value of a one-value SELECT whose parameters are bound. */
static store_rc store_value(store *s, const store_q *q, int64_t *v)
{
    store_rc r = store_row(s, q);
    if (r == STORE_OK) *v = sqlite3_column_int64(q->st, VALUE_COL);
    store_done(q);
    return r;
}

static store_rc store_begin(store *s)
{
    store_q q = store_query(s, ST_BEGIN);
    return store_run(s, &q);
}

/* Commit when r is STORE_OK, else roll back; returns r or the failure of
** the commit (or of the rollback: the connection is then unusable). */
static store_rc store_end(store *s, store_rc r)
{
    if (r == STORE_OK) {
        store_q q = store_query(s, ST_COMMIT);
        r = store_run(s, &q);
        if (r == STORE_OK) return r;
    }
    if (!sqlite3_get_autocommit(s->db)) { /* a failed COMMIT may have rolled back already */
        store_q q = store_query(s, ST_ROLLBACK);
        if (store_run(s, &q) != STORE_OK) r = STORE_ERROR;
    }
    return r;
}

/* ---- reading columns ---------------------------------------------------------- */

static char *store_text_dup(sqlite3_stmt *st, int col)
{
    const unsigned char *t = sqlite3_column_text(st, col);
    return strdup(t ? (const char *)t : "");
}

/* The text into *out (free()), NULL when the column is NULL; -1 when
** memory ran out. */
static int store_text_or_null(sqlite3_stmt *st, int col, char **out)
{
    *out = sqlite3_column_type(st, col) == SQLITE_NULL ? NULL : store_text_dup(st, col);
    return sqlite3_column_type(st, col) != SQLITE_NULL && !*out ? -1 : 0;
}

static void store_copy_text(sqlite3_stmt *st, int col, char *dst, size_t size)
{
    const unsigned char *t = sqlite3_column_text(st, col);
    snprintf(dst, size, "%s", t ? (const char *)t : "");
}

/* A row's text columns as tables: each copied into a char array of the row
** (STORE_TEXT: col and the array, whose sizeof is its size), or each
** nullable one into an owned member. */
typedef struct store_text {
    int col;
    char *dst;
    size_t size;
} store_text;
#define STORE_TEXT(col, array) ((store_text){(col), (array), sizeof(array)})
typedef struct store_opt_text {
    int col;
    char **dst;
} store_opt_text;
#define STORE_N(table) (sizeof(table) / sizeof((table)[0]))

static void store_copy_texts(sqlite3_stmt *st, const store_text *t, size_t n)
{
    for (size_t i = 0; i < n; i++) store_copy_text(st, t[i].col, t[i].dst, t[i].size);
}

/* store_text_or_null of each; -1 when memory ran out (what was read stays). */
static int store_texts_or_null(sqlite3_stmt *st, const store_opt_text *t, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (store_text_or_null(st, t[i].col, t[i].dst)) return -1;
    return 0;
}

/* A copy of a BLOB column into *out (free()), NULL when it is NULL or
** empty; *len its size. Returns -1 when memory ran out. */
static int store_blob_dup(sqlite3_stmt *st, int col, unsigned char **out, size_t *len)
{
    const void *b = sqlite3_column_blob(st, col); /* before _bytes, as SQLite asks */
    size_t n = (size_t)sqlite3_column_bytes(st, col);
    *out = NULL;
    *len = 0;
    if (!b || !n) return 0;
    if (!(*out = malloc(n))) return -1;
    memcpy(*out, b, n);
    *len = n;
    return 0;
}

/* A BLOB column as exactly n doubles into out (core/bytebuf); -1 when its
** size is not n * 8. */
static int store_column_doubles(sqlite3_stmt *st, int col, double *out, size_t n)
{
    const unsigned char *b = sqlite3_column_blob(st, col);
    size_t len = (size_t)sqlite3_column_bytes(st, col);
    bytebuf_reader rd;
    if (n > SIZE_MAX / 8 || len != n * 8 || (n && !b)) return -1;
    bytebuf_reader_init(&rd, b, len);
    return bytebuf_get_f64s(&rd, out, n);
}

static double store_real_or_nan(sqlite3_stmt *st, int col)
{
    return sqlite3_column_type(st, col) == SQLITE_NULL ? (double)NAN
                                                       : sqlite3_column_double(st, col);
}

/* How rows of one kind (a simulation, a model, ...) are read into the
** caller's structs of size bytes. read fills one (cleared by its caller)
** from the current row, with full = 1 also from the columns past the summary
** (arrays, weights, residuals); it returns 0, or -1 when memory ran out or
** the row is corrupt, and what it filled is then still free_item's to
** release. what names a row of the kind in error messages. */
typedef struct store_kind {
    const char *what;
    size_t size;
    int (*read)(sqlite3_stmt *st, void *item, int full);
    void (*free_item)(void *item);
} store_kind;

/* Up to limit items with seq < before (0: no bound), newest first, into
** out[limit]; the caller has bound any parameters past ?2. */
static store_rc store_list(store *s, store_q *q, const store_kind *l, int64_t before, int limit,
                           void *out, int *count, int *more)
{
    unsigned char *items = out;
    int rc, n = 0;
    assert(limit >= 0);
    *count = *more = 0;
    store_bind_int64(q, 1, (int64_t)limit + 1); /* one more tells whether a next page exists */
    store_bind_int64(q, 2, before > 0 ? before : INT64_MAX);
    while ((rc = store_step(s, q)) == SQLITE_ROW) {
        if (n == limit) {
            *more = 1;
            break;
        }
        void *item = items + (size_t)n * l->size;
        memset(item, 0, l->size);
        if (l->read(q->st, item, 0)) {
            l->free_item(item);
            snprintf(s->err, sizeof s->err, "out of memory (or a corrupt row) reading a list");
            rc = SQLITE_NOMEM;
            break;
        }
        n++;
    }
    store_done(q);
    store_rc r = store_code(rc);
    if (r != STORE_OK) {
        while (n > 0) l->free_item(items + (size_t)--n * l->size);
        return r;
    }
    *count = n;
    return STORE_OK;
}

/* ---- shapes the tables share ---------------------------------------------------- */

/* The row of statement k (?1 = key; summary_k or full_k, as full says)
** read as kind into out: cleared first, the caller's to free on STORE_OK,
** released on failure. STORE_NOT_FOUND when there is no such row;
** STORE_ERROR when it is corrupt or memory ran out. */
static store_rc store_get(store *s, const store_kind *kind, int summary_k, int full_k,
                          const char *key, int full, void *out)
{
    assert(store_sql[full_k].cols > store_sql[summary_k].cols);
    store_q q = store_query(s, full ? full_k : summary_k);
    memset(out, 0, kind->size);
    store_bind_text(&q, 1, key);
    store_rc r = store_row(s, &q);
    if (r == STORE_OK && kind->read(q.st, out, full)) {
        snprintf(s->err, sizeof s->err, "%s %s: corrupt row or out of memory", kind->what, key);
        kind->free_item(out);
        r = STORE_ERROR;
    }
    store_done(&q);
    return r;
}

/* A row others depend on (a simulation its models, a dataset its fits) as
** its delete sees it. */
typedef struct store_owner {
    int count;        /* SELECT how many rows depend on ?1 */
    int delete_deps;  /* DELETE the rows that depend on ?1 */
    int delete_row;   /* DELETE the row ?1 */
    const char *refs; /* "model(s) reference simulation": the conflict's message */
} store_owner;

/* Delete row id of owner o in one transaction; its dependents block it
** (STORE_CONFLICT, s->err says how many) unless cascade, which deletes
** them. STORE_NOT_FOUND when there is no such row. */
static store_rc store_delete_owner(store *s, const store_owner *o, const char *id, int cascade)
{
    int64_t refs = 0;
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_q q = store_query(s, o->count);
    store_bind_text(&q, 1, id);
    r = store_value(s, &q, &refs);
    if (r == STORE_OK && refs > 0 && !cascade) {
        snprintf(s->err, sizeof s->err, "%lld %s %s", (long long)refs, o->refs, id);
        r = STORE_CONFLICT;
    }
    /* what the dependents own goes with them (ON DELETE CASCADE) */
    if (r == STORE_OK && refs > 0) r = store_run_id(s, o->delete_deps, id);
    if (r == STORE_OK) r = store_run_id(s, o->delete_row, id);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return store_end(s, r);
}

/* A work queue (training jobs, fits) as its claims and cancels see it. */
typedef struct store_queue {
    const store_kind *kind; /* what next reads; kind->what names a row in messages */
    int next;               /* SELECT the oldest queued row */
    int start;              /* UPDATE it running: ?1 = its id, ?2 = now */
    int cancel_queued;      /* UPDATE row ?1 cancelled (finished at ?2) if still queued */
    int cancel_flag;        /* UPDATE the cancel flag of row ?1 if running */
    /* The rest of a claim (of cancelling a queued row) in its transaction,
    ** with the row's id (the key cancel was given); NULL: nothing more. */
    store_rc (*started)(store *s, const char *id);
    store_rc (*cancelled)(store *s, const char *key);
} store_queue;

/* Inside a transaction: the oldest queued row of qu into out and marked
** running; id is out's id field, which the read fills. */
static store_rc store_claim_next(store *s, const store_queue *qu, void *out, const char *id)
{
    char now[STORE_TIME_MAX];
    store_q q = store_query(s, qu->next);
    store_rc r = store_row(s, &q);
    if (r == STORE_OK && qu->kind->read(q.st, out, 0)) {
        snprintf(s->err, sizeof s->err, "out of memory reading the next %s", qu->kind->what);
        r = STORE_ERROR;
    }
    store_done(&q);
    if (r != STORE_OK) return r;
    store_now(now);
    q = store_query(s, qu->start);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, now);
    r = store_run(s, &q);
    if (r == STORE_OK && qu->started) r = qu->started(s, id);
    return r;
}

/* Take the oldest queued row of qu into out (cleared first; the caller's
** to free on STORE_OK, released on failure) and mark it running, in one
** transaction. id is out's id field. STORE_NOT_FOUND when none is queued. */
static store_rc store_claim(store *s, const store_queue *qu, void *out, const char *id)
{
    assert(id >= (const char *)out && id < (const char *)out + qu->kind->size);
    memset(out, 0, qu->kind->size);
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    r = store_end(s, store_claim_next(s, qu, out, id));
    if (r != STORE_OK) qu->kind->free_item(out);
    return r;
}

/* Cancel row key of qu in one transaction: a queued one at once (*now = 1,
** then qu->cancelled), a running one by its cancel flag (*now = 0), for
** its worker. STORE_CONFLICT when it is neither: it has ended, or is not. */
static store_rc store_cancel(store *s, const store_queue *qu, const char *key, int *now)
{
    char ts[STORE_TIME_MAX];
    *now = 0;
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_now(ts);
    store_q q = store_query(s, qu->cancel_queued);
    store_bind_text(&q, 1, key);
    store_bind_text(&q, 2, ts);
    r = store_run(s, &q);
    if (r == STORE_OK && sqlite3_changes(s->db) == 1) {
        *now = 1;
        if (qu->cancelled) r = qu->cancelled(s, key);
    } else if (r == STORE_OK) {
        r = store_run_id(s, qu->cancel_flag, key);
        if (r == STORE_OK && sqlite3_changes(s->db) == 0) {
            snprintf(s->err, sizeof s->err, "the %s has already ended", qu->kind->what);
            r = STORE_CONFLICT;
        }
    }
    return store_end(s, r);
}

/* The cancel flag of row id (one-value SELECT k) into *cancel: 0 when
** the row is gone (STORE_NOT_FOUND). */
static store_rc store_cancel_flag(store *s, int k, const char *id, int *cancel)
{
    int64_t v = 0;
    store_q q = store_query(s, k);
    store_bind_text(&q, 1, id);
    store_rc r = store_value(s, &q, &v);
    *cancel = v != 0;
    return r;
}

/* ---- migrations ------------------------------------------------------------ */

const embed_file *store_migration(int n)
{
    char prefix[32];
    snprintf(prefix, sizeof prefix, "migrations/%04d_", n);
    for (size_t i = 0; i < embed_count; i++) {
        const char *name = embed_files[i].name;
        size_t len = strlen(name);
        if (!strncmp(name, prefix, strlen(prefix)) && len > 4 && !strcmp(name + len - 4, ".sql"))
            return &embed_files[i];
    }
    return NULL;
}

int store_latest_version(void)
{
    int n = 0;
    while (store_migration(n + 1)) n++;
    return n;
}

static int store_user_version(store *s, int *v)
{
    int64_t x = 0;
    store_q q = store_query(s, ST_USER_VERSION);
    if (store_value(s, &q, &x) != STORE_OK) return -1;
    *v = (int)x;
    return 0;
}

/* Inside the transaction of store_migrate: migrations v+1 .. latest, then
** the version. Returns 0, or -1 with err filled. */
static int store_apply_migrations(store *s, int v, int latest, char *err, size_t errsize)
{
    char *msg = NULL, sql[64];
    for (int n = v + 1; n <= latest; n++) {
        const embed_file *f = store_migration(n);
        assert(f); /* store_latest_version counted it */
        if (sqlite3_exec(s->db, (const char *)f->data, NULL, NULL, &msg) != SQLITE_OK) {
            snprintf(err, errsize, "migration %s failed: %s", f->name, msg ? msg : "?");
            sqlite3_free(msg);
            return -1;
        }
    }
    snprintf(sql, sizeof sql, "PRAGMA user_version = %d", latest);
    if (sqlite3_exec(s->db, sql, NULL, NULL, NULL) != SQLITE_OK) {
        snprintf(err, errsize, "cannot record the schema version: %s", sqlite3_errmsg(s->db));
        return -1;
    }
    return 0;
}

/* Inside the transaction, after the migrations: 0 when no reference
** dangles (they ran with foreign keys off), else -1 with err filled. */
static int store_check_references(store *s, char *err, size_t errsize)
{
    int64_t n = -1;
    store_q q = store_query(s, ST_FK_CHECK);
    if (store_value(s, &q, &n) == STORE_OK && n == 0) return 0;
    snprintf(err, errsize, "the migrations left %lld broken references: %s", (long long)n, s->err);
    return -1;
}

/* Foreign keys on (1) or off (0); SQLite ignores the change inside a
** transaction, so it is made around store_migrate's. */
static void store_foreign_keys(store *s, int on)
{
    (void)sqlite3_exec(s->db, on ? "PRAGMA foreign_keys = ON" : "PRAGMA foreign_keys = OFF", NULL,
                       NULL, NULL);
}

/* Migrations rebuild tables (0007: models), which with foreign keys on
** would cascade the old table's DROP into its dependents: they run with
** foreign keys off, and the references are checked before the commit. */
static int store_migrate_tx(store *s, int *from, int *to, char *err, size_t errsize);

int store_migrate(store *s, int *from, int *to, char *err, size_t errsize)
{
    store_foreign_keys(s, 0);
    int rc = store_migrate_tx(s, from, to, err, errsize);
    store_foreign_keys(s, 1);
    return rc;
}

static int store_migrate_tx(store *s, int *from, int *to, char *err, size_t errsize)
{
    int latest = store_latest_version(), v = 0;
    if (store_begin(s) != STORE_OK || store_user_version(s, &v)) {
        snprintf(err, errsize, "cannot read the schema version: %s", s->err);
        store_end(s, STORE_ERROR);
        return -1;
    }
    if (from) *from = v;
    if (to) *to = v;
    if (v > latest) {
        snprintf(err, errsize,
                 "the database has schema version %d but this binary knows only "
                 "versions up to %d: it was written by a newer pendulumd; upgrade the binary "
                 "or restore a backup",
                 v, latest);
        store_end(s, STORE_ERROR);
        return -1;
    }
    if (store_apply_migrations(s, v, latest, err, errsize) ||
        (v < latest && store_check_references(s, err, errsize))) {
        store_end(s, STORE_ERROR);
        return -1;
    }
    if (store_end(s, STORE_OK) != STORE_OK) {
        snprintf(err, errsize, "cannot commit the migrations: %s", s->err);
        return -1;
    }
    if (to) *to = latest;
    return 0;
}

int store_ping(store *s)
{
    int v;
    return (store_user_version(s, &v) == 0 && v == store_latest_version()) ? 0 : -1;
}

int store_file_intact(store *s)
{
    struct stat st;
    if (!s->path[0]) return 0;
    if (stat(s->path, &st)) {
        snprintf(s->err, sizeof s->err, "the database file %.120s is gone: %s", s->path,
                 strerror(errno));
        return -1;
    }
    if (st.st_dev != s->dev || st.st_ino != s->ino) {
        snprintf(s->err, sizeof s->err,
                 "the database file %.120s was replaced by another file since it was opened",
                 s->path);
        return -1;
    }
    return 0;
}

/* Rewriting the schema version with its own value is a real write (a page
** into the WAL) that changes nothing. */
store_rc store_probe_write(store *s)
{
    char sql[64];
    snprintf(sql, sizeof sql, "PRAGMA user_version = %d", store_latest_version());
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    int rc = sqlite3_exec(s->db, sql, NULL, NULL, NULL);
    if (rc != SQLITE_OK) {
        snprintf(s->err, sizeof s->err, "%s", sqlite3_errmsg(s->db));
        s->last_rc = sqlite3_extended_errcode(s->db);
    }
    return store_end(s, rc == SQLITE_OK ? STORE_OK : store_code(rc));
}

/* ---- ids and times --------------------------------------------------------- */

void store_new_id(const char *prefix, char *id)
{
    unsigned char r[10];
    size_t got = 0;
    while (got < sizeof r) {
        ssize_t n = getrandom(r + got, sizeof r - got, 0);
        if (n > 0)
            got += (size_t)n;
        else if (errno != EINTR)
            break;
    }
    if (got < sizeof r) { /* no entropy source: time and address still make it unique enough */
        struct timeval tv;
        gettimeofday(&tv, NULL);
        uint64_t x = ((uint64_t)tv.tv_sec * 1000000u + (uint64_t)tv.tv_usec) ^ (uintptr_t)id;
        memcpy(r, &x, 8);
    }
    int o = snprintf(id, STORE_ID_MAX, "%s_", prefix);
    for (size_t i = 0; i < sizeof r && o + 2 < STORE_ID_MAX; i++)
        o += snprintf(id + o, (size_t)(STORE_ID_MAX - o), "%02x", r[i]);
}

void store_now(char *buf)
{
    struct timeval tv;
    struct tm tm;
    gettimeofday(&tv, NULL);
    gmtime_r(&tv.tv_sec, &tm);
    size_t n = strftime(buf, STORE_TIME_MAX, "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(buf + n, STORE_TIME_MAX - n, ".%03dZ", (int)(tv.tv_usec / 1000) % 1000);
}

/* A new row: a fresh id ("prefix_...") into id[STORE_ID_MAX], the time
** into created_at[STORE_TIME_MAX], and its INSERT (statement k) with ?1 =
** id, ready for the other binds. */
static store_q store_insert_query(store *s, int k, const char *prefix, char *id, char *created_at)
{
    store_new_id(prefix, id);
    store_now(created_at);
    store_q q = store_query(s, k);
    store_bind_text(&q, 1, id);
    return q;
}

/* The id column of the row whose request_id is request_id (statement k). */
static store_rc store_id_by_request(store *s, int k, const char *request_id, char *id)
{
    store_q q = store_query(s, k);
    store_bind_text(&q, 1, request_id);
    store_rc r = store_row(s, &q);
    if (r == STORE_OK) store_copy_text(q.st, VALUE_COL, id, STORE_ID_MAX);
    store_done(&q);
    return r;
}

/* ---- pool -------------------------------------------------------------------- */

struct store_pool {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int n, free_n;
    store **all, **free_list;
};

store_pool *store_pool_open(const char *path, int n, char *err, size_t errsize)
{
    assert(n > 0);
    store_pool *p = calloc(1, sizeof *p);
    if (!p || !(p->all = calloc((size_t)n, sizeof(store *))) ||
        !(p->free_list = calloc((size_t)n, sizeof(store *)))) {
        snprintf(err, errsize, "out of memory");
        if (p) free(p->all);
        free(p);
        return NULL;
    }
    if (pthread_mutex_init(&p->mu, NULL) || pthread_cond_init(&p->cv, NULL)) {
        snprintf(err, errsize, "cannot create the pool's lock");
        free(p->all);
        free(p->free_list);
        free(p);
        return NULL;
    }
    for (int i = 0; i < n; i++) {
        if (!(p->all[i] = store_open(path, err, errsize))) {
            store_pool_close(p);
            return NULL;
        }
        p->free_list[p->free_n++] = p->all[i];
        p->n++;
    }
    return p;
}

void store_pool_close(store_pool *p)
{
    if (!p) return;
    assert(p->free_n == p->n); /* every connection given back */
    for (int i = 0; i < p->n; i++) store_close(p->all[i]);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->cv);
    free(p->all);
    free(p->free_list);
    free(p);
}

store *store_pool_get(store_pool *p)
{
    pthread_mutex_lock(&p->mu);
    while (p->free_n == 0) pthread_cond_wait(&p->cv, &p->mu);
    store *s = p->free_list[--p->free_n];
    pthread_mutex_unlock(&p->mu);
    return s;
}

void store_pool_put(store_pool *p, store *s)
{
    pthread_mutex_lock(&p->mu);
    assert(p->free_n < p->n);
    p->free_list[p->free_n++] = s;
    pthread_cond_signal(&p->cv);
    pthread_mutex_unlock(&p->mu);
}

/* ---- simulations ----------------------------------------------------------- */

void store_sim_free(store_sim *r)
{
    free(r->spec_json);
    free(r->stats_json);
    free(r->t);
    free(r->y);
    free(r->e);
    free(r->events);
    free(r->sens);
    r->spec_json = r->stats_json = NULL;
    r->t = r->y = r->e = r->events = r->sens = NULL;
    r->n_events_values = r->n_sens_values = 0;
}

store_rc store_sim_insert(store *s, store_sim *r)
{
    size_t n = r->n;
    store_q q = store_insert_query(s, ST_SIM_INSERT, "sim", r->id, r->created_at);
    store_bind_text(&q, 2, r->created_at);
    store_bind_text(&q, 3, r->request_id);
    store_bind_text(&q, 4, r->spec_json);
    store_bind_int64(&q, 5, r->status);
    store_bind_int64(&q, 6, (int64_t)n);
    store_bind_text(&q, 7, r->stats_json);
    store_bind_doubles(&q, 8, r->energy, 4);
    store_bind_double(&q, 9, r->seconds);
    store_bind_doubles(&q, 10, r->t, n);
    for (int c = 0; c < 4; c++) store_bind_doubles(&q, 11 + c, r->y + (size_t)c * n, n);
    store_bind_doubles(&q, 15, r->e, n);
    if (r->events)
        store_bind_doubles(&q, 16, r->events, r->n_events_values);
    else
        store_bind_blob(&q, 16, NULL, 0); /* NULL: no events */
    if (r->sens)
        store_bind_doubles(&q, 17, r->sens, r->n_sens_values);
    else
        store_bind_blob(&q, 17, NULL, 0); /* NULL: no sensitivities */
    store_bind_text(&q, 18, r->name);
    store_rc res = store_run(s, &q);
    if (res == STORE_CONFLICT && r->request_id[0])
        return store_sim_by_request(s, r->request_id, r->id) == STORE_OK ? STORE_CONFLICT
                                                                         : STORE_ERROR;
    if (res == STORE_OK) r->seq = sqlite3_last_insert_rowid(s->db);
    return res;
}

store_rc store_sim_by_request(store *s, const char *request_id, char *id)
{
    return store_id_by_request(s, ST_SIM_BY_REQUEST, request_id, id);
}

/* The float64 BLOB in column col of a ST_SIM_GET row into new *v (*n
** values; NULL and 0 when the column is NULL). */
static int store_sim_blob(sqlite3_stmt *st, int col, double **v, size_t *n)
{
    if (sqlite3_column_type(st, col) == SQLITE_NULL) return 0;
    size_t len = (size_t)sqlite3_column_bytes(st, col);
    if (len % sizeof(double)) return -1;
    *n = len / sizeof(double);
    *v = malloc(len ? len : 1);
    if (!*v) return -1;
    return store_column_doubles(st, col, *v, *n);
}

/* The arrays of a ST_SIM_GET row (out->n points) into new t, y, e, the
** events and the sensitivities. */
static int store_sim_arrays(sqlite3_stmt *st, store_sim *out)
{
    size_t n = out->n;
    if (n > SIZE_MAX / (4 * sizeof(double))) return -1;
    out->t = malloc((n ? n : 1) * sizeof(double));
    out->y = malloc((n ? 4 * n : 1) * sizeof(double));
    out->e = malloc((n ? n : 1) * sizeof(double));
    if (!out->t || !out->y || !out->e || store_column_doubles(st, SIM_COL_T, out->t, n)) return -1;
    for (int c = 0; c < 4; c++)
        if (store_column_doubles(st, SIM_COL_X + c, out->y + (size_t)c * n, n)) return -1;
    if (store_column_doubles(st, SIM_COL_ENERGY_VALUES, out->e, n)) return -1;
    if (store_sim_blob(st, SIM_COL_EVENTS, &out->events, &out->n_events_values)) return -1;
    return store_sim_blob(st, SIM_COL_SENS, &out->sens, &out->n_sens_values);
}

/* The SIM_COLS of the current row into *item, a store_sim (full: the
** arrays after them too, else NULL); -1 when memory ran out or a BLOB has
** the wrong size. */
static int store_sim_row(sqlite3_stmt *st, void *item, int full)
{
    store_sim *out = item;
    const store_text texts[] = {
        STORE_TEXT(SIM_COL_ID, out->id), STORE_TEXT(SIM_COL_CREATED_AT, out->created_at),
        STORE_TEXT(SIM_COL_REQUEST_ID, out->request_id), STORE_TEXT(SIM_COL_NAME, out->name)};
    store_copy_texts(st, texts, STORE_N(texts));
    out->seq = sqlite3_column_int64(st, SIM_COL_SEQ);
    out->status = sqlite3_column_int(st, SIM_COL_STATUS);
    out->n = (size_t)sqlite3_column_int64(st, SIM_COL_N_POINTS);
    out->seconds = sqlite3_column_double(st, SIM_COL_SECONDS);
    out->spec_json = store_text_dup(st, SIM_COL_SPEC);
    out->stats_json = store_text_dup(st, SIM_COL_STATS);
    if (!out->spec_json || !out->stats_json) return -1;
    /* 4 figures, or the 3 of a row stored before the balance residual */
    out->energy[3] = NAN;
    int four = sqlite3_column_bytes(st, SIM_COL_ENERGY) == 4 * 8;
    if (store_column_doubles(st, SIM_COL_ENERGY, out->energy, four ? 4 : 3)) return -1;
    return full ? store_sim_arrays(st, out) : 0;
}

static void store_sim_item_free(void *item) { store_sim_free(item); }

static const store_kind store_sims = {"simulation", sizeof(store_sim), store_sim_row,
                                      store_sim_item_free};

store_rc store_sim_get(store *s, const char *id, int with_arrays, store_sim *out)
{
    return store_get(s, &store_sims, ST_SIM_GET_SUMMARY, ST_SIM_GET, id, with_arrays, out);
}

store_rc store_sim_list(store *s, int64_t before, int limit, store_sim *out, int *count, int *more)
{
    store_q q = store_query(s, ST_SIM_LIST);
    return store_list(s, &q, &store_sims, before, limit, out, count, more);
}

store_rc store_sim_delete(store *s, const char *id, int cascade)
{
    /* the models' jobs and history go with them */
    static const store_owner sim = {ST_SIM_MODEL_COUNT, ST_SIM_DELETE_MODELS, ST_SIM_DELETE,
                                    "model(s) reference simulation"};
    return store_delete_owner(s, &sim, id, cascade);
}

/* The ids (first column) of statement k with ?1 = key, ?2 = max. */
static store_rc store_ids(store *s, int k, const char *key, char (*ids)[STORE_ID_MAX], int max,
                          int *count)
{
    int rc, n = 0;
    assert(max >= 0);
    store_q q = store_query(s, k);
    store_bind_text(&q, 1, key);
    store_bind_int64(&q, 2, max);
    while ((rc = store_step(s, &q)) == SQLITE_ROW) {
        assert(n < max); /* LIMIT ?2 */
        store_copy_text(q.st, VALUE_COL, ids[n++], STORE_ID_MAX);
    }
    store_done(&q);
    *count = n;
    return store_code(rc);
}

store_rc store_sim_models(store *s, const char *sim_id, char (*ids)[STORE_ID_MAX], int max,
                          int *count)
{
    return store_ids(s, ST_SIM_MODELS, sim_id, ids, max, count);
}

store_rc store_count(store *s, const char *table, int64_t *n)
{
    assert(!strcmp(table, "models") || !strcmp(table, "simulations"));
    store_q q = store_query(s, !strcmp(table, "models") ? ST_COUNT_MODELS : ST_COUNT_SIMS);
    return store_value(s, &q, n);
}

/* ---- models and jobs ------------------------------------------------------- */

void store_model_free(store_model *m)
{
    free(m->spec_json);
    free(m->normalisation);
    free(m->metrics);
    free(m->timings);
    free(m->error);
    free(m->weights);
    free(m->progress);
    free(m->losses);
    m->spec_json = m->normalisation = m->metrics = m->timings = m->error = NULL;
    m->progress = m->losses = NULL;
    m->weights = NULL;
}

/* The MODEL_COLS of the current row (and with_weights, the weights after
** them) into *item, a store_model; -1 when memory ran out. */
static int store_model_row(sqlite3_stmt *st, void *item, int with_weights)
{
    store_model *m = item;
    const store_text texts[] = {STORE_TEXT(MODEL_COL_ID, m->id),
                                STORE_TEXT(MODEL_COL_NAME, m->name),
                                STORE_TEXT(MODEL_COL_CREATED_AT, m->created_at),
                                STORE_TEXT(MODEL_COL_UPDATED_AT, m->updated_at),
                                STORE_TEXT(MODEL_COL_REQUEST_ID, m->request_id),
                                STORE_TEXT(MODEL_COL_SIMULATION_ID, m->simulation_id),
                                STORE_TEXT(MODEL_COL_STATUS, m->status),
                                STORE_TEXT(MODEL_COL_JOB_ID, m->job_id),
                                STORE_TEXT(MODEL_COL_JOB_STATE, m->job_state),
                                STORE_TEXT(MODEL_COL_STARTED_AT, m->started_at),
                                STORE_TEXT(MODEL_COL_FINISHED_AT, m->finished_at)};
    const store_opt_text optional[] = {{MODEL_COL_NORMALISATION, &m->normalisation},
                                       {MODEL_COL_METRICS, &m->metrics},
                                       {MODEL_COL_TIMINGS, &m->timings},
                                       {MODEL_COL_ERROR, &m->error},
                                       {MODEL_COL_PROGRESS, &m->progress},
                                       {MODEL_COL_LOSSES, &m->losses}};
    store_copy_texts(st, texts, STORE_N(texts));
    m->seq = sqlite3_column_int64(st, MODEL_COL_SEQ);
    m->checkpoint_epoch = sqlite3_column_int64(st, MODEL_COL_CHECKPOINT_EPOCH);
    m->version = sqlite3_column_int(st, MODEL_COL_VERSION);
    m->cancel = sqlite3_column_int(st, MODEL_COL_CANCEL);
    m->attempts = sqlite3_column_int(st, MODEL_COL_ATTEMPTS);
    if (!(m->spec_json = store_text_dup(st, MODEL_COL_SPEC))) return -1;
    if (store_texts_or_null(st, optional, STORE_N(optional))) return -1;
    if (with_weights && store_blob_dup(st, MODEL_COL_WEIGHTS, &m->weights, &m->weights_len))
        return -1;
    return 0;
}

static void store_model_item_free(void *item) { store_model_free(item); }

static const store_kind store_models = {"model", sizeof(store_model), store_model_row,
                                        store_model_item_free};

/* Replay check shared by create and import: inside the transaction. */
static store_rc store_model_replay(store *s, store_model *m, int *replay)
{
    if (!m->request_id[0]) return STORE_OK;
    store_rc r = store_id_by_request(s, ST_MODEL_BY_REQUEST, m->request_id, m->id);
    if (r == STORE_OK) {
        *replay = 1;
        return STORE_CONFLICT;
    }
    return r == STORE_NOT_FOUND ? STORE_OK : r;
}

/* Inside the insert's transaction: a first version (m->version 0) needs a
** name nobody uses (STORE_CONFLICT), a next one (m->version -1) a name
** that has versions (STORE_NOT_FOUND). Unnamed models are always new. */
static store_rc store_model_name_check(store *s, const store_model *m)
{
    int64_t n = 0;
    if (!m->name[0]) return m->version < 0 ? STORE_NOT_FOUND : STORE_OK;
    store_q q = store_query(s, ST_MODEL_NAME_USED);
    store_bind_text(&q, 1, m->name);
    store_rc r = store_value(s, &q, &n);
    if (r != STORE_OK) return r;
    if (m->version < 0 && n == 0) return STORE_NOT_FOUND;
    if (m->version >= 0 && n > 0) {
        snprintf(s->err, sizeof s->err, "the name %s is taken", m->name);
        return STORE_CONFLICT;
    }
    return STORE_OK;
}

/* The version the row id got (inside its insert's transaction). */
static store_rc store_model_version_of(store *s, store_model *m)
{
    store_model got;
    store_rc r = store_get(s, &store_models, ST_MODEL_GET, ST_MODEL_GET_W, m->id, 0, &got);
    if (r != STORE_OK) return r;
    m->version = got.version;
    store_model_free(&got);
    return STORE_OK;
}

/* The common start of inserting a new model row (create and import):
** BEGIN IMMEDIATE, the replay check, a fresh id and timestamps, the status,
** and parameters 1-4 (id, name, created_at, request_id) bound on statement
** `which` into *q. Anything but STORE_OK means the insert must not go on
** (*q is then inert: its binds are skipped); either way the caller ends
** with store_end. */
static store_rc store_model_start(store *s, store_model *m, int *replay, int which,
                                  const char *status, store_q *q)
{
    store_q inert = {NULL, SQLITE_OK, 0};
    *q = inert;
    *replay = 0;
    store_rc r = store_begin(s);
    if (r == STORE_OK) r = store_model_replay(s, m, replay);
    if (r == STORE_OK) r = store_model_name_check(s, m);
    if (r != STORE_OK) return r;
    *q = store_insert_query(s, which, "mdl", m->id, m->created_at);
    snprintf(m->updated_at, sizeof m->updated_at, "%s", m->created_at);
    snprintf(m->status, sizeof m->status, "%s", status);
    store_bind_text(q, 2, m->name);
    store_bind_text(q, 3, m->created_at);
    store_bind_text(q, 4, m->request_id);
    return STORE_OK;
}

/* The queued job of the model just inserted (job_id, job_state filled in). */
static store_rc store_job_insert(store *s, store_model *m)
{
    store_new_id("job", m->job_id);
    snprintf(m->job_state, sizeof m->job_state, "queued");
    store_q q = store_query(s, ST_JOB_INSERT);
    store_bind_text(&q, 1, m->job_id);
    store_bind_text(&q, 2, m->id);
    store_bind_text(&q, 3, m->created_at);
    return store_run(s, &q);
}

store_rc store_model_create(store *s, store_model *m, int *replay)
{
    store_q q;
    store_rc r = store_model_start(s, m, replay, ST_MODEL_INSERT, "queued", &q);
    store_bind_text(&q, 5, m->simulation_id);
    store_bind_text(&q, 6, m->spec_json);
    if (r == STORE_OK) r = store_run(s, &q);
    if (r == STORE_OK) r = store_job_insert(s, m);
    if (r == STORE_OK) r = store_model_version_of(s, m);
    return store_end(s, r);
}

store_rc store_model_import(store *s, store_model *m, int *replay)
{
    store_q q;
    store_rc r = store_model_start(s, m, replay, ST_MODEL_IMPORT, "succeeded", &q);
    store_bind_text(&q, 5, m->spec_json);
    store_bind_text(&q, 6, m->normalisation);
    store_bind_blob(&q, 7, m->weights, m->weights_len);
    store_bind_text(&q, 8, m->metrics);
    store_bind_text(&q, 9, m->timings);
    if (r == STORE_OK) r = store_run(s, &q);
    if (r == STORE_OK) r = store_model_version_of(s, m);
    return store_end(s, r);
}

store_rc store_model_get(store *s, const char *ref, int with_weights, store_model *out)
{
    char id[STORE_ID_MAX];
    memset(out, 0, sizeof *out);
    store_rc r = store_model_resolve(s, ref, id);
    if (r != STORE_OK) return r;
    return store_get(s, &store_models, ST_MODEL_GET, ST_MODEL_GET_W, id, with_weights, out);
}

store_rc store_model_list(store *s, const char *status, int64_t before, int limit, store_model *out,
                          int *count, int *more)
{
    store_q q = store_query(s, ST_MODEL_LIST);
    store_bind_text(&q, 3, status);
    return store_list(s, &q, &store_models, before, limit, out, count, more);
}

store_rc store_model_delete(store *s, const char *id)
{
    store_rc r = store_run_id(s, ST_MODEL_DELETE, id);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return r;
}

/* UPDATE models SET status = ? for a model id (or, by_job, a job id). */
static store_rc store_set_model_status(store *s, const char *id, int by_job, const char *status)
{
    char now[STORE_TIME_MAX];
    store_now(now);
    store_q q = store_query(s, by_job ? ST_MODEL_STATUS_BY_JOB : ST_MODEL_SET_STATUS);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, status);
    store_bind_text(&q, 3, now);
    return store_run(s, &q);
}

store_rc store_job_requeue_running(store *s, int *n)
{
    *n = 0;
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_q q = store_query(s, ST_JOB_REQUEUE_ALL);
    r = store_run(s, &q);
    if (r == STORE_OK) {
        *n = sqlite3_changes(s->db);
        q = store_query(s, ST_MODEL_REQUEUE_ALL);
        r = store_run(s, &q);
    }
    if (r == STORE_OK) {
        q = store_query(s, ST_FIT_REQUEUE_ALL);
        r = store_run(s, &q);
        if (r == STORE_OK) *n += sqlite3_changes(s->db);
    }
    if (r == STORE_OK) {
        q = store_query(s, ST_SWEEP_REQUEUE_ALL);
        r = store_run(s, &q);
        if (r == STORE_OK) *n += sqlite3_changes(s->db);
    }
    r = store_end(s, r);
    if (r != STORE_OK) *n = 0;
    return r;
}

void store_job_free(store_job *j)
{
    free(j->spec_json);
    free(j->checkpoint);
    j->spec_json = NULL;
    j->checkpoint = NULL;
}

/* The ST_JOB_NEXT row into *item, a store_job (there is no more to read:
** full is ignored); -1 when memory ran out. */
static int store_job_row(sqlite3_stmt *st, void *item, int full)
{
    store_job *out = item;
    (void)full;
    store_copy_text(st, NEXT_COL_ID, out->id, sizeof out->id);
    store_copy_text(st, NEXT_COL_MODEL_ID, out->model_id, sizeof out->model_id);
    out->spec_json = store_text_dup(st, NEXT_COL_SPEC);
    out->checkpoint_epoch = sqlite3_column_int64(st, NEXT_COL_CHECKPOINT_EPOCH);
    out->attempts = sqlite3_column_int(st, NEXT_COL_ATTEMPTS) + 1; /* this start counts */
    if (store_blob_dup(st, NEXT_COL_CHECKPOINT, &out->checkpoint, &out->checkpoint_len)) return -1;
    return out->spec_json ? 0 : -1;
}

static void store_job_item_free(void *item) { store_job_free(item); }

/* A claimed job's model runs with it; a job cancelled while queued ends
** its model too. */
static store_rc store_job_started(store *s, const char *job_id)
{
    return store_set_model_status(s, job_id, 1, "running");
}

static store_rc store_job_cancelled(store *s, const char *model_id)
{
    return store_set_model_status(s, model_id, 0, "cancelled");
}

/* The job queue: cancels are keyed by model id, the job's public handle. */
static const store_kind store_jobs = {"job", sizeof(store_job), store_job_row, store_job_item_free};
static const store_queue store_job_queue = {
    &store_jobs,        ST_JOB_NEXT,       ST_JOB_START,       ST_JOB_CANCEL_QUEUED,
    ST_JOB_CANCEL_FLAG, store_job_started, store_job_cancelled};

store_rc store_job_cancel(store *s, const char *model_id, int *now)
{
    return store_cancel(s, &store_job_queue, model_id, now);
}

store_rc store_job_claim(store *s, store_job *out)
{
    return store_claim(s, &store_job_queue, out, out->id);
}

store_rc store_job_progress(store *s, const char *job_id, const char *progress, const char *losses)
{
    char now[STORE_TIME_MAX];
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_now(now);
    store_q q = store_query(s, ST_JOB_PROGRESS);
    store_bind_text(&q, 1, job_id);
    store_bind_text(&q, 2, progress);
    store_bind_text(&q, 3, losses);
    r = store_run(s, &q);
    if (r == STORE_OK) { /* lists ordered or filtered by updated_at see the job move */
        q = store_query(s, ST_MODEL_TOUCH_BY_JOB);
        store_bind_text(&q, 1, job_id);
        store_bind_text(&q, 2, now);
        r = store_run(s, &q);
    }
    return store_end(s, r);
}

store_rc store_job_checkpoint(store *s, const char *job_id, const unsigned char *buf, size_t len,
                              long long epoch)
{
    char now[STORE_TIME_MAX];
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_now(now);
    store_q q = store_query(s, ST_JOB_CHECKPOINT);
    store_bind_text(&q, 1, job_id);
    store_bind_blob(&q, 2, buf, len);
    r = store_run(s, &q);
    if (r == STORE_OK) {
        q = store_query(s, ST_JOB_CHECKPOINT_AT);
        store_bind_text(&q, 1, job_id);
        store_bind_int64(&q, 2, epoch);
        store_bind_text(&q, 3, now);
        r = store_run(s, &q);
    }
    return store_end(s, r);
}

store_rc store_job_checkpoint_get(store *s, const char *job_id, unsigned char **buf, size_t *len)
{
    store_q q = store_query(s, ST_JOB_CHECKPOINT_GET);
    store_bind_text(&q, 1, job_id);
    *buf = NULL;
    *len = 0;
    store_rc r = store_row(s, &q);
    if (r == STORE_OK && store_blob_dup(q.st, VALUE_COL, buf, len)) r = STORE_ERROR;
    store_done(&q);
    return r == STORE_NOT_FOUND ? STORE_OK : r;
}

store_rc store_job_requeue(store *s, const char *job_id)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    r = store_run_id(s, ST_JOB_REQUEUE, job_id);
    if (r == STORE_OK) r = store_set_model_status(s, job_id, 1, "queued");
    return store_end(s, r);
}

/* Parameters 1-4 of ST_JOB_FINISH and ST_MODEL_FINISH alike. */
static void store_bind_end(store_q *q, const char *job_id, const store_job_outcome *o,
                           const char *now)
{
    store_bind_text(q, 1, job_id);
    store_bind_text(q, 2, o->state);
    store_bind_text(q, 3, o->error);
    store_bind_text(q, 4, now);
}

store_rc store_job_finish(store *s, const char *job_id, const store_job_outcome *o)
{
    char now[STORE_TIME_MAX];
    assert(o->state && (!strcmp(o->state, "succeeded") || !strcmp(o->state, "failed") ||
                        !strcmp(o->state, "cancelled")));
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_now(now);
    store_q q = store_query(s, ST_JOB_FINISH);
    store_bind_end(&q, job_id, o, now);
    r = store_run(s, &q);
    if (r == STORE_OK && !o->keep_checkpoint) r = store_run_id(s, ST_JOB_CHECKPOINT_DROP, job_id);
    if (r == STORE_OK) {
        q = store_query(s, ST_MODEL_FINISH);
        store_bind_end(&q, job_id, o, now);
        store_bind_blob(&q, 5, o->weights, o->weights_len);
        store_bind_text(&q, 6, o->normalisation);
        store_bind_text(&q, 7, o->metrics);
        store_bind_text(&q, 8, o->timings);
        r = store_run(s, &q);
    }
    return store_end(s, r);
}

store_rc store_job_cancel_requested(store *s, const char *job_id, int *cancel)
{
    return store_cancel_flag(s, ST_JOB_CANCEL_REQ, job_id, cancel);
}

/* The (name, count) rows of query k (COUNTS_COLS) into counts[i] for
** names[i], i < n; 0 for a name without a row. */
static store_rc store_counts_of(store *s, int k, const char *const *names, long long *counts, int n)
{
    int rc;
    for (int i = 0; i < n; i++) counts[i] = 0;
    store_q q = store_query(s, k);
    while ((rc = store_step(s, &q)) == SQLITE_ROW) {
        const char *state = (const char *)sqlite3_column_text(q.st, COUNTS_COL_STATE);
        for (int i = 0; i < n && state; i++)
            if (!strcmp(state, names[i])) counts[i] = sqlite3_column_int64(q.st, COUNTS_COL_COUNT);
    }
    store_done(&q);
    return store_code(rc);
}

store_rc store_job_counts(store *s, const char *const *names, long long *counts, int n)
{
    return store_counts_of(s, ST_JOB_COUNTS, names, counts, n);
}

/* ---- history --------------------------------------------------------------------- */

store_rc store_history_add(store *s, const char *model_id, const store_history_row *rows, int n)
{
    assert(n >= 0);
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    for (int i = 0; i < n && r == STORE_OK; i++) {
        const store_history_row *h = &rows[i];
        store_q q = store_query(s, ST_HISTORY_ADD);
        store_bind_text(&q, 1, model_id);
        store_bind_int64(&q, 2, h->window);
        store_bind_int64(&q, 3, h->phase);
        store_bind_int64(&q, 4, h->epoch);
        const double real[HIST_N_REALS] = {h->loss, h->loss_data, h->loss_physics, h->loss_ic,
                                           h->lr};
        for (int k = 0; k < HIST_N_REALS; k++) store_bind_real_or_null(&q, 5 + k, real[k]);
        r = store_run(s, &q);
    }
    return store_end(s, r);
}

/* The current ST_HISTORY_GET row. */
static void store_history_row_read(sqlite3_stmt *st, store_history_row *h)
{
    h->window = sqlite3_column_int(st, HIST_COL_WIN);
    h->phase = sqlite3_column_int(st, HIST_COL_PHASE);
    h->epoch = sqlite3_column_int64(st, HIST_COL_EPOCH);
    double *real[HIST_N_REALS] = {&h->loss, &h->loss_data, &h->loss_physics, &h->loss_ic, &h->lr};
    for (int k = 0; k < HIST_N_REALS; k++) *real[k] = store_real_or_nan(st, HIST_COL_LOSS + k);
}

/* The rows of q (bound) into *rows (malloc'd) and *n. */
static store_rc store_history_read(store *s, store_q q, store_history_row **rows, size_t *n)
{
    size_t cap = 256, k = 0;
    int rc;
    *rows = NULL;
    *n = 0;
    store_history_row *v = malloc(cap * sizeof *v);
    if (!v) {
        store_done(&q);
        snprintf(s->err, sizeof s->err, "out of memory reading the history");
        return STORE_ERROR;
    }
    while ((rc = store_step(s, &q)) == SQLITE_ROW) {
        if (k == cap) {
            store_history_row *nv = realloc(v, 2 * cap * sizeof *v);
            if (!nv) {
                snprintf(s->err, sizeof s->err, "out of memory reading the history");
                rc = SQLITE_NOMEM;
                break;
            }
            v = nv;
            cap *= 2;
        }
        store_history_row_read(q.st, &v[k++]);
    }
    store_done(&q);
    store_rc r = store_code(rc);
    if (r != STORE_OK) {
        free(v);
        return r;
    }
    *rows = v;
    *n = k;
    return STORE_OK;
}

store_rc store_history_get(store *s, const char *model_id, store_history_row **rows, size_t *n)
{
    store_q q = store_query(s, ST_HISTORY_GET);
    store_bind_text(&q, 1, model_id);
    return store_history_read(s, q, rows, n);
}

store_rc store_history_sample(store *s, const char *model_id, size_t max, store_history_row **rows,
                              size_t *n, size_t *total)
{
    int64_t all = 0;
    store_q q = store_query(s, ST_HISTORY_COUNT);
    store_bind_text(&q, 1, model_id);
    store_rc r = store_value(s, &q, &all);
    *rows = NULL;
    *n = *total = 0;
    if (r != STORE_OK) return r;
    *total = (size_t)all;
    /* rows 0, k, 2k, ... and the last: at most max when k = ceil((all - 1) / (max - 1)) */
    if (max < 2) max = 2;
    int64_t k = (size_t)all <= max ? 1 : (all - 2) / (int64_t)(max - 1) + 1;
    q = store_query(s, ST_HISTORY_SAMPLE);
    store_bind_text(&q, 1, model_id);
    store_bind_int64(&q, 2, k);
    store_bind_int64(&q, 3, all - 1);
    return store_history_read(s, q, rows, n);
}

/* ---- datasets ---------------------------------------------------------------------- */

void store_dataset_free(store_dataset *d)
{
    free(d->notes);
    free(d->sigma_json);
    free(d->t);
    d->notes = d->sigma_json = NULL;
    d->t = NULL;
    for (int c = 0; c < 4; c++) {
        free(d->y[c]);
        d->y[c] = NULL;
    }
}

store_rc store_dataset_insert(store *s, store_dataset *d)
{
    store_q q = store_insert_query(s, ST_DS_INSERT, "ds", d->id, d->created_at);
    store_bind_text(&q, 2, d->name);
    store_bind_text(&q, 3, d->created_at);
    store_bind_text(&q, 4, d->notes);
    store_bind_int64(&q, 5, (int64_t)d->n);
    store_bind_text(&q, 6, d->sigma_json ? d->sigma_json : "{}");
    store_bind_doubles(&q, 7, d->t, d->n);
    for (int c = 0; c < 4; c++) {
        if (d->has[c])
            store_bind_doubles(&q, 8 + c, d->y[c], d->n);
        else
            store_bind_blob(&q, 8 + c, NULL, 0); /* NULL: not measured */
    }
    store_rc r = store_run(s, &q);
    if (r == STORE_OK) d->seq = sqlite3_last_insert_rowid(s->db);
    return r;
}

/* The arrays of a ST_DS_GET row (d->n points) into new t and y. */
static int store_dataset_arrays(sqlite3_stmt *st, store_dataset *d)
{
    size_t n = d->n;
    if (n > SIZE_MAX / sizeof(double)) return -1;
    if (!(d->t = malloc((n ? n : 1) * sizeof(double)))) return -1;
    if (store_column_doubles(st, DS_COL_T, d->t, n)) return -1;
    for (int c = 0; c < 4; c++) {
        if (!d->has[c]) continue;
        if (!(d->y[c] = malloc((n ? n : 1) * sizeof(double)))) return -1;
        if (store_column_doubles(st, DS_COL_X + c, d->y[c], n)) return -1;
    }
    return 0;
}

/* The DS_COLS of the current row into *item, a store_dataset (full: the
** arrays after them too, else NULL); -1 when memory ran out or an array
** has the wrong size. */
static int store_dataset_row(sqlite3_stmt *st, void *item, int full)
{
    store_dataset *d = item;
    const store_text texts[] = {STORE_TEXT(DS_COL_ID, d->id), STORE_TEXT(DS_COL_NAME, d->name),
                                STORE_TEXT(DS_COL_CREATED_AT, d->created_at)};
    store_copy_texts(st, texts, STORE_N(texts));
    d->seq = sqlite3_column_int64(st, DS_COL_SEQ);
    d->n = (size_t)sqlite3_column_int64(st, DS_COL_N_POINTS);
    for (int c = 0; c < 4; c++) d->has[c] = sqlite3_column_int(st, DS_COL_HAS_X + c);
    if (store_text_or_null(st, DS_COL_NOTES, &d->notes)) return -1;
    if (!(d->sigma_json = store_text_dup(st, DS_COL_SIGMA))) return -1;
    return full ? store_dataset_arrays(st, d) : 0;
}

static void store_dataset_item_free(void *item) { store_dataset_free(item); }

static const store_kind store_datasets = {"dataset", sizeof(store_dataset), store_dataset_row,
                                          store_dataset_item_free};

store_rc store_dataset_get(store *s, const char *id, int with_arrays, store_dataset *out)
{
    return store_get(s, &store_datasets, ST_DS_GET_SUMMARY, ST_DS_GET, id, with_arrays, out);
}

store_rc store_dataset_list(store *s, int64_t before, int limit, store_dataset *out, int *count,
                            int *more)
{
    store_q q = store_query(s, ST_DS_LIST);
    return store_list(s, &q, &store_datasets, before, limit, out, count, more);
}

store_rc store_dataset_delete(store *s, const char *id, int cascade)
{
    static const store_owner dataset = {ST_DS_FIT_COUNT, ST_DS_DELETE_FITS, ST_DS_DELETE,
                                        "fit(s) use dataset"};
    return store_delete_owner(s, &dataset, id, cascade);
}

store_rc store_dataset_fits(store *s, const char *ds_id, char (*ids)[STORE_ID_MAX], int max,
                            int *count)
{
    return store_ids(s, ST_DS_FITS, ds_id, ids, max, count);
}

/* ---- fits -------------------------------------------------------------------------- */

void store_fit_free(store_fit *f)
{
    free(f->spec_json);
    free(f->progress);
    free(f->result);
    free(f->error);
    free(f->residuals);
    f->spec_json = f->progress = f->result = f->error = f->residuals = NULL;
}

store_rc store_fit_create(store *s, store_fit *f, const char (*ids)[STORE_ID_MAX], int n)
{
    store_rc r = store_begin(s);
    if (r != STORE_OK) return r;
    store_q q = store_insert_query(s, ST_FIT_INSERT, "fit", f->id, f->created_at);
    snprintf(f->updated_at, sizeof f->updated_at, "%s", f->created_at);
    snprintf(f->status, sizeof f->status, "queued");
    store_bind_text(&q, 2, f->created_at);
    store_bind_text(&q, 3, f->spec_json);
    r = store_run(s, &q);
    /* The fit's own rowid, read before the run rows: that fit_datasets is
    ** WITHOUT ROWID (and so leaves the last rowid alone) is the schema's
    ** choice, not a property this function may lean on. */
    if (r == STORE_OK) f->seq = sqlite3_last_insert_rowid(s->db);
    for (int i = 0; i < n && r == STORE_OK; i++) {
        q = store_query(s, ST_FIT_RUN_INSERT);
        store_bind_text(&q, 1, f->id);
        store_bind_int64(&q, 2, i);
        store_bind_text(&q, 3, ids[i]);
        r = store_run(s, &q);
    }
    return store_end(s, r);
}

/* The FIT_COLS of the current row (and with_residuals, the residuals) into
** *item, a store_fit; -1 when memory ran out. */
static int store_fit_row(sqlite3_stmt *st, void *item, int with_residuals)
{
    store_fit *f = item;
    const store_text texts[] = {STORE_TEXT(FIT_COL_ID, f->id),
                                STORE_TEXT(FIT_COL_CREATED_AT, f->created_at),
                                STORE_TEXT(FIT_COL_UPDATED_AT, f->updated_at),
                                STORE_TEXT(FIT_COL_STATUS, f->status),
                                STORE_TEXT(FIT_COL_SIMULATION_ID, f->simulation_id),
                                STORE_TEXT(FIT_COL_STARTED_AT, f->started_at),
                                STORE_TEXT(FIT_COL_FINISHED_AT, f->finished_at)};
    const store_opt_text optional[] = {
        {FIT_COL_PROGRESS, &f->progress}, {FIT_COL_RESULT, &f->result}, {FIT_COL_ERROR, &f->error}};
    store_copy_texts(st, texts, STORE_N(texts));
    f->seq = sqlite3_column_int64(st, FIT_COL_SEQ);
    f->cancel = sqlite3_column_int(st, FIT_COL_CANCEL);
    f->attempts = sqlite3_column_int(st, FIT_COL_ATTEMPTS);
    if (!(f->spec_json = store_text_dup(st, FIT_COL_SPEC))) return -1;
    if (store_texts_or_null(st, optional, STORE_N(optional))) return -1;
    return with_residuals ? store_text_or_null(st, FIT_COL_RESIDUALS, &f->residuals) : 0;
}

/* A ST_FIT_NEXT row, the FIT_COLS, as its claim leaves it: this start
** counts among the attempts. */
static int store_fit_next_row(sqlite3_stmt *st, void *item, int full)
{
    store_fit *f = item;
    assert(!full); /* ST_FIT_NEXT has no residuals */
    int rc = store_fit_row(st, f, 0);
    f->attempts++;
    return rc;
}

static void store_fit_item_free(void *item) { store_fit_free(item); }

static const store_kind store_fits = {"fit", sizeof(store_fit), store_fit_row, store_fit_item_free};
static const store_kind store_fit_nexts = {"fit", sizeof(store_fit), store_fit_next_row,
                                           store_fit_item_free};
/* The fit queue: the fits table itself; nothing else moves with a fit. */
static const store_queue store_fit_queue = {
    &store_fit_nexts,   ST_FIT_NEXT, ST_FIT_START, ST_FIT_CANCEL_QUEUED,
    ST_FIT_CANCEL_FLAG, NULL,        NULL};

store_rc store_fit_get(store *s, const char *id, int with_residuals, store_fit *out)
{
    return store_get(s, &store_fits, ST_FIT_GET, ST_FIT_GET_R, id, with_residuals, out);
}

store_rc store_fit_list(store *s, int64_t before, int limit, store_fit *out, int *count, int *more)
{
    store_q q = store_query(s, ST_FIT_LIST);
    return store_list(s, &q, &store_fits, before, limit, out, count, more);
}

store_rc store_fit_delete(store *s, const char *id)
{
    store_rc r = store_run_id(s, ST_FIT_DELETE, id);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return r;
}

store_rc store_fit_cancel(store *s, const char *id, int *now)
{
    return store_cancel(s, &store_fit_queue, id, now);
}

store_rc store_fit_claim(store *s, store_fit *out)
{
    return store_claim(s, &store_fit_queue, out, out->id);
}

store_rc store_fit_progress(store *s, const char *id, const char *progress)
{
    store_q q = store_query(s, ST_FIT_PROGRESS);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, progress);
    return store_run(s, &q);
}

store_rc store_fit_cancel_requested(store *s, const char *id, int *cancel)
{
    return store_cancel_flag(s, ST_FIT_CANCEL_REQ, id, cancel);
}

store_rc store_fit_requeue(store *s, const char *id) { return store_run_id(s, ST_FIT_REQUEUE, id); }

store_rc store_fit_finish(store *s, const char *id, const store_fit_outcome *o)
{
    char now[STORE_TIME_MAX];
    assert(o->state);
    store_now(now);
    store_q q = store_query(s, ST_FIT_FINISH);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, o->state);
    store_bind_text(&q, 3, o->error);
    store_bind_text(&q, 4, now);
    store_bind_text(&q, 5, o->result);
    store_bind_text(&q, 6, o->residuals);
    store_bind_text(&q, 7, o->progress);
    store_bind_text(&q, 8, o->simulation_id ? o->simulation_id : "");
    return store_run(s, &q);
}

/* ---- sweeps ------------------------------------------------------------------------ */

void store_sweep_free(store_sweep *w)
{
    free(w->spec_json);
    free(w->progress);
    free(w->error);
    free(w->result);
    w->spec_json = w->progress = w->error = w->result = NULL;
}

store_rc store_sweep_create(store *s, store_sweep *w, const char *result, const char *progress)
{
    store_q q = store_insert_query(s, ST_SWEEP_INSERT, "swp", w->id, w->created_at);
    snprintf(w->updated_at, sizeof w->updated_at, "%s", w->created_at);
    snprintf(w->status, sizeof w->status, "%s", result ? "succeeded" : "queued");
    store_bind_text(&q, 2, w->created_at);
    store_bind_text(&q, 3, w->spec_json);
    store_bind_text(&q, 4, w->status);
    store_bind_int64(&q, 5, (int64_t)w->n_runs);
    store_bind_text(&q, 6, progress ? progress : "{}");
    store_bind_text(&q, 7, result);
    store_rc r = store_run(s, &q);
    if (r == STORE_OK) w->seq = sqlite3_last_insert_rowid(s->db);
    return r;
}

/* The SWEEP_COLS of the current row (full: the result too) into *item, a
** store_sweep; -1 when memory ran out. */
static int store_sweep_row(sqlite3_stmt *st, void *item, int full)
{
    store_sweep *w = item;
    const store_text texts[] = {STORE_TEXT(SWEEP_COL_ID, w->id),
                                STORE_TEXT(SWEEP_COL_CREATED_AT, w->created_at),
                                STORE_TEXT(SWEEP_COL_UPDATED_AT, w->updated_at),
                                STORE_TEXT(SWEEP_COL_STATUS, w->status),
                                STORE_TEXT(SWEEP_COL_STARTED_AT, w->started_at),
                                STORE_TEXT(SWEEP_COL_FINISHED_AT, w->finished_at)};
    const store_opt_text optional[] = {{SWEEP_COL_PROGRESS, &w->progress},
                                       {SWEEP_COL_ERROR, &w->error}};
    store_copy_texts(st, texts, STORE_N(texts));
    w->seq = sqlite3_column_int64(st, SWEEP_COL_SEQ);
    w->n_runs = (size_t)sqlite3_column_int64(st, SWEEP_COL_N_RUNS);
    w->cancel = sqlite3_column_int(st, SWEEP_COL_CANCEL);
    w->attempts = sqlite3_column_int(st, SWEEP_COL_ATTEMPTS);
    if (!(w->spec_json = store_text_dup(st, SWEEP_COL_SPEC))) return -1;
    if (store_texts_or_null(st, optional, STORE_N(optional))) return -1;
    return full ? store_text_or_null(st, SWEEP_COL_RESULT, &w->result) : 0;
}

/* A ST_SWEEP_NEXT row as its claim leaves it: this start counts. */
static int store_sweep_next_row(sqlite3_stmt *st, void *item, int full)
{
    store_sweep *w = item;
    assert(!full);
    int rc = store_sweep_row(st, w, 0);
    w->attempts++;
    return rc;
}

static void store_sweep_item_free(void *item) { store_sweep_free(item); }

static const store_kind store_sweeps = {"sweep", sizeof(store_sweep), store_sweep_row,
                                        store_sweep_item_free};
static const store_kind store_sweep_nexts = {"sweep", sizeof(store_sweep), store_sweep_next_row,
                                             store_sweep_item_free};
static const store_queue store_sweep_queue = {&store_sweep_nexts,
                                              ST_SWEEP_NEXT,
                                              ST_SWEEP_START,
                                              ST_SWEEP_CANCEL_QUEUED,
                                              ST_SWEEP_CANCEL_FLAG,
                                              NULL,
                                              NULL};

store_rc store_sweep_get(store *s, const char *id, int with_result, store_sweep *out)
{
    return store_get(s, &store_sweeps, ST_SWEEP_GET, ST_SWEEP_GET_R, id, with_result, out);
}

store_rc store_sweep_list(store *s, int64_t before, int limit, store_sweep *out, int *count,
                          int *more)
{
    store_q q = store_query(s, ST_SWEEP_LIST);
    return store_list(s, &q, &store_sweeps, before, limit, out, count, more);
}

store_rc store_sweep_delete(store *s, const char *id)
{
    store_rc r = store_run_id(s, ST_SWEEP_DELETE, id);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return r;
}

store_rc store_sweep_cancel(store *s, const char *id, int *now)
{
    return store_cancel(s, &store_sweep_queue, id, now);
}

store_rc store_sweep_claim(store *s, store_sweep *out)
{
    return store_claim(s, &store_sweep_queue, out, out->id);
}

store_rc store_sweep_progress(store *s, const char *id, const char *progress)
{
    char now[STORE_TIME_MAX];
    store_now(now);
    store_q q = store_query(s, ST_SWEEP_PROGRESS);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, progress);
    store_bind_text(&q, 3, now);
    return store_run(s, &q);
}

store_rc store_sweep_cancel_requested(store *s, const char *id, int *cancel)
{
    return store_cancel_flag(s, ST_SWEEP_CANCEL_REQ, id, cancel);
}

store_rc store_sweep_requeue(store *s, const char *id)
{
    return store_run_id(s, ST_SWEEP_REQUEUE, id);
}

store_rc store_sweep_finish(store *s, const char *id, const char *state, const char *error,
                            const char *result, const char *progress)
{
    char now[STORE_TIME_MAX];
    store_now(now);
    store_q q = store_query(s, ST_SWEEP_FINISH);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, state);
    store_bind_text(&q, 3, error);
    store_bind_text(&q, 4, now);
    store_bind_text(&q, 5, result);
    store_bind_text(&q, 6, progress);
    return store_run(s, &q);
}

/* ---- versions, aliases, tags and notes, filtered lists ------------------------------- */

/* "name@suffix" split at its last '@' into name and suffix; 0 when ref has
** no '@' (or either side is empty or too long). */
static int store_ref_split(const char *ref, char *name, size_t nsize, const char **suffix)
{
    const char *at = strrchr(ref, '@');
    if (!at || at == ref || !at[1] || (size_t)(at - ref) >= nsize) return 0;
    memcpy(name, ref, (size_t)(at - ref));
    name[at - ref] = '\0';
    *suffix = at + 1;
    return 1;
}

/* Whether s is a version number: 1 to 9 digits. */
static int store_is_version(const char *s)
{
    size_t n = strspn(s, "0123456789");
    return n > 0 && n <= 9 && s[n] == '\0';
}

store_rc store_model_resolve(store *s, const char *ref, char *id)
{
    char name[STORE_NAME_MAX];
    const char *suffix = NULL;
    store_q q;
    if (store_ref_split(ref, name, sizeof name, &suffix)) {
        int version = store_is_version(suffix);
        q = store_query(s, version ? ST_MODEL_RESOLVE_VERSION : ST_MODEL_RESOLVE_ALIAS);
        store_bind_text(&q, 1, name);
        if (version)
            store_bind_int64(&q, 2, strtoll(suffix, NULL, 10));
        else
            store_bind_text(&q, 2, suffix);
    } else {
        q = store_query(s, ST_MODEL_RESOLVE);
        store_bind_text(&q, 1, ref);
    }
    store_rc r = store_row(s, &q);
    if (r == STORE_OK) store_copy_text(q.st, VALUE_COL, id, STORE_ID_MAX);
    store_done(&q);
    return r;
}

store_rc store_model_create_version(store *s, store_model *m, int *replay)
{
    m->version = -1; /* the name must have versions already */
    return store_model_create(s, m, replay);
}

store_rc store_model_versions(store *s, const char *name, int before_version, int limit,
                              store_model *out, int *count, int *more)
{
    store_q q = store_query(s, ST_MODEL_VERSIONS);
    store_bind_text(&q, 3, name);
    return store_list(s, &q, &store_models, before_version, limit, out, count, more);
}

store_rc store_alias_set(store *s, const char *name, const char *alias, const char *model_id)
{
    char now[STORE_TIME_MAX];
    store_now(now);
    store_q q = store_query(s, ST_ALIAS_SET);
    store_bind_text(&q, 1, name);
    store_bind_text(&q, 2, alias);
    store_bind_text(&q, 3, model_id);
    store_bind_text(&q, 4, now);
    return store_run(s, &q);
}

store_rc store_alias_delete(store *s, const char *name, const char *alias)
{
    store_q q = store_query(s, ST_ALIAS_DELETE);
    store_bind_text(&q, 1, name);
    store_bind_text(&q, 2, alias);
    store_rc r = store_run(s, &q);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return r;
}

store_rc store_alias_list(store *s, const char *name, const char *alias, store_alias *out, int max,
                          int *count)
{
    int rc, n = 0;
    store_q q = store_query(s, ST_ALIAS_LIST);
    store_bind_text(&q, 1, name);
    store_bind_text(&q, 2, alias);
    while ((rc = store_step(s, &q)) == SQLITE_ROW && n < max) {
        store_alias *a = &out[n++];
        store_copy_text(q.st, ALIAS_COL_ALIAS, a->alias, sizeof a->alias);
        store_copy_text(q.st, ALIAS_COL_MODEL_ID, a->model_id, sizeof a->model_id);
        store_copy_text(q.st, ALIAS_COL_SET_AT, a->set_at, sizeof a->set_at);
        a->version = sqlite3_column_int(q.st, ALIAS_COL_VERSION);
    }
    store_done(&q);
    *count = n;
    return store_code(rc);
}

store_rc store_model_aliases(store *s, const char *model_id, char **json)
{
    store_q q = store_query(s, ST_MODEL_ALIASES);
    store_bind_text(&q, 1, model_id);
    *json = NULL;
    store_rc r = store_row(s, &q);
    if (r == STORE_OK && !(*json = store_text_dup(q.st, VALUE_COL))) r = STORE_ERROR;
    store_done(&q);
    return r;
}

/* The statements of table t: get meta, set meta, find. */
static const int store_meta_st[STORE_N_TABLES][3] = {
    [STORE_T_SIM] = {ST_META_GET_SIM, ST_META_SET_SIM, ST_SIM_FIND},
    [STORE_T_MODEL] = {ST_META_GET_MODEL, ST_META_SET_MODEL, ST_MODEL_FIND},
    [STORE_T_DATASET] = {ST_META_GET_DS, ST_META_SET_DS, ST_DS_FIND},
    [STORE_T_FIT] = {ST_META_GET_FIT, ST_META_SET_FIT, ST_FIT_FIND},
    [STORE_T_SWEEP] = {ST_META_GET_SWEEP, ST_META_SET_SWEEP, ST_SWEEP_FIND},
};

void store_meta_free(store_meta *m)
{
    free(m->tags);
    free(m->notes);
    m->tags = m->notes = NULL;
}

store_rc store_meta_get(store *s, store_table t, const char *id, store_meta *out)
{
    memset(out, 0, sizeof *out);
    store_q q = store_query(s, store_meta_st[t][0]);
    store_bind_text(&q, 1, id);
    store_rc r = store_row(s, &q);
    if (r == STORE_OK && (!(out->tags = store_text_dup(q.st, META_COL_TAGS)) ||
                          store_text_or_null(q.st, META_COL_NOTES, &out->notes))) {
        store_meta_free(out);
        r = STORE_ERROR;
    }
    store_done(&q);
    return r;
}

store_rc store_meta_set(store *s, store_table t, const char *id, const char *tags, int set_notes,
                        const char *notes)
{
    store_q q = store_query(s, store_meta_st[t][1]);
    store_bind_text(&q, 1, id);
    store_bind_text(&q, 2, tags);
    store_bind_text(&q, 3, notes);
    store_bind_int64(&q, 4, set_notes);
    store_rc r = store_run(s, &q);
    if (r == STORE_OK && sqlite3_changes(s->db) == 0) r = STORE_NOT_FOUND;
    return r;
}

/* The filter's ?3 .. ?7 on a find statement (NULL: no filter). */
static void store_bind_filter(store_q *q, const store_filter *f)
{
    static const store_filter none = {NULL, NULL, NULL, NULL, NULL, -1};
    if (!f) f = &none;
    store_bind_text(q, 3, f->tags);
    store_bind_text(q, 4, f->created_after);
    store_bind_text(q, 5, f->created_before);
    store_bind_text(q, 6, f->name_prefix);
    if (f->status_code >= 0)
        store_bind_int64(q, 7, f->status_code);
    else
        store_bind_text(q, 7, f->status);
}

/* A filtered page of table t read as kind. */
static store_rc store_find(store *s, store_table t, const store_kind *kind, const store_filter *f,
                           int64_t before, int limit, void *out, int *count, int *more)
{
    store_q q = store_query(s, store_meta_st[t][2]);
    store_bind_filter(&q, f);
    return store_list(s, &q, kind, before, limit, out, count, more);
}

store_rc store_sim_find(store *s, const store_filter *f, int64_t before, int limit, store_sim *out,
                        int *count, int *more)
{
    return store_find(s, STORE_T_SIM, &store_sims, f, before, limit, out, count, more);
}

store_rc store_model_find(store *s, const store_filter *f, int64_t before, int limit,
                          store_model *out, int *count, int *more)
{
    return store_find(s, STORE_T_MODEL, &store_models, f, before, limit, out, count, more);
}

store_rc store_dataset_find(store *s, const store_filter *f, int64_t before, int limit,
                            store_dataset *out, int *count, int *more)
{
    return store_find(s, STORE_T_DATASET, &store_datasets, f, before, limit, out, count, more);
}

store_rc store_fit_find(store *s, const store_filter *f, int64_t before, int limit, store_fit *out,
                        int *count, int *more)
{
    return store_find(s, STORE_T_FIT, &store_fits, f, before, limit, out, count, more);
}

/* ---- the job queue across kinds ------------------------------------------------------ */

/* One ST_QUEUE_LIST row into *item, a store_queue_item; -1 when memory ran
** out. */
static int store_queue_row(sqlite3_stmt *st, void *item, int full)
{
    store_queue_item *q = item;
    (void)full;
    store_copy_text(st, QUEUE_COL_KIND, q->kind, sizeof q->kind);
    store_copy_text(st, QUEUE_COL_ID, q->id, sizeof q->id);
    store_copy_text(st, QUEUE_COL_NAME, q->name, sizeof q->name);
    store_copy_text(st, QUEUE_COL_STATE, q->state, sizeof q->state);
    store_copy_text(st, QUEUE_COL_CREATED_AT, q->created_at, sizeof q->created_at);
    store_copy_text(st, QUEUE_COL_STARTED_AT, q->started_at, sizeof q->started_at);
    q->work = sqlite3_column_int64(st, QUEUE_COL_WORK);
    return store_text_or_null(st, QUEUE_COL_PROGRESS, &q->progress);
}

static void store_queue_item_free(void *item)
{
    store_queue_item *q = item;
    free(q->progress);
    q->progress = NULL;
}

static const store_kind store_queue_items = {"job", sizeof(store_queue_item), store_queue_row,
                                             store_queue_item_free};

store_rc store_queue_depth(store *s, long long *n)
{
    int64_t v = 0;
    store_q q = store_query(s, ST_QUEUE_DEPTH);
    store_rc r = store_value(s, &q, &v);
    *n = r == STORE_OK ? (long long)v : 0;
    return r;
}

store_rc store_queue_kinds(store *s, const char *const *kinds, long long *counts, int n)
{
    return store_counts_of(s, ST_QUEUE_KINDS, kinds, counts, n);
}

store_rc store_queue_list(store *s, int max, store_queue_item **items, int *n, int *more)
{
    *n = *more = 0;
    *items = calloc((size_t)(max > 0 ? max : 1), sizeof **items);
    if (!*items) return STORE_ERROR;
    store_q q = store_query(s, ST_QUEUE_LIST);
    store_rc r = store_list(s, &q, &store_queue_items, 0, max, *items, n, more);
    if (r != STORE_OK) {
        free(*items);
        *items = NULL;
    }
    return r;
}

void store_queue_free(store_queue_item *items, int n)
{
    for (int i = 0; items && i < n; i++) store_queue_item_free(&items[i]);
    free(items);
}

store_rc store_sweep_find(store *s, const store_filter *f, int64_t before, int limit,
                          store_sweep *out, int *count, int *more)
{
    return store_find(s, STORE_T_SWEEP, &store_sweeps, f, before, limit, out, count, more);
}

/* Every find statement's first two columns are seq and id. */
static int store_ref_row(sqlite3_stmt *st, void *item, int full)
{
    store_row_ref *out = item;
    (void)full;
    out->seq = sqlite3_column_int64(st, 0);
    store_copy_text(st, 1, out->id, sizeof out->id);
    return 0;
}

static void store_ref_free(void *item) { (void)item; }

static const store_kind store_refs = {"row", sizeof(store_row_ref), store_ref_row, store_ref_free};

store_rc store_find_refs(store *s, store_table t, const store_filter *f, int64_t before, int limit,
                         store_row_ref *out, int *count, int *more)
{
    return store_find(s, t, &store_refs, f, before, limit, out, count, more);
}
