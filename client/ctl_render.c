/*
** ctl_render.c: tables, CSV, problems, progress (see ctl_render.h).
*/
#include "ctl_render.h"

#include <stdlib.h>
#include <string.h>

#define CTL_CELL 64 /* room for one formatted cell */

static const char *const ctl_components[] = {"x", "theta", "v", "omega"};

/* ---- tables ------------------------------------------------------------- */

int ctl_table_init(ctl_table *t, int ncol, const char *const *headers)
{
    memset(t, 0, sizeof *t);
    if (ncol < 1 || ncol > 32) return -1; /* 32: the widths ctl_table_print keeps */
    t->ncol = ncol;
    if (ctl_table_row(t, headers) == 0) return 0;
    ctl_table_free(t); /* callers only free tables that were made */
    return -1;
}

int ctl_table_row(ctl_table *t, const char *const *cells)
{
    if (t->nrow == t->cap) {
        int cap = t->cap ? 2 * t->cap : 16;
        char **p = realloc(t->cell, (size_t)cap * (size_t)t->ncol * sizeof *p);
        if (!p) return -1;
        t->cell = p;
        t->cap = cap;
    }
    char **row = t->cell + (size_t)t->nrow * (size_t)t->ncol;
    for (int j = 0; j < t->ncol; j++) {
        row[j] = strdup(cells[j] ? cells[j] : "-");
        if (!row[j]) {
            while (j--) free(row[j]);
            return -1;
        }
    }
    t->nrow++;
    return 0;
}

void ctl_table_print(const ctl_table *t, FILE *out)
{
    size_t width[32] = {0};
    int ncol = t->ncol < 32 ? t->ncol : 32;
    for (int i = 0; i < t->nrow; i++)
        for (int j = 0; j < ncol; j++) {
            size_t n = strlen(t->cell[(size_t)i * (size_t)t->ncol + (size_t)j]);
            if (n > width[j]) width[j] = n;
        }
    for (int i = 0; i < t->nrow; i++) {
        for (int j = 0; j < ncol; j++) {
            const char *s = t->cell[(size_t)i * (size_t)t->ncol + (size_t)j];
            /* no padding after the last column: no trailing blanks in pipes */
            if (j + 1 < ncol)
                fprintf(out, "%-*s  ", (int)width[j], s);
            else
                fputs(s, out);
        }
        fputc('\n', out);
    }
}

void ctl_table_free(ctl_table *t)
{
    for (size_t i = 0; i < (size_t)t->nrow * (size_t)t->ncol; i++) free(t->cell[i]);
    free(t->cell);
    memset(t, 0, sizeof *t);
}

const char *ctl_render_value(const json_t *v, char *buf, size_t len)
{
    if (json_is_integer(v))
        snprintf(buf, len, "%lld", (long long)json_integer_value(v));
    else if (json_is_number(v))
        snprintf(buf, len, "%.6g", json_number_value(v));
    else if (json_is_string(v))
        snprintf(buf, len, "%s", json_string_value(v));
    else if (json_is_true(v))
        snprintf(buf, len, "true");
    else if (json_is_false(v))
        snprintf(buf, len, "false");
    else
        snprintf(buf, len, "-");
    return buf;
}

/* ---- errors and raw bodies --------------------------------------------- */

/* How much of detail to print: the daemon's detail for an invalid request
** is "3 invalid fields: FIRST MESSAGE" and the field lines below list every
** message, so the first would show twice; a detail that is one field's
** message is left out whole. */
static int ctl_render_detail_len(const char *detail, const json_t *errors)
{
    size_t n = strlen(detail), i;
    json_t *e;
    json_array_foreach(errors, i, e) {
        const char *msg = json_string_value(json_object_get(e, "message"));
        size_t m = msg ? strlen(msg) : 0;
        if (!m) continue;
        if (m == n && !strcmp(detail, msg)) return 0;
        if (m + 2 <= n && !strcmp(detail + n - m, msg) && !strncmp(detail + n - m - 2, ": ", 2))
            return (int)(n - m - 2);
    }
    return (int)n;
}

