/*
** test_limits.c: every limit of a training field comes from core's table
** (pinn_config_fields), and the layers agree with it: server/openapi.json
** states the same bounds, and the spec parser accepts each bound and
** refuses one step beyond it with a message that names the field. Also the
** simulation spec's fixed bounds (rtol, atol, the methods) and the lengths
** of names and request ids.
*/
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "spec.h"
#include "store.h"
#include "pinn_inv.h"
#include "unit.h"

/* components.schemas.NAME of server/openapi.json (tests run from the
** repository root); *doc receives the document to json_decref. */
static const json_t *openapi_schema(const char *name, json_t **doc)
{
    json_error_t jerr;
    *doc = json_load_file("server/openapi.json", 0, &jerr);
    return json_object_get(json_object_get(json_object_get(*doc, "components"), "schemas"), name);
}

/* 1 when schema key `key` states bound b as it should: present with value
** b when `want`, absent otherwise. */
static int openapi_bound(const json_t *prop, const char *key, int want, double b)
{
    const json_t *v = json_object_get(prop, key);
    if (!want) return v == NULL;
    return json_is_number(v) && json_number_value(v) == b;
}

/* Why prop does not state f's type and bounds, or NULL. */
static const char *openapi_mismatch(const json_t *prop, const pinn_config_field *f)
{
    static const char *const types[] = {"integer", "integer", "number", "boolean", "integer"};
    const char *type = json_string_value(json_object_get(prop, "type"));
    int b = f->kind != PINN_FIELD_BOOL; /* a boolean states no bounds */
    if (!json_is_object(prop)) return "no such property";
    if (!type || strcmp(type, types[f->kind])) return "type";
    if (json_object_get(prop, "enum")) return "enum (the table has none)";
    if (!openapi_bound(prop, "minimum", b && isfinite(f->min) && !f->min_open, f->min))
        return "minimum";
    if (!openapi_bound(prop, "exclusiveMinimum", b && isfinite(f->min) && f->min_open, f->min))
        return "exclusiveMinimum";
    if (!openapi_bound(prop, "maximum", b && isfinite(f->max) && !f->max_open, f->max))
        return "maximum";
    if (!openapi_bound(prop, "exclusiveMaximum", b && isfinite(f->max) && f->max_open, f->max))
        return "exclusiveMaximum";
    return NULL;
}

/* The fields of one section of the spec are the table's, and no others. */
static const char *openapi_section_extra(const json_t *spec, const char *section)
{
    const json_t *sec = json_object_get(spec, section);
    const char *key;
    json_t *v;
    if (!json_is_false(json_object_get(sec, "additionalProperties")))
        return "additionalProperties is not false";
    json_object_foreach(json_object_get(sec, "properties"), key, v) {
        if (!pinn_config_field_find(section, key)) return key;
    }
    return NULL;
}

TEST(limits_openapi_training_fields_match_the_table)
{
    json_t *doc;
    const json_t *spec = json_object_get(openapi_schema("TrainingSpec", &doc), "properties");
    size_t n;
    const pinn_config_field *fields = pinn_config_fields(&n);
    const char *why = spec ? NULL : "no components.schemas.TrainingSpec.properties";
    for (size_t i = 0; i < n && !why; i++) {
        const pinn_config_field *f = &fields[i];
        const json_t *sec = json_object_get(json_object_get(spec, f->section), "properties");
        why = openapi_mismatch(json_object_get(sec, f->name), f);
        if (why) {
            json_decref(doc);
            CHECK_MSG(0, "server/openapi.json %s.%s: %s differs from core's table", f->section,
                      f->name, why);
        }
    }
    const char *extra = why ? NULL : openapi_section_extra(spec, "network");
    if (!extra && !why) extra = openapi_section_extra(spec, "training");
    /* the presets' enum is the list of preset names */
    const json_t *presets = json_object_get(json_object_get(spec, "preset"), "enum");
    size_t np = 0;
    while (pinn_preset_names[np]) np++;
    int same = json_array_size(presets) == np;
    for (size_t i = 0; same && i < np; i++) {
        const char *name = json_string_value(json_array_get(presets, i));
        same = name && !strcmp(name, pinn_preset_names[i]);
    }
    json_decref(doc);
    CHECK_MSG(!why, "server/openapi.json: %s", why);
    CHECK_MSG(!extra, "server/openapi.json network/training: %s is not in core's table", extra);
    CHECK_MSG(same, "server/openapi.json preset: enum differs from pinn_preset_names");
}

