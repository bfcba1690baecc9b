/*
** spec.c: parsing and validation of request bodies (see spec.h).
**
** Each part of a spec has a small parser that checks types first, then
** ranges, and records every problem it finds rather than stopping at the
** first, so that a client fixes its request in one round trip. Cross-field
** rules (t_eval inside t_span, first_step inside the span) run last, only
** when the fields they relate parsed cleanly.
*/
#include "spec.h"

#include "fit.h"
#include "sens.h"

#include <float.h>
#include <stddef.h>
#include <stdint.h>
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void spec_limits_default(spec_limits *lim)
{
    lim->max_points = SPEC_MAX_POINTS_DEFAULT;
    lim->max_steps = SPEC_MAX_STEPS_DEFAULT;
    lim->max_sweep_runs = SPEC_MAX_SWEEP_RUNS_DEFAULT;
    lim->max_sweep_work = SPEC_MAX_SWEEP_WORK_DEFAULT;
    lim->sweep_sync_runs = SPEC_SWEEP_SYNC_RUNS_DEFAULT;
}

void spec_errors_add(spec_errors *err, const char *field, const char *fmt, ...)
{
    if (err->n >= SPEC_MAX_ERRORS) {
        err->truncated = 1;
        return;
    }
    spec_error *e = &err->e[err->n++];
    va_list ap;
    snprintf(e->field, sizeof e->field, "%s", field);
    va_start(ap, fmt);
    vsnprintf(e->message, sizeof e->message, fmt, ap);
    va_end(ap);
}

void spec_errors_format(const spec_errors *err, char *buf, size_t size)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < err->n && used < size; i++) {
        int w = snprintf(buf + used, size - used, "%s%s", i ? "; " : "", err->e[i].message);
        if (w < 0) break;
        used += (size_t)w;
    }
}

/* ---- loading ----------------------------------------------------------- */

/* Copy of buf in which bare NaN/Infinity tokens outside strings are quoted. */
static char *spec_quote_nonfinite(const char *buf, size_t len, size_t *out_len)
{
    static const char *const tokens[] = {"-Infinity", "Infinity", "NaN"};
    char *out = malloc(len + len / 3 * 2 + 3); /* each token grows by 2 bytes at most */
    size_t o = 0;
    int in_string = 0;
    if (!out) return NULL;
    for (size_t i = 0; i < len; i++) {
        char ch = buf[i];
        if (in_string) {
            out[o++] = ch;
            if (ch == '\\' && i + 1 < len)
                out[o++] = buf[++i];
            else if (ch == '"')
                in_string = 0;
            continue;
        }
        if (ch == '"') in_string = 1;
        size_t k = 0;
        for (; k < sizeof tokens / sizeof tokens[0]; k++) {
            size_t tl = strlen(tokens[k]);
            if (len - i >= tl && memcmp(buf + i, tokens[k], tl) == 0) break;
        }
        if (k == sizeof tokens / sizeof tokens[0]) {
            out[o++] = ch;
            continue;
        }
        size_t tl = strlen(tokens[k]);
        out[o++] = '"';
        memcpy(out + o, tokens[k], tl);
        o += tl;
        out[o++] = '"';
        i += tl - 1;
    }
    *out_len = o;
    return out;
}

json_t *spec_load(const char *buf, size_t len, spec_errors *err)
{
    json_error_t jerr;
    size_t qlen = 0;
    char *quoted = spec_quote_nonfinite(buf, len, &qlen);
    if (!quoted) {
        spec_errors_add(err, "", "out of memory while reading the body");
        return NULL;
    }
    json_t *root = json_loadb(quoted, qlen, JSON_REJECT_DUPLICATES, &jerr);
    free(quoted);
    if (!root)
        spec_errors_add(err, "", "malformed JSON at line %d, column %d: %s", jerr.line, jerr.column,
                        jerr.text);
    return root;
}

/* ---- typed getters ----------------------------------------------------- */

static const char *spec_nonfinite_name(const json_t *v)
{
    const char *s = json_is_string(v) ? json_string_value(v) : NULL;
    if (s && (!strcmp(s, "NaN") || !strcmp(s, "Infinity") || !strcmp(s, "-Infinity"))) return s;
    return NULL;
}

/* A finite JSON number (integer or real) into *out. */
static int spec_number(const json_t *v, const char *field, double *out, spec_errors *err)
{
    const char *nf = spec_nonfinite_name(v);
    if (nf) {
        spec_errors_add(err, field, "%s must be a finite number, got %s", field, nf);
        return -1;
    }
    if (!json_is_number(v)) {
        spec_errors_add(err, field, "%s must be a number", field);
        return -1;
    }
    *out = json_number_value(v);
    if (!isfinite(*out)) {
        spec_errors_add(err, field, "%s must be a finite number", field);
        return -1;
    }
    return 0;
}

/* A whole number in [lo, hi]; 1001 and 1001.0 alike. */
static int spec_count(const json_t *v, const char *field, long lo, long hi, long *out,
                      spec_errors *err)
{
    double d;
    if (spec_number(v, field, &d, err)) return -1;
    if (d != floor(d)) {
        spec_errors_add(err, field, "%s must be a whole number, got %g", field, d);
        return -1;
    }
    if (d < (double)lo || d > (double)hi) {
        spec_errors_add(err, field, "%s must be between %ld and %ld, got %.0f", field, lo, hi, d);
        return -1;
    }
    *out = (long)d;
    return 0;
}

/* ---- unknown fields and the names they were near ------------------------ */

/* Longest name compared; longer keys are not near anything. */
#define SPEC_NEAR_MAX 48
/* Most names one suggestion lists (more ties say nothing useful). */
#define SPEC_NEAR_LIST 3

/* Edit distance of a and b, case-insensitively, counting insertions and
** deletions only (a substitution costs 2): so "k" is 1 from "k1" and "k2"
** but 2 from "m", and a suggestion keeps what the user typed. -1 when
** either is longer than SPEC_NEAR_MAX. */
static int spec_indel_distance(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    int row[SPEC_NEAR_MAX + 1];
    if (na > SPEC_NEAR_MAX || nb > SPEC_NEAR_MAX) return -1;
    for (size_t j = 0; j <= nb; j++) row[j] = (int)j;
    for (size_t i = 1; i <= na; i++) {
        int diag = row[0];
        row[0] = (int)i;
        for (size_t j = 1; j <= nb; j++) {
            int up = row[j];
            int same = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]);
            int best = (same ? diag : diag + 2);
            if (up + 1 < best) best = up + 1;
            if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[nb];
}

void spec_near_names(const char *key, const char *const *names, size_t n, char *out, size_t size)
{
    int best = -1, count = 0;
    size_t klen = strlen(key);
    /* near: within half the key's length (at least 1) */
    int within = klen / 2 > 1 ? (int)(klen / 2) : 1;
    out[0] = '\0';
    for (size_t i = 0; i < n; i++) {
        int d = spec_indel_distance(key, names[i]);
        if (d < 0 || d > within) continue;
        if (best < 0 || d < best) best = d, count = 0;
        if (d == best) count++;
    }
    if (best < 0 || count > SPEC_NEAR_LIST) return;
    for (size_t i = 0, k = 0; i < n; i++) {
        if (spec_indel_distance(key, names[i]) != best) continue;
        size_t used = strlen(out);
        snprintf(out + used, size - used, "%s%s", k ? (k + 1 == (size_t)count ? " or " : ", ") : "",
                 names[i]);
        k++;
    }
}

/* "unknown field F" for key of field F, naming the names near it. */
static void spec_unknown_field(spec_errors *err, const char *field, const char *key,
                               const char *const *names, size_t n)
{
    char near[SPEC_MESSAGE_MAX / 2];
    spec_near_names(key, names, n, near, sizeof near);
    if (near[0])
        spec_errors_add(err, field, "unknown field %s (did you mean %s?)", field, near);
    else
        spec_errors_add(err, field, "unknown field %s", field);
}

/* Report keys of obj that are not in allowed[] (NULL-terminated). */
static int spec_known_keys(const json_t *obj, const char *prefix, const char *const *allowed,
                           spec_errors *err)
{
    const char *key;
    json_t *val;
    int bad = 0;
    size_t n = 0;
    while (allowed[n]) n++;
    json_object_foreach((json_t *)obj, key, val) {
        int ok = 0;
        for (const char *const *a = allowed; *a && !ok; a++) ok = !strcmp(key, *a);
        if (ok) continue;
        char field[SPEC_FIELD_MAX];
        snprintf(field, sizeof field, "%s%s%s", prefix, *prefix ? "." : "", key);
        spec_unknown_field(err, field, key, allowed, n);
        bad = 1;
    }
    return bad ? -1 : 0;
}

/* An unknown key of a pinn_config_field table (of section, NULL: any). */
static void spec_unknown_config_field(spec_errors *err, const char *field, const char *key,
                                      const pinn_config_field *fields, size_t nf,
                                      const char *section)
{
    const char *names[128];
    size_t n = 0;
    for (size_t i = 0; i < nf && n < sizeof names / sizeof names[0]; i++)
        if (!section || !strcmp(fields[i].section, section)) names[n++] = fields[i].name;
    spec_unknown_field(err, field, key, names, n);
}

/* An array of finite numbers into out[len] (len fixed when want > 0). */
static int spec_number_array(const json_t *v, const char *field, size_t want, size_t max,
                             double *out, spec_errors *err)
{
    char item[SPEC_FIELD_MAX];
    size_t n = json_array_size(v);
    if (!json_is_array(v) || (want && n != want)) {
        if (want)
            spec_errors_add(err, field, "%s must be an array of %zu numbers", field, want);
        else
            spec_errors_add(err, field, "%s must be an array of numbers", field);
        return -1;
    }
    if (n == 0 || n > max) {
        spec_errors_add(err, field, "%s must have between 1 and %zu values, got %zu", field, max,
                        n);
        return -1;
    }
    int bad = 0;
    for (size_t i = 0; i < n; i++) {
        snprintf(item, sizeof item, "%s[%zu]", field, i);
        if (spec_number(json_array_get(v, i), item, &out[i], err)) bad = 1;
    }
    return bad ? -1 : 0;
}

/* ---- parts of a simulation spec --------------------------------------- */

static int spec_parse_params(const json_t *v, pendulum_params *p, spec_errors *err)
{
    static const char *const keys[] = {"M",   "m",       "l",  "k1",    "k2", "g",
                                       "c_x", "c_theta", "F0", "Omega", NULL};
    char field[SPEC_FIELD_MAX];
    const char *why = NULL;
    if (!json_is_object(v)) {
        spec_errors_add(err, "params", "params must be an object");
        return -1;
    }
    int bad = spec_known_keys(v, "params", keys, err);
    for (int i = 0; i < 10; i++) {
        const json_t *x = json_object_get(v, pendulum_param_names[i]);
        snprintf(field, sizeof field, "params.%s", pendulum_param_names[i]);
        if (x && spec_number(x, field, pendulum_param_ref(p, i), err)) bad = 1;
    }
    /* Every value out of its range, not only the first: each rule is about
    ** one parameter, so a refused value is set back to its (valid) default
    ** and the check runs again, at most once per parameter. */
    pendulum_params standard;
    pendulum_params_default(&standard);
    const char *name;
    for (int k = 0; k < 10 && (name = pendulum_params_validate(p, &why)); k++) {
        int i = 0;
        while (i < 9 && strcmp(pendulum_param_names[i], name) != 0) i++;
        snprintf(field, sizeof field, "params.%s", name);
        spec_errors_add(err, field, "%s %s", field, why);
        *pendulum_param_ref(p, i) = *pendulum_param_ref(&standard, i);
        bad = 1;
    }
    return bad ? -1 : 0;
}

static int spec_parse_y0(const json_t *v, double *y0, spec_errors *err)
{
    static const char *const keys[] = {"x", "theta", "v", "omega", NULL};
    char field[SPEC_FIELD_MAX];
    if (json_is_array(v)) return spec_number_array(v, "y0", PENDULUM_DIM, PENDULUM_DIM, y0, err);
    if (!json_is_object(v)) {
        spec_errors_add(err, "y0",
                        "y0 must be an object {x, theta, v, omega} or an array of 4 numbers");
        return -1;
    }
    int bad = spec_known_keys(v, "y0", keys, err);
    for (int i = 0; i < PENDULUM_DIM; i++) {
        const json_t *x = json_object_get(v, pendulum_state_names[i]);
        snprintf(field, sizeof field, "y0.%s", pendulum_state_names[i]);
        if (!x) {
            spec_errors_add(err, field, "%s is required", field);
            bad = 1;
        } else if (spec_number(x, field, &y0[i], err)) {
            bad = 1;
        }
    }
    return bad ? -1 : 0;
}

static int spec_parse_span(const json_t *v, sim_spec *s, spec_errors *err)
{
    double span[2];
    if (spec_number_array(v, "t_span", 2, 2, span, err)) return -1;
    if (!(span[1] > span[0])) {
        spec_errors_add(err, "t_span",
                        "t_span must be increasing: t_span[1] (%g) must be greater "
                        "than t_span[0] (%g)",
                        span[1], span[0]);
        return -1;
    }
    if (!isfinite(span[1] - span[0])) { /* t1 - t0 overflows: no output time is computable */
        spec_errors_add(err, "t_span", "t_span must have a finite length, got [%g, %g]", span[0],
                        span[1]);
        return -1;
    }
    s->t0 = span[0];
    s->t1 = span[1];
    return 0;
}

static int spec_parse_t_eval(const json_t *v, const spec_limits *lim, sim_spec *s, spec_errors *err)
{
    size_t n = json_array_size(v);
    if (json_is_array(v) && n > lim->max_points) {
        spec_errors_add(err, "t_eval", "t_eval has %zu times, more than the limit of %zu", n,
                        lim->max_points);
        return -1;
    }
    s->t_eval = calloc(n ? n : 1, sizeof *s->t_eval);
    if (!s->t_eval) {
        spec_errors_add(err, "t_eval", "out of memory reading t_eval");
        return -1;
    }
    if (spec_number_array(v, "t_eval", 0, lim->max_points, s->t_eval, err)) return -1;
    for (size_t k = 1; k < n; k++) {
        if (!(s->t_eval[k] > s->t_eval[k - 1])) {
            spec_errors_add(err, "t_eval",
                            "t_eval must be strictly increasing, but t_eval[%zu] "
                            "(%g) <= t_eval[%zu] (%g)",
                            k, s->t_eval[k], k - 1, s->t_eval[k - 1]);
            return -1;
        }
    }
    s->n_points = n;
    return 0;
}