void ctl_render_problem(FILE *out, long status, const char *body, size_t len)
{
    json_t *doc = json_loadb(body, len, 0, NULL);
    const char *title = json_string_value(json_object_get(doc, "title"));
    const char *detail = json_string_value(json_object_get(doc, "detail"));
    if (!detail) detail = json_string_value(json_object_get(doc, "error")); /* OIP's shape */
    if (!doc && len) {
        /* not JSON (a proxy's HTML page, say): its first line says enough */
        fprintf(out, "pendulumctl: HTTP %ld: %.*s\n", status, (int)strcspn(body, "\r\n"), body);
    } else {
        int shown = detail ? ctl_render_detail_len(detail, json_object_get(doc, "errors")) : 0;
        fprintf(out, "pendulumctl: %s (%ld)%s%.*s\n", title ? title : "error", status,
                shown ? ": " : "", shown, shown ? detail : "");
    }
    size_t i;
    json_t *e;
    json_array_foreach(json_object_get(doc, "errors"), i, e) {
        const char *field = json_string_value(json_object_get(e, "field"));
        const char *msg = json_string_value(json_object_get(e, "message"));
        size_t n = field ? strlen(field) : 0;
        /* some messages repeat their field as "name: ..."; say it once */
        if (msg && n && !strncmp(msg, field, n) && !strncmp(msg + n, ": ", 2)) msg += n + 2;
        fprintf(out, "  %s: %s\n", n ? field : "(body)", msg ? msg : "?");
    }
    if (json_is_true(json_object_get(doc, "errors_truncated"))) fputs("  ...\n", out);
    json_decref(doc);
}

void ctl_render_raw(FILE *out, const char *body, size_t len)
{
    fwrite(body, 1, len, out);
    if (len && body[len - 1] != '\n' && !memchr(body, '\0', len)) fputc('\n', out);
}

/* ---- one simulation, one model ------------------------------------------ */

static void ctl_kv(FILE *out, const char *key, const char *val)
{
    fprintf(out, "%-13s %s\n", key, val);
}

static const char *ctl_get(const json_t *o, const char *key, char *buf)
{
    return ctl_render_value(json_object_get(o, key), buf, CTL_CELL);
}

/* y0 in either form, as "x=.. theta=.. v=.. omega=..". */
static void ctl_render_y0(const json_t *y0, char *buf, size_t len)
{
    size_t o = 0;
    buf[0] = '\0';
    for (int i = 0; i < 4 && o < len; i++) {
        char v[CTL_CELL];
        const json_t *e = json_is_array(y0) ? json_array_get(y0, (size_t)i)
                                            : json_object_get(y0, ctl_components[i]);
        o += (size_t)snprintf(buf + o, len - o, "%s%s=%s", i ? " " : "", ctl_components[i],
                              ctl_render_value(e, v, sizeof v));
    }
}