TEST(limits_openapi_pinn_fit_fields_match_the_table)
{
    json_t *doc;
    const json_t *sch = openapi_schema("PinnFitSettings", &doc);
    const json_t *props = json_object_get(sch, "properties");
    size_t n;
    const pinn_config_field *fields = pinn_inv_fields(&n);
    const char *why = props ? NULL : "no components.schemas.PinnFitSettings.properties", *name = "";
    for (size_t i = 0; i < n && !why; i++) {
        name = fields[i].name;
        why = openapi_mismatch(json_object_get(props, name), &fields[i]);
    }
    const char *extra = NULL, *key;
    json_t *v;
    json_object_foreach((json_t *)props, key, v) {
        int found = 0;
        for (size_t i = 0; i < n; i++) found |= !strcmp(fields[i].name, key);
        if (!found) extra = key;
    }
    int closed = json_is_false(json_object_get(sch, "additionalProperties"));
    json_decref(doc);
    CHECK_MSG(!why, "server/openapi.json PinnFitSettings.%s: %s differs from pinn_inv_fields", name,
              why);
    CHECK_MSG(!extra, "server/openapi.json PinnFitSettings.%s is not in pinn_inv_fields", extra);
    CHECK(closed);
}

/* ---- the parser at each bound ---- */

/* A training spec that needs little memory, with one field set to text. */
static void bound_body(const pinn_config_field *f, const char *text, char *buf, size_t size)
{
    static const char *const base[][2] = {{"network", "hidden_layers"},
                                          {"network", "width"},
                                          {"training", "lbfgs_history"},
                                          {"training", "n_collocation"}};
    static const char *const base_value[] = {"1", "8", "1", "10"};
    char net[256] = "", tr[256] = "";
    for (size_t i = 0; i < sizeof base / sizeof base[0]; i++) {
        if (!strcmp(base[i][1], f->name)) continue;
        char *s = !strcmp(base[i][0], "network") ? net : tr;
        size_t used = strlen(s);
        snprintf(s + used, 256 - used, "%s\"%s\":%s", used ? "," : "", base[i][1], base_value[i]);
    }
    char *s = !strcmp(f->section, "network") ? net : tr;
    size_t used = strlen(s);
    snprintf(s + used, 256 - used, "%s\"%s\":%s", used ? "," : "", f->name, text);
    snprintf(buf, size,
             "{\"simulation\":{\"y0\":[0.3,1,0,0],\"t_span\":[0,10],\"n_points\":101},"
             "\"network\":{%s},\"training\":{%s}}",
             net, tr);
}

/* Parse the spec with f = text: 0 when accepted (and f holds want), 1 when
** refused with an error on f that names it, -1 otherwise (printed). */
static int bound_try(const pinn_config_field *f, const char *text, double want)
{
    char body[1024], field[SPEC_FIELD_MAX];
    spec_errors err = {0};
    spec_training t;
    bound_body(f, text, body, sizeof body);
    snprintf(field, sizeof field, "%s.%s", f->section, f->name);
    json_t *root = spec_load(body, strlen(body), &err);
    spec_status st = root ? spec_parse_training(root, NULL, 0, &t, &err) : SPEC_MALFORMED;
    json_decref(root);
    double got = st == SPEC_OK ? pinn_config_field_get(&t.config, f) : 0;
    if (root) spec_training_free(&t);
    if (st == SPEC_OK && got == want) return 0;
    if (st == SPEC_INVALID && err.n == 1 && !strcmp(err.e[0].field, field) &&
        strstr(err.e[0].message, field))
        return 1;
    printf("    %s = %s: status %d, %d errors%s%s\n", field, text, (int)st, err.n,
           err.n ? ", first: " : "", err.n ? err.e[0].message : "");
    return -1;
}