static int spec_parse_times(const json_t *root, const spec_limits *lim, sim_spec *s,
                            spec_errors *err)
{
    const json_t *np = json_object_get(root, "n_points"), *te = json_object_get(root, "t_eval");
    long n;
    if (np && te) {
        spec_errors_add(err, "t_eval", "give either n_points or t_eval, not both");
        return -1;
    }
    if (te) return spec_parse_t_eval(te, lim, s, err);
    if (!np && s->n_points > lim->max_points) { /* the default must obey the limit too */
        spec_errors_add(err, "n_points",
                        "n_points defaults to %zu, more than the limit of %zu: "
                        "give n_points or t_eval",
                        s->n_points, lim->max_points);
        return -1;
    }
    if (!np) return 0;
    if (spec_count(np, "n_points", 1, (long)lim->max_points, &n, err)) return -1;
    s->n_points = (size_t)n;
    return 0;
}

static int spec_parse_atol(const json_t *v, double *atol, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    if (json_is_array(v)) {
        if (spec_number_array(v, "atol", PENDULUM_DIM, PENDULUM_DIM, atol, err)) return -1;
    } else {
        if (spec_number(v, "atol", &atol[0], err)) return -1;
        for (int i = 1; i < PENDULUM_DIM; i++) atol[i] = atol[0];
    }
    for (int i = 0; i < PENDULUM_DIM; i++) {
        snprintf(field, sizeof field, json_is_array(v) ? "atol[%d]" : "atol", i);
        if (atol[i] < 0.0) {
            spec_errors_add(err, field, "%s must be >= 0, got %g", field, atol[i]);
            return -1;
        }
    }
    return 0;
}

/* Optional positive number: absent leaves *out alone. */
static int spec_positive(const json_t *root, const char *key, double *out, spec_errors *err)
{
    const json_t *v = json_object_get(root, key);
    double d;
    if (!v) return 0;
    if (spec_number(v, key, &d, err)) return -1;
    if (!(d > 0.0)) {
        spec_errors_add(err, key, "%s must be greater than 0, got %g", key, d);
        return -1;
    }
    *out = d;
    return 0;
}

static int spec_parse_solver(const json_t *root, const spec_limits *lim, sim_spec *s,
                             spec_errors *err)
{
    const json_t *v;
    int bad = 0;
    if ((v = json_object_get(root, "method"))) {
        if (!json_is_string(v) || ode_method_parse(json_string_value(v), &s->method)) {
            char list[128] = "";
            for (int m = 0; m < ODE_N_METHODS; m++) {
                size_t used = strlen(list);
                snprintf(list + used, sizeof list - used, "%s\"%s\"", m ? ", " : "",
                         ode_method_name((ode_method)m));
            }
            spec_errors_add(err, "method", "method must be one of %s%s%s%s", list,
                            json_is_string(v) ? ", got \"" : "",
                            json_is_string(v) ? json_string_value(v) : "",
                            json_is_string(v) ? "\"" : "");
            bad = 1;
        }
    }
    if ((v = json_object_get(root, "rtol"))) {
        double r;
        if (spec_number(v, "rtol", &r, err)) {
            bad = 1;
        } else if (r < SPEC_RTOL_MIN || r >= 1.0) {
            spec_errors_add(err, "rtol", "rtol must be in [%.3g, 1), got %g", SPEC_RTOL_MIN, r);
            bad = 1;
        } else {
            s->rtol = r;
        }
    }
    if ((v = json_object_get(root, "atol")) && spec_parse_atol(v, s->atol, err)) bad = 1;
    if (spec_positive(root, "first_step", &s->first_step, err)) bad = 1;
    if (spec_positive(root, "max_step", &s->max_step, err)) bad = 1;
    /* The limit is also the default, so that no request's work is unbounded. */
    s->max_steps = lim->max_steps;
    if ((v = json_object_get(root, "max_steps")) &&
        spec_count(v, "max_steps", 1, lim->max_steps, &s->max_steps, err))
        bad = 1;
    return bad ? -1 : 0;
}

static int spec_parse_request_id(const json_t *root, char *request_id, spec_errors *err)
{
    const json_t *v = json_object_get(root, "request_id");
    const char *s = json_string_value(v);
    if (request_id) request_id[0] = '\0';
    if (!v) return 0;
    if (!s || !*s || strlen(s) > SPEC_REQUEST_ID_MAX) {
        spec_errors_add(err, "request_id", "request_id must be a string of 1 to %d characters",
                        SPEC_REQUEST_ID_MAX);
        return -1;
    }
    if (request_id) snprintf(request_id, SPEC_REQUEST_ID_MAX + 1, "%s", s);
    return 0;
}

/* ---- events of a simulation -------------------------------------------- */

/* The quantities an event may watch, in sim_event.quantity order. */
static const char *const spec_event_variables[] = {"x", "theta", "v", "omega", "energy", NULL};

/* 1..SIM_EVENT_NAME_MAX of [A-Za-z0-9_-]: names become column names
** ("events.NAME.count") and CSV cells, so no dots, commas or quotes. */
static int spec_event_name(const json_t *v, const char *field, char *out, spec_errors *err)
{
    const char *s = json_string_value(v);
    size_t n = s ? strlen(s) : 0;
    int ok = s && n >= 1 && n <= SIM_EVENT_NAME_MAX;
    for (size_t i = 0; ok && i < n; i++) {
        char c = s[i];
        ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
             c == '_' || c == '-';
    }
    if (!ok) {
        spec_errors_add(err, field, "%s must be 1 to %d characters of A-Z a-z 0-9 _ -", field,
                        SIM_EVENT_NAME_MAX);
        return -1;
    }
    snprintf(out, SIM_EVENT_NAME_MAX + 1, "%s", s);
    return 0;
}

static int spec_event_variable(const json_t *v, const char *field, int *out, spec_errors *err)
{
    const char *s = json_string_value(v);
    for (int q = 0; s && spec_event_variables[q]; q++) {
        if (!strcmp(s, spec_event_variables[q])) {
            *out = q;
            return 0;
        }
    }
    spec_errors_add(err, field, "%s must be one of \"x\", \"theta\", \"v\", \"omega\", \"energy\"",
                    field);
    return -1;
}

/* terminal: false (never), true (the first occurrence) or N >= 1. */
static int spec_event_terminal(const json_t *v, const char *field, long *out, spec_errors *err)
{
    if (json_is_boolean(v)) {
        *out = json_is_true(v) ? 1 : 0;
        return 0;
    }
    if (json_is_number(v)) return spec_count(v, field, 1, 1000000000L, out, err);
    spec_errors_add(err, field, "%s must be false, true or a whole number >= 1", field);
    return -1;
}

/* One {"name", "variable", "value", "direction", "terminal"} of events[i]. */
static int spec_parse_event(const json_t *v, size_t i, sim_event *e, spec_errors *err)
{
    static const char *const keys[] = {"name", "variable", "value", "direction", "terminal", NULL};
    char at[SPEC_FIELD_MAX], field[SPEC_FIELD_MAX];
    const json_t *x;
    long dir = 0;
    snprintf(at, sizeof at, "events[%zu]", i);
    memset(e, 0, sizeof *e);
    if (!json_is_object(v)) {
        spec_errors_add(err, at,
                        "%s must be an object {name, variable, value, direction, terminal}", at);
        return -1;
    }
    int bad = spec_known_keys(v, at, keys, err);
    snprintf(field, sizeof field, "events[%zu].name", i);
    if (!(x = json_object_get(v, "name")))
        spec_errors_add(err, field, "%s is required", field), bad = -1;
    else
        bad |= spec_event_name(x, field, e->name, err);
    snprintf(field, sizeof field, "events[%zu].variable", i);
    if (!(x = json_object_get(v, "variable")))
        spec_errors_add(err, field, "%s is required", field), bad = -1;
    else
        bad |= spec_event_variable(x, field, &e->quantity, err);
    snprintf(field, sizeof field, "events[%zu].value", i);
    if ((x = json_object_get(v, "value"))) bad |= spec_number(x, field, &e->value, err);
    snprintf(field, sizeof field, "events[%zu].direction", i);
    if ((x = json_object_get(v, "direction"))) bad |= spec_count(x, field, -1, 1, &dir, err);
    e->direction = (int)dir;
    snprintf(field, sizeof field, "events[%zu].terminal", i);
    if ((x = json_object_get(v, "terminal")))
        bad |= spec_event_terminal(x, field, &e->terminal, err);
    return bad ? -1 : 0;
}

/* "events": up to SIM_MAX_EVENTS events with distinct names. */
static int spec_parse_events(const json_t *v, sim_spec *s, spec_errors *err)
{
    size_t n = json_array_size(v);
    if (!json_is_array(v) || n > SIM_MAX_EVENTS) {
        spec_errors_add(err, "events", "events must be an array of at most %d events",
                        SIM_MAX_EVENTS);
        return -1;
    }
    int bad = 0;
    for (size_t i = 0; i < n; i++) {
        if (spec_parse_event(json_array_get(v, i), i, &s->events[i], err)) {
            bad = 1;
            continue;
        }
        for (size_t j = 0; j < i; j++) {
            if (strcmp(s->events[i].name, s->events[j].name) != 0) continue;
            char field[SPEC_FIELD_MAX];
            snprintf(field, sizeof field, "events[%zu].name", i);
            spec_errors_add(err, field, "%s \"%s\" is the name of events[%zu] already", field,
                            s->events[i].name, j);
            bad = 1;
        }
    }
    s->n_events = bad ? 0 : n;
    return bad ? -1 : 0;
}

/* ---- quantities: parameters and start-state components ---------------- */

int spec_quantity_list(const json_t *v, const char *key, int *q, size_t *n, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    int seen[SENS_N_QUANTITIES] = {0}, bad = 0;
    size_t len = json_array_size(v);
    *n = 0;
    if (!json_is_array(v) || len > SENS_N_QUANTITIES) {
        spec_errors_add(err, key, "%s must be an array of at most %d names", key,
                        SENS_N_QUANTITIES);
        return -1;
    }
    for (size_t i = 0; i < len; i++) {
        const char *name = json_string_value(json_array_get(v, i));
        int k = name ? sens_quantity_parse(name) : -1;
        snprintf(field, sizeof field, "%s[%zu]", key, i);
        if (k < 0) {
            spec_errors_add(err, field,
                            "%s: '%.32s' is not a parameter (M, m, l, k1, k2, g, c_x, "
                            "c_theta, F0, Omega) or a start-state component (y0.x, y0.theta, y0.v, "
                            "y0.omega)",
                            field, name ? name : "?");
            bad = 1;
        } else if (seen[k]++) {
            spec_errors_add(err, field, "%s: %s is listed twice", field, name);
            bad = 1;
        } else {
            q[(*n)++] = k;
        }
    }
    return bad ? -1 : 0;
}

/* "sensitivities": the quantities whose dy/dq the result adds. */
static int spec_parse_sensitivities(const json_t *v, sim_spec *s, spec_errors *err)
{
    if (spec_quantity_list(v, "sensitivities", s->sens, &s->n_sens, err)) {
        s->n_sens = 0;
        return -1;
    }
    return 0;
}

/* The sensitivity columns count against the output limit: n_points
** samples of the state and of each sensitivity. */
static int spec_check_sensitivity_size(const sim_spec *s, const spec_limits *lim, spec_errors *err)
{
    if (!s->n_sens || s->n_points <= lim->max_points / (1 + s->n_sens)) return 0;
    spec_errors_add(err, "sensitivities",
                    "sensitivities: %zu output times x (1 + %zu sensitivities) is more than the "
                    "limit of %zu points",
                    s->n_points, s->n_sens, lim->max_points);
    return -1;
}

/* Rules between fields, once each field is valid on its own. */
static int spec_check_consistency(sim_spec *s, spec_errors *err)
{
    if (s->t_eval && (s->t_eval[0] < s->t0 || s->t_eval[s->n_points - 1] > s->t1)) {
        spec_errors_add(err, "t_eval", "t_eval must lie within t_span [%g, %g]", s->t0, s->t1);
        return -1;
    }
    if (s->first_step > s->t1 - s->t0) {
        spec_errors_add(err, "first_step", "first_step (%g) must not exceed the span length (%g)",
                        s->first_step, s->t1 - s->t0);
        return -1;
    }
    return 0;
}

static int spec_name_chars(const char *s, size_t n, size_t max, const char *extra);

/* "name" of a simulation request: a model name's characters (they go in
** ?name_prefix= and file names), not only dots. */
static int spec_parse_sim_name(const json_t *root, char *name, spec_errors *err)
{
    const json_t *v = json_object_get(root, "name");
    const char *s = json_string_value(v);
    size_t n = s ? strlen(s) : 0;
    name[0] = '\0';
    if (!v) return 0;
    if (!s || !spec_name_chars(s, n, SPEC_NAME_MAX, "") || strspn(s, ".") == n) {
        spec_errors_add(err, "name",
                        "name must be a string of 1 to %d characters of A-Z a-z 0-9 . _ -, "
                        "not only dots",
                        SPEC_NAME_MAX);
        return -1;
    }
    memcpy(name, s, n + 1);
    return 0;
}

/* "store": true (default) or false; without storage a request_id has
** nothing to answer a retry with, so the two do not go together. */
static int spec_parse_sim_store(const json_t *root, spec_sim_request *rq, spec_errors *err)
{
    const json_t *v = json_object_get(root, "store");
    rq->store = 1;
    if (!v) return 0;
    if (!json_is_boolean(v)) {
        spec_errors_add(err, "store", "store must be true or false");
        return -1;
    }
    rq->store = json_is_true(v);
    if (!rq->store && rq->request_id[0]) {
        spec_errors_add(err, "request_id",
                        "request_id needs \"store\": true: an unstored run leaves nothing to "
                        "answer a retry with");
        return -1;
    }
    return 0;
}

/* t_eval without t_span: its first and last times are the span. */
static int spec_span_of_t_eval(sim_spec *s, spec_errors *err)
{
    if (s->n_points < 2) {
        spec_errors_add(err, "t_eval",
                        "t_eval alone must have at least 2 times (its first and last are the "
                        "span); give t_span for a single time");
        return -1;
    }
    s->t0 = s->t_eval[0];
    s->t1 = s->t_eval[s->n_points - 1];
    if (!isfinite(s->t1 - s->t0)) {
        spec_errors_add(err, "t_eval", "t_eval must span a finite length, got [%g, %g]", s->t0,
                        s->t1);
        return -1;
    }
    return 0;
}

