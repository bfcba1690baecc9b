/*
** spec.h: request bodies (JSON) into validated core structs.
**
** ALL validation of user input lives here, and both the command line
** (`pendulumd simulate`) and the HTTP handlers call it, so a spec is accepted
** or refused identically everywhere, with the same messages. Errors name
** the field with a dotted path (`params.M`, `y0.theta`, `t_eval[3]`) so that
** the HTTP layer can put them straight into an RFC 9457 problem document.
*/
#ifndef SPEC_H
#define SPEC_H

#include <float.h>
#include <jansson.h>
#include <stddef.h>

#include "model_io.h"
#include "pinn.h"
#include "pinn_inv.h"
#include "sim.h"

#define SPEC_MAX_ERRORS     16
#define SPEC_FIELD_MAX      64
#define SPEC_MESSAGE_MAX    200
#define SPEC_REQUEST_ID_MAX 128

typedef struct spec_error {
    char field[SPEC_FIELD_MAX];     /* "" for the body as a whole */
    char message[SPEC_MESSAGE_MAX]; /* complete sentence naming the field */
} spec_error;

typedef enum {
    SPEC_OK = 0,
    SPEC_MALFORMED, /* not JSON at all (HTTP 400) */
    SPEC_INVALID    /* JSON, but wrong types or values (HTTP 422) */
} spec_status;

typedef struct spec_errors {
    spec_error e[SPEC_MAX_ERRORS];
    int n;         /* errors recorded (at most SPEC_MAX_ERRORS) */
    int truncated; /* more errors were found than recorded */
} spec_errors;

typedef struct spec_limits {
    size_t max_points;      /* largest n_points / t_eval length */
    long max_steps;         /* largest max_steps a client may ask for, and the default */
    size_t max_sweep_runs;  /* most runs in one sweep (--max-sweep-runs) */
    double max_sweep_work;  /* most runs x (max_steps + n_points) of one sweep (--max-sweep-work) */
    size_t sweep_sync_runs; /* sweeps of at most this many runs answer at once, larger ones
                               become jobs (--sweep-sync-runs) */
} spec_limits;

#define SPEC_MAX_POINTS_DEFAULT      100000
#define SPEC_MAX_STEPS_DEFAULT       10000000L
#define SPEC_MAX_SWEEP_RUNS_DEFAULT  100000
#define SPEC_MAX_SWEEP_WORK_DEFAULT  2e9
#define SPEC_SWEEP_SYNC_RUNS_DEFAULT 1024
/* The fixed bounds of a simulation spec: rtol in [SPEC_RTOL_MIN, 1), atol
** >= 0, method one of ode_method_name(0 .. ODE_N_METHODS - 1). */
#define SPEC_RTOL_MIN (100.0 * DBL_EPSILON)

/* Defaults: SPEC_MAX_POINTS_DEFAULT points, SPEC_MAX_STEPS_DEFAULT steps.
** Every parser takes lim == NULL as these defaults. */
void spec_limits_default(spec_limits *lim);

/* Parse a request body. Strict JSON (duplicate keys are an error) with one
** extension: bare NaN / Infinity / -Infinity tokens, as Python's json
** module writes them, become the strings "NaN" etc. so that validation can
** name the field that holds them. Returns a new reference, or NULL with the
** reason in *err (status SPEC_MALFORMED). */
json_t *spec_load(const char *buf, size_t len, spec_errors *err);

/* Validate `root` as a simulation spec and fill *out (sim_spec_free it
** afterwards, also on error). request_id (if not NULL, at least
** SPEC_REQUEST_ID_MAX + 1 bytes) receives the optional client request id,
** "" when absent. Returns SPEC_OK or SPEC_INVALID with *err filled.
** t_eval without t_span sets the span to its first and last times (it
** needs two of them then). Every bad field is reported, not the first. */
spec_status spec_parse_simulation(const json_t *root, const spec_limits *lim, sim_spec *out,
                                  char *request_id, spec_errors *err);

/* The names of JSON array v under key (a parameter of pendulum_param_names
** or y0.x|theta|v|omega, sens.h's quantities) into q[SENS_N_QUANTITIES]
** in order, *n of them. Refuses a non-array, more than SENS_N_QUANTITIES
** names, and each unknown or repeated name (naming key[i]). A simulation
** spec's "sensitivities" and a fit's "free" are read by it. */
int spec_quantity_list(const json_t *v, const char *key, int *q, size_t *n, spec_errors *err);

