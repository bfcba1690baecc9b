/*
** test_spec_sweeps.c: sweep requests (spec_parse_sweep): the run count of
** each mode, the order of a grid, the values of linspace / logspace and of
** a seeded random box (the same for a run whatever else is computed), the
** work limit lowering or refusing max_steps, and server/openapi.json
** stating the same modes and axis count.
*/
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "spec.h"
#include "unit.h"

#define SW_BASE "\"base\": {\"y0\": [0, 0.5, 0, 0], \"t_span\": [0, 10], \"n_points\": 11}"

static spec_status sw_parse(const char *body, const spec_limits *lim, spec_sweep *s,
                            spec_errors *err)
{
    memset(err, 0, sizeof *err);
    memset(s, 0, sizeof *s);
    json_t *root = spec_load(body, strlen(body), err);
    spec_status st = root ? spec_parse_sweep(root, lim, s, err) : SPEC_MALFORMED;
    json_decref(root);
    return st;
}

static int sw_has(const spec_errors *err, const char *field, const char *text)
{
    for (int i = 0; i < err->n; i++)
        if (!strcmp(err->e[i].field, field) && strstr(err->e[i].message, text)) return 1;
    for (int i = 0; i < err->n; i++) printf("      %s: %s\n", err->e[i].field, err->e[i].message);
    return 0;
}

TEST(sweep_grid_order_and_spaces)
{
    spec_sweep s;
    spec_errors err;
    CHECK(sw_parse("{" SW_BASE ", \"vary\": {\"y0.theta\": {\"linspace\": [0, 1, 3]},"
                   " \"params.k1\": {\"logspace\": [0, 2, 3]}}}",
                   NULL, &s, &err) == SPEC_OK);
    CHECK(s.mode == SPEC_SWEEP_GRID && s.n_runs == 9 && s.n_axes == 2);
    CHECK(spec_sweep_value(&s, 0, 0) == 0.0 && spec_sweep_value(&s, 3, 0) == 0.5 &&
          spec_sweep_value(&s, 8, 0) == 1.0);
    CHECK(spec_sweep_value(&s, 0, 1) == 1.0 && spec_sweep_value(&s, 1, 1) == 10.0 &&
          spec_sweep_value(&s, 5, 1) == 100.0);
    sim_spec run;
    spec_sweep_run(&s, 5, &run);
    CHECK(run.y0[1] == 0.5 && run.params.k1 == 100.0 && run.t_eval == s.base.t_eval);
    spec_sweep_free(&s);
}

TEST(sweep_random_is_seeded_per_run)
{
    spec_sweep a, b;
    spec_errors err;
    const char *body = "{" SW_BASE ", \"mode\": \"random\", \"n\": 1000, \"seed\": 7, \"vary\":"
                       " {\"y0.theta\": {\"uniform\": [0.1, 0.2]}, \"params.M\": {\"uniform\": "
                       "[1, 3]}}}";
    CHECK(sw_parse(body, NULL, &a, &err) == SPEC_OK && a.n_runs == 1000);
    CHECK(sw_parse(body, NULL, &b, &err) == SPEC_OK);
    double mean = 0, lo = 1, hi = 0;
    int same = 1;
    for (size_t i = 0; i < a.n_runs; i++) {
        double v = spec_sweep_value(&a, i, 0);
        same &= v == spec_sweep_value(&b, i, 0);
        mean += v / (double)a.n_runs;
        lo = fmin(lo, v), hi = fmax(hi, v);
    }
    CHECK(same && lo >= 0.1 && hi <= 0.2 && fabs(mean - 0.15) < 0.005);
    CHECK(spec_sweep_value(&a, 3, 0) != spec_sweep_value(&a, 3, 1)); /* axes drawn apart */
    spec_sweep_free(&a);
    spec_sweep_free(&b);
}

