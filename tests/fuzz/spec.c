/*
** spec.c (fuzz): request bodies through spec_load and one parser.
**
** Built once per parser with -DFUZZ_PARSE=simulation|training|predict|oip|sweep;
** the input is the raw body, exactly as a client sends it. Whatever the
** body, the parser returns a status, fills its errors within bounds and
** frees what it allocated. A valid simulation spec is also run (with at
** most 300 steps), so that the solver sees every spec the parser lets by.
*/
#include <assert.h>
#include <math.h>
#include <stdio.h>

#include "fuzz.h"
#include "spec.h"

#define FUZZ_STR2(x) #x
#define FUZZ_STR(x) FUZZ_STR2(x)

static void fuzz_check_errors(const spec_errors *err)
{
    char buf[512];
    assert(err->n >= 0 && err->n <= SPEC_MAX_ERRORS);
    for (int i = 0; i < err->n; i++) {
        assert(memchr(err->e[i].field, '\0', SPEC_FIELD_MAX));
        assert(memchr(err->e[i].message, '\0', SPEC_MESSAGE_MAX));
    }
    spec_errors_format(err, buf, sizeof buf);
    assert(strlen(buf) < sizeof buf);
}

static void fuzz_parse(const json_t *root, const spec_limits *lim, spec_errors *err)
{
    const char *which = FUZZ_STR(FUZZ_PARSE);
    if (!strcmp(which, "simulation")) {
        sim_spec s;
        char rid[SPEC_REQUEST_ID_MAX + 1];
        spec_status st = spec_parse_simulation(root, lim, &s, rid, err);
        if (st == SPEC_OK) {
            assert(s.t1 > s.t0 && s.n_points >= 1 && s.n_points <= lim->max_points);
            assert(s.max_steps <= lim->max_steps);
            double *t = malloc(s.n_points * sizeof *t);
            if (!t) abort();
            sim_spec_times(&s, t);
            free(t);
            /* and the solver on it, with the step budget cut to keep inputs cheap */
            sim_result r;
            if (!s.max_steps || s.max_steps > 300) s.max_steps = 300;
            if (sim_run(&s, &r) == 0) {
                /* a terminal event cuts the grid at its stop */
                assert((r.status == ODE_EVENT ? r.n <= s.n_points : r.n == s.n_points) &&
                       r.stats.naccept + r.stats.nreject <= s.max_steps);
                sim_result_free(&r);
            }
        }
        sim_spec_free(&s);
    } else if (!strcmp(which, "training")) {
        spec_training t;
        spec_status st = spec_parse_training(root, lim, 1, &t, err);
        if (st == SPEC_OK) {
            assert(!pinn_config_validate(&t.config, NULL, 0));
            json_decref(spec_training_to_json(&t));
        }
        spec_training_free(&t);
        spec_training t2;
        spec_errors e2 = {0};
        spec_parse_training(root, lim, 0, &t2, &e2);
        spec_training_free(&t2);
    } else if (!strcmp(which, "sweep")) {
        spec_sweep w;
        if (spec_parse_sweep(root, lim, &w, err) == SPEC_OK) {
            assert(w.n_runs >= 1 && w.n_runs <= lim->max_sweep_runs);
            assert((double)w.n_runs * ((double)w.base.max_steps + (double)w.base.n_points) <=
                   lim->max_sweep_work);
            for (size_t i = 0; i < w.n_runs; i += w.n_runs / 8 + 1) {
                sim_spec run;
                spec_sweep_run(&w, i, &run);
                for (int a = 0; a < w.n_axes; a++) assert(!isnan(spec_sweep_value(&w, i, a)));
            }
        }
        spec_sweep_free(&w);
    } else if (!strcmp(which, "predict")) {
        spec_predict p;
        if (spec_parse_predict(root, lim, &p, err) == SPEC_OK)
            assert(p.n >= 1 && p.n <= lim->max_points && p.t);
        spec_predict_free(&p);
    } else {
        double *t = NULL;
        size_t n = 0;
        char id[SPEC_REQUEST_ID_MAX + 1];
        spec_oip_options opt;
        if (spec_parse_oip_infer(root, lim, &t, &n, id, &opt, err) == SPEC_OK)
            assert(n >= 1 && n <= lim->max_points && t);
        free(t);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    spec_errors err = {0};
    spec_limits lim;
    spec_limits_default(&lim);
    lim.max_points = 1000; /* keep each input cheap */
    lim.max_sweep_runs = 10000;
    json_t *root = spec_load((const char *)data, size, &err);
    if (root) fuzz_parse(root, &lim, &err);
    fuzz_check_errors(&err);
    json_decref(root);
    return 0;
}