void ctl_render_sim(FILE *out, const json_t *sim)
{
    char a[CTL_CELL], b[CTL_CELL], c[CTL_CELL], line[4 * CTL_CELL];
    const json_t *spec = json_object_get(sim, "spec"), *span = json_object_get(spec, "t_span");
    const json_t *stats = json_object_get(sim, "stats"), *energy = json_object_get(sim, "energy");
    ctl_kv(out, "id", ctl_get(sim, "id", a));
    ctl_kv(out, "created", ctl_get(sim, "created_at", a));
    ctl_kv(out, "status", ctl_get(sim, "status", a));
    ctl_kv(out, "points", ctl_get(sim, "n_points", a));
    snprintf(line, sizeof line, "%s .. %s", ctl_render_value(json_array_get(span, 0), a, sizeof a),
             ctl_render_value(json_array_get(span, 1), b, sizeof b));
    ctl_kv(out, "t_span", line);
    ctl_render_y0(json_object_get(spec, "y0"), line, sizeof line);
    ctl_kv(out, "y0", line);
    snprintf(line, sizeof line, "%s (rtol %s)", ctl_get(spec, "method", a),
             ctl_get(spec, "rtol", b));
    ctl_kv(out, "method", line);
    snprintf(line, sizeof line, "%s accepted, %s rejected, %s evaluations",
             ctl_get(stats, "naccept", a), ctl_get(stats, "nreject", b), ctl_get(stats, "nfev", c));
    ctl_kv(out, "steps", line);
    snprintf(line, sizeof line, "%s -> %s (max relative drift %s)", ctl_get(energy, "initial", a),
             ctl_get(energy, "final", b), ctl_get(energy, "max_rel_drift", c));
    ctl_kv(out, "energy", line);
    ctl_kv(out, "seconds", ctl_get(sim, "seconds", a));
    if (json_integer_value(json_object_get(sim, "nonfinite")) > 0)
        ctl_kv(out, "nonfinite", ctl_get(sim, "nonfinite", a));
    ctl_render_sim_extras(out, sim);
}

/* The names of a JSON list joined by ", " into buf. */
static void ctl_join(const json_t *list, char *buf, size_t len)
{
    size_t i, o = 0;
    json_t *v;
    buf[0] = '\0';
    json_array_foreach(list, i, v) {
        char cell[CTL_CELL];
        int w = snprintf(buf + o, len - o, "%s%s", i ? ", " : "",
                         ctl_render_value(v, cell, sizeof cell));
        if (w < 0 || (size_t)w >= len - o) break;
        o += (size_t)w;
    }
}

void ctl_render_sim_extras(FILE *out, const json_t *sim)
{
    char a[CTL_CELL], b[CTL_CELL], line[4 * CTL_CELL];
    const json_t *names = json_object_get(json_object_get(sim, "spec"), "sensitivities");
    const json_t *events = json_object_get(sim, "events"), *ev;
    const char *name;
    if (json_array_size(names)) {
        ctl_join(names, line, sizeof line);
        ctl_kv(out, "sensitivities", line);
    }
    json_object_foreach((json_t *)events, name, ev) {
        const json_t *t = json_object_get(ev, "t");
        size_t n = json_array_size(t);
        if (n)
            snprintf(line, sizeof line, "%s: %zu, first at t=%s, last at t=%s", name, n,
                     ctl_render_value(json_array_get(t, 0), a, sizeof a),
                     ctl_render_value(json_array_get(t, n - 1), b, sizeof b));
        else
            snprintf(line, sizeof line, "%s: none", name);
        ctl_kv(out, "event", line);
    }
    if (json_object_get(sim, "stop_event"))
        ctl_kv(out, "stopped by", ctl_get(sim, "stop_event", a));
}

void ctl_render_dataset(FILE *out, const json_t *ds)
{
    char a[CTL_CELL], b[CTL_CELL], line[4 * CTL_CELL];
    const json_t *span = json_object_get(ds, "t_span"), *sigma = json_object_get(ds, "sigma");
    const json_t *missing = json_object_get(ds, "missing"), *v;
    const char *key;
    ctl_kv(out, "id", ctl_get(ds, "id", a));
    ctl_kv(out, "name", ctl_get(ds, "name", a));
    ctl_kv(out, "created", ctl_get(ds, "created_at", a));
    ctl_kv(out, "points", ctl_get(ds, "n_points", a));
    ctl_join(json_object_get(ds, "columns"), line, sizeof line);
    ctl_kv(out, "columns", line);
    if (json_is_array(span)) {
        snprintf(line, sizeof line, "%s .. %s",
                 ctl_render_value(json_array_get(span, 0), a, sizeof a),
                 ctl_render_value(json_array_get(span, 1), b, sizeof b));
        ctl_kv(out, "t_span", line);
    }
    json_object_foreach((json_t *)sigma, key, v) {
        snprintf(line, sizeof line, "%s=%s", key, ctl_render_value(v, a, sizeof a));
        ctl_kv(out, "sigma", line);
    }
    json_object_foreach((json_t *)missing, key, v) {
        if (!json_integer_value(v)) continue;
        snprintf(line, sizeof line, "%s: %s", key, ctl_render_value(v, a, sizeof a));
        ctl_kv(out, "missing", line);
    }
    if (json_is_string(json_object_get(ds, "notes"))) ctl_kv(out, "notes", ctl_get(ds, "notes", a));
}