TEST(sweep_refusals_name_the_field)
{
    spec_sweep s;
    spec_errors err;
    CHECK(sw_parse("{" SW_BASE ", \"mode\": \"zip\", \"vary\": {\"y0.x\": [1, 2], "
                   "\"params.g\": [1]}}",
                   NULL, &s, &err) == SPEC_INVALID &&
          sw_has(&err, "vary.params.g", "zip needs lists as long"));
    spec_sweep_free(&s);
    CHECK(sw_parse("{" SW_BASE ", \"vary\": {\"params.q\": [1]}}", NULL, &s, &err) ==
              SPEC_INVALID &&
          sw_has(&err, "vary.params.q", "can vary"));
    spec_sweep_free(&s);
    CHECK(sw_parse("{\"base\": {\"y0\": [0, 0, 0, 0]}, \"vary\": {\"params.g\": [1]}}", NULL, &s,
                   &err) == SPEC_INVALID &&
          sw_has(&err, "base.t_span", "required"));
    spec_sweep_free(&s);
    CHECK(sw_parse("{" SW_BASE ", \"vary\": {\"params.g\": {\"linspace\": [1, 2, 0]}}}", NULL, &s,
                   &err) == SPEC_INVALID &&
          sw_has(&err, "vary.params.g.linspace[2]", "between 1 and"));
    spec_sweep_free(&s);
    CHECK(sw_parse("{" SW_BASE ", \"vary\": {\"params.g\": [1]}, \"n\": 3}", NULL, &s, &err) ==
              SPEC_INVALID &&
          sw_has(&err, "n", "random"));
    spec_sweep_free(&s);
}

TEST(sweep_work_limit_lowers_or_refuses_max_steps)
{
    spec_limits lim;
    spec_sweep s;
    spec_errors err;
    spec_limits_default(&lim);
    lim.max_steps = 1000000;
    lim.max_sweep_work = 1e6;
    lim.max_sweep_runs = 50;
    CHECK(sw_parse("{" SW_BASE ", \"vary\": {\"params.g\": {\"linspace\": [1, 2, 10]}}}", &lim, &s,
                   &err) == SPEC_OK);
    CHECK(s.base.max_steps == 1000000 / 10 - 11); /* runs x (max_steps + n_points) = the limit */
    spec_sweep_free(&s);
    CHECK(sw_parse("{\"base\": {\"y0\": [0, 0.5, 0, 0], \"t_span\": [0, 10], \"n_points\": 11, "
                   "\"max_steps\": 200000}, \"vary\": {\"params.g\": {\"linspace\": [1, 2, 10]}}}",
                   &lim, &s, &err) == SPEC_INVALID &&
          sw_has(&err, "base.max_steps", "--max-sweep-work"));
    spec_sweep_free(&s);
    CHECK(sw_parse("{" SW_BASE ", \"vary\": {\"params.g\": {\"linspace\": [1, 2, 10]},"
                   " \"y0.x\": {\"linspace\": [0, 1, 6]}}}",
                   &lim, &s, &err) == SPEC_INVALID &&
          sw_has(&err, "vary", "--max-sweep-runs"));
    spec_sweep_free(&s);
}

TEST(sweep_openapi_states_the_modes_and_axes)
{
    json_error_t jerr;
    json_t *doc = json_load_file("server/openapi.json", 0, &jerr);
    const json_t *props = json_object_get(
        json_object_get(json_object_get(json_object_get(doc, "components"), "schemas"),
                        "SweepSpec"),
        "properties");
    const json_t *modes = json_object_get(json_object_get(props, "mode"), "enum");
    int same = 1;
    size_t n = 0;
    for (; spec_sweep_modes[n]; n++) {
        const char *m = json_string_value(json_array_get(modes, n));
        same &= m && !strcmp(m, spec_sweep_modes[n]);
    }
    CHECK_MSG(same && json_array_size(modes) == n, "SweepSpec.mode differs from spec_sweep_modes");
    CHECK(json_integer_value(json_object_get(json_object_get(props, "vary"), "maxProperties")) ==
          SPEC_SWEEP_MAX_AXES);
    json_decref(doc);
}