/* "%.17g" of v (or %.0f for the integer kinds) into buf. */
static const char *bound_text(const pinn_config_field *f, double v, char *buf, size_t size)
{
    snprintf(buf, size, f->kind == PINN_FIELD_REAL ? "%.17g" : "%.0f", v);
    return buf;
}

/* One bound b of f (lower when dir < 0): b itself (refused when open), one
** step outward refused, one step inward accepted when b is open. */
static int bound_check(const pinn_config_field *f, double b, int open, int dir)
{
    char text[64];
    double out = f->kind == PINN_FIELD_REAL ? nextafter(b, dir * INFINITY) : b + dir;
    double in = f->kind == PINN_FIELD_REAL ? nextafter(b, -dir * INFINITY) : b - dir;
    if (isinf(b)) /* no bound: only finite numbers */
        return bound_try(f, dir > 0 ? "Infinity" : "-Infinity", 0) == 1;
    if (bound_try(f, bound_text(f, b, text, sizeof text), b) != open) return 0;
    if (open && bound_try(f, bound_text(f, in, text, sizeof text), in) != 0) return 0;
    return bound_try(f, bound_text(f, out, text, sizeof text), 0) == 1;
}

TEST(limits_spec_accepts_each_bound_and_refuses_one_step_beyond)
{
    size_t n;
    const pinn_config_field *fields = pinn_config_fields(&n);
    CHECK(n > 0);
    for (size_t i = 0; i < n; i++) {
        const pinn_config_field *f = &fields[i];
        if (f->kind == PINN_FIELD_BOOL) {
            CHECK_MSG(bound_try(f, "true", 1) == 0 && bound_try(f, "false", 0) == 0 &&
                          bound_try(f, "1", 0) == 1,
                      "%s.%s: true/false", f->section, f->name);
            continue;
        }
        /* integers have closed, finite bounds (spec_count's) */
        CHECK_MSG(f->kind == PINN_FIELD_REAL ||
                      (!f->min_open && !f->max_open && isfinite(f->min) && isfinite(f->max)),
                  "%s.%s: an integer field with an open or infinite bound", f->section, f->name);
        CHECK_MSG(bound_check(f, f->min, f->min_open, -1), "%s.%s: lower bound %g", f->section,
                  f->name, f->min);
        CHECK_MSG(bound_check(f, f->max, f->max_open, +1), "%s.%s: upper bound %g", f->section,
                  f->name, f->max);
    }
}

TEST(limits_validate_names_the_field_with_the_tables_bounds)
{
    size_t n;
    const pinn_config_field *fields = pinn_config_fields(&n);
    for (size_t i = 0; i < n; i++) {
        const pinn_config_field *f = &fields[i];
        pinn_config c;
        char why[128], rule[128];
        pinn_config_default(&c);
        pinn_config_field_set(&c, f, f->max_open || isinf(f->max) ? f->max : f->max + 1);
        if (isinf(f->max)) pinn_config_field_set(&c, f, f->min - 1);
        if (f->kind == PINN_FIELD_REAL && isinf(f->max) && !isinf(f->min))
            pinn_config_field_set(&c, f, f->min_open ? f->min : nextafter(f->min, -INFINITY));
        const char *bad = pinn_config_validate(&c, why, sizeof why);
        pinn_config_field_rule(f, rule, sizeof rule);
        CHECK_MSG(bad && !strcmp(bad, f->name) && !strcmp(why, rule), "%s: validate says %s %s",
                  f->name, bad ? bad : "(valid)", bad ? why : "");
    }
    pinn_config c;
    char why[128];
    pinn_config_default(&c);
    c.lambda_data = c.lambda_physics = c.lambda_ic = 0;
    CHECK(!strcmp(pinn_config_validate(&c, why, sizeof why), "lambda_data") &&
          strstr(why, "must not all be 0"));
}

/* ---- the simulation spec's fixed bounds and the name lengths ---- */

/* 1 when the simulation spec {y0, t_span, key: text} parses. */
static int sim_accepts(const char *key, const char *text)
{
    char body[256];
    spec_errors err = {0};
    sim_spec s;
    snprintf(body, sizeof body, "{\"y0\":[0,1,0,0],\"t_span\":[0,1],\"%s\":%s}", key, text);
    json_t *root = spec_load(body, strlen(body), &err);
    spec_status st = root ? spec_parse_simulation(root, NULL, &s, NULL, &err) : SPEC_MALFORMED;
    json_decref(root);
    if (root) sim_spec_free(&s);
    return st == SPEC_OK;
}

