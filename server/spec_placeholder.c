/*
** spec_placeholder.c: PLACEHOLDER (see spec_placeholder.h): just enough of
** the training and prediction parsers to drive the daemon until the real
** ones land in spec.c.
*/
#include "spec_placeholder.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *section, *name;
    int kind; /* 0 int, 1 long, 2 real */
    size_t off;
} ph_field;

#define PH(sec, f, k) {sec, #f, k, offsetof(pinn_config, f)}
static const ph_field ph_fields[] = {
    PH("network", hidden_layers, 0), PH("network", width, 0), PH("network", time_features, 0),
    PH("training", pretrain_epochs, 1), PH("training", physics_epochs, 1),
    PH("training", lbfgs_iterations, 1), PH("training", lr, 2), PH("training", physics_lr, 2),
    PH("training", n_collocation, 0), PH("training", hard_ic, 0), PH("training", windows, 0),
    PH("training", lambda_physics, 2),
};
#define PH_N (sizeof ph_fields / sizeof ph_fields[0])

spec_status spec_parse_training(const json_t *root, const spec_limits *lim,
                                int allow_simulation_id, spec_training *out, spec_errors *err)
{
    memset(out, 0, sizeof *out);
    sim_spec_default(&out->simulation);
    const json_t *sim = json_object_get(root, "simulation");
    const char *sid = json_string_value(json_object_get(root, "simulation_id"));
    const char *preset = json_string_value(json_object_get(root, "preset"));
    const char *name = json_string_value(json_object_get(root, "name"));
    const char *rid = json_string_value(json_object_get(root, "request_id"));
    if (!json_is_object(root)) return spec_errors_add(err, "", "must be an object"), SPEC_INVALID;
    if (!!sim == !!(sid && allow_simulation_id))
        return spec_errors_add(err, "simulation", "give simulation or simulation_id"), SPEC_INVALID;
    if (sim) {
        if (spec_parse_simulation(sim, lim, &out->simulation, NULL, err)) return SPEC_INVALID;
        out->has_simulation = 1;
    } else {
        snprintf(out->simulation_id, sizeof out->simulation_id, "%s", sid);
    }
    snprintf(out->preset, sizeof out->preset, "%s", preset ? preset : "accurate");
    if (pinn_config_preset(out->preset, &out->config))
        return spec_errors_add(err, "preset", "preset unknown"), SPEC_INVALID;
    for (size_t i = 0; i < PH_N; i++) {
        const json_t *v = json_object_get(json_object_get(root, ph_fields[i].section), ph_fields[i].name);
        char *p = (char *)&out->config + ph_fields[i].off;
        if (!v) continue;
        if (ph_fields[i].kind == 0) *(int *)(void *)p = (int)json_number_value(v);
        else if (ph_fields[i].kind == 1) *(long *)(void *)p = (long)json_number_value(v);
        else *(double *)(void *)p = json_number_value(v);
    }
    const char *why, *bad = pinn_config_validate(&out->config, &why);
    if (bad) return spec_errors_add(err, bad, "%s %s", bad, why), SPEC_INVALID;
    if (name) snprintf(out->name, sizeof out->name, "%s", name);
    if (rid) snprintf(out->request_id, sizeof out->request_id, "%s", rid);
    return SPEC_OK;
}

void spec_training_free(spec_training *t)
{
    sim_spec_free(&t->simulation);
}

json_t *spec_training_to_json(const spec_training *t)
{
    json_t *doc = json_object(), *net = json_object(), *tr = json_object();
    for (size_t i = 0; i < PH_N; i++) {
        const char *p = (const char *)&t->config + ph_fields[i].off;
        json_t *v = ph_fields[i].kind == 0   ? json_integer(*(const int *)(const void *)p)
                    : ph_fields[i].kind == 1 ? json_integer(*(const long *)(const void *)p)
                                             : json_real(*(const double *)(const void *)p);
        json_object_set_new(!strcmp(ph_fields[i].section, "network") ? net : tr, ph_fields[i].name, v);
    }
    json_object_set_new(doc, "preset", json_string(t->preset));
    json_object_set_new(doc, "network", net);
    json_object_set_new(doc, "training", tr);
    if (t->simulation_id[0]) json_object_set_new(doc, "simulation_id", json_string(t->simulation_id));
    if (t->name[0]) json_object_set_new(doc, "name", json_string(t->name));
    return doc;
}

spec_status spec_parse_predict(const json_t *root, const spec_limits *lim, spec_predict *out,
                               spec_errors *err)
{
    const json_t *t = json_object_get(root, "t"), *span = json_object_get(root, "t_span");
    memset(out, 0, sizeof *out);
    if (t) {
        size_t n = json_array_size(t);
        if (!n || n > lim->max_points) return spec_errors_add(err, "t", "t: 1..max values"), SPEC_INVALID;
        out->t = malloc(n * sizeof *out->t);
        for (size_t i = 0; out->t && i < n; i++) out->t[i] = json_number_value(json_array_get(t, i));
        out->n = n;
        return out->t ? SPEC_OK : SPEC_INVALID;
    }
    long n = (long)json_number_value(json_object_get(root, "n_points"));
    double a = json_number_value(json_array_get(span, 0)), b = json_number_value(json_array_get(span, 1));
    if (!span || n < 1 || (size_t)n > lim->max_points || !(b > a))
        return spec_errors_add(err, "t_span", "t_span and n_points required"), SPEC_INVALID;
    out->t = malloc((size_t)n * sizeof *out->t);
    for (long i = 0; out->t && i < n; i++) out->t[i] = n == 1 ? b : a + (b - a) * (double)i / (double)(n - 1);
    out->n = (size_t)n;
    return out->t ? SPEC_OK : SPEC_INVALID;
}

void spec_predict_free(spec_predict *p)
{
    free(p->t);
    p->t = NULL;
}
