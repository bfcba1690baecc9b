/*
** test_spec_fit.c: validation of datasets (JSON and CSV) and fit requests
** (server/spec.c), and a small fit through fits_solve (server/fits.c), so
** that the sanitizers and valgrind see every path a daemon upload takes.
*/
#include <math.h>
#include <string.h>

#include "fits.h"
#include "spec.h"
#include "unit.h"

/* Whether err holds an error on field. */
static int has_field(const spec_errors *err, const char *field)
{
    for (int i = 0; i < err->n; i++)
        if (!strcmp(err->e[i].field, field)) return 1;
    for (int i = 0; i < err->n; i++) printf("    got %s: %s\n", err->e[i].field, err->e[i].message);
    return 0;
}

/* Parse body as a JSON dataset; 1 when refused naming field. */
static int ds_refused(const char *body, const char *field)
{
    spec_errors err = {0};
    spec_dataset d;
    json_t *root = spec_load(body, strlen(body), &err);
    spec_status st = root ? spec_parse_dataset(root, NULL, &d, &err) : SPEC_MALFORMED;
    json_decref(root);
    if (root) spec_dataset_free(&d);
    return st == SPEC_INVALID && has_field(&err, field);
}

static int csv_refused(const char *text, const char *sigma_x, const char *field)
{
    spec_errors err = {0};
    spec_dataset d;
    const char *sigma[4] = {sigma_x, NULL, NULL, NULL};
    spec_status st = spec_parse_dataset_csv(text, strlen(text), NULL, sigma, NULL, &d, &err);
    spec_dataset_free(&d);
    return st == SPEC_INVALID && has_field(&err, field);
}

TEST(spec_dataset_json_and_csv_agree)
{
    const char *json =
        "{\"name\":\"a\",\"t\":[0,0.5,1],\"y\":{\"x\":[1,null,3]},\"sigma\":{\"x\":0.1}}";
    const char *csv = "t, x\r\n0,1\r\n0.5,\r\n\n1,3\n";
    const char *sigma[4] = {"0.1", NULL, NULL, NULL};
    spec_errors err = {0};
    spec_dataset a, b;
    json_t *root = spec_load(json, strlen(json), &err);
    CHECK(spec_parse_dataset(root, NULL, &a, &err) == SPEC_OK);
    CHECK(spec_parse_dataset_csv(csv, strlen(csv), "a", sigma, NULL, &b, &err) == SPEC_OK);
    CHECK(a.n == 3 && b.n == 3 && !a.y[1] && !b.y[1] && a.sigma[0] == 0.1 && b.sigma[0] == 0.1);
    for (size_t k = 0; k < 3; k++) CHECK(a.t[k] == b.t[k]);
    CHECK(isnan(a.y[0][1]) && isnan(b.y[0][1]) && a.y[0][2] == 3 && b.y[0][2] == 3);
    CHECK(spec_dataset_count(&a, 0) == 2 && !strcmp(b.name, "a"));
    json_decref(root);
    spec_dataset_free(&a);
    spec_dataset_free(&b);
}

TEST(spec_dataset_refusals_name_the_field)
{
    CHECK(ds_refused("{\"t\":[0,1,1],\"y\":{\"x\":[0,1,2]}}", "t[2]"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{\"x\":[0,NaN]}}", "y.x[1]"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{\"x\":[0]}}", "y.x"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{\"speed\":[0,1]}}", "y.speed"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{}}", "y"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{\"x\":[null,null]}}", "y"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{\"x\":[0,1]},\"sigma\":{\"x\":-1}}", "sigma.x"));
    CHECK(ds_refused("{\"t\":[0,1],\"y\":{\"x\":[0,1]},\"sigma\":{\"v\":1}}", "sigma.v"));
    CHECK(csv_refused("t,speed\n0,1\n", NULL, "y.speed"));
    CHECK(csv_refused("x\n0\n", NULL, "t"));
    CHECK(csv_refused("t,x\n0,1\n1,x\n", NULL, "y.x[1]"));
    CHECK(csv_refused("t,x\n0,1\n1,2,3\n", NULL, "body"));
    CHECK(csv_refused("t,x\n0,1\n1,2\n", "0", "sigma.x"));
    CHECK(csv_refused("t,x\n", NULL, "t"));
}

/* Parse body as a fit request; 1 when refused naming field. */
static int fit_refused(const char *body, const char *field)
{
    spec_errors err = {0};
    spec_fit f;
    json_t *root = spec_load(body, strlen(body), &err);
    spec_status st = spec_parse_fit(root, NULL, 0, &f, &err);
    json_decref(root);
    spec_fit_free(&f);
    return st == SPEC_INVALID && has_field(&err, field);
}

TEST(spec_fit_refusals_name_the_field)
{
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"k1\",\"k2\"]}", "free"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"k1\",\"spring\"]}", "free[1]"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"k1\",\"k1\"]}", "free[1]"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"l\"],\"bounds\":{\"l\":[0.5,2]},"
                      "\"initial\":{\"l\":3}}",
                      "initial.l"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"l\"],\"initial\":{\"k1\":3}}",
                      "initial.k1"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"l\"],\"bounds\":{\"k1\":[0,1]}}",
                      "bounds.k1"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"M\",\"m\",\"k1\"]}", "free"));
    CHECK(fit_refused("{\"free\":[\"l\"]}", "dataset_id"));
    CHECK(fit_refused("{\"dataset_ids\":[\"ds_1\",\"ds_2\"],\"free\":[\"l\"],\"y0\":[{}]}", "y0"));
    CHECK(fit_refused("{\"dataset_id\":\"ds_1\",\"free\":[\"l\"],\"method\":\"magic\"}", "method"));
    CHECK(fit_refused("{\"dataset\":{\"t\":[0,1],\"y\":{}},\"free\":[\"l\"]}", "dataset.y"));
}

/* A noise-free run of the standard pendulum with k1 = 4 at 200 times. */
TEST(fits_solve_recovers_k1_noise_free)
{
    sim_spec s;
    sim_result r;
    sim_spec_default(&s);
    s.params.k1 = 4.0;
    s.y0[0] = 0.1, s.y0[1] = 0.5;
    s.t1 = 5.0, s.n_points = 200, s.rtol = 1e-11;
    CHECK(sim_run(&s, &r) == 0 && r.status == ODE_SUCCESS);
    const char *body = "{\"dataset_id\":\"ds_x\",\"free\":[\"k1\",\"y0.theta\"],"
                       "\"initial\":{\"k1\":3.5},\"y0\":{\"x\":0.1,\"v\":0,\"omega\":0}}";
    spec_errors err = {0};
    spec_fit f;
    json_t *root = spec_load(body, strlen(body), &err);
    CHECK(spec_parse_fit(root, NULL, 0, &f, &err) == SPEC_OK);
    json_decref(root);
    spec_dataset d = {.n = r.n, .t = r.t, .y = {r.y, r.y + r.n, NULL, NULL}};
    const spec_dataset *dp = &d;
    fits_outcome o;
    CHECK(spec_fit_check_data(&f, &dp, "dataset_id", &err) == SPEC_OK);
    CHECK(fits_solve(&f, &dp, NULL, &o) == FIT_SUCCESS && o.ok);
    CHECK_NEAR(o.res.params.k1, 4.0, 1e-6);
    CHECK(json_is_object(json_object_get(o.result, "estimates")));
    CHECK(!strcmp(
        json_string_value(json_object_get(json_object_get(o.result, "ci95"), "distribution")),
        "student_t"));
    fits_outcome_free(&o);
    spec_fit_free(&f);
    sim_result_free(&r);
    sim_spec_free(&s);
}