/* The simulation spec of root, and with rq the fields of a request around
** it (name, store, request_id); request_id as spec_parse_simulation's. */
static spec_status spec_parse_sim(const json_t *root, const spec_limits *lim, sim_spec *out,
                                  char *request_id, spec_sim_request *rq, spec_errors *err)
{
    spec_limits defaults;
    if (!lim) {
        spec_limits_default(&defaults);
        lim = &defaults;
    }
    static const char *const keys[] = {
        "params",    "y0",         "t_span", "n_points",      "t_eval",
        "method",    "rtol",       "atol",   "first_step",    "max_step",
        "max_steps", "request_id", "events", "sensitivities", NULL};
    static const char *const request_keys[] = {
        "params", "y0",         "t_span",   "n_points",  "t_eval",     "method", "rtol",
        "atol",   "first_step", "max_step", "max_steps", "request_id", "events", "sensitivities",
        "name",   "store",      NULL};
    const json_t *v;
    int bad = 0, has_span = 0;
    sim_spec_default(out);
    if (rq) memset(rq, 0, sizeof *rq), rq->store = 1;
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the simulation spec must be a JSON object");
        return SPEC_INVALID;
    }
    bad |= spec_known_keys(root, "", rq ? request_keys : keys, err);
    if ((v = json_object_get(root, "params"))) bad |= spec_parse_params(v, &out->params, err);
    if ((v = json_object_get(root, "y0")))
        bad |= spec_parse_y0(v, out->y0, err);
    else
        spec_errors_add(err, "y0", "y0 is required"), bad = -1;
    if ((v = json_object_get(root, "t_span")))
        bad |= spec_parse_span(v, out, err), has_span = 1;
    else if (!json_object_get(root, "t_eval"))
        spec_errors_add(err, "t_span",
                        "t_span is required (or t_eval, whose first and last "
                        "times are then the span)"),
            bad = -1;
    int times_bad = spec_parse_times(root, lim, out, err);
    bad |= times_bad;
    if (!has_span && !times_bad && out->t_eval) bad |= spec_span_of_t_eval(out, err);
    bad |= spec_parse_solver(root, lim, out, err);
    bad |= spec_parse_request_id(root, rq ? rq->request_id : request_id, err);
    if (rq) bad |= spec_parse_sim_name(root, rq->name, err);
    if (rq) bad |= spec_parse_sim_store(root, rq, err);
    if ((v = json_object_get(root, "events"))) bad |= spec_parse_events(v, out, err);
    if ((v = json_object_get(root, "sensitivities"))) bad |= spec_parse_sensitivities(v, out, err);
    if (!bad) bad |= spec_check_consistency(out, err);
    if (!bad) bad |= spec_check_sensitivity_size(out, lim, err);
    return bad ? SPEC_INVALID : SPEC_OK;
}

spec_status spec_parse_simulation(const json_t *root, const spec_limits *lim, sim_spec *out,
                                  char *request_id, spec_errors *err)
{
    return spec_parse_sim(root, lim, out, request_id, NULL, err);
}

spec_status spec_parse_sim_request(const json_t *root, const spec_limits *lim, sim_spec *out,
                                   spec_sim_request *rq, spec_errors *err)
{
    return spec_parse_sim(root, lim, out, NULL, rq, err);
}

/* ---- training specs ---------------------------------------------------- */

/* network.* and training.* are the fields of core's table
** (pinn_config_fields): their names, types and bounds. Each value is
** checked against its bounds as it is read, so that every bad field is
** reported at once; pinn_config_validate then checks the rules between
** fields. */
static int spec_set_field(const pinn_config_field *f, const json_t *v, void *cfg, spec_errors *err)
{
    char field[SPEC_FIELD_MAX], rule[SPEC_MESSAGE_MAX];
    long n;
    double d;
    snprintf(field, sizeof field, "%s.%s", f->section, f->name);
    switch (f->kind) {
    case PINN_FIELD_BOOL:
        if (!json_is_boolean(v)) {
            spec_errors_add(err, field, "%s must be true or false", field);
            return -1;
        }
        d = json_is_true(v);
        break;
    case PINN_FIELD_REAL:
        if (spec_number(v, field, &d, err)) return -1;
        if (!pinn_config_field_ok(f, d)) {
            pinn_config_field_rule(f, rule, sizeof rule);
            spec_errors_add(err, field, "%s %s, got %g", field, rule, d);
            return -1;
        }
        break;
    default: /* the integer kinds: closed bounds */
        if (spec_count(v, field, (long)f->min, (long)f->max, &n, err)) return -1;
        d = (double)n;
        break;
    }
    pinn_field_set_at(cfg, f, d);
    return 0;
}

/* network.* or training.*: every key must be a field of that section. */
static int spec_parse_section(const json_t *root, const char *section, pinn_config *cfg,
                              spec_errors *err)
{
    const json_t *obj = json_object_get(root, section);
    const char *key;
    json_t *v;
    int bad = 0;
    if (!obj) return 0;
    if (!json_is_object(obj)) {
        spec_errors_add(err, section, "%s must be an object", section);
        return -1;
    }
    json_object_foreach((json_t *)obj, key, v) {
        const pinn_config_field *f = pinn_config_field_find(section, key);
        if (!f) {
            char field[SPEC_FIELD_MAX];
            size_t nf;
            const pinn_config_field *all = pinn_config_fields(&nf);
            snprintf(field, sizeof field, "%s.%s", section, key);
            spec_unknown_config_field(err, field, key, all, nf, section);
            bad = 1;
        } else if (spec_set_field(f, v, cfg, err)) {
            bad = 1;
        }
    }
    return bad ? -1 : 0;
}

/* Prefix the fields and messages of errors [from, n) with "simulation.". */
static void spec_errors_prefix(spec_errors *err, int from, const char *prefix)
{
    for (int i = from; i < err->n; i++) {
        spec_error *e = &err->e[i];
        char field[SPEC_FIELD_MAX], msg[SPEC_MESSAGE_MAX];
        size_t fl = strlen(e->field);
        snprintf(field, sizeof field, "%s%s%s", prefix, fl ? "." : "", e->field);
        if (fl && !strncmp(e->message, e->field, fl))
            snprintf(msg, sizeof msg, "%s.%s", prefix, e->message);
        else
            snprintf(msg, sizeof msg, "%s: %s", prefix, e->message);
        memcpy(e->field, field, sizeof field);
        memcpy(e->message, msg, sizeof msg);
    }
}

static int spec_parse_string(const json_t *root, const char *key, size_t max, char *out,
                             spec_errors *err)
{
    const json_t *v = json_object_get(root, key);
    const char *s = json_string_value(v);
    out[0] = '\0';
    if (!v) return 0;
    if (!s || !*s || strlen(s) > max) {
        spec_errors_add(err, key, "%s must be a string of 1 to %zu characters", key, max);
        return -1;
    }
    memcpy(out, s, strlen(s) + 1);
    return 0;
}

static int spec_parse_source(const json_t *root, const spec_limits *lim, int allow_id,
                             spec_training *out, spec_errors *err)
{
    const json_t *sim = json_object_get(root, "simulation");
    int has_id = json_object_get(root, "simulation_id") != NULL;
    if (has_id && !allow_id) {
        spec_errors_add(err, "simulation_id",
                        "simulation_id is only accepted by the daemon; "
                        "give the simulation spec inline as \"simulation\"");
        return -1;
    }
    if (!sim && !has_id) {
        spec_errors_add(err, "simulation",
                        allow_id ? "simulation (a spec) or simulation_id is "
                                   "required"
                                 : "simulation is required");
        return -1;
    }
    if (sim && has_id) {
        spec_errors_add(err, "simulation_id", "give either simulation or simulation_id, not both");
        return -1;
    }
    if (has_id)
        return spec_parse_string(root, "simulation_id", SPEC_ID_MAX, out->simulation_id, err);
    int from = err->n;
    out->has_simulation = 1;
    if (spec_parse_simulation(sim, lim, &out->simulation, NULL, err) == SPEC_OK) {
        if (out->simulation.n_points >= 2) return 0;
        spec_errors_add(err, "n_points", "n_points must be at least 2 to train on");
    }
    spec_errors_prefix(err, from, "simulation");
    return -1;
}

static int spec_parse_preset(const json_t *root, spec_training *out, spec_errors *err)
{
    const json_t *v = json_object_get(root, "preset");
    const char *name = v ? json_string_value(v) : SPEC_DEFAULT_PRESET;
    if (!name || pinn_config_preset(name, &out->config)) {
        char list[128] = "";
        for (const char *const *p = pinn_preset_names; *p; p++) {
            size_t used = strlen(list);
            snprintf(list + used, sizeof list - used, "%s\"%s\"", used ? ", " : "", *p);
        }
        spec_errors_add(err, "preset", "preset must be one of %s", list);
        return -1;
    }
    snprintf(out->preset, sizeof out->preset, "%s", name);
    return 0;
}

/* Each field is capped, but not their product: a job's memory grows with
** width^2 x layers x (windows + optimiser state) and with the activations
** of every data and collocation column. Refuse a spec that would need more
** than SPEC_MAX_TRAIN_BYTES rather than let one job take the daemon down. */
#define SPEC_MAX_TRAIN_BYTES (2.0 * 1024 * 1024 * 1024)

static int spec_check_training_memory(const spec_training *t, spec_errors *err)
{
    const pinn_config *c = &t->config;
    double w = c->width, layers = c->hidden_layers, n_in = 1.0 + 4.0 * c->time_features;
    double per_window = n_in * w + w + (layers - 1) * (w * w + w) + 4 * w + 4;
    /* weights of every window, and for the one in training: gradient, two
    ** AdamW moments, the L-BFGS history (2 m vectors) and a few work vectors */
    double params = per_window * (c->windows + 6.0 + 2.0 * c->lbfgs_history);
    double columns =
        (t->has_simulation ? (double)t->simulation.n_points : 0.0) + 1.0 + 2.0 * c->n_collocation;
    double activations = columns * w * (layers + 1) * 4.0;
    double bytes = 8.0 * (params + activations);
    if (bytes <= SPEC_MAX_TRAIN_BYTES) return 0;
    spec_errors_add(err, "network.width",
                    "the training would need about %.1f GiB of memory, more "
                    "than the %.0f GiB a job may use: reduce network.width, network.hidden_layers, "
                    "training.windows, training.n_collocation or training.lbfgs_history",
                    bytes / 1073741824.0, SPEC_MAX_TRAIN_BYTES / 1073741824.0);
    return -1;
}

/* "init_from": a model reference (spec_parse_model_ref), "" when absent. */
static int spec_parse_init_from(const json_t *root, char *ref, spec_errors *err)
{
    const json_t *v = json_object_get(root, "init_from");
    ref[0] = '\0';
    if (!v) return 0;
    if (!json_is_string(v)) {
        spec_errors_add(err, "init_from",
                        "init_from must be a model id, name, name@version or "
                        "name@alias");
        return -1;
    }
    return spec_parse_model_ref("init_from", json_string_value(v), ref, err) ? -1 : 0;
}

spec_status spec_parse_training(const json_t *root, const spec_limits *lim, int allow_simulation_id,
                                spec_training *out, spec_errors *err)
{
    spec_limits defaults;
    if (!lim) {
        spec_limits_default(&defaults);
        lim = &defaults;
    }
    static const char *const keys[] = {"simulation", "simulation_id", "preset",
                                       "network",    "training",      "name",
                                       "request_id", "init_from",     NULL};
    int bad = 0;
    memset(out, 0, sizeof *out);
    sim_spec_default(&out->simulation);
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the training spec must be a JSON object");
        return SPEC_INVALID;
    }
    bad |= spec_known_keys(root, "", keys, err);
    bad |= spec_parse_source(root, lim, allow_simulation_id, out, err);
    if (spec_parse_preset(root, out, err) == 0) {
        bad |= spec_parse_section(root, "network", &out->config, err);
        bad |= spec_parse_section(root, "training", &out->config, err);
    } else {
        bad = -1;
    }
    const json_t *name_v = json_object_get(root, "name");
    if (name_v && !json_is_string(name_v)) {
        spec_errors_add(err, "name", "name must be a string");
        bad = -1;
    } else if (name_v && spec_parse_model_name(json_string_value(name_v), out->name, err)) {
        bad = -1;
    }
    bad |= spec_parse_request_id(root, out->request_id, err);
    bad |= spec_parse_init_from(root, out->init_from, err);
    if (bad) return SPEC_INVALID;
    if (spec_check_training_memory(out, err)) return SPEC_INVALID;
    char why[SPEC_MESSAGE_MAX];
    const char *name = pinn_config_validate(&out->config, why, sizeof why);
    if (name) {
        const pinn_config_field *f = pinn_config_field_find(NULL, name);
        char field[SPEC_FIELD_MAX];
        snprintf(field, sizeof field, "%s.%s", f ? f->section : "training", name);
        spec_errors_add(err, field, "%s %s", field, why);
        return SPEC_INVALID;
    }
    return SPEC_OK;
}

void spec_training_free(spec_training *t) { sim_spec_free(&t->simulation); }

json_t *spec_training_to_json(const spec_training *t)
{
    json_t *doc = json_object(), *net = json_object(), *tr = json_object();
    if (!doc || !net || !tr) {
        json_decref(doc);
        json_decref(net);
        json_decref(tr);
        return NULL;
    }
    size_t nf;
    const pinn_config_field *fields = pinn_config_fields(&nf);
    for (size_t i = 0; i < nf; i++) {
        const pinn_config_field *f = &fields[i];
        double d = pinn_config_field_get(&t->config, f);
        json_t *v = f->kind == PINN_FIELD_REAL   ? json_real(d)
                    : f->kind == PINN_FIELD_BOOL ? json_boolean(d != 0)
                                                 : json_integer((json_int_t)d);
        json_object_set_new(!strcmp(f->section, "network") ? net : tr, f->name, v);
    }
    json_object_set_new(doc, "preset", json_string(t->preset));
    json_object_set_new(doc, "network", net);
    json_object_set_new(doc, "training", tr);
    if (t->simulation_id[0])
        json_object_set_new(doc, "simulation_id", json_string(t->simulation_id));
    if (t->name[0]) json_object_set_new(doc, "name", json_string(t->name));
    if (t->init_from[0]) json_object_set_new(doc, "init_from", json_string(t->init_from));
    return doc;
}

void spec_training_model_info(const spec_training *t, model_info *info)
{
    const sim_spec *s = &t->simulation;
    memset(info, 0, sizeof *info);
    info->known = MODEL_INFO_PRESET | MODEL_INFO_CASE | MODEL_INFO_TRAINING;
    snprintf(info->preset, sizeof info->preset, "%s", t->preset);
    if (!info->preset[0]) info->known &= ~(unsigned)MODEL_INFO_PRESET;
    memcpy(info->y0, s->y0, sizeof info->y0);
    info->t0 = s->t0;
    info->t1 = s->t1;
    info->n_points = s->n_points;
    info->epochs[0] = (uint64_t)t->config.pretrain_epochs;
    info->epochs[1] = (uint64_t)t->config.physics_epochs;
    info->epochs[2] = (uint64_t)t->config.lbfgs_iterations;
}

