/*
** test_presets.c: GET /v1/presets (server/api_presets.c) says what the
** trainer does: every value is core's preset, every bound core's field
** table, and the default is the preset a spec without "preset" trains.
*/
#include <math.h>
#include <string.h>

#include "api_presets.h"
#include "pinn.h"
#include "spec.h"
#include "unit.h"

/* The item of doc named name, or NULL. */
static const json_t *presets_item(const json_t *doc, const char *name)
{
    size_t i;
    const json_t *it;
    json_array_foreach(json_object_get(doc, "items"), i, it) {
        if (!strcmp(json_string_value(json_object_get(it, "name")), name)) return it;
    }
    return NULL;
}

TEST(presets_values_are_cores_presets)
{
    json_t *doc = api_presets_doc();
    size_t nf, np = 0;
    const pinn_config_field *fields = pinn_config_fields(&nf);
    CHECK(doc);
    for (const char *const *p = pinn_preset_names; *p; p++, np++) {
        pinn_config cfg;
        const json_t *it = presets_item(doc, *p);
        CHECK_MSG(it && !pinn_config_preset(*p, &cfg), "preset %s is not listed", *p);
        for (size_t i = 0; i < nf; i++) {
            const json_t *v =
                json_object_get(json_object_get(it, fields[i].section), fields[i].name);
            double want = pinn_config_field_get(&cfg, &fields[i]);
            double got = json_is_boolean(v) ? (double)json_is_true(v) : json_number_value(v);
            CHECK_MSG(v && got == want, "%s %s.%s: listed %g, the preset has %g", *p,
                      fields[i].section, fields[i].name, got, want);
        }
    }
    CHECK(json_array_size(json_object_get(doc, "items")) == np);
    json_decref(doc);
}

TEST(presets_fields_are_the_table)
{
    json_t *doc = api_presets_doc();
    size_t nf;
    const pinn_config_field *fields = pinn_config_fields(&nf);
    const json_t *list = json_object_get(doc, "fields");
    CHECK(doc && json_array_size(list) == nf);
    for (size_t i = 0; i < nf; i++) {
        const json_t *f = json_array_get(list, i);
        const json_t *lo = json_object_get(f, "minimum"), *hi = json_object_get(f, "maximum");
        int is_bool = fields[i].kind == PINN_FIELD_BOOL;
        CHECK(!strcmp(json_string_value(json_object_get(f, "name")), fields[i].name));
        CHECK(!strcmp(json_string_value(json_object_get(f, "section")), fields[i].section));
        CHECK_MSG(is_bool || !isfinite(fields[i].min) ? json_is_null(lo)
                                                      : json_number_value(lo) == fields[i].min,
                  "%s minimum", fields[i].name);
        CHECK_MSG(is_bool || !isfinite(fields[i].max) ? json_is_null(hi)
                                                      : json_number_value(hi) == fields[i].max,
                  "%s maximum", fields[i].name);
        CHECK(json_is_true(json_object_get(f, "exclusive_minimum")) == !!fields[i].min_open);
        CHECK(strlen(json_string_value(json_object_get(f, "rule"))) > 0);
    }
    json_decref(doc);
}

TEST(presets_default_is_what_a_spec_without_preset_trains)
{
    json_t *doc = api_presets_doc();
    const char *body = "{\"simulation\": {\"y0\": [0.3, 1, 0, 0], \"t_span\": [0, 10]}}";
    spec_errors err = {0};
    spec_training t;
    json_t *root = spec_load(body, strlen(body), &err);
    CHECK(doc && root);
    CHECK(spec_parse_training(root, NULL, 0, &t, &err) == SPEC_OK);
    const char *def = json_string_value(json_object_get(doc, "default"));
    const json_t *it = presets_item(doc, def ? def : "");
    CHECK_MSG(def && !strcmp(def, t.preset), "default %s, a spec without preset trains %s", def,
              t.preset);
    CHECK(it && json_is_true(json_object_get(it, "default")));
    spec_training_free(&t);
    json_decref(root);
    json_decref(doc);
}