/* "45% physics, epoch 292/650" from a model's progress. */
static void ctl_render_progress_text(const json_t *p, char *buf, size_t len)
{
    char ph[CTL_CELL], e[CTL_CELL], n[CTL_CELL];
    double f = json_number_value(json_object_get(p, "fraction"));
    snprintf(buf, len, "%3.0f%% %s, epoch %s/%s", 100.0 * f, ctl_get(p, "phase", ph),
             ctl_get(p, "epoch", e), ctl_get(p, "epochs_total", n));
}

const char *ctl_render_queue_text(const json_t *doc, char *buf, size_t len)
{
    char pos[CTL_CELL], at[CTL_CELL], in[CTL_CELL];
    const json_t *place = json_object_get(doc, "queue_position");
    if (!json_is_integer(place)) return NULL;
    ctl_render_value(place, pos, sizeof pos);
    if (json_is_string(json_object_get(doc, "estimated_start")))
        snprintf(buf, len, "position %s, estimated start %s (in %s s)", pos,
                 ctl_get(doc, "estimated_start", at), ctl_get(doc, "estimated_start_in_s", in));
    else
        snprintf(buf, len, "position %s, estimated start unknown yet", pos);
    return buf;
}

void ctl_render_model(FILE *out, const json_t *model)
{
    char a[CTL_CELL], b[CTL_CELL], c[CTL_CELL], d[CTL_CELL], line[4 * CTL_CELL];
    const json_t *p = json_object_get(model, "progress"), *job = json_object_get(model, "job");
    const json_t *loss = json_object_get(model, "losses"),
                 *metrics = json_object_get(model, "metrics");
    ctl_kv(out, "id", ctl_get(model, "id", a));
    ctl_kv(out, "name", ctl_get(model, "name", a));
    ctl_kv(out, "status", ctl_get(model, "status", a));
    ctl_kv(out, "simulation", ctl_get(model, "simulation_id", a));
    ctl_kv(out, "updated", ctl_get(model, "updated_at", a));
    ctl_render_progress_text(p, line, sizeof line);
    ctl_kv(out, "progress", line);
    if (ctl_render_queue_text(model, line, sizeof line)) ctl_kv(out, "queue", line);
    if (json_is_number(json_object_get(p, "eta_s"))) {
        snprintf(line, sizeof line, "%ss (%s epochs/s)", ctl_get(p, "eta_s", a),
                 ctl_get(p, "epochs_per_s", b));
        ctl_kv(out, "eta", line);
    }
    if (json_is_object(loss)) {
        snprintf(line, sizeof line, "%s (data %s, physics %s, ic %s)", ctl_get(loss, "loss", a),
                 ctl_get(loss, "data", b), ctl_get(loss, "physics", c), ctl_get(loss, "ic", d));
        ctl_kv(out, "loss", line);
    }
    if (json_is_object(job)) {
        snprintf(line, sizeof line, "%s %s, attempt %s", ctl_get(job, "id", a),
                 ctl_get(job, "state", b), ctl_get(job, "attempts", c));
        ctl_kv(out, "job", line);
    }
    if (json_is_string(json_object_get(model, "error")))
        ctl_kv(out, "error", ctl_get(model, "error", a));
    if (json_is_object(metrics)) {
        fputs("\nerror against the RK45 reference:\n", out);
        ctl_render_metrics(out, metrics);
    }
}