/* ---- prediction requests ---------------------------------------------- */

spec_status spec_parse_predict(const json_t *root, const spec_limits *lim, spec_predict *out,
                               spec_errors *err)
{
    spec_limits defaults;
    if (!lim) {
        spec_limits_default(&defaults);
        lim = &defaults;
    }
    static const char *const keys[] = {"t", "t_span", "n_points", "extrapolate", NULL};
    const json_t *t, *span, *np, *ex;
    memset(out, 0, sizeof *out);
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the prediction request must be a JSON object");
        return SPEC_INVALID;
    }
    if (spec_known_keys(root, "", keys, err)) return SPEC_INVALID;
    if ((ex = json_object_get(root, "extrapolate")) && !json_is_boolean(ex)) {
        spec_errors_add(err, "extrapolate", "extrapolate must be true or false");
        return SPEC_INVALID;
    }
    out->extrapolate = json_is_true(ex);
    t = json_object_get(root, "t");
    span = json_object_get(root, "t_span");
    np = json_object_get(root, "n_points");
    if (t && (span || np)) {
        spec_errors_add(err, "t", "give either t or t_span with n_points, not both");
        return SPEC_INVALID;
    }
    if (t) {
        size_t n = json_array_size(t);
        out->t = calloc(n ? n : 1, sizeof *out->t);
        if (!out->t) return spec_errors_add(err, "t", "out of memory reading t"), SPEC_INVALID;
        if (spec_number_array(t, "t", 0, lim->max_points, out->t, err)) return SPEC_INVALID;
        out->n = n;
        return SPEC_OK;
    }
    if (!span || !np) {
        spec_errors_add(err, span ? "n_points" : "t",
                        span ? "n_points is required with t_span"
                             : "t (an array of times) or t_span with n_points is required");
        return SPEC_INVALID;
    }
    sim_spec grid;
    long n;
    sim_spec_default(&grid);
    if (spec_parse_span(span, &grid, err) ||
        spec_count(np, "n_points", 1, (long)lim->max_points, &n, err))
        return SPEC_INVALID;
    grid.n_points = (size_t)n;
    out->t = malloc((size_t)n * sizeof *out->t);
    if (!out->t) return spec_errors_add(err, "t", "out of memory"), SPEC_INVALID;
    sim_spec_times(&grid, out->t);
    out->n = (size_t)n;
    return SPEC_OK;
}

void spec_predict_free(spec_predict *p)
{
    free(p->t);
    p->t = NULL;
    p->n = 0;
}

spec_status spec_check_predict_span(const double *t, size_t n, int extrapolate, double t0,
                                    double t1, int partial, const char *field, unsigned char *flags,
                                    spec_errors *err)
{
    size_t first = n;
    for (size_t i = 0; i < n; i++) {
        int out = t[i] < t0 || t[i] > t1;
        if (flags) flags[i] = (unsigned char)out;
        if (out && first == n) first = i;
    }
    if (first == n || extrapolate) return SPEC_OK;
    spec_errors_add(err, field,
                    "%s: t[%zu] = %.17g is outside %s [%.17g, %.17g]; give \"extrapolate\": "
                    "true to predict there anyway (each point is then flagged)",
                    field, first, t[first],
                    partial ? "the span of the windows finished so far"
                            : "the span the model was trained on",
                    t0, t1);
    return SPEC_INVALID;
}

/* ---- daemon requests ---- */

spec_status spec_parse_page(const char *limit, const char *cursor, int *out_limit,
                            long long *before, spec_errors *err)
{
    int bad = 0;
    char *end;
    *out_limit = SPEC_PAGE_DEFAULT;
    *before = 0;
    if (limit) {
        long n = strtol(limit, &end, 10);
        if (!*limit || *end || n < 1 || n > SPEC_PAGE_MAX) {
            spec_errors_add(err, "limit",
                            "limit must be a whole number between 1 and %d, got '%.40s'",
                            SPEC_PAGE_MAX, limit);
            bad = 1;
        } else {
            *out_limit = (int)n;
        }
    }
    if (cursor) {
        /* "c" + decimal position: opaque to clients, cheap to check here. */
        long long p = cursor[0] == 'c' && cursor[1] ? strtoll(cursor + 1, &end, 10) : -1;
        if (p <= 0 || *end) {
            spec_errors_add(err, "cursor",
                            "cursor must be a next_cursor value returned by a "
                            "previous page, got '%.40s'",
                            cursor);
            bad = 1;
        } else {
            *before = p;
        }
    }
    return bad ? SPEC_INVALID : SPEC_OK;
}

void spec_format_cursor(long long seq, char *buf, size_t size)
{
    snprintf(buf, size, "c%lld", seq);
}

spec_status spec_parse_sim_view(const char *format, const char *fields, const char *accept,
                                spec_view *out, spec_errors *err)
{
    int csv = 0, summary = 0, bad = 0;
    if (format) {
        if (!strcmp(format, "csv"))
            csv = 1;
        else if (strcmp(format, "json") != 0) {
            spec_errors_add(err, "format", "format must be \"json\" or \"csv\", got '%.40s'",
                            format);
            bad = 1;
        }
    } else if (accept && strstr(accept, "text/csv")) {
        csv = 1;
    }
    if (fields) {
        if (!strcmp(fields, "summary"))
            summary = 1;
        else if (strcmp(fields, "all") != 0) {
            spec_errors_add(err, "fields", "fields must be \"all\" or \"summary\", got '%.40s'",
                            fields);
            bad = 1;
        }
    }
    if (!bad && csv && summary) {
        spec_errors_add(err, "fields", "fields=summary has no CSV form: use format=json");
        bad = 1;
    }
    *out = csv ? SPEC_VIEW_CSV : summary ? SPEC_VIEW_SUMMARY : SPEC_VIEW_FULL;
    return bad ? SPEC_INVALID : SPEC_OK;
}

spec_status spec_parse_flag(const char *name, const char *value, int *out, spec_errors *err)
{
    *out = 0;
    if (!value) return SPEC_OK;
    if (!strcmp(value, "true") || !strcmp(value, "1"))
        *out = 1;
    else if (strcmp(value, "false") != 0 && strcmp(value, "0") != 0) {
        spec_errors_add(err, name, "%s must be true or false, got '%.40s'", name, value);
        return SPEC_INVALID;
    }
    return SPEC_OK;
}

const char *const spec_model_states[] = {"queued", "running",   "succeeded",
                                         "failed", "cancelled", NULL};

spec_status spec_parse_model_status(const char *value, const char **out, spec_errors *err)
{
    *out = NULL;
    if (!value) return SPEC_OK;
    for (const char *const *s = spec_model_states; *s; s++) {
        if (!strcmp(value, *s)) {
            *out = *s;
            return SPEC_OK;
        }
    }
    spec_errors_add(err, "status",
                    "status must be one of queued, running, succeeded, failed, "
                    "cancelled, got '%.40s'",
                    value);
    return SPEC_INVALID;
}

spec_status spec_parse_model_name(const char *value, char *name, spec_errors *err)
{
    size_t n = value ? strlen(value) : 0;
    name[0] = '\0';
    if (!value) return SPEC_OK;
    int bad = !spec_name_chars(value, n, SPEC_NAME_MAX, "") || !strncmp(value, "mdl_", 4);
    /* only dots ("." and ".."): clients normalise such a path segment away */
    bad |= n > 0 && strspn(value, ".") == n;
    if (bad) {
        spec_errors_add(err, "name",
                        "name must be 1 to %d characters of A-Z a-z 0-9 . _ -, not only dots, "
                        "and must not start with \"mdl_\"",
                        SPEC_NAME_MAX);
        return SPEC_INVALID;
    }
    memcpy(name, value, n + 1);
    return SPEC_OK;
}

/* A count of points in a query parameter named field: 2 to lim->max_points. */
static spec_status spec_parse_points(const char *field, const char *value, const spec_limits *lim,
                                     size_t *n, spec_errors *err)
{
    char *end;
    if (!value) return SPEC_OK;
    long v = strtol(value, &end, 10);
    if (!*value || *end || v < 2 || (size_t)v > lim->max_points) {
        spec_errors_add(err, field,
                        "%s must be a whole number between 2 and %zu, got "
                        "'%.40s'",
                        field, lim->max_points, value);
        return SPEC_INVALID;
    }
    *n = (size_t)v;
    return SPEC_OK;
}

spec_status spec_parse_compare(const char *value, const spec_limits *lim, size_t *n,
                               spec_errors *err)
{
    return spec_parse_points("n_points", value, lim, n, err);
}

spec_status spec_parse_history_points(const char *value, const spec_limits *lim, size_t *n,
                                      spec_errors *err)
{
    return spec_parse_points("max_points", value, lim, n, err);
}

/* The "t" input tensor: shape [N] or [N, 1], FP64, data flat or nested. */
static int spec_oip_input(const json_t *in, const spec_limits *lim, double **t, size_t *n,
                          spec_errors *err)
{
    static const char *const keys[] = {"name", "shape", "datatype", "data", "parameters", NULL};
    const json_t *shape = json_object_get(in, "shape"), *data = json_object_get(in, "data");
    const char *dt = json_string_value(json_object_get(in, "datatype"));
    double d0 = 0, d1 = 1;
    if (spec_known_keys(in, "inputs[0]", keys, err)) return -1;
    if (!dt || strcmp(dt, "FP64") != 0) {
        spec_errors_add(err, "inputs[0].datatype", "inputs[0].datatype must be \"FP64\"");
        return -1;
    }
    size_t ns = json_array_size(shape);
    if (!json_is_array(shape) || ns < 1 || ns > 2 ||
        spec_number(json_array_get(shape, 0), "inputs[0].shape[0]", &d0, err) ||
        (ns == 2 && spec_number(json_array_get(shape, 1), "inputs[0].shape[1]", &d1, err)) ||
        d0 < 1 || d0 != floor(d0) || d0 > (double)lim->max_points || d1 != 1) {
        spec_errors_add(err, "inputs[0].shape",
                        "inputs[0].shape must be [N] or [N, 1] with "
                        "1 <= N <= %zu",
                        lim->max_points);
        return -1;
    }
    size_t want = (size_t)d0, nd = json_array_size(data);
    if (!json_is_array(data) || nd != want) {
        spec_errors_add(err, "inputs[0].data", "inputs[0].data must hold %zu numbers (the shape)",
                        want);
        return -1;
    }
    *t = malloc(want * sizeof **t);
    if (!*t) return spec_errors_add(err, "inputs[0].data", "out of memory"), -1;
    for (size_t i = 0; i < want; i++) {
        char field[SPEC_FIELD_MAX];
        const json_t *v = json_array_get(data, i);
        if (json_is_array(v) && json_array_size(v) == 1) v = json_array_get(v, 0);
        snprintf(field, sizeof field, "inputs[0].data[%zu]", i);
        if (spec_number(v, field, &(*t)[i], err)) {
            free(*t);
            *t = NULL;
            return -1;
        }
    }
    *n = want;
    return 0;
}

/* parameters.extrapolate into opt; -1 with err filled when it is not a
** boolean (other parameters are the client's business, as in KServe). */
static int spec_oip_parameters(const json_t *root, spec_oip_options *opt, spec_errors *err)
{
    const json_t *par = json_object_get(root, "parameters");
    const json_t *ex = json_object_get(par, "extrapolate");
    if (par && !json_is_object(par)) {
        spec_errors_add(err, "parameters", "parameters must be an object");
        return -1;
    }
    if (ex && !json_is_boolean(ex)) {
        spec_errors_add(err, "parameters.extrapolate", "parameters.extrapolate must be a boolean");
        return -1;
    }
    opt->extrapolate = json_is_true(ex);
    opt->state = 1;
    opt->extrapolated = opt->extrapolate;
    return 0;
}

spec_status spec_parse_oip_infer(const json_t *root, const spec_limits *lim, double **t, size_t *n,
                                 char *id, spec_oip_options *opt, spec_errors *err)
{
    static const char *const keys[] = {"id", "inputs", "outputs", "parameters", NULL};
    const json_t *inputs = json_object_get(root, "inputs"), *outputs, *v;
    *t = NULL;
    *n = 0;
    id[0] = '\0';
    memset(opt, 0, sizeof *opt);
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the inference request must be a JSON object");
        return SPEC_INVALID;
    }
    if (spec_known_keys(root, "", keys, err) || spec_oip_parameters(root, opt, err))
        return SPEC_INVALID;
    if ((v = json_object_get(root, "id"))) {
        const char *s = json_string_value(v);
        if (!s || strlen(s) > SPEC_REQUEST_ID_MAX) {
            spec_errors_add(err, "id", "id must be a string of at most %d characters",
                            SPEC_REQUEST_ID_MAX);
            return SPEC_INVALID;
        }
        snprintf(id, SPEC_REQUEST_ID_MAX + 1, "%s", s);
    }
    if ((outputs = json_object_get(root, "outputs"))) {
        size_t k;
        json_t *o;
        if (!json_is_array(outputs)) {
            spec_errors_add(err, "outputs", "outputs must be an array of {\"name\": \"state\"}");
            return SPEC_INVALID;
        }
        opt->state = opt->extrapolated = 0;
        json_array_foreach(outputs, k, o) {
            const char *nm = json_string_value(json_object_get(o, "name"));
            int state = nm && !strcmp(nm, "state"), flags = nm && !strcmp(nm, "extrapolated");
            if (!state && !flags) {
                spec_errors_add(err, "outputs", "the outputs are \"state\" and \"extrapolated\"");
                return SPEC_INVALID;
            }
            opt->state |= state;
            opt->extrapolated |= flags;
        }
    }
    const char *name = json_string_value(json_object_get(json_array_get(inputs, 0), "name"));
    if (!json_is_array(inputs) || json_array_size(inputs) != 1 || !name || strcmp(name, "t") != 0) {
        spec_errors_add(err, "inputs", "inputs must hold exactly one tensor named \"t\"");
        return SPEC_INVALID;
    }
    return spec_oip_input(json_array_get(inputs, 0), lim, t, n, err) ? SPEC_INVALID : SPEC_OK;
}

/* ---- measured data ----------------------------------------------------- */

void spec_dataset_free(spec_dataset *d)
{
    free(d->notes);
    free(d->t);
    d->notes = NULL;
    d->t = NULL;
    for (int c = 0; c < PENDULUM_DIM; c++) {
        free(d->y[c]);
        d->y[c] = NULL;
    }
}

