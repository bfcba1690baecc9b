/*
** test_spec_runs.c: the fields of a simulation request around the spec
** (name, store), t_eval as the span, every bad field at once, the near
** names an unknown field suggests, and the one filter a bulk delete needs
** (server/spec.h).
*/
#include <stdio.h>
#include <string.h>

#include "spec.h"
#include "unit.h"

typedef struct {
    spec_status status;
    spec_errors err;
    sim_spec spec;
    spec_sim_request rq;
} req_parsed;

/* spec_load + spec_parse_sim_request (request = 1, as POST /v1/simulations
** and `pendulumd simulate` do) or spec_parse_simulation (request = 0). */
static void req_parse(const char *body, int request, req_parsed *out)
{
    memset(out, 0, sizeof *out);
    sim_spec_default(&out->spec);
    json_t *root = spec_load(body, strlen(body), &out->err);
    if (!root) {
        out->status = SPEC_MALFORMED;
        return;
    }
    out->status = request ? spec_parse_sim_request(root, NULL, &out->spec, &out->rq, &out->err)
                          : spec_parse_simulation(root, NULL, &out->spec, NULL, &out->err);
    json_decref(root);
}

/* The message of the error on field, or NULL (printing them all). */
static const char *req_error(const req_parsed *p, const char *field)
{
    for (int i = 0; i < p->err.n; i++)
        if (!strcmp(p->err.e[i].field, field)) return p->err.e[i].message;
    for (int i = 0; i < p->err.n; i++)
        printf("      error %d: %s: %s\n", i, p->err.e[i].field, p->err.e[i].message);
    return NULL;
}

#define Y0 "\"y0\": [0.1, 0, 0, 0]"

TEST(spec_runs_near_names_by_edit_distance)
{
    static const char *const params[] = {"M", "m",   "l",       "k1", "k2",
                                         "g", "c_x", "c_theta", "F0", "Omega"};
    static const char *const top[] = {"t_span", "t_eval", "n_points", "rtol", "atol", "method"};
    char out[128];
    spec_near_names("k", params, 10, out, sizeof out);
    CHECK_MSG(!strcmp(out, "k1 or k2"), "k -> \"%s\"", out);
    spec_near_names("tspan", top, 6, out, sizeof out);
    CHECK_MSG(!strcmp(out, "t_span"), "tspan -> \"%s\"", out);
    spec_near_names("tol", top, 6, out, sizeof out);
    CHECK_MSG(!strcmp(out, "rtol or atol"), "tol -> \"%s\"", out);
    spec_near_names("OMEGA", params, 10, out, sizeof out); /* case aside */
    CHECK_MSG(!strcmp(out, "Omega"), "OMEGA -> \"%s\"", out);
    spec_near_names("speed", params, 10, out, sizeof out); /* nothing near: no guess */
    CHECK_MSG(!strcmp(out, ""), "speed -> \"%s\"", out);
    spec_near_names("x", params, 10, out, sizeof out); /* 1 letter, 2 edits from all: none */
    CHECK_MSG(!strcmp(out, ""), "x -> \"%s\"", out);
}

TEST(spec_runs_every_param_problem_at_once)
{
    req_parsed p;
    req_parse("{" Y0 ", \"t_span\": [0, 1], \"params\": {\"M\": -1, \"k\": 5, \"l\": 0}}", 0, &p);
    const char *k = req_error(&p, "params.k"), *M = req_error(&p, "params.M");
    const char *l = req_error(&p, "params.l");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID);
    CHECK_MSG(k && strstr(k, "unknown field params.k") && strstr(k, "did you mean k1 or k2?"), "%s",
              k ? k : "no params.k error");
    CHECK_MSG(M && strstr(M, "greater than 0"), "%s", M ? M : "no params.M error");
    CHECK_MSG(l && strstr(l, "greater than 0"), "%s", l ? l : "no params.l error");
    CHECK(p.err.n == 3);
}

TEST(spec_runs_unknown_fields_suggest_in_every_table)
{
    req_parsed p;
    req_parse("{" Y0 ", \"tspan\": [0, 1], \"t_span\": [0, 1]}", 0, &p);
    const char *m = req_error(&p, "tspan");
    sim_spec_free(&p.spec);
    CHECK_MSG(m && strstr(m, "did you mean t_span?"), "%s", m ? m : "no tspan error");

    /* a training section: the field table of core (pinn_config_fields) */
    const char *body =
        "{\"simulation\": {" Y0 ", \"t_span\": [0, 1]}, \"network\": {\"widht\": 8}}";
    spec_errors err = {0};
    spec_training t;
    json_t *root = spec_load(body, strlen(body), &err);
    CHECK(root);
    spec_status st = spec_parse_training(root, NULL, 0, &t, &err);
    json_decref(root);
    spec_training_free(&t);
    CHECK(st == SPEC_INVALID && err.n >= 1);
    CHECK_MSG(!strcmp(err.e[0].field, "network.widht") && strstr(err.e[0].message, "width"),
              "%s: %s", err.e[0].field, err.e[0].message);
}