void ctl_render_metrics(FILE *out, const json_t *metrics)
{
    static const char *const kinds[] = {"mae", "rmse", "max_abs", "rel_l2"};
    static const char *const head[] = {"component", "mae", "rmse", "max_abs", "rel_l2"};
    char cells[5][CTL_CELL];
    const char *row[5];
    ctl_table t;
    if (ctl_table_init(&t, 5, head)) return;
    for (int i = 0; i < 4; i++) {
        row[0] = ctl_components[i];
        for (int k = 0; k < 4; k++)
            row[k + 1] = ctl_render_value(
                json_object_get(json_object_get(metrics, ctl_components[i]), kinds[k]),
                cells[k + 1], CTL_CELL);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

/* ---- lists --------------------------------------------------------------- */

void ctl_render_sim_list(FILE *out, const json_t *items)
{
    static const char *const head[] = {"ID",    "CREATED", "STATUS", "POINTS",
                                       "T_END", "METHOD",  "Y0",     "DRIFT"};
    char c[8][4 * CTL_CELL];
    const char *row[8];
    size_t i;
    json_t *s;
    ctl_table t;
    if (ctl_table_init(&t, 8, head)) return;
    json_array_foreach(items, i, s) {
        const json_t *spec = json_object_get(s, "spec");
        row[0] = ctl_get(s, "id", c[0]);
        row[1] = ctl_get(s, "created_at", c[1]);
        row[2] = ctl_get(s, "status", c[2]);
        row[3] = ctl_get(s, "n_points", c[3]);
        row[4] =
            ctl_render_value(json_array_get(json_object_get(spec, "t_span"), 1), c[4], CTL_CELL);
        row[5] = ctl_get(spec, "method", c[5]);
        ctl_render_y0(json_object_get(spec, "y0"), c[6], sizeof c[6]);
        row[6] = c[6];
        row[7] = ctl_get(json_object_get(s, "energy"), "max_rel_drift", c[7]);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

void ctl_render_model_list(FILE *out, const json_t *items)
{
    static const char *const head[] = {"ID", "NAME", "STATUS", "PROGRESS", "SIMULATION", "UPDATED"};
    char c[6][4 * CTL_CELL];
    const char *row[6];
    size_t i;
    json_t *m;
    ctl_table t;
    if (ctl_table_init(&t, 6, head)) return;
    json_array_foreach(items, i, m) {
        row[0] = ctl_get(m, "id", c[0]);
        row[1] = ctl_get(m, "name", c[1]);
        row[2] = ctl_get(m, "status", c[2]);
        snprintf(
            c[3], sizeof c[3], "%.0f%%",
            100.0 * json_number_value(json_object_get(json_object_get(m, "progress"), "fraction")));
        row[3] = c[3];
        row[4] = ctl_get(m, "simulation_id", c[4]);
        row[5] = ctl_get(m, "updated_at", c[5]);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

void ctl_render_dataset_list(FILE *out, const json_t *items)
{
    static const char *const head[] = {"ID", "NAME", "CREATED", "POINTS", "COLUMNS"};
    char c[5][4 * CTL_CELL];
    const char *row[5];
    size_t i;
    json_t *d;
    ctl_table t;
    if (ctl_table_init(&t, 5, head)) return;
    json_array_foreach(items, i, d) {
        row[0] = ctl_get(d, "id", c[0]);
        row[1] = ctl_get(d, "name", c[1]);
        row[2] = ctl_get(d, "created_at", c[2]);
        row[3] = ctl_get(d, "n_points", c[3]);
        ctl_join(json_object_get(d, "columns"), c[4], sizeof c[4]);
        row[4] = c[4];
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
}

/* ---- columns --------------------------------------------------------------- */

/* One number for CSV: full precision (%.17g round-trips a double), and
** "nan" where the server wrote null for a non-finite value. */
static void ctl_csv_number(FILE *out, const json_t *v)
{
    if (json_is_number(v))
        fprintf(out, "%.17g", json_number_value(v));
    else if (json_is_boolean(v)) /* predict's extrapolated flags */
        fputs(json_is_true(v) ? "true" : "false", out);
    else
        fputs("nan", out);
}

static void ctl_render_csv(FILE *out, int ncol, const char *const *names, const json_t *const *cols,
                           size_t n)
{
    for (int j = 0; j < ncol; j++) fprintf(out, "%s%s", j ? "," : "", names[j]);
    fputc('\n', out);
    for (size_t i = 0; i < n; i++) {
        for (int j = 0; j < ncol; j++) {
            if (j) fputc(',', out);
            ctl_csv_number(out, json_array_get(cols[j], i));
        }
        fputc('\n', out);
    }
}

int ctl_render_columns(FILE *out, int csv, int ncol, const char *const *names,
                       const json_t *const *cols)
{
    size_t n = json_array_size(cols[0]);
    for (int j = 0; j < ncol; j++)
        if (!json_is_array(cols[j]) || json_array_size(cols[j]) != n) return -1;
    if (csv) {
        ctl_render_csv(out, ncol, names, cols, n);
        return 0;
    }
    char cells[16][CTL_CELL];
    const char *row[16];
    ctl_table t;
    if (ncol > 16 || ctl_table_init(&t, ncol, names)) return -1;
    for (size_t i = 0; i < n; i++) {
        for (int j = 0; j < ncol; j++)
            row[j] = ctl_render_value(json_array_get(cols[j], i), cells[j], CTL_CELL);
        if (ctl_table_row(&t, row)) break;
    }
    ctl_table_print(&t, out);
    ctl_table_free(&t);
    return 0;
}

/* ---- progress ---------------------------------------------------------------- */

void ctl_render_progress_bar(FILE *out, const json_t *model, int width)
{
    char bar[128], text[4 * CTL_CELL], eta[CTL_CELL];
    const json_t *p = json_object_get(model, "progress");
    double f = json_number_value(json_object_get(p, "fraction"));
    if (width > (int)sizeof bar - 1) width = (int)sizeof bar - 1;
    int full = (int)(f * width + 0.5);
    if (full < 0) full = 0;
    if (full > width) full = width;
    memset(bar, '#', (size_t)full);
    memset(bar + full, '-', (size_t)(width - full));
    bar[width] = '\0';
    ctl_render_progress_text(p, text, sizeof text);
    eta[0] = '\0';
    if (json_is_number(json_object_get(p, "eta_s")))
        snprintf(eta, sizeof eta, ", eta %.0fs", json_number_value(json_object_get(p, "eta_s")));
    /* ESC [ K (erase to end of line) wipes what a longer previous line left */
    const char *status = json_string_value(json_object_get(model, "status"));
    fprintf(out, "\r[%s] %s%s %s\033[K", bar, text, eta, status ? status : "");
    fflush(out);
}

void ctl_render_progress_line(FILE *out, const json_t *model)
{
    char a[CTL_CELL], b[CTL_CELL], c[CTL_CELL], d[CTL_CELL], e[CTL_CELL], f[CTL_CELL];
    const json_t *p = json_object_get(model, "progress");
    fprintf(out, "model=%s status=%s phase=%s epoch=%s epochs_total=%s fraction=%.3f eta_s=%s\n",
            ctl_get(model, "id", a), ctl_get(model, "status", b), ctl_get(p, "phase", c),
            ctl_get(p, "epoch", d), ctl_get(p, "epochs_total", e),
            json_number_value(json_object_get(p, "fraction")), ctl_get(p, "eta_s", f));
    fflush(out);
}