size_t spec_dataset_count(const spec_dataset *d, int c)
{
    size_t k = 0;
    for (size_t i = 0; d->y[c] && i < d->n; i++) k += isfinite(d->y[c][i]) != 0;
    return k;
}

/* The index of state column name, or -1. */
static int spec_column_index(const char *name)
{
    for (int c = 0; c < PENDULUM_DIM; c++)
        if (!strcmp(name, pendulum_state_names[c])) return c;
    return -1;
}

/* Rules on the whole dataset, shared by the JSON and CSV forms: times
** strictly increasing, at least one column and one measured sample, sigma
** only for measured columns. */
static int spec_dataset_check(const spec_dataset *d, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    size_t measured = 0;
    int columns = 0, bad = 0;
    for (size_t k = 1; k < d->n; k++) {
        if (d->t[k] > d->t[k - 1]) continue;
        snprintf(field, sizeof field, "t[%zu]", k);
        spec_errors_add(err, field,
                        "%s (%g) must be greater than t[%zu] (%g): times must be strictly "
                        "increasing",
                        field, d->t[k], k - 1, d->t[k - 1]);
        bad = 1;
        break;
    }
    for (int c = 0; c < PENDULUM_DIM; c++) {
        columns += d->y[c] != NULL;
        measured += spec_dataset_count(d, c);
        if (d->sigma[c] > 0 && !d->y[c]) {
            snprintf(field, sizeof field, "sigma.%s", pendulum_state_names[c]);
            spec_errors_add(err, field, "%s is given but the data has no %s column", field,
                            pendulum_state_names[c]);
            bad = 1;
        }
    }
    if (!columns)
        spec_errors_add(err, "y", "y must hold at least one of the columns x, theta, v, omega");
    else if (!measured)
        spec_errors_add(err, "y", "y has no measured sample: every value is missing");
    return bad || !measured ? -1 : 0;
}

/* sigma.c: a finite number > 0 (a JSON value). */
static int spec_sigma_value(const json_t *v, const char *field, double *out, spec_errors *err)
{
    if (spec_number(v, field, out, err)) return -1;
    if (*out > 0) return 0;
    spec_errors_add(err, field, "%s must be greater than 0, got %g", field, *out);
    *out = 0;
    return -1;
}

static int spec_parse_sigma(const json_t *v, double *sigma, spec_errors *err)
{
    static const char *const keys[] = {"x", "theta", "v", "omega", NULL};
    char field[SPEC_FIELD_MAX];
    if (!json_is_object(v)) {
        spec_errors_add(err, "sigma", "sigma must be an object such as {\"x\": 0.001}");
        return -1;
    }
    int bad = spec_known_keys(v, "sigma", keys, err);
    for (int c = 0; c < PENDULUM_DIM; c++) {
        const json_t *x = json_object_get(v, pendulum_state_names[c]);
        snprintf(field, sizeof field, "sigma.%s", pendulum_state_names[c]);
        if (x && spec_sigma_value(x, field, &sigma[c], err)) bad = 1;
    }
    return bad ? -1 : 0;
}

/* One column of y: n numbers or nulls (missing: NaN) into a new array. */
static int spec_parse_column(const json_t *v, const char *name, size_t n, double **out,
                             spec_errors *err)
{
    char field[SPEC_FIELD_MAX], item[SPEC_FIELD_MAX + 24];
    int bad = 0;
    snprintf(field, sizeof field, "y.%s", name);
    if (!json_is_array(v)) {
        spec_errors_add(err, field, "%s must be an array of numbers (null: missing)", field);
        return -1;
    }
    if (json_array_size(v) != n) {
        spec_errors_add(err, field, "%s has %zu values but t has %zu", field, json_array_size(v),
                        n);
        return -1;
    }
    if (!(*out = malloc((n ? n : 1) * sizeof **out))) {
        spec_errors_add(err, field, "out of memory reading %s", field);
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        const json_t *x = json_array_get(v, i);
        snprintf(item, sizeof item, "%s[%zu]", field, i);
        (*out)[i] = NAN;
        if (!json_is_null(x) && spec_number(x, item, &(*out)[i], err) && ++bad >= 4) break;
    }
    return bad ? -1 : 0;
}

static int spec_parse_columns(const json_t *v, spec_dataset *d, spec_errors *err)
{
    const char *key;
    json_t *val;
    int bad = 0;
    if (!json_is_object(v)) {
        spec_errors_add(err, "y", "y must be an object of columns such as {\"x\": [...]}");
        return -1;
    }
    json_object_foreach((json_t *)v, key, val) {
        int c = spec_column_index(key);
        char field[SPEC_FIELD_MAX];
        snprintf(field, sizeof field, "y.%s", key);
        if (c < 0)
            spec_errors_add(err, field, "unknown column %s (columns: x, theta, v, omega)", field),
                bad = 1;
        else if (spec_parse_column(val, key, d->n, &d->y[c], err))
            bad = 1;
    }
    return bad ? -1 : 0;
}

static int spec_parse_times_of(const json_t *v, const spec_limits *lim, spec_dataset *d,
                               spec_errors *err)
{
    size_t n = json_array_size(v);
    if (!v) {
        spec_errors_add(err, "t", "t is required");
        return -1;
    }
    if (json_is_array(v) && n > lim->max_points) {
        spec_errors_add(err, "t", "t has %zu samples, more than the limit of %zu", n,
                        lim->max_points);
        return -1;
    }
    if (!(d->t = calloc(n ? n : 1, sizeof *d->t))) {
        spec_errors_add(err, "t", "out of memory reading t");
        return -1;
    }
    if (spec_number_array(v, "t", 0, lim->max_points, d->t, err)) return -1;
    d->n = n;
    return 0;
}

static int spec_parse_notes(const json_t *root, spec_dataset *d, spec_errors *err)
{
    const json_t *v = json_object_get(root, "notes");
    if (!v) return 0;
    if (!json_is_string(v) || json_string_length(v) > SPEC_NOTES_MAX) {
        spec_errors_add(err, "notes", "notes must be a string of at most %d bytes", SPEC_NOTES_MAX);
        return -1;
    }
    return (d->notes = strdup(json_string_value(v))) ? 0 : -1;
}

spec_status spec_parse_dataset(const json_t *root, const spec_limits *lim, spec_dataset *out,
                               spec_errors *err)
{
    static const char *const keys[] = {"name", "t", "y", "sigma", "notes", NULL};
    spec_limits defaults;
    memset(out, 0, sizeof *out);
    if (!lim) spec_limits_default(&defaults), lim = &defaults;
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the dataset must be a JSON object");
        return SPEC_INVALID;
    }
    int bad = spec_known_keys(root, "", keys, err);
    bad |= spec_parse_string(root, "name", SPEC_NAME_MAX, out->name, err);
    bad |= spec_parse_notes(root, out, err);
    const json_t *v = json_object_get(root, "sigma");
    if (v) bad |= spec_parse_sigma(v, out->sigma, err);
    if (spec_parse_times_of(json_object_get(root, "t"), lim, out, err)) return SPEC_INVALID;
    if (!(v = json_object_get(root, "y")))
        spec_errors_add(err, "y", "y is required (columns x, theta, v, omega)"), bad = 1;
    else if (spec_parse_columns(v, out, err))
        bad = 1;
    if (!bad) bad |= spec_dataset_check(out, err);
    return bad ? SPEC_INVALID : SPEC_OK;
}

/* ---- the CSV form ---- */

/* A CSV text walked field by field: a field ends at ',' or the end of its
** line (LF or CRLF). */
typedef struct spec_csv {
    const char *p, *end;
    size_t line; /* 1-based line of the field being read */
} spec_csv;

/* The next field of the current line into buf (trimmed of blanks); returns
** 1 when more fields follow on this line, 0 at its end. */
static int spec_csv_field(spec_csv *c, char *buf, size_t size)
{
    const char *a = c->p;
    while (c->p < c->end && *c->p != ',' && *c->p != '\n') c->p++;
    const char *b = c->p;
    int more = c->p < c->end && *c->p == ',';
    if (c->p < c->end) c->p++;
    if (!more) c->line++;
    while (a < b && (*a == ' ' || *a == '\t')) a++;
    while (b > a && (b[-1] == ' ' || b[-1] == '\t' || b[-1] == '\r')) b--;
    size_t n = (size_t)(b - a) < size - 1 ? (size_t)(b - a) : size - 1;
    memcpy(buf, a, n);
    buf[n] = '\0';
    return more;
}

/* Rows of data after the header: non-blank lines. */
static size_t spec_csv_rows(const char *p, const char *end)
{
    size_t rows = 0;
    int blank = 1;
    for (; p < end; p++) {
        if (*p == '\n')
            rows += !blank, blank = 1;
        else if (*p != '\r' && *p != ' ' && *p != '\t')
            blank = 0;
    }
    return rows + !blank;
}

/* The header: which column each field is (-1: t). Returns the field count,
** or -1 with errors. */
static int spec_csv_header(spec_csv *c, int col[5], spec_errors *err)
{
    char name[64], field[SPEC_FIELD_MAX + 8];
    int n = 0, more = 1, bad = 0, seen_t = 0, seen[PENDULUM_DIM] = {0};
    while (more) {
        more = spec_csv_field(c, name, sizeof name);
        int k = !strcmp(name, "t") ? -1 : spec_column_index(name);
        snprintf(field, sizeof field, "y.%s", name);
        if (n == 5 || (k < 0 && strcmp(name, "t") != 0)) {
            spec_errors_add(err, field,
                            "unknown column %s in the CSV header (columns: t, x, "
                            "theta, v, omega)",
                            name);
            bad = 1;
        } else if (k < 0 ? seen_t++ : seen[k]++) {
            spec_errors_add(err, field, "the CSV header names %s twice", name);
            bad = 1;
        } else {
            col[n++] = k;
        }
    }
    if (!seen_t) spec_errors_add(err, "t", "the CSV header must name a t column"), bad = 1;
    return bad ? -1 : n;
}

/* One value of row k in column col (-1: t) into *out; empty is missing. */
static int spec_csv_value(const char *text, int col, size_t k, double *out, spec_errors *err)
{
    char field[SPEC_FIELD_MAX], *end;
    if (col < 0)
        snprintf(field, sizeof field, "t[%zu]", k);
    else
        snprintf(field, sizeof field, "y.%s[%zu]", pendulum_state_names[col], k);
    *out = NAN;
    if (!*text && col >= 0) return 0;
    double v = strtod(text, &end);
    if (!*text || *end || !isfinite(v)) {
        spec_errors_add(err, field, "%s must be a finite number, got '%.30s'", field, text);
        return -1;
    }
    *out = v;
    return 0;
}

/* The data rows into d (arrays allocated for rows samples). */
static int spec_csv_body(spec_csv *c, const int col[5], int ncol, size_t rows, spec_dataset *d,
                         spec_errors *err)
{
    char text[128];
    int bad = 0;
    for (size_t k = 0; k < rows && bad < 4; k++) {
        while (c->p < c->end && (*c->p == '\n' || *c->p == '\r')) c->line += *c->p++ == '\n';
        size_t line = c->line;
        int i = 0, more = 1;
        for (; more; i++) {
            more = spec_csv_field(c, text, sizeof text);
            double *dst = i >= ncol ? NULL : col[i] < 0 ? &d->t[k] : &d->y[col[i]][k];
            if (dst && spec_csv_value(text, i < ncol ? col[i] : -1, k, dst, err)) bad++;
        }
        if (i != ncol) {
            spec_errors_add(err, "body", "line %zu of the CSV has %d fields, the header %d", line,
                            i, ncol);
            bad++;
        }
    }
    d->n = rows;
    return bad ? -1 : 0;
}

/* The query values name and sigma.* into d. */
static int spec_csv_query(const char *name, const char *const sigma[PENDULUM_DIM], spec_dataset *d,
                          spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    int bad = 0;
    json_t *v;
    if (name && (!*name || strlen(name) > SPEC_NAME_MAX))
        spec_errors_add(err, "name", "name must be a string of 1 to %d characters", SPEC_NAME_MAX),
            bad = 1;
    else if (name)
        snprintf(d->name, sizeof d->name, "%s", name);
    for (int c = 0; sigma && c < PENDULUM_DIM; c++) {
        if (!sigma[c]) continue;
        snprintf(field, sizeof field, "sigma.%s", pendulum_state_names[c]);
        char *end;
        double x = strtod(sigma[c], &end);
        v = *sigma[c] && !*end ? json_real(x) : json_string(sigma[c]);
        if (!v || spec_sigma_value(v, field, &d->sigma[c], err)) bad = 1;
        json_decref(v);
    }
    return bad ? -1 : 0;
}

spec_status spec_parse_dataset_csv(const char *buf, size_t len, const char *name,
                                   const char *const sigma[PENDULUM_DIM], const spec_limits *lim,
                                   spec_dataset *out, spec_errors *err)
{
    spec_limits defaults;
    spec_csv c = {buf, buf + len, 1};
    int col[5];
    memset(out, 0, sizeof *out);
    if (!lim) spec_limits_default(&defaults), lim = &defaults;
    int bad = spec_csv_query(name, sigma, out, err);
    int ncol = spec_csv_header(&c, col, err);
    if (ncol < 0) return SPEC_INVALID;
    size_t rows = spec_csv_rows(c.p, c.end);
    if (rows == 0 || rows > lim->max_points) {
        spec_errors_add(err, "t", "the CSV must have between 1 and %zu rows of data, got %zu",
                        lim->max_points, rows);
        return SPEC_INVALID;
    }
    if (!(out->t = malloc(rows * sizeof *out->t))) return SPEC_INVALID;
    for (int i = 0; i < ncol; i++)
        if (col[i] >= 0 && !(out->y[col[i]] = malloc(rows * sizeof(double)))) return SPEC_INVALID;
    bad |= spec_csv_body(&c, col, ncol, rows, out, err);
    if (!bad) bad |= spec_dataset_check(out, err);
    return bad ? SPEC_INVALID : SPEC_OK;
}

/* ---- fit requests ------------------------------------------------------ */

void spec_fit_free(spec_fit *f) { spec_dataset_free(&f->dataset); }

/* A dataset id: "ds_" and at most SPEC_ID_MAX characters. */
static int spec_dataset_id(const json_t *v, const char *field, char *out, spec_errors *err)
{
    const char *s = json_string_value(v);
    if (!s || strncmp(s, "ds_", 3) != 0 || strlen(s) > SPEC_ID_MAX) {
        spec_errors_add(err, field, "%s must be a dataset id (\"ds_...\")", field);
        return -1;
    }
    memcpy(out, s, strlen(s) + 1);
    return 0;
}