/* ---- training specs ---- */

#define SPEC_NAME_MAX 64 /* model names (and STORE_NAME_MAX): spec_parse_model_name */
#define SPEC_ID_MAX   64

/* The fields of POST /v1/simulations around the spec itself. */
typedef struct spec_sim_request {
    char request_id[SPEC_REQUEST_ID_MAX + 1]; /* "" when absent */
    char name[SPEC_NAME_MAX + 1];             /* "" when absent */
    int store;                                /* 0: "store": false, run and answer only */
} spec_sim_request;

/* A simulation spec with the request's own fields: "name" (a model
** name's characters, 1..SPEC_NAME_MAX, not only dots), "store" (a
** boolean, default true; false refuses a request_id) and "request_id".
** As spec_parse_simulation otherwise (which refuses name and store: a
** sweep's base or a training's inline simulation has neither). */
spec_status spec_parse_sim_request(const json_t *root, const spec_limits *lim, sim_spec *out,
                                   spec_sim_request *rq, spec_errors *err);

/* The names of names[n] nearest to key by edit distance (case aside;
** insertions and deletions only), "a, b or c", into out[size]: "" when
** none is within half of key's length (at least 1) or more than 3 tie.
** Unknown fields name them: "unknown field params.k (did you mean k1 or
** k2?)". */
void spec_near_names(const char *key, const char *const *names, size_t n, char *out, size_t size);
/* The preset of a training spec that names none (GET /v1/presets says so). */
#define SPEC_DEFAULT_PRESET "accurate"

/* The body of `pendulumd train` and POST /v1/models:
**   {"simulation": {...} | "simulation_id": "...", "preset": "accurate",
**    "network": {...}, "training": {...}, "name": "...", "request_id": "...",
**    "init_from": "name" | "name@3" | "name@alias" | "mdl_..."}
** network.* and training.* override the preset's pinn_config fields by name.
** init_from (the daemon resolves it) starts from that model's weights. */
typedef struct spec_training {
    int has_simulation;                  /* an inline "simulation" spec was given */
    sim_spec simulation;                 /* valid when has_simulation (sim_spec_free it) */
    char simulation_id[SPEC_ID_MAX + 1]; /* "" unless given */
    char preset[32];                     /* the preset the config started from */
    pinn_config config;                  /* preset + overrides, validated */
    char name[SPEC_NAME_MAX + 1];        /* "" unless given */
    char request_id[SPEC_REQUEST_ID_MAX + 1];
    char init_from[2 * SPEC_NAME_MAX + 2]; /* a model reference (spec_parse_model_ref), "" */
} spec_training;

/* The largest training a client may ask for is in core's field table
** (pinn_config_fields: epochs, width, collocation points, threads...); the
** memory of the whole is bounded by spec_parse_training. */

/* Validate `root` as a training spec. allow_simulation_id: the daemon
** accepts a stored simulation's id in place of the inline spec; the command
** line does not. Exactly one of the two must be present. Free with
** spec_training_free, also on error. */
spec_status spec_parse_training(const json_t *root, const spec_limits *lim, int allow_simulation_id,
                                spec_training *out, spec_errors *err);
void spec_training_free(spec_training *t);

/* The training spec as understood (preset expanded), for storage and echo. */
json_t *spec_training_to_json(const spec_training *t);

/* What a model file records of the training t (model_io.h): its preset,
** its simulation's y0, span and grid, and its planned epochs per window,
** into *info (zeroed first; known: PRESET | CASE | TRAINING). The caller
** adds the metrics and the training time. */
void spec_training_model_info(const spec_training *t, model_info *info);

/* ---- prediction requests ---- */

/* {"t": [...]} (any finite times, any order) or {"t_span": [a, b],
** "n_points": N} (N evenly spaced times, a < b, N >= 1; N = 1 gives b),
** and optionally "extrapolate": true (times outside the model's span are
** answered and flagged instead of refused). */
typedef struct spec_predict {
    size_t n;
    double *t;       /* owned: n times */
    int extrapolate; /* 0 unless the request says true */
} spec_predict;

spec_status spec_parse_predict(const json_t *root, const spec_limits *lim, spec_predict *out,
                               spec_errors *err);
void spec_predict_free(spec_predict *p);

