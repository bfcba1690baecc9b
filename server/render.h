/*
** render.h: core results into JSON documents and CSV text.
**
** Trajectories are columnar (one array per state component, as NumPy and
** pandas users expect). A non-finite number cannot be written in JSON, so
** it becomes null and is counted in the document's "nonfinite" field:
** never silently dropped. The documents are written out by jtext.h, whose
** reals are the shortest text that reads back to the same float64.
*/
#ifndef RENDER_H
#define RENDER_H

#include <jansson.h>
#include <stdio.h>

#include "pinn.h"
#include "sim.h"

/* Flags for json_dumps and friends used for every document we emit. */
#define RENDER_JSON_FLAGS (JSON_COMPACT | JSON_REAL_PRECISION(17))

/* A real, or null (and ++*nonfinite) when v is NaN or infinite. */
json_t *render_real(double v, size_t *nonfinite);

/* Array of n reals (nulls for non-finite values). */
json_t *render_array(const double *v, size_t n, size_t *nonfinite);

/* The spec as it was understood, with every default filled in. */
json_t *render_sim_spec(const sim_spec *s);

/* The simulation result: status, t, y (columns), energy, events (when the
** spec has any), stats, spec, and nonfinite; with sensitivities also
** "sensitivities" ({"k1": {columns}, ...}, in the spec's order) and
** "sensitivity_stats" ({status, nfev, naccept, nreject} of their run).
** with_arrays = 0 leaves out t, y, energy.values, the events and both
** sensitivity fields (a summary).
** Returns a new reference or NULL when memory ran out. */
json_t *render_sim_result(const sim_spec *s, const sim_result *r, int with_arrays);

/* The spec's events as a client writes them: [{"name", "variable", "value",
** "direction", "terminal": false | N}] (spec order). */
json_t *render_sim_events_spec(const sim_spec *s);

/* {"NAME": {"t": [...], "y": {"x": [...], "theta": [...], "v": [...],
** "omega": [...]}}, ...}: each event's occurrences in time order. The
** full result document holds it as "events" (with "t_end" and
** "stop_event", the event's name, after a terminal stop); a summary does
** not. */
json_t *render_sim_events(const sim_spec *s, const sim_result *r, size_t *nonfinite);

/* The events of r in one long CSV table, every event's occurrences merged
** in time order (ties in spec order): header "event,t,x,theta,v,omega",
** no comments, empty cells for non-finite values (pandas.read_csv reads it
** as is). Returns 0, or -1 on a write error. */
int render_sim_events_csv(const sim_spec *s, const sim_result *r, FILE *out);

/* CSV with header "t,x,theta,v,omega,energy" and, with sensitivities, one
** column per quantity Q and component after it, named as
** render_sens_column_name says; non-finite values are empty cells.
** Returns 0, or -1 on a write error. */
int render_sim_csv(const sim_result *r, FILE *out);

/* The spec's sensitivities as a list of names (["k1", "y0.theta"]). */
json_t *render_sim_sens_names(const sim_spec *s);

/* The name of sensitivity column i (0 .. 4 n_sens - 1: quantity i / 4,
** component i % 4) into buf: "dx/dk1", "dtheta/dk1", ..., "domega/dy0.theta".
** 0, or -1 when i is out of range or buf too small. */
int render_sens_column_name(const sim_result *r, size_t i, char *buf, size_t size);

/* Columns {"x": [...], "theta": [...], "v": [...], "omega": [...]} of a
** trajectory y (4 columns of n: y[c * n + k]). */
json_t *render_columns(const double *y, size_t n, size_t *nonfinite);

/* One CSV cell and the separator after it (",", "\n" or ""): the shortest
** text that reads back to v, as the JSON replies print it (dtoa.h), or
** nothing when v is not finite (a missing value). Returns 0 or -1 on a
** write error. */
int render_csv_cell(FILE *out, double v, const char *sep);

/* CSV "t,x,theta,v,omega" (plus ",energy" when energy is not NULL). */
int render_trajectory_csv(const double *t, const double *y, const double *energy, size_t n,
                          FILE *out);

/* {"x": {"mae", "rmse", "max_abs", "rel_l2"}, "theta": {...}, ...} */
json_t *render_pinn_metrics(const pinn_metrics *m);

/* {"pretrain": {"epochs", "seconds", "epochs_per_s"}, "physics": ..., "lbfgs":
** {"iterations", ...}, "total_seconds"} */
json_t *render_pinn_timing(const pinn_report *r);

/* {"t": [...], "y": {columns}, "nonfinite": N} for n times. */
json_t *render_trajectory(const double *t, const double *y, size_t n);

/* The prediction reply {"model_id", "n_points", "t", "y": {columns},
** "nonfinite"} written straight to text, without building a json_t per
** number (the hot path of small predictions): byte for byte what
** jtext_dumps writes for that document. model_id must need no
** JSON escaping (ids do not). Returns a malloc'd NUL-terminated string
** (*len bytes) or NULL when memory ran out; *nonfinite counts nulls. */
char *render_prediction_text(const char *model_id, const double *t, const double *y, size_t n,
                             size_t *len, size_t *nonfinite);

/* What a prediction reply says beside its columns: the span the model
** answers for (trained, or with partial the finished windows'), and with
** extrapolated (NULL: not asked) a flag per point outside it. */
typedef struct render_prediction_extra {
    double span[2];
    int partial;
    const unsigned char *extrapolated; /* n flags or NULL */
} render_prediction_extra;

/* render_prediction_text's document with, after "nonfinite", "span": [a,
** b], "partial": bool and (when x->extrapolated) "extrapolated": [bool per
** point]; byte for byte what jtext_dumps writes for it. Same ownership. */
char *render_prediction_reply(const char *model_id, const double *t, const double *y, size_t n,
                              const render_prediction_extra *x, size_t *len, size_t *nonfinite);

/* A prediction as CSV: "t,x,theta,v,omega", plus ",extrapolated" (true or
** false per row) when extrapolated is not NULL; cells as render_csv_cell.
** Returns 0, or -1 on a write error. */
int render_prediction_csv(const double *t, const double *y, size_t n,
                          const unsigned char *extrapolated, FILE *out);

/* ---- daemon requests ---- */

/* {"x": v[0], "theta": v[1], "v": v[2], "omega": v[3]} (nulls counted). */
json_t *render_components(const double *v, size_t *nonfinite);

/* The normalisation of each window of a model: a list of {t_start, t_end,
** mu_t, s_t, mu_y, s_y}. */
json_t *render_model_normalisation(const pinn_model *m);

#endif