static int spec_fit_dataset_ids(const json_t *v, spec_fit *f, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    size_t n = json_array_size(v);
    int bad = 0;
    if (!json_is_array(v) || n < 1 || n > SPEC_FIT_MAX_RUNS) {
        spec_errors_add(err, "dataset_ids", "dataset_ids must be an array of 1 to %d dataset ids",
                        SPEC_FIT_MAX_RUNS);
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        snprintf(field, sizeof field, "dataset_ids[%zu]", i);
        bad |= spec_dataset_id(json_array_get(v, i), field, f->dataset_ids[i], err);
    }
    f->n_runs = (int)n;
    return bad ? -1 : 0;
}

/* The inline dataset (an object, or with allow_path a file path). */
static int spec_fit_inline(const json_t *v, const spec_limits *lim, int allow_path, spec_fit *f,
                           spec_errors *err)
{
    const char *path = json_string_value(v);
    f->n_runs = 1;
    if (path && allow_path && *path && strlen(path) < sizeof f->dataset_path) {
        memcpy(f->dataset_path, path, strlen(path) + 1);
        return 0;
    }
    if (!json_is_object(v)) {
        spec_errors_add(err, "dataset",
                        allow_path ? "dataset must be a dataset (the body of POST /v1/datasets) or "
                                     "the path of a CSV or JSON file"
                                   : "dataset must be a dataset (the body of POST /v1/datasets)");
        return -1;
    }
    int from = err->n;
    f->has_dataset = 1;
    if (spec_parse_dataset(v, lim, &f->dataset, err) == SPEC_OK) return 0;
    spec_errors_prefix(err, from, "dataset");
    return -1;
}

/* Exactly one of dataset_id, dataset_ids, dataset. */
static int spec_fit_source(const json_t *root, const spec_limits *lim, int allow_path, spec_fit *f,
                           spec_errors *err)
{
    const json_t *id = json_object_get(root, "dataset_id"),
                 *ids = json_object_get(root, "dataset_ids"),
                 *inl = json_object_get(root, "dataset");
    if ((id != NULL) + (ids != NULL) + (inl != NULL) != 1) {
        spec_errors_add(err, "dataset_id",
                        "give exactly one of dataset_id, dataset_ids and dataset (inline)");
        return -1;
    }
    if (ids) return spec_fit_dataset_ids(ids, f, err);
    if (inl) return spec_fit_inline(inl, lim, allow_path, f, err);
    f->n_runs = 1;
    return spec_dataset_id(id, "dataset_id", f->dataset_ids[0], err);
}

/* The free list into f (param_free, y0_free, free_order). */
static int spec_fit_free_list(const json_t *v, spec_fit *f, spec_errors *err)
{
    size_t n = json_array_size(v);
    if (!json_is_array(v) || n < 1) {
        spec_errors_add(err, "free", "free must be an array of 1 to %d names", SENS_N_QUANTITIES);
        return -1;
    }
    if (spec_quantity_list(v, "free", f->free_order, &n, err)) return -1;
    f->nfree = (int)n;
    for (int j = 0; j < f->nfree; j++) {
        int q = f->free_order[j];
        if (q < SENS_N_PARAMS)
            f->param_free[q] = 1;
        else
            f->y0_free[q - SENS_Y0] = 1;
    }
    return 0;
}

/* initial: start values of free parameters ("y0.*" keys: of every run). */
static int spec_fit_initial(const json_t *v, spec_fit *f, spec_errors *err)
{
    const char *key;
    json_t *val;
    char field[SPEC_FIELD_MAX];
    int bad = 0;
    if (!json_is_object(v)) {
        spec_errors_add(err, "initial", "initial must be an object such as {\"k1\": 3.0}");
        return -1;
    }
    json_object_foreach((json_t *)v, key, val) {
        int q = sens_quantity_parse(key);
        double x;
        snprintf(field, sizeof field, "initial.%s", key);
        if (q < 0 || (q < SENS_N_PARAMS ? !f->param_free[q] : !f->y0_free[q - SENS_Y0])) {
            spec_errors_add(err, field, "%s: %s is not free (a fixed value goes in params or y0)",
                            field, key);
            bad = 1;
        } else if (spec_number(val, field, &x, err)) {
            bad = 1;
        } else if (q < SENS_N_PARAMS) {
            *pendulum_param_ref(&f->params, q) = x;
        } else {
            for (int r = 0; r < SPEC_FIT_MAX_RUNS; r++)
                f->y0[r][q - SENS_Y0] = x, f->y0_given[r][q - SENS_Y0] = 1;
        }
    }
    return bad ? -1 : 0;
}

/* bounds: {"l": [lo, hi]} for free parameters, narrowing the physical box. */
static int spec_fit_bounds(const json_t *v, spec_fit *f, spec_errors *err)
{
    const char *key;
    json_t *val;
    char field[SPEC_FIELD_MAX];
    int bad = 0;
    if (!json_is_object(v)) {
        spec_errors_add(err, "bounds", "bounds must be an object such as {\"l\": [0.1, 5]}");
        return -1;
    }
    json_object_foreach((json_t *)v, key, val) {
        int q = sens_quantity_parse(key);
        double b[2];
        snprintf(field, sizeof field, "bounds.%s", key);
        if (q < 0 || q >= SENS_N_PARAMS || !f->param_free[q]) {
            spec_errors_add(err, field, "%s: only free parameters can be bounded", field);
            bad = 1;
        } else if (spec_number_array(val, field, 2, 2, b, err)) {
            bad = 1;
        } else if (!(b[0] < b[1])) {
            spec_errors_add(err, field, "%s must be [lower, upper] with lower < upper", field);
            bad = 1;
        } else {
            f->lower[q] = fmax(f->lower[q], b[0]);
            f->upper[q] = fmin(f->upper[q], b[1]);
        }
    }
    return bad ? -1 : 0;
}

/* One start state (any of its components) for run r. */
static int spec_fit_y0_one(const json_t *v, const char *field, spec_fit *f, int r, spec_errors *err)
{
    static const char *const keys[] = {"x", "theta", "v", "omega", NULL};
    char item[SPEC_FIELD_MAX + 16];
    int bad = 0;
    if (!json_is_object(v)) {
        spec_errors_add(err, field, "%s must be an object {x, theta, v, omega}", field);
        return -1;
    }
    bad |= spec_known_keys(v, field, keys, err);
    for (int c = 0; c < PENDULUM_DIM; c++) {
        const json_t *x = json_object_get(v, pendulum_state_names[c]);
        snprintf(item, sizeof item, "%s.%s", field, pendulum_state_names[c]);
        if (!x || f->y0_given[r][c]) continue; /* initial wins over y0 */
        if (spec_number(x, item, &f->y0[r][c], err))
            bad = 1;
        else
            f->y0_given[r][c] = 1;
    }
    return bad ? -1 : 0;
}

/* y0: one object for every run, or a list of one per run. */
static int spec_fit_y0(const json_t *v, spec_fit *f, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    int bad = 0;
    if (!json_is_array(v)) {
        for (int r = 0; r < f->n_runs; r++) bad |= spec_fit_y0_one(v, "y0", f, r, err);
        return bad ? -1 : 0;
    }
    if ((int)json_array_size(v) != f->n_runs) {
        spec_errors_add(err, "y0",
                        "y0 is a list of %zu start states for %d runs: give one per run "
                        "(or one object for all)",
                        json_array_size(v), f->n_runs);
        return -1;
    }
    for (int r = 0; r < f->n_runs; r++) {
        snprintf(field, sizeof field, "y0[%d]", r);
        bad |= spec_fit_y0_one(json_array_get(v, (size_t)r), field, f, r, err);
    }
    return bad ? -1 : 0;
}

static int spec_fit_parse_method(const json_t *root, spec_fit *f, spec_errors *err)
{
    const json_t *v = json_object_get(root, "method");
    const char *m = v ? json_string_value(v) : "least_squares";
    long it = 0;
    if (m && !strcmp(m, "least_squares"))
        f->method = SPEC_FIT_LEAST_SQUARES;
    else if (m && !strcmp(m, "pinn"))
        f->method = SPEC_FIT_PINN;
    else {
        spec_errors_add(err, "method", "method must be \"least_squares\" or \"pinn\"");
        return -1;
    }
    if ((v = json_object_get(root, "max_iter")) && spec_count(v, "max_iter", 1, 10000, &it, err))
        return -1;
    f->max_iter = (int)it;
    return 0;
}

/* "pinn": the settings of the PINN route (pinn_inv_fields), only with
** method "pinn", which fits one run. */
static int spec_fit_parse_pinn(const json_t *root, spec_fit *f, spec_errors *err)
{
    const json_t *obj = json_object_get(root, "pinn");
    const char *key;
    json_t *v;
    int bad = 0;
    pinn_inv_config_default(&f->pinn);
    if (f->method == SPEC_FIT_PINN && f->n_runs > 1) {
        spec_errors_add(err, "dataset_ids", "dataset_ids: the pinn method fits one run");
        bad = 1;
    }
    if (!obj) return bad ? -1 : 0;
    if (f->method != SPEC_FIT_PINN) {
        spec_errors_add(err, "pinn", "pinn: settings of the \"pinn\" method only");
        return -1;
    }
    if (!json_is_object(obj)) {
        spec_errors_add(err, "pinn", "pinn must be an object");
        return -1;
    }
    size_t nf;
    const pinn_config_field *fields = pinn_inv_fields(&nf);
    json_object_foreach((json_t *)obj, key, v) {
        const pinn_config_field *fd = NULL;
        for (size_t i = 0; i < nf && !fd; i++)
            if (!strcmp(fields[i].name, key)) fd = &fields[i];
        if (!fd) {
            char field[SPEC_FIELD_MAX];
            snprintf(field, sizeof field, "pinn.%s", key);
            spec_unknown_config_field(err, field, key, fields, nf, NULL);
            bad = 1;
        } else if (spec_set_field(fd, v, &f->pinn, err)) {
            bad = 1;
        }
    }
    return bad ? -1 : 0;
}

/* Start values inside their bounds. */
static int spec_fit_check_starts(const json_t *root, const spec_fit *f, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    const json_t *init = json_object_get(root, "initial");
    pendulum_params p = f->params;
    int bad = 0;
    for (int q = 0; q < SENS_N_PARAMS; q++) {
        double x = *pendulum_param_ref(&p, q);
        if (!f->param_free[q] || (f->lower[q] <= x && x <= f->upper[q])) continue;
        snprintf(field, sizeof field, "%s.%s",
                 json_object_get(init, pendulum_param_names[q]) ? "initial" : "params",
                 pendulum_param_names[q]);
        spec_errors_add(err, field, "%s: the start value %g lies outside the bounds [%g, %g]",
                        field, x, f->lower[q], f->upper[q]);
        bad = 1;
    }
    return bad ? -1 : 0;
}

/* Structural identifiability from the request alone (fit.h). */
static int spec_fit_structural(const spec_fit *f, spec_errors *err)
{
    fit_problem pb;
    char why[256];
    fit_problem_init(&pb);
    pb.params = f->params;
    memcpy(pb.param_free, f->param_free, sizeof pb.param_free);
    if (f->param_free[3] && f->param_free[4]) {
        spec_errors_add(err, "free", "free: k1 and k2 enter the model only as k1 + k2: fix one");
        return -1;
    }
    if (!fit_structural_check(&pb, NULL, why, sizeof why)) return 0;
    spec_errors_add(err, "free", "free: %s", why);
    return -1;
}

static void spec_fit_init(spec_fit *f)
{
    fit_problem pb;
    memset(f, 0, sizeof *f);
    fit_problem_init(&pb);
    f->params = pb.params;
    memcpy(f->lower, pb.lower, sizeof f->lower);
    memcpy(f->upper, pb.upper, sizeof f->upper);
}

spec_status spec_parse_fit(const json_t *root, const spec_limits *lim, int allow_path,
                           spec_fit *out, spec_errors *err)
{
    static const char *const keys[] = {"dataset_id", "dataset_ids", "dataset", "params",
                                       "y0",         "free",        "initial", "bounds",
                                       "method",     "max_iter",    "pinn",    NULL};
    const json_t *v;
    spec_fit_init(out);
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the fit request must be a JSON object");
        return SPEC_INVALID;
    }
    int bad = spec_known_keys(root, "", keys, err);
    bad |= spec_fit_source(root, lim, allow_path, out, err);
    bad |= spec_fit_parse_method(root, out, err);
    if (!bad) bad |= spec_fit_parse_pinn(root, out, err);
    if ((v = json_object_get(root, "params"))) bad |= spec_parse_params(v, &out->params, err);
    if (!(v = json_object_get(root, "free")))
        spec_errors_add(err, "free", "free is required: the names to fit"), bad = -1;
    else
        bad |= spec_fit_free_list(v, out, err);
    if (bad) return SPEC_INVALID;
    bad |= spec_fit_structural(out, err);
    if ((v = json_object_get(root, "initial"))) bad |= spec_fit_initial(v, out, err);
    if ((v = json_object_get(root, "bounds"))) bad |= spec_fit_bounds(v, out, err);
    if ((v = json_object_get(root, "y0"))) bad |= spec_fit_y0(v, out, err);
    if (!bad) bad |= spec_fit_check_starts(root, out, err);
    return bad ? SPEC_INVALID : SPEC_OK;
}

spec_status spec_fit_check_data(const spec_fit *f, const spec_dataset *const *ds, const char *field,
                                spec_errors *err)
{
    size_t m = 0;
    int nfree = 0;
    for (int q = 0; q < SENS_N_PARAMS; q++) nfree += f->param_free[q] != 0;
    for (int r = 0; r < f->n_runs; r++) {
        size_t obs = 0;
        for (int c = 0; c < PENDULUM_DIM; c++) obs += spec_dataset_count(ds[r], c);
        for (int c = 0; c < PENDULUM_DIM; c++) nfree += f->y0_free[c] != 0;
        m += obs;
        if (ds[r]->n < 2) {
            spec_errors_add(err, field, "%s: a fit needs at least 2 sample times", field);
            return SPEC_INVALID;
        }
    }
    if (m >= (size_t)nfree) return SPEC_OK;
    spec_errors_add(err, field,
                    "%s: the data has %zu measured samples for %d free values: a fit "
                    "needs at least as many samples as free values",
                    field, m, nfree);
    return SPEC_INVALID;
}

/* ---- parameter sweeps -------------------------------------------------- */

const char *const spec_sweep_modes[] = {"grid", "zip", "random", NULL};