TEST(spec_runs_t_eval_alone_is_the_span)
{
    req_parsed p;
    req_parse("{" Y0 ", \"t_eval\": [0.5, 1, 2.25]}", 0, &p);
    CHECK(p.status == SPEC_OK);
    CHECK(p.spec.t0 == 0.5 && p.spec.t1 == 2.25 && p.spec.n_points == 3);
    sim_spec_free(&p.spec);

    req_parse("{" Y0 ", \"t_eval\": [3]}", 0, &p); /* one time spans nothing */
    const char *m = req_error(&p, "t_eval");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "at least 2 times"));

    req_parse("{" Y0 ", \"t_eval\": [0, 2, 1]}", 0, &p); /* still sorted */
    m = req_error(&p, "t_eval");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "strictly increasing"));

    req_parse("{" Y0 ", \"t_eval\": [0, \"NaN\"]}", 0, &p); /* still finite */
    m = req_error(&p, "t_eval[1]");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "finite"));

    req_parse("{" Y0 ", \"t_eval\": [-1e308, 1e308]}", 0, &p); /* a span of finite length */
    m = req_error(&p, "t_eval");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "finite length"));

    req_parse("{" Y0 "}", 0, &p); /* neither: the message names both ways */
    m = req_error(&p, "t_span");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "t_eval"));
}

TEST(spec_runs_t_eval_alone_obeys_the_point_limit)
{
    spec_limits lim;
    spec_errors err = {0};
    sim_spec s;
    spec_limits_default(&lim);
    lim.max_points = 2;
    const char *body = "{" Y0 ", \"t_eval\": [0, 1, 2]}";
    json_t *root = spec_load(body, strlen(body), &err);
    CHECK(root);
    spec_status st = spec_parse_simulation(root, &lim, &s, NULL, &err);
    json_decref(root);
    sim_spec_free(&s);
    CHECK(st == SPEC_INVALID && err.n == 1 && !strcmp(err.e[0].field, "t_eval") &&
          strstr(err.e[0].message, "limit of 2"));
}

TEST(spec_runs_name_and_store)
{
    req_parsed p;
    req_parse("{" Y0 ", \"t_span\": [0, 1], \"name\": \"run-07.a\", \"store\": false}", 1, &p);
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_OK && !strcmp(p.rq.name, "run-07.a") && p.rq.store == 0);

    req_parse("{" Y0 ", \"t_span\": [0, 1], \"request_id\": \"r1\"}", 1, &p);
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_OK && p.rq.store == 1 && !p.rq.name[0] &&
          !strcmp(p.rq.request_id, "r1"));

    static const char *const bad_names[] = {"\"\"", "\"a b\"", "\"..\"", "7", "\"a/b\""};
    for (size_t i = 0; i < sizeof bad_names / sizeof bad_names[0]; i++) {
        char body[256];
        snprintf(body, sizeof body, "{" Y0 ", \"t_span\": [0, 1], \"name\": %s}", bad_names[i]);
        req_parse(body, 1, &p);
        const char *m = req_error(&p, "name");
        sim_spec_free(&p.spec);
        CHECK_MSG(p.status == SPEC_INVALID && m && strstr(m, "A-Z a-z 0-9"), "%s", body);
    }
    req_parse("{" Y0 ", \"t_span\": [0, 1], \"store\": \"no\"}", 1, &p);
    const char *m = req_error(&p, "store");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "true or false"));

    /* unstored: nothing to answer a retry with */
    req_parse("{" Y0 ", \"t_span\": [0, 1], \"store\": false, \"request_id\": \"r1\"}", 1, &p);
    m = req_error(&p, "request_id");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && m && strstr(m, "store"));

    /* a sweep's base or a training's inline simulation has neither */
    req_parse("{" Y0 ", \"t_span\": [0, 1], \"name\": \"x\", \"store\": true}", 0, &p);
    const char *n = req_error(&p, "name"), *s = req_error(&p, "store");
    sim_spec_free(&p.spec);
    CHECK(p.status == SPEC_INVALID && n && strstr(n, "unknown field") && s);
}

TEST(spec_runs_bulk_delete_needs_a_filter)
{
    spec_filter f;
    spec_errors err = {0};
    const char *tags[] = {"scratch"};
    CHECK(spec_parse_filter(NULL, 0, NULL, NULL, NULL, NULL, SPEC_FILTER_NAME, &f, &err) ==
          SPEC_OK);
    CHECK(spec_check_bulk_filter(&f, &err) == SPEC_INVALID && err.n == 1 &&
          strstr(err.e[0].message, "at least one filter"));
    spec_filter_free(&f);
    memset(&err, 0, sizeof err);
    CHECK(spec_parse_filter(tags, 1, NULL, NULL, NULL, NULL, 0, &f, &err) == SPEC_OK);
    CHECK(spec_check_bulk_filter(&f, &err) == SPEC_OK);
    spec_filter_free(&f);
    CHECK(spec_parse_filter(NULL, 0, NULL, "run-", NULL, NULL, SPEC_FILTER_NAME, &f, &err) ==
          SPEC_OK);
    CHECK(spec_check_bulk_filter(&f, &err) == SPEC_OK);
    spec_filter_free(&f);
    CHECK(spec_parse_filter(NULL, 0, NULL, NULL, "2026-01-01", NULL, 0, &f, &err) == SPEC_OK);
    CHECK(spec_check_bulk_filter(&f, &err) == SPEC_OK);
    spec_filter_free(&f);
}
