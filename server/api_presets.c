/*
** api_presets.c: the training presets and the field table as a document
** (see api_presets.h).
**
** A preset is expanded through spec_training_to_json, the function that
** writes a model's stored spec, so a preset here and the "network" and
** "training" of a model trained on it are the same text.
*/
#include "api_presets.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pinn.h"
#include "spec.h"

/* {"name", "default", "network", "training"} of preset name, or NULL. */
static json_t *api_preset_doc(const char *name)
{
    spec_training t;
    memset(&t, 0, sizeof t);
    if (pinn_config_preset(name, &t.config)) return NULL;
    snprintf(t.preset, sizeof t.preset, "%s", name);
    json_t *spec = spec_training_to_json(&t);
    json_t *doc = spec ? json_pack("{s:s, s:b, s:O, s:O}", "name", name, "default",
                                   !strcmp(name, SPEC_DEFAULT_PRESET), "network",
                                   json_object_get(spec, "network"), "training",
                                   json_object_get(spec, "training"))
                       : NULL;
    json_decref(spec);
    return doc;
}

/* A bound of f as JSON: null for "no bound" (an infinite one) and for a
** bool; whole for the integer kinds. */
static json_t *api_preset_bound(const pinn_config_field *f, double b)
{
    if (f->kind == PINN_FIELD_BOOL || !isfinite(b)) return json_null();
    return f->kind == PINN_FIELD_REAL ? json_real(b) : json_integer((json_int_t)b);
}

static json_t *api_preset_field_doc(const pinn_config_field *f)
{
    static const char *const types[] = {[PINN_FIELD_INT] = "integer",
                                        [PINN_FIELD_LONG] = "integer",
                                        [PINN_FIELD_REAL] = "number",
                                        [PINN_FIELD_BOOL] = "boolean",
                                        [PINN_FIELD_U64] = "integer"};
    char rule[160];
    pinn_config_field_rule(f, rule, sizeof rule);
    return json_pack("{s:s, s:s, s:s, s:o, s:o, s:b, s:b, s:s, s:s}", "section", f->section, "name",
                     f->name, "type", types[f->kind], "minimum", api_preset_bound(f, f->min),
                     "maximum", api_preset_bound(f, f->max), "exclusive_minimum", f->min_open,
                     "exclusive_maximum", f->max_open, "rule", rule, "description",
                     f->what ? f->what : "");
}

json_t *api_presets_doc(void)
{
    json_t *items = json_array(), *fields = json_array();
    int bad = !items || !fields;
    for (const char *const *p = pinn_preset_names; *p && !bad; p++)
        bad = json_array_append_new(items, api_preset_doc(*p)) != 0;
    size_t n = 0;
    const pinn_config_field *table = pinn_config_fields(&n);
    for (size_t i = 0; i < n && !bad; i++)
        bad = json_array_append_new(fields, api_preset_field_doc(&table[i])) != 0;
    if (bad) {
        json_decref(items);
        json_decref(fields);
        return NULL;
    }
    return json_pack("{s:s, s:o, s:o}", "default", SPEC_DEFAULT_PRESET, "items", items, "fields",
                     fields);
}

void api_presets_list(http_request *req, http_response *res)
{
    (void)req;
    json_t *doc = api_presets_doc();
    if (!doc) {
        http_problem(res, 500, "out of memory writing the presets", NULL);
        return;
    }
    http_reply_json(res, 200, doc);
}