void spec_sweep_free(spec_sweep *s)
{
    sim_spec_free(&s->base);
    for (int a = 0; a < s->n_axes; a++) {
        free(s->axes[a].values);
        s->axes[a].values = NULL;
    }
    s->n_axes = 0;
}

/* "y0.theta" -> 0..3, "params.k1" -> 4 + index; -1 when neither. */
static int spec_sweep_target(const char *name)
{
    for (int i = 0; i < PENDULUM_DIM; i++)
        if (!strncmp(name, "y0.", 3) && !strcmp(name + 3, pendulum_state_names[i])) return i;
    for (int i = 0; i < 10; i++)
        if (!strncmp(name, "params.", 7) && !strcmp(name + 7, pendulum_param_names[i]))
            return PENDULUM_DIM + i;
    return -1;
}

/* {"linspace": [a, b, n]} or {"logspace": [a, b, n]} into new values. */
static int spec_sweep_space(const json_t *v, const char *kind, const char *field, size_t max,
                            spec_sweep_axis *ax, spec_errors *err)
{
    char f[2 * SPEC_FIELD_MAX];
    double abn[3];
    long n;
    snprintf(f, sizeof f, "%s.%s", field, kind);
    if (spec_number_array(v, f, 3, 3, abn, err)) return -1;
    snprintf(f, sizeof f, "%s.%s[2]", field, kind);
    if (spec_count(json_array_get(v, 2), f, 1, (long)max, &n, err)) return -1;
    if (!strcmp(kind, "logspace") && (fabs(abn[0]) > 300 || fabs(abn[1]) > 300)) {
        spec_errors_add(err, field, "%s.logspace exponents must lie in [-300, 300]", field);
        return -1;
    }
    ax->values = malloc((size_t)n * sizeof *ax->values);
    if (!ax->values) {
        spec_errors_add(err, field, "out of memory reading %s", field);
        return -1;
    }
    ax->n = (size_t)n;
    for (long k = 0; k < n; k++) {
        /* as the output grids: a + (b - a) k / (n - 1), the nearest doubles to decimal steps */
        double u = n == 1 ? abn[0] : abn[0] + (abn[1] - abn[0]) * (double)k / (double)(n - 1);
        if (k == n - 1 && n > 1) u = abn[1];
        ax->values[k] = !strcmp(kind, "logspace") ? pow(10.0, u) : u;
    }
    return 0;
}

/* {"uniform": [a, b]}, a <= b: a random axis. */
static int spec_sweep_uniform(const json_t *v, const char *field, spec_sweep_axis *ax,
                              spec_errors *err)
{
    char f[2 * SPEC_FIELD_MAX];
    double ab[2];
    snprintf(f, sizeof f, "%s.uniform", field);
    if (spec_number_array(v, f, 2, 2, ab, err)) return -1;
    if (!(ab[1] >= ab[0])) {
        spec_errors_add(err, f, "%s must be [low, high] with low <= high", f);
        return -1;
    }
    ax->lo = ab[0];
    ax->hi = ab[1];
    return 0;
}

/* One axis's values: a list, a linspace or logspace, or a uniform box. */
static int spec_sweep_axis_values(const json_t *v, const char *field, size_t max,
                                  spec_sweep_axis *ax, spec_errors *err)
{
    static const char *const kinds[] = {"linspace", "logspace", "uniform", NULL};
    if (json_is_array(v)) {
        size_t n = json_array_size(v);
        ax->values = calloc(n ? n : 1, sizeof *ax->values);
        if (!ax->values) return -1;
        ax->n = n;
        return spec_number_array(v, field, 0, max, ax->values, err);
    }
    const char *key = json_is_object(v) && json_object_size(v) == 1
                          ? json_object_iter_key(json_object_iter((json_t *)v))
                          : NULL;
    for (int k = 0; key && kinds[k]; k++) {
        if (strcmp(key, kinds[k]) != 0) continue;
        const json_t *arg = json_object_get(v, key);
        return k == 2 ? spec_sweep_uniform(arg, field, ax, err)
                      : spec_sweep_space(arg, key, field, max, ax, err);
    }
    spec_errors_add(err, field,
                    "%s must be a list of numbers, {\"linspace\": [a, b, n]}, {\"logspace\": "
                    "[a, b, n]} or {\"uniform\": [a, b]}",
                    field);
    return -1;
}

/* A value of axis ax set into spec *s. */
static void spec_sweep_set(sim_spec *s, int target, double value)
{
    if (target < PENDULUM_DIM)
        s->y0[target] = value;
    else
        *pendulum_param_ref(&s->params, target - PENDULUM_DIM) = value;
}

/* Every value of a parameter axis must give valid parameters with the
** base's others (a random box: both ends, the ranges being intervals). */
static int spec_sweep_check_values(const spec_sweep *sw, const spec_sweep_axis *ax,
                                   const char *field, spec_errors *err)
{
    const char *why = NULL;
    size_t n = ax->values ? ax->n : 2;
    for (size_t k = 0; ax->target >= PENDULUM_DIM && k < n; k++) {
        pendulum_params p = sw->base.params;
        double v = ax->values ? ax->values[k] : k ? ax->hi : ax->lo;
        *pendulum_param_ref(&p, ax->target - PENDULUM_DIM) = v;
        if (!pendulum_params_validate(&p, &why)) continue;
        spec_errors_add(err, field, "%s: %s = %g gives invalid parameters: %s %s", field, ax->name,
                        v, ax->name + 7, why);
        return -1;
    }
    for (size_t k = 0; ax->values && k < ax->n; k++) {
        if (isfinite(ax->values[k])) continue;
        spec_errors_add(err, field, "%s must hold finite values", field);
        return -1;
    }
    return 0;
}

static int spec_sweep_parse_vary(const json_t *v, const spec_limits *lim, spec_sweep *sw,
                                 spec_errors *err)
{
    const char *key;
    json_t *val;
    int bad = 0;
    if (!json_is_object(v) || json_object_size(v) == 0 ||
        json_object_size(v) > SPEC_SWEEP_MAX_AXES) {
        spec_errors_add(err, "vary", "vary must be an object of 1 to %d fields to vary",
                        SPEC_SWEEP_MAX_AXES);
        return -1;
    }
    json_object_foreach((json_t *)v, key, val) {
        char field[SPEC_FIELD_MAX];
        snprintf(field, sizeof field, "vary.%s", key);
        int target = spec_sweep_target(key);
        if (target < 0) {
            spec_errors_add(err, field,
                            "%s: only y0.x, y0.theta, y0.v, y0.omega and params.NAME can vary",
                            field);
            bad = 1;
            continue;
        }
        spec_sweep_axis *ax = &sw->axes[sw->n_axes++];
        snprintf(ax->name, sizeof ax->name, "%s", key);
        ax->target = target;
        if (spec_sweep_axis_values(val, field, lim->max_sweep_runs, ax, err) ||
            spec_sweep_check_values(sw, ax, field, err))
            bad = 1;
    }
    return bad ? -1 : 0;
}

/* mode, n, seed, async. */
static int spec_sweep_parse_mode(const json_t *root, const spec_limits *lim, spec_sweep *sw,
                                 spec_errors *err)
{
    const json_t *v = json_object_get(root, "mode");
    const char *m = v ? json_string_value(v) : "grid";
    long n = 0;
    int found = 0;
    for (int k = 0; m && spec_sweep_modes[k]; k++)
        if (!strcmp(m, spec_sweep_modes[k])) sw->mode = (spec_sweep_mode)k, found = 1;
    if (!found) {
        spec_errors_add(err, "mode", "mode must be \"grid\", \"zip\" or \"random\"");
        return -1;
    }
    v = json_object_get(root, "n");
    if (sw->mode == SPEC_SWEEP_RANDOM && !v) {
        spec_errors_add(err, "n", "n (the number of runs) is required in random mode");
        return -1;
    }
    if (v && sw->mode != SPEC_SWEEP_RANDOM) {
        spec_errors_add(err, "n", "n goes with mode \"random\" only");
        return -1;
    }
    if (v && spec_count(v, "n", 1, (long)lim->max_sweep_runs, &n, err)) return -1;
    sw->n_runs = (size_t)n;
    if ((v = json_object_get(root, "seed"))) {
        double d;
        if (spec_number(v, "seed", &d, err)) return -1;
        if (d != floor(d) || d < 0 || d > 9007199254740992.0) {
            spec_errors_add(err, "seed", "seed must be a whole number in [0, 2^53]");
            return -1;
        }
        sw->seed = (unsigned long long)d;
    }
    if ((v = json_object_get(root, "async"))) {
        if (!json_is_boolean(v)) {
            spec_errors_add(err, "async", "async must be true or false");
            return -1;
        }
        sw->async = json_is_true(v);
    }
    return 0;
}

/* The number of runs the axes make in their mode (0 with an error when
** they do not fit it or the limit). */
static int spec_sweep_count(spec_sweep *sw, const spec_limits *lim, spec_errors *err)
{
    double runs = sw->mode == SPEC_SWEEP_RANDOM ? (double)sw->n_runs : 1.0;
    for (int a = 0; a < sw->n_axes; a++) {
        const spec_sweep_axis *ax = &sw->axes[a];
        char field[SPEC_FIELD_MAX];
        snprintf(field, sizeof field, "vary.%s", ax->name);
        if ((sw->mode == SPEC_SWEEP_RANDOM) != !ax->values) {
            spec_errors_add(err, field,
                            sw->mode == SPEC_SWEEP_RANDOM
                                ? "%s must be {\"uniform\": [a, b]} in random mode"
                                : "%s: {\"uniform\": [a, b]} needs mode \"random\"",
                            field);
            return -1;
        }
        if (sw->mode == SPEC_SWEEP_ZIP && ax->n != sw->axes[0].n) {
            spec_errors_add(err, field, "%s has %zu values, %s %zu: zip needs lists as long", field,
                            ax->n, sw->axes[0].name, sw->axes[0].n);
            return -1;
        }
        if (sw->mode == SPEC_SWEEP_GRID) runs *= (double)ax->n;
        if (sw->mode == SPEC_SWEEP_ZIP) runs = (double)ax->n;
    }
    if (runs > (double)lim->max_sweep_runs) {
        spec_errors_add(err, "vary",
                        "the sweep has %.0f runs, more than the limit of %zu (--max-sweep-runs)",
                        runs, lim->max_sweep_runs);
        return -1;
    }
    sw->n_runs = (size_t)runs;
    return 0;
}

/* n_runs x (max_steps + n_points) within the limit; a base that gives no
** max_steps gets the largest that fits. */
static int spec_sweep_work(const json_t *base, const spec_limits *lim, spec_sweep *sw,
                           spec_errors *err)
{
    double runs = (double)sw->n_runs, pts = (double)sw->base.n_points;
    double fit = floor(lim->max_sweep_work / runs - pts);
    if (!json_object_get(base, "max_steps") && fit < (double)sw->base.max_steps)
        sw->base.max_steps = fit >= (double)SPEC_SWEEP_MIN_STEPS ? (long)fit : SPEC_SWEEP_MIN_STEPS;
    double work = runs * ((double)sw->base.max_steps + pts);
    if (work <= lim->max_sweep_work) return 0;
    const char *field = json_object_get(base, "max_steps") ? "base.max_steps" : "vary";
    spec_errors_add(err, field,
                    "%s: the sweep's work, %.0f runs x (%ld max_steps + %zu n_points) = %.3g, "
                    "is more than the limit of %.3g (--max-sweep-work)",
                    field, runs, sw->base.max_steps, sw->base.n_points, work, lim->max_sweep_work);
    return -1;
}

spec_status spec_parse_sweep(const json_t *root, const spec_limits *lim, spec_sweep *out,
                             spec_errors *err)
{
    static const char *const keys[] = {"base", "vary", "mode", "n", "seed", "async", NULL};
    spec_limits defaults;
    if (!lim) spec_limits_default(&defaults), lim = &defaults;
    memset(out, 0, sizeof *out);
    sim_spec_default(&out->base);
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the sweep must be a JSON object");
        return SPEC_INVALID;
    }
    int bad = spec_known_keys(root, "", keys, err);
    const json_t *base = json_object_get(root, "base"), *vary = json_object_get(root, "vary");
    int from = err->n;
    if (!base)
        spec_errors_add(err, "base", "base (the simulation spec of every run) is required"),
            bad = 1;
    else if (spec_parse_simulation(base, lim, &out->base, NULL, err) != SPEC_OK)
        spec_errors_prefix(err, from, "base"), bad = 1;
    bad |= spec_sweep_parse_mode(root, lim, out, err);
    if (!vary)
        spec_errors_add(err, "vary", "vary is required"), bad = 1;
    else if (!bad)
        bad |= spec_sweep_parse_vary(vary, lim, out, err);
    if (!bad) bad |= spec_sweep_count(out, lim, err);
    if (!bad) bad |= spec_sweep_work(base, lim, out, err);
    return bad ? SPEC_INVALID : SPEC_OK;
}

/* A uniform number in [0, 1) for (seed, run, axis): splitmix64 of a
** counter, so that any run is drawn on its own. */
static double spec_sweep_uniform01(unsigned long long seed, size_t i, int a)
{
    uint64_t z = (uint64_t)seed * 0x9E3779B97F4A7C15ULL + (uint64_t)i * 0xBF58476D1CE4E5B9ULL +
                 (uint64_t)a * 0x94D049BB133111EBULL + 0x2545F4914F6CDD1DULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1.0p-53;
}

double spec_sweep_value(const spec_sweep *s, size_t i, int a)
{
    const spec_sweep_axis *ax = &s->axes[a];
    if (s->mode == SPEC_SWEEP_RANDOM)
        return ax->lo + (ax->hi - ax->lo) * spec_sweep_uniform01(s->seed, i, a);
    if (s->mode == SPEC_SWEEP_ZIP) return ax->values[i];
    size_t stride = 1;
    for (int b = s->n_axes - 1; b > a; b--) stride *= s->axes[b].n;
    return ax->values[(i / stride) % ax->n];
}

void spec_sweep_run(const spec_sweep *s, size_t i, sim_spec *out)
{
    *out = s->base;
    for (int a = 0; a < s->n_axes; a++)
        spec_sweep_set(out, s->axes[a].target, spec_sweep_value(s, i, a));
}

/* ---- experiments: model references, aliases, tags, filters, comparisons ---- */

/* Whether s[0..n) is 1..max characters of a model name's set plus extra. */
static int spec_name_chars(const char *s, size_t n, size_t max, const char *extra)
{
    if (n == 0 || n > max) return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-' || (c && strchr(extra, c))))
            return 0;
    }
    return 1;
}

