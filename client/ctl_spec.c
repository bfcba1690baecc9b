/*
** ctl_spec.c: standard cases, spec files, path setter (see ctl_spec.h).
*/
#include "ctl_spec.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Mirrors data/cases.json (checked by tests/ctl). */
static const ctl_case ctl_case_table[] = {
    {"case1", "small amplitude, nearly linear", {0.05, 0.05, 0.0, 0.0}},
    {"case2", "asymmetric start, opposite signs", {0.10, -0.20, 0.0, 0.0}},
    {"case3", "initial velocities, moderate angle", {0.0, 0.5, 0.5, 0.0}},
    {"case4", "high energy, strongly nonlinear", {0.30, 1.00, 0.0, 0.0}},
    {"case5", "strong excitation, large swing", {0.50, 2.00, 0.0, 0.0}},
};
#define CTL_NCASES        (sizeof ctl_case_table / sizeof ctl_case_table[0])
#define CTL_CASE_T_END    10.0
#define CTL_CASE_N_POINTS 1001

const ctl_case *ctl_cases(size_t *n)
{
    *n = CTL_NCASES;
    return ctl_case_table;
}

/* The standard parameter set, sent explicitly so that a case means the
** same thing whatever the server's defaults become. */
static json_t *ctl_case_params(void)
{
    return json_pack("{s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:f}", "M", 1.0, "m", 0.5, "l",
                     1.0, "k1", 5.0, "k2", 5.0, "g", 9.81, "c_x", 0.0, "c_theta", 0.0, "F0", 0.0,
                     "Omega", 0.0);
}

static json_t *ctl_vec4(const double *v)
{
    return json_pack("[f, f, f, f]", v[0], v[1], v[2], v[3]);
}

json_t *ctl_case_spec(const char *name)
{
    for (size_t i = 0; i < CTL_NCASES; i++) {
        if (strcmp(ctl_case_table[i].name, name) != 0) continue;
        return json_pack("{s:o, s:o, s:[f, f], s:i}", "params", ctl_case_params(), "y0",
                         ctl_vec4(ctl_case_table[i].y0), "t_span", 0.0, CTL_CASE_T_END, "n_points",
                         CTL_CASE_N_POINTS);
    }
    return NULL;
}

json_t *ctl_cases_json(void)
{
    json_t *list = json_array();
    for (size_t i = 0; list && i < CTL_NCASES; i++) {
        const ctl_case *c = &ctl_case_table[i];
        json_array_append_new(list, json_pack("{s:s, s:s, s:o}", "name", c->name, "note", c->note,
                                              "y0", ctl_vec4(c->y0)));
    }
    return json_pack("{s:o, s:[f, f], s:i, s:o}", "params", ctl_case_params(), "t_span", 0.0,
                     CTL_CASE_T_END, "n_points", CTL_CASE_N_POINTS, "cases", list);
}

json_t *ctl_spec_load(const char *path, char *err, size_t errlen)
{
    json_error_t je;
    json_t *root = !strcmp(path, "-") ? json_loadf(stdin, 0, &je) : json_load_file(path, 0, &je);
    if (!root) {
        if (je.line > 0)
            snprintf(err, errlen, "%s:%d: %s", path, je.line, je.text);
        else
            snprintf(err, errlen, "%s", je.text); /* cannot open: jansson names the file */
        return NULL;
    }
    if (!json_is_object(root)) {
        snprintf(err, errlen, "%s: the spec must be a JSON object", path);
        json_decref(root);
        return NULL;
    }
    return root;
}

/* y0 as {x, theta, v, omega} -> [x, theta, v, omega], in place. */
static void ctl_spec_y0_array(json_t *obj)
{
    static const char *const names[] = {"x", "theta", "v", "omega"};
    json_t *y0 = json_object_get(obj, "y0");
    if (!json_is_object(y0)) return;
    json_t *arr = json_array();
    for (int i = 0; i < 4; i++) {
        json_t *v = json_object_get(y0, names[i]);
        json_array_append_new(arr, v ? json_incref(v) : json_real(0.0));
    }
    json_object_set_new(obj, "y0", arr);
}

/* One path segment: its name (copied to key) and array index (-1: none).
** Returns the rest of the path after the segment, or NULL when malformed. */
static const char *ctl_spec_segment(const char *path, char *key, size_t keylen, long *index)
{
    size_t n = strcspn(path, ".[");
    if (n == 0 || n >= keylen) return NULL;
    memcpy(key, path, n);
    key[n] = '\0';
    path += n;
    *index = -1;
    if (*path == '[') {
        char *end;
        *index = strtol(path + 1, &end, 10);
        if (end == path + 1 || *end != ']' || *index < 0) return NULL;
        path = end + 1;
    }
    if (*path == '.') path++;
    return path;
}

int ctl_spec_set(json_t *root, const char *path, json_t *val)
{
    char key[64];
    long index;
    json_t *node = root;
    while (json_is_object(node)) {
        const char *rest = ctl_spec_segment(path, key, sizeof key, &index);
        if (!rest) break;
        if (!strcmp(key, "y0")) ctl_spec_y0_array(node);
        if (index >= 0) {
            json_t *arr = json_object_get(node, key);
            if (*rest || !json_is_array(arr) || (size_t)index >= json_array_size(arr)) break;
            return json_array_set_new(arr, (size_t)index, val);
        }
        if (!*rest) return json_object_set_new(node, key, val);
        json_t *child = json_object_get(node, key);
        if (!child) {
            child = json_object();
            if (json_object_set_new(node, key, child)) break;
        }
        node = child;
        path = rest;
    }
    json_decref(val);
    return -1;
}