TEST(limits_openapi_simulation_bounds_and_name_lengths)
{
    json_t *doc;
    const json_t *sim = json_object_get(openapi_schema("SimulationSpec", &doc), "properties");
    const json_t *methods = json_object_get(json_object_get(sim, "method"), "enum");
    int same = json_array_size(methods) == ODE_N_METHODS;
    for (int m = 0; same && m < ODE_N_METHODS; m++) {
        const char *name = json_string_value(json_array_get(methods, (size_t)m));
        same = name && !strcmp(name, ode_method_name((ode_method)m));
    }
    const json_t *rtol = json_object_get(sim, "rtol");
    const json_t *atol = json_object_get(json_object_get(sim, "atol"), "oneOf");
    int rtol_ok = openapi_bound(rtol, "minimum", 1, SPEC_RTOL_MIN) &&
                  openapi_bound(rtol, "exclusiveMaximum", 1, 1.0);
    int atol_ok =
        openapi_bound(json_array_get(atol, 0), "minimum", 1, 0.0) &&
        openapi_bound(json_object_get(json_array_get(atol, 1), "items"), "minimum", 1, 0.0);
    int rid_ok =
        openapi_bound(json_object_get(sim, "request_id"), "maxLength", 1, SPEC_REQUEST_ID_MAX);
    json_decref(doc);
    const json_t *tr = json_object_get(openapi_schema("TrainingSpec", &doc), "properties");
    int name_ok = openapi_bound(json_object_get(tr, "name"), "maxLength", 1, SPEC_NAME_MAX);
    rid_ok = rid_ok &&
             openapi_bound(json_object_get(tr, "request_id"), "maxLength", 1, SPEC_REQUEST_ID_MAX);
    json_decref(doc);
    CHECK_MSG(same, "server/openapi.json SimulationSpec.method: enum differs from ode's methods");
    CHECK_MSG(rtol_ok, "server/openapi.json SimulationSpec.rtol: bounds differ from spec.h");
    CHECK_MSG(atol_ok, "server/openapi.json SimulationSpec.atol: minimum must be 0");
    CHECK_MSG(rid_ok, "server/openapi.json request_id: maxLength differs from spec.h");
    CHECK_MSG(name_ok, "server/openapi.json TrainingSpec.name: maxLength differs from spec.h");
    /* the parser at the same bounds */
    char text[64];
    snprintf(text, sizeof text, "%.17g", SPEC_RTOL_MIN);
    CHECK(sim_accepts("rtol", text));
    snprintf(text, sizeof text, "%.17g", nextafter(SPEC_RTOL_MIN, 0));
    CHECK(!sim_accepts("rtol", text));
    snprintf(text, sizeof text, "%.17g", nextafter(1.0, 0));
    CHECK(sim_accepts("rtol", text) && !sim_accepts("rtol", "1"));
    CHECK(sim_accepts("atol", "0") && !sim_accepts("atol", "-5e-324"));
    for (int m = 0; m < ODE_N_METHODS; m++) {
        snprintf(text, sizeof text, "\"%s\"", ode_method_name((ode_method)m));
        CHECK_MSG(sim_accepts("method", text), "method %s refused", text);
    }
    /* a model name: SPEC_NAME_MAX characters, as the store keeps them */
    char name[SPEC_NAME_MAX + 2], out[SPEC_NAME_MAX + 1];
    spec_errors err = {0};
    memset(name, 'a', SPEC_NAME_MAX);
    name[SPEC_NAME_MAX] = '\0';
    CHECK(STORE_NAME_MAX == SPEC_NAME_MAX + 1);
    CHECK(spec_parse_model_name(name, out, &err) == SPEC_OK && !strcmp(out, name));
    strcat(name, "a");
    CHECK(spec_parse_model_name(name, out, &err) == SPEC_INVALID &&
          !strcmp(err.e[0].field, "name"));
}