/* The span rule of predictions: every t[0..n) inside [t0, t1] (the span
** the model was trained on, or with partial the span its finished windows
** cover), unless extrapolate. SPEC_OK, or SPEC_INVALID with one error on
** field ("t", or "inputs[0].data" on the Open Inference Protocol) giving
** the first index outside, its time and the span. flags (may be NULL)
** receives, for each point, 1 when it lies outside. */
spec_status spec_check_predict_span(const double *t, size_t n, int extrapolate, double t0,
                                    double t1, int partial, const char *field, unsigned char *flags,
                                    spec_errors *err);

/* Record an error (printf-style message). Used by the parsers and by
** callers that add checks of their own on top. */
void spec_errors_add(spec_errors *err, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* "field: message" lines joined by "; " into buf (for logs and the CLI). */
void spec_errors_format(const spec_errors *err, char *buf, size_t size);

/* ---- daemon requests ---- */
/* Query parameters and bodies of the HTTP API (server/api_*.c). Query
** values arrive as strings (NULL when absent); errors name the parameter. */

#define SPEC_PAGE_DEFAULT 20
#define SPEC_PAGE_MAX     100

/* ?limit=N&cursor=C of a list: limit in [1, SPEC_PAGE_MAX] (default
** SPEC_PAGE_DEFAULT); cursor is the opaque next_cursor of the previous page
** (it encodes a position: *before, 0 when absent). */
spec_status spec_parse_page(const char *limit, const char *cursor, int *out_limit,
                            long long *before, spec_errors *err);

/* The cursor string for a page that ended at position seq (buf >= 24 bytes). */
void spec_format_cursor(long long seq, char *buf, size_t size);

typedef enum { SPEC_VIEW_FULL = 0, SPEC_VIEW_SUMMARY, SPEC_VIEW_CSV } spec_view;

/* How to return a simulation: ?format=json|csv (or Accept: text/csv when
** format is absent) and ?fields=all|summary. CSV has no summary form. */
spec_status spec_parse_sim_view(const char *format, const char *fields, const char *accept,
                                spec_view *out, spec_errors *err);

/* A boolean query parameter "true"/"false"/"1"/"0" (absent: *out = 0). */
spec_status spec_parse_flag(const char *name, const char *value, int *out, spec_errors *err);

/* Model states a list can be filtered by (?status=). */
extern const char *const spec_model_states[]; /* NULL-terminated */

/* ?status=S of GET /v1/models: one of spec_model_states, or absent
** (*out = NULL). */
spec_status spec_parse_model_status(const char *value, const char **out, spec_errors *err);

/* ?name=N of POST /v1/models/import (and a training spec's name):
** 1..SPEC_NAME_MAX of [A-Za-z0-9._-], not starting with "mdl_" (ids and
** names share the /v2/models/{name} path); absent gives "". name needs
** SPEC_NAME_MAX + 1 bytes. */
spec_status spec_parse_model_name(const char *value, char *name, spec_errors *err);

/* ?n_points=N of GET /v1/models/{id}/compare: 2..max_points; absent keeps
** *n. */
spec_status spec_parse_compare(const char *value, const spec_limits *lim, size_t *n,
                               spec_errors *err);

/* ?max_points=N of GET /v1/models/{id}/history: 2..max_points; absent
** keeps *n (SPEC_HISTORY_POINTS by default). */
#define SPEC_HISTORY_POINTS 2000
spec_status spec_parse_history_points(const char *value, const spec_limits *lim, size_t *n,
                                      spec_errors *err);

/* What an infer request asks beside its times: parameters.extrapolate (a
** boolean, default false) and which outputs ("state" and "extrapolated",
** a BOOL tensor of [N]; without "outputs": state, and extrapolated when
** extrapolate is true). */
typedef struct spec_oip_options {
    int extrapolate;
    int state, extrapolated; /* the outputs to send */
} spec_oip_options;

/* Open Inference Protocol v2 infer body:
**   {"id": "...", "inputs": [{"name": "t", "shape": [N, 1] or [N],
**    "datatype": "FP64", "data": [...]}], "outputs": [{"name": "state"}],
**    "parameters": {...}}
** data may be flat or nested ([[t0], [t1], ...]); its size must match the
** shape. *t (n values, malloc'd: free it) and id (at least
** SPEC_REQUEST_ID_MAX + 1 bytes, "" when absent) are filled. Errors name
** the field ("inputs[0].shape"). */
spec_status spec_parse_oip_infer(const json_t *root, const spec_limits *lim, double **t, size_t *n,
                                 char *id, spec_oip_options *opt, spec_errors *err);

/* ---- measured data (datasets) ---- */

#define SPEC_NOTES_MAX 4096

/* One sensor log: times and any non-empty subset of the state columns. */
typedef struct spec_dataset {
    char name[SPEC_NAME_MAX + 1]; /* "" unless given */
    char *notes;                  /* owned, NULL unless given */
    size_t n;
    double *t;                  /* owned: n strictly increasing finite times */
    double *y[PENDULUM_DIM];    /* owned: n values each (NaN: missing); NULL: not measured */
    double sigma[PENDULUM_DIM]; /* noise level per column, > 0; 0 when not given */
} spec_dataset;

/* The JSON body of POST /v1/datasets:
**   {"name": "run-07", "t": [...], "y": {"x": [...], "theta": [...]},
**    "sigma": {"x": 0.001}, "notes": "..."}
** y holds any non-empty subset of x, theta, v, omega, each as long as t;
** null marks a missing sample. At most lim->max_points samples. Errors name
** the field (t[17], y.x, y.speed, sigma.x). Free with spec_dataset_free,
** also on error. */
spec_status spec_parse_dataset(const json_t *root, const spec_limits *lim, spec_dataset *out,
                               spec_errors *err);

/* The CSV form: a header row naming t and any of the four columns (in any
** order), then one row per sample; an empty field is a missing sample.
** name and sigma[c] (the query values name and sigma.x ..., NULL when
** absent) complete it. The same rules and field names as the JSON form
** (a value of row k is y.x[k], its time t[k]). */
spec_status spec_parse_dataset_csv(const char *buf, size_t len, const char *name,
                                   const char *const sigma[PENDULUM_DIM], const spec_limits *lim,
                                   spec_dataset *out, spec_errors *err);

void spec_dataset_free(spec_dataset *d);

/* Samples of column c that were measured (finite values). */
size_t spec_dataset_count(const spec_dataset *d, int c);

/* ---- fit requests ---- */

#define SPEC_FIT_MAX_RUNS 16

typedef enum { SPEC_FIT_LEAST_SQUARES = 0, SPEC_FIT_PINN } spec_fit_method;

/* The body of POST /v1/fits and `pendulumd fit`:
**   {"dataset_id": "ds_..." | "dataset_ids": [...] | "dataset": {...},
**    "params": {...}, "y0": {...} | [{...}, ...], "free": ["k1", "y0.x"],
**    "initial": {"k1": 3.0}, "bounds": {"l": [0.1, 5]},
**    "method": "least_squares" | "pinn", "max_iter": 200,
**    "pinn": {"windows": 6, "seeds": 3, ...}}
** free names parameters and y0.x|theta|v|omega (a start-state component is
** free in every run). A free parameter starts at initial, else params,
** else its standard value; a start state at y0 (which may give only some
** components, or be one object per run), else the run's first observation
** of it, else 0. bounds (free parameters only) narrow the physical ranges. */
typedef struct spec_fit {
    int n_runs;                                           /* 1 .. SPEC_FIT_MAX_RUNS */
    char dataset_ids[SPEC_FIT_MAX_RUNS][SPEC_ID_MAX + 1]; /* "" for an inline dataset */
    int has_dataset;                                      /* "dataset" given inline (run 0) */
    spec_dataset dataset;                                 /* valid when has_dataset */
    char dataset_path[256];                               /* "dataset": "file.csv" (allow_path) */
    pendulum_params params;                               /* fixed values and start values */
    int param_free[10];                                   /* pendulum_param_names order */
    double lower[10], upper[10];
    int y0_free[PENDULUM_DIM];
    double y0[SPEC_FIT_MAX_RUNS][PENDULUM_DIM];
    int y0_given[SPEC_FIT_MAX_RUNS][PENDULUM_DIM];
    int nfree;          /* entries of free */
    int free_order[14]; /* the free list as given (sens.h quantity indices) */
    spec_fit_method method;
    int max_iter;         /* 0: the engine's default */
    pinn_inv_config pinn; /* "pinn": {...} over pinn_inv_config_default (method "pinn") */
} spec_fit;

/* Validate root as a fit request. allow_path: "dataset" may be a file path
** (the command line reads it; dataset_path is set). Checks everything the
** request shows alone, including structural identifiability
** (fit_structural_check: k1 and k2 both free is refused naming both). */
spec_status spec_parse_fit(const json_t *root, const spec_limits *lim, int allow_path,
                           spec_fit *out, spec_errors *err);
void spec_fit_free(spec_fit *f);

/* The checks that need the runs' data: ds[n_runs] are the runs in order
** (borrowed). Refuses a fit whose runs hold fewer observed samples than
** free values (naming field, "dataset_id", "dataset" or "dataset_ids[i]"),
** and a free start-state component of a run that observes nothing. */
spec_status spec_fit_check_data(const spec_fit *f, const spec_dataset *const *ds, const char *field,
                                spec_errors *err);

/* ---- parameter sweeps ---- */

#define SPEC_SWEEP_MAX_AXES 8
#define SPEC_SWEEP_NAME_MAX 16 /* "params.c_theta" */
/* Fewest step attempts a sweep's run may be left with when the work limit
** lowers the default max_steps (below it the sweep is refused). */
#define SPEC_SWEEP_MIN_STEPS 1000L

typedef enum { SPEC_SWEEP_GRID = 0, SPEC_SWEEP_ZIP, SPEC_SWEEP_RANDOM } spec_sweep_mode;
extern const char *const spec_sweep_modes[]; /* "grid", "zip", "random"; NULL-terminated */

/* One varied field: a start-state component or a parameter. */
typedef struct spec_sweep_axis {
    char name[SPEC_SWEEP_NAME_MAX + 1]; /* "y0.theta", "params.k1" */
    int target;     /* 0..3: y0 component; 4 + i: parameter i (pendulum_param_names) */
    size_t n;       /* values (grid, zip; 0 for random) */
    double *values; /* owned: n values */
    double lo, hi;  /* random: the uniform box [lo, hi] */
} spec_sweep_axis;

/* The body of POST /v1/sweeps:
**   {"base": SIM_SPEC, "vary": {"y0.theta": [0.1, 0.2] | {"linspace": [a, b, n]}
**    | {"logspace": [a, b, n]} | {"uniform": [a, b]}, "params.k1": ...},
**    "mode": "grid" | "zip" | "random", "n": N, "seed": S, "async": false}
** grid (default): every combination, the first axis varying slowest
** (run i = i0 * n1 * n2 ... + i1 * n2 ... + ...); zip: the lists side by
** side (all as long); random: n runs, each axis uniform in its box
** (only "uniform" axes), drawn from seed (default 0) by run and axis, so
** run i is the same however the sweep is computed. logspace is NumPy's:
** 10^a .. 10^b. The runs' work is bounded: n_runs <= max_sweep_runs and
** n_runs x (max_steps + n_points) <= max_sweep_work; a base without
** max_steps gets the largest that fits (at most lim->max_steps, at least
** SPEC_SWEEP_MIN_STEPS). async: become a job even when small. */
typedef struct spec_sweep {
    sim_spec base; /* validated; its max_steps is the per-run limit */
    spec_sweep_mode mode;
    int n_axes;
    spec_sweep_axis axes[SPEC_SWEEP_MAX_AXES];
    size_t n_runs;
    unsigned long long seed;
    int async; /* 1: asked to run as a job */
} spec_sweep;

/* Validate root as a sweep. Errors name the field ("base.t_span",
** "vary.params.k1", "vary.y0.theta[2]", "n"); a sweep past the work
** limits is refused naming "vary" or "base.max_steps" and the limit.
** spec_sweep_free it, also on error. */
spec_status spec_parse_sweep(const json_t *root, const spec_limits *lim, spec_sweep *out,
                             spec_errors *err);
void spec_sweep_free(spec_sweep *s);

/* The value of axis a in run i (< n_runs). */
double spec_sweep_value(const spec_sweep *s, size_t i, int a);

/* Run i's simulation spec: the base with the axes' values. *out borrows
** the base's t_eval: do not sim_spec_free it. */
void spec_sweep_run(const spec_sweep *s, size_t i, sim_spec *out);

/* ---- experiments: model references, aliases, tags, filters, comparisons ---- */

#define SPEC_REF_MAX     (2 * SPEC_NAME_MAX + 1) /* "name@alias" */
#define SPEC_TAGS_MAX    16                      /* tags on one row */
#define SPEC_TAG_MAX     32                      /* characters of one tag */
#define SPEC_COMPARE_MAX 8                       /* models in one comparison */
#define SPEC_TIME_MAX    32                      /* "2026-12-16T04:00:00.000Z" */

/* A model reference where a model id goes: "mdl_..." (an id), "name",
** "name@3" (a version) or "name@alias"; name and alias as
** spec_parse_model_name says. ref needs SPEC_REF_MAX + 1 bytes. Errors
** name field. */
spec_status spec_parse_model_ref(const char *field, const char *value, char *ref, spec_errors *err);

/* The {alias} of /v1/models/{name}/aliases/{alias}: a model name's
** characters, not all digits (those are versions). alias needs
** SPEC_NAME_MAX + 1 bytes. */
spec_status spec_parse_alias(const char *value, char *alias, spec_errors *err);

/* PATCH bodies: {"tags": [...], "notes": "..." | null}; each key optional
** (absent: unchanged), nothing else. tags: at most SPEC_TAGS_MAX distinct
** strings of 1 to SPEC_TAG_MAX of A-Z a-z 0-9 . _ - : = / (kept in the
** order given); notes at most SPEC_NOTES_MAX bytes, null clears them. */
typedef struct spec_meta {
    char *tags;    /* owned: the tags as a JSON array text, NULL when absent */
    int set_notes; /* "notes" was given */
    char *notes;   /* owned, NULL for null */
} spec_meta;
spec_status spec_parse_meta(const json_t *root, spec_meta *out, spec_errors *err);
void spec_meta_free(spec_meta *m);

/* Which filters a list takes (spec_parse_filter's allowed). */
enum {
    SPEC_FILTER_NAME = 1,      /* ?name_prefix= (simulations, models, datasets) */
    SPEC_FILTER_STATE = 2,     /* ?status= a job state (models, fits) */
    SPEC_FILTER_SIM_STATUS = 4 /* ?status= a solver status (simulations) */
};

/* The filters of a list: ?tag= (repeatable: every one must be carried),
** ?status=, ?name_prefix=, ?created_after= and ?created_before= (RFC 3339;
** exclusive). */
typedef struct spec_filter {
    char *tags;                        /* owned: JSON array text, NULL when none */
    char created_after[SPEC_TIME_MAX]; /* store_now's format, "" when absent */
    char created_before[SPEC_TIME_MAX];
    char name_prefix[SPEC_NAME_MAX + 1]; /* "" when absent */
    const char *status;                  /* static, NULL when absent */
    int status_code;                     /* SPEC_FILTER_SIM_STATUS: the ode_status, else -1 */
} spec_filter;

/* The query values (NULL when absent; tags[n_tags] the ?tag= values) into
** *out (spec_filter_free it, also on error). A filter the list does not
** take (not in allowed) is a 422 naming it. */
spec_status spec_parse_filter(const char *const *tags, int n_tags, const char *status,
                              const char *name_prefix, const char *after, const char *before,
                              int allowed, spec_filter *out, spec_errors *err);
void spec_filter_free(spec_filter *f);

/* A bulk delete (DELETE on a list) takes the list's filters and needs at
** least one of them: SPEC_INVALID naming the body ("") when f keeps
** everything. */
spec_status spec_check_bulk_filter(const spec_filter *f, spec_errors *err);

/* An RFC 3339 time ("2026-12-16T04:00:00Z", fractions and offsets too, or
** a date alone) as UTC with milliseconds into out[SPEC_TIME_MAX]. */
spec_status spec_parse_time(const char *field, const char *value, char *out, spec_errors *err);

/* POST /v1/comparisons: {"models": [ref, ...], "against": "reference" |
** "sim_..." | "ds_...", "n_points": N}: 1 to SPEC_COMPARE_MAX distinct
** model references; against defaults to "reference" (the first model's
** training simulation); n_points (2 .. max_points, default 1001) is the
** common grid unless against is a dataset (then its times). */
typedef struct spec_comparison {
    int n;
    char models[SPEC_COMPARE_MAX][SPEC_REF_MAX + 1];
    char against[SPEC_ID_MAX + 1];
    size_t n_points;
} spec_comparison;
spec_status spec_parse_comparison(const json_t *root, const spec_limits *lim, spec_comparison *out,
                                  spec_errors *err);

#endif
