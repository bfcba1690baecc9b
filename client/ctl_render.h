/*
** ctl_render.h: what pendulumctl prints: tables for people, CSV for
** trajectories, problem documents as readable errors, progress.
**
** Everything here takes the server's JSON documents as they come and
** never fails on a missing member: an older or newer server still gets a
** readable (if emptier) table, and --json is there for the exact document.
*/
#ifndef CTL_RENDER_H
#define CTL_RENDER_H

#include <stddef.h>
#include <stdio.h>

#include <jansson.h>

/* A column-aligned table. Cells are copied; free with ctl_table_free. */
typedef struct {
    int ncol, nrow, cap;
    char **cell; /* nrow rows of ncol strings, row 0 being the header */
} ctl_table;

/* Start a table with ncol headers. Returns 0, or -1 when out of memory. */
int ctl_table_init(ctl_table *t, int ncol, const char *const *headers);
/* Add a row of ncol cells (NULL cells print as "-"). Returns 0 or -1. */
int ctl_table_row(ctl_table *t, const char *const *cells);
void ctl_table_print(const ctl_table *t, FILE *out);
void ctl_table_free(ctl_table *t);

/* v as short text for a cell: numbers with 6 significant digits, strings
** as they are, null/absent as "-". Writes into buf (len bytes), returns it. */
const char *ctl_render_value(const json_t *v, char *buf, size_t len);

/* An error response as the user should read it, on out:
**   pendulumctl: TITLE (STATUS): DETAIL
**     FIELD: MESSAGE          (one line per entry of the problem's errors)
** body is the raw response (problem+json, other JSON, or text). */
void ctl_render_problem(FILE *out, long status, const char *body, size_t len);

/* Write body (len bytes) to out as it is, adding a final newline when the
** body is text without one. */
void ctl_render_raw(FILE *out, const char *body, size_t len);

/* One stored simulation, as "key  value" lines (ctl_render_sim_extras
** included). */
void ctl_render_sim(FILE *out, const json_t *sim);

/* What a simulation has beyond the trajectory, when present: the names of
** its sensitivities, and per event "NAME: COUNT, first at t=.., last at
** t=.." (plus the event that stopped the run). */
void ctl_render_sim_extras(FILE *out, const json_t *sim);

/* One dataset (id, name, points, columns, span, sigma, missing samples). */
void ctl_render_dataset(FILE *out, const json_t *ds);
void ctl_render_dataset_list(FILE *out, const json_t *items);

/* A queued job's place (doc: a model, fit or sweep document, or an entry
** of GET /v1/jobs) as "position 2, estimated start TIME (in S s)" into buf
** (len bytes): buf, or NULL when doc carries no place (not queued). */
const char *ctl_render_queue_text(const json_t *doc, char *buf, size_t len);

/* One model: status, progress, losses, queue place, metrics, error. */
void ctl_render_model(FILE *out, const json_t *model);

/* A metrics object {x: {mae, rmse, max_abs, rel_l2}, theta: ...} (the train
** report's shape) as a table with one row per state component. */
void ctl_render_metrics(FILE *out, const json_t *metrics);

/* Lists (the "items" of a page, concatenated). */
void ctl_render_sim_list(FILE *out, const json_t *items);
void ctl_render_model_list(FILE *out, const json_t *items);

/* Parallel columns (JSON arrays of equal length) as CSV with a header row
** (csv != 0) or as a table. Returns 0, or -1 when the columns are missing
** or of different lengths. */
int ctl_render_columns(FILE *out, int csv, int ncol, const char *const *names,
                       const json_t *const *cols);

/* Progress of a model. The bar form redraws one terminal line (width
** columns for the bar) and ends with '\r'; the line form is one
** "model=... status=... epoch=..." line per call, for logs and pipes. */
void ctl_render_progress_bar(FILE *out, const json_t *model, int width);
void ctl_render_progress_line(FILE *out, const json_t *model);

#endif