spec_status spec_parse_model_ref(const char *field, const char *value, char *ref, spec_errors *err)
{
    size_t n = value ? strlen(value) : 0;
    const char *at = value ? strchr(value, '@') : NULL;
    size_t head = at ? (size_t)(at - value) : n;
    int ok = value && spec_name_chars(value, head, SPEC_NAME_MAX + 4, "") &&
             (!at || (strncmp(value, "mdl_", 4) != 0 &&
                      spec_name_chars(at + 1, n - head - 1, SPEC_NAME_MAX, "")));
    ref[0] = '\0';
    if (!ok) {
        spec_errors_add(err, field,
                        "%s must be a model id, a name, name@version or name@alias (names and "
                        "aliases: 1 to %d characters of A-Z a-z 0-9 . _ -)",
                        field, SPEC_NAME_MAX);
        return SPEC_INVALID;
    }
    memcpy(ref, value, n + 1);
    return SPEC_OK;
}

spec_status spec_parse_alias(const char *value, char *alias, spec_errors *err)
{
    size_t n = value ? strlen(value) : 0;
    alias[0] = '\0';
    if (!value || !spec_name_chars(value, n, SPEC_NAME_MAX, "") ||
        strspn(value, "0123456789") == n) {
        spec_errors_add(err, "alias",
                        "alias must be 1 to %d characters of A-Z a-z 0-9 . _ -, not all digits "
                        "(those address versions)",
                        SPEC_NAME_MAX);
        return SPEC_INVALID;
    }
    memcpy(alias, value, n + 1);
    return SPEC_OK;
}

/* One tag: 1 to SPEC_TAG_MAX of the tag characters. */
static int spec_tag_ok(const char *t)
{
    return t && spec_name_chars(t, strlen(t), SPEC_TAG_MAX, ":=/");
}

#define SPEC_TAG_RULE "1 to 32 characters of A-Z a-z 0-9 . _ - : = /"

/* The tags array of a PATCH into a JSON array text *out (malloc'd). */
static int spec_parse_tag_list(const json_t *v, char **out, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    size_t i;
    json_t *t;
    if (!json_is_array(v) || json_array_size(v) > SPEC_TAGS_MAX) {
        spec_errors_add(err, "tags", "tags must be a list of at most %d strings", SPEC_TAGS_MAX);
        return -1;
    }
    int bad = 0;
    json_array_foreach(v, i, t) {
        snprintf(field, sizeof field, "tags[%zu]", i);
        if (!spec_tag_ok(json_string_value(t))) {
            spec_errors_add(err, field, "%s must be %s", field, SPEC_TAG_RULE);
            bad = -1;
            continue;
        }
        for (size_t k = 0; k < i; k++)
            if (json_equal(t, json_array_get(v, k))) {
                spec_errors_add(err, field, "%s repeats tags[%zu]", field, k);
                bad = -1;
            }
    }
    if (!bad && !(*out = json_dumps(v, JSON_COMPACT))) bad = -1;
    return bad;
}

spec_status spec_parse_meta(const json_t *root, spec_meta *out, spec_errors *err)
{
    static const char *const keys[] = {"tags", "notes", NULL};
    memset(out, 0, sizeof *out);
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the body must be a JSON object with tags and/or notes");
        return SPEC_INVALID;
    }
    int bad = spec_known_keys(root, "", keys, err);
    const json_t *tags = json_object_get(root, "tags"), *notes = json_object_get(root, "notes");
    if (tags && spec_parse_tag_list(tags, &out->tags, err)) bad = -1;
    if (notes && !json_is_null(notes) &&
        (!json_is_string(notes) || json_string_length(notes) > SPEC_NOTES_MAX)) {
        spec_errors_add(err, "notes", "notes must be a string of at most %d bytes, or null",
                        SPEC_NOTES_MAX);
        bad = -1;
    } else if (notes) {
        out->set_notes = 1;
        if (json_is_string(notes) && !(out->notes = strdup(json_string_value(notes)))) bad = -1;
    }
    if (!bad && !tags && !notes) {
        spec_errors_add(err, "", "the body must set tags or notes");
        bad = -1;
    }
    return bad ? SPEC_INVALID : SPEC_OK;
}

void spec_meta_free(spec_meta *m)
{
    free(m->tags);
    free(m->notes);
    m->tags = m->notes = NULL;
}

/* Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's
** days_from_civil), so that no time zone or locale is involved. */
static long long spec_days_from_civil(long long y, int m, int d)
{
    y -= m <= 2;
    long long era = (y >= 0 ? y : y - 399) / 400;
    long long yoe = y - era * 400;
    long long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    long long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

/* The inverse, into *y, *m, *d. */
static void spec_civil_from_days(long long z, long long *y, int *m, int *d)
{
    z += 719468;
    long long era = (z >= 0 ? z : z - 146096) / 146097;
    long long doe = z - era * 146097;
    long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    long long mp = (5 * doy + 2) / 153;
    *d = (int)(doy - (153 * mp + 2) / 5 + 1);
    *m = (int)(mp < 10 ? mp + 3 : mp - 9);
    *y = yoe + era * 400 + (*m <= 2);
}

/* n digits at *p into *v (advancing *p); -1 when they are not digits. */
static int spec_digits(const char **p, int n, int *v)
{
    *v = 0;
    for (int i = 0; i < n; i++, (*p)++) {
        if (**p < '0' || **p > '9') return -1;
        *v = *v * 10 + (**p - '0');
    }
    return 0;
}

/* "YYYY-MM-DD[THH:MM:SS[.fff...](Z|+HH:MM|-HH:MM)]" as ms since the epoch. */
static int spec_rfc3339_ms(const char *s, long long *ms)
{
    int y, mo, d, h = 0, mi = 0, se = 0, frac = 0, oh = 0, om = 0, sign = 0;
    const char *p = s;
    if (spec_digits(&p, 4, &y) || *p++ != '-' || spec_digits(&p, 2, &mo) || *p++ != '-' ||
        spec_digits(&p, 2, &d))
        return -1;
    if (*p == 'T' || *p == 't' || *p == ' ') {
        p++;
        if (spec_digits(&p, 2, &h) || *p++ != ':' || spec_digits(&p, 2, &mi) || *p++ != ':' ||
            spec_digits(&p, 2, &se))
            return -1;
        if (*p == '.') {
            int k = 0;
            for (p++; *p >= '0' && *p <= '9'; p++, k++)
                if (k < 3) frac = frac * 10 + (*p - '0');
            if (k == 0) return -1;
            for (; k < 3; k++) frac *= 10;
        }
        if (*p == 'Z' || *p == 'z') {
            p++;
        } else if (*p == '+' || *p == '-') {
            sign = *p++ == '-' ? -1 : 1;
            if (spec_digits(&p, 2, &oh) || *p++ != ':' || spec_digits(&p, 2, &om)) return -1;
        } else {
            return -1;
        }
    }
    if (*p || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || se > 60 || oh > 23 ||
        om > 59)
        return -1;
    long long days = spec_days_from_civil(y, mo, d);
    *ms = ((days * 24 + h) * 60 + mi) * 60000LL + se * 1000LL + frac -
          sign * (oh * 60 + om) * 60000LL;
    return 0;
}

spec_status spec_parse_time(const char *field, const char *value, char *out, spec_errors *err)
{
    long long ms, y;
    int m, d;
    out[0] = '\0';
    if (!value || spec_rfc3339_ms(value, &ms)) {
        spec_errors_add(err, field,
                        "%s must be an RFC 3339 time such as 2026-12-16T04:00:00Z (or a date)",
                        field);
        return SPEC_INVALID;
    }
    long long day = (ms >= 0 ? ms : ms - 86399999) / 86400000, rest = ms - day * 86400000;
    spec_civil_from_days(day, &y, &m, &d);
    if (y < 0 || y > 9999) y = y < 0 ? 0 : 9999; /* the 4-digit years of RFC 3339 */
    snprintf(out, SPEC_TIME_MAX, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", (int)y, m % 100, d % 100,
             (int)(rest / 3600000) % 100, (int)(rest / 60000 % 60), (int)(rest / 1000 % 60),
             (int)(rest % 1000));
    return SPEC_OK;
}

/* ?status= of a simulation list: an ode_status name into *code. */
static int spec_parse_sim_status(const char *value, int *code, spec_errors *err)
{
    for (int s = ODE_SUCCESS; s <= ODE_EVENT; s++)
        if (!strcmp(value, ode_status_name((ode_status)s))) {
            *code = s;
            return 0;
        }
    spec_errors_add(err, "status",
                    "status must be a solver status (success, step_limit, step_underflow, "
                    "nonfinite, ...), got \"%.40s\"",
                    value);
    return -1;
}

/* A filter the list does not take. */
static int spec_filter_refused(const char *field, spec_errors *err)
{
    spec_errors_add(err, field, "%s is not a filter of this list", field);
    return -1;
}

/* ?status= by the kind of list (allowed). */
static int spec_filter_status(const char *status, int allowed, spec_filter *out, spec_errors *err)
{
    if (!status) return 0;
    if (allowed & SPEC_FILTER_SIM_STATUS)
        return spec_parse_sim_status(status, &out->status_code, err);
    if (!(allowed & SPEC_FILTER_STATE)) return spec_filter_refused("status", err);
    return spec_parse_model_status(status, &out->status, err) ? -1 : 0;
}

/* The ?tag= values as a JSON array text. */
static int spec_filter_tags(const char *const *tags, int n, spec_filter *out, spec_errors *err)
{
    if (n == 0) return 0;
    json_t *a = json_array();
    int bad = n > SPEC_TAGS_MAX;
    if (bad) spec_errors_add(err, "tag", "at most %d tag filters", SPEC_TAGS_MAX);
    for (int i = 0; i < n && !bad; i++) {
        if (!spec_tag_ok(tags[i])) {
            spec_errors_add(err, "tag", "tag must be %s, got \"%.40s\"", SPEC_TAG_RULE, tags[i]);
            bad = 1;
        } else {
            json_array_append_new(a, json_string(tags[i]));
        }
    }
    if (!bad && !(out->tags = json_dumps(a, JSON_COMPACT))) bad = 1;
    json_decref(a);
    return bad ? -1 : 0;
}

spec_status spec_parse_filter(const char *const *tags, int n_tags, const char *status,
                              const char *name_prefix, const char *after, const char *before,
                              int allowed, spec_filter *out, spec_errors *err)
{
    memset(out, 0, sizeof *out);
    out->status_code = -1;
    int bad = spec_filter_tags(tags, n_tags, out, err);
    bad |= spec_filter_status(status, allowed, out, err);
    if (name_prefix && !(allowed & SPEC_FILTER_NAME)) {
        bad |= spec_filter_refused("name_prefix", err);
    } else if (name_prefix) {
        if (!spec_name_chars(name_prefix, strlen(name_prefix), SPEC_NAME_MAX, "")) {
            spec_errors_add(err, "name_prefix",
                            "name_prefix must be 1 to %d characters of A-Z a-z 0-9 . _ -",
                            SPEC_NAME_MAX);
            bad = -1;
        } else {
            snprintf(out->name_prefix, sizeof out->name_prefix, "%s", name_prefix);
        }
    }
    if (after && spec_parse_time("created_after", after, out->created_after, err)) bad = -1;
    if (before && spec_parse_time("created_before", before, out->created_before, err)) bad = -1;
    return bad ? SPEC_INVALID : SPEC_OK;
}

void spec_filter_free(spec_filter *f)
{
    free(f->tags);
    f->tags = NULL;
}

spec_status spec_check_bulk_filter(const spec_filter *f, spec_errors *err)
{
    if (f->tags || f->created_after[0] || f->created_before[0] || f->name_prefix[0] || f->status)
        return SPEC_OK;
    spec_errors_add(err, "",
                    "a bulk delete needs at least one filter (tag, status, name_prefix, "
                    "created_after or created_before); it never deletes everything");
    return SPEC_INVALID;
}

/* "models" of a comparison: 1..SPEC_COMPARE_MAX distinct references. */
static int spec_comparison_models(const json_t *v, spec_comparison *out, spec_errors *err)
{
    char field[SPEC_FIELD_MAX];
    size_t i;
    json_t *m;
    if (!json_is_array(v) || json_array_size(v) < 1 || json_array_size(v) > SPEC_COMPARE_MAX) {
        spec_errors_add(err, "models", "models must be a list of 1 to %d model references",
                        SPEC_COMPARE_MAX);
        return -1;
    }
    int bad = 0;
    json_array_foreach(v, i, m) {
        snprintf(field, sizeof field, "models[%zu]", i);
        if (spec_parse_model_ref(field, json_string_value(m), out->models[i], err)) bad = -1;
        for (size_t k = 0; !bad && k < i; k++)
            if (!strcmp(out->models[k], out->models[i])) {
                spec_errors_add(err, field, "%s repeats models[%zu]", field, k);
                bad = -1;
            }
    }
    out->n = (int)json_array_size(v);
    return bad;
}

spec_status spec_parse_comparison(const json_t *root, const spec_limits *lim, spec_comparison *out,
                                  spec_errors *err)
{
    static const char *const keys[] = {"models", "against", "n_points", NULL};
    spec_limits defaults;
    if (!lim) {
        spec_limits_default(&defaults);
        lim = &defaults;
    }
    memset(out, 0, sizeof *out);
    snprintf(out->against, sizeof out->against, "reference");
    out->n_points = 1001;
    if (!json_is_object(root)) {
        spec_errors_add(err, "", "the comparison must be a JSON object");
        return SPEC_INVALID;
    }
    int bad = spec_known_keys(root, "", keys, err);
    bad |= spec_comparison_models(json_object_get(root, "models"), out, err);
    const json_t *ag = json_object_get(root, "against");
    const char *a = json_string_value(ag);
    if (ag &&
        (!a ||
         (strcmp(a, "reference") != 0 && strncmp(a, "sim_", 4) != 0 && strncmp(a, "ds_", 3) != 0) ||
         strlen(a) > SPEC_ID_MAX)) {
        spec_errors_add(err, "against",
                        "against must be \"reference\", a simulation id (sim_...) or a dataset "
                        "id (ds_...)");
        bad = -1;
    } else if (a) {
        snprintf(out->against, sizeof out->against, "%s", a);
    }
    const json_t *np = json_object_get(root, "n_points");
    if (np) {
        double d = json_number_value(np);
        if (!json_is_number(np) || d != floor(d) || d < 2 || d > (double)lim->max_points) {
            spec_errors_add(err, "n_points", "n_points must be an integer from 2 to %zu",
                            lim->max_points);
            bad = -1;
        } else {
            out->n_points = (size_t)d;
        }
    }
    return bad ? SPEC_INVALID : SPEC_OK;
}
