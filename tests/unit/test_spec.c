/*
** test_spec.c: validation of simulation specs (server/spec.h). One test per
** class of bad spec, each checking the status, the field the error names
** and the gist of its message; then a full valid spec, field by field.
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "spec.h"
#include "unit.h"

#define BASE "\"y0\": [0.1, 0.2, 0, 0], \"t_span\": [0, 10]"

typedef struct {
    spec_status status;
    spec_errors err;
    sim_spec spec;
    char request_id[SPEC_REQUEST_ID_MAX + 1];
} parsed;

/* spec_load + spec_parse_simulation, as the CLI and HTTP layers do. */
static void parse(const char *body, parsed *out)
{
    memset(out, 0, sizeof *out);
    json_t *root = spec_load(body, strlen(body), &out->err);
    if (!root) {
        out->status = SPEC_MALFORMED;
        sim_spec_default(&out->spec);
        return;
    }
    spec_limits lim;
    spec_limits_default(&lim);
    out->status = spec_parse_simulation(root, &lim, &out->spec, out->request_id, &out->err);
    json_decref(root);
}

static void done(parsed *p) { sim_spec_free(&p->spec); }

/* Index of the error for `field` whose message contains `text`, or -1. */
static int find_error(const parsed *p, const char *field, const char *text)
{
    for (int i = 0; i < p->err.n; i++)
        if (!strcmp(p->err.e[i].field, field) && strstr(p->err.e[i].message, text)) return i;
    return -1;
}

static void dump(const parsed *p)
{
    for (int i = 0; i < p->err.n; i++)
        printf("      error %d: field \"%s\": %s\n", i, p->err.e[i].field, p->err.e[i].message);
}

/* The body is refused with `status`, and one error names `field` with a
** message containing `text`. */
#define CHECK_REFUSED(body, st, fld, text)                                                         \
    do {                                                                                           \
        parsed p_;                                                                                 \
        parse(body, &p_);                                                                          \
        int ok_ = p_.status == (st) && find_error(&p_, fld, text) >= 0;                            \
        if (!ok_) dump(&p_);                                                                       \
        done(&p_);                                                                                 \
        CHECK_MSG(ok_, "%s: expected status %d with %s: \"%s\", got status %d", body, (int)(st),   \
                  fld, text, (int)p_.status);                                                      \
    } while (0)

#define CHECK_ACCEPTED(body)                                                                       \
    do {                                                                                           \
        parsed p_;                                                                                 \
        parse(body, &p_);                                                                          \
        if (p_.status != SPEC_OK) dump(&p_);                                                       \
        done(&p_);                                                                                 \
        CHECK_MSG(p_.status == SPEC_OK, "%s: refused", body);                                      \
    } while (0)

TEST(spec_minimal_accepted) { CHECK_ACCEPTED("{" BASE "}"); }

TEST(spec_malformed_json)
{
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [0, 1]", SPEC_MALFORMED, "",
                  "malformed JSON");
    CHECK_REFUSED("", SPEC_MALFORMED, "", "malformed JSON");
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0],}", SPEC_MALFORMED, "", "line 1");
    CHECK_REFUSED("[1, 2", SPEC_MALFORMED, "", "malformed JSON");
    /* JSON, but not an object */
    CHECK_REFUSED("[1, 2]", SPEC_INVALID, "", "must be a JSON object");
}

TEST(spec_duplicate_keys)
{
    CHECK_REFUSED("{" BASE ", \"t_span\": [0, 5]}", SPEC_MALFORMED, "", "duplicate");
    CHECK_REFUSED("{" BASE ", \"params\": {\"M\": 1, \"M\": 2}}", SPEC_MALFORMED, "", "duplicate");
}

TEST(spec_unknown_top_level_key)
{
    CHECK_REFUSED("{" BASE ", \"tspan\": [0, 1]}", SPEC_INVALID, "tspan", "unknown field tspan");
}

TEST(spec_unknown_params_key)
{
    CHECK_REFUSED("{" BASE ", \"params\": {\"mass\": 1}}", SPEC_INVALID, "params.mass",
                  "unknown field params.mass");
    CHECK_REFUSED("{" BASE ", \"params\": 3}", SPEC_INVALID, "params", "must be an object");
}

TEST(spec_non_numeric_param)
{
    CHECK_REFUSED("{" BASE ", \"params\": {\"M\": \"heavy\"}}", SPEC_INVALID, "params.M",
                  "params.M must be a number");
    CHECK_REFUSED("{" BASE ", \"params\": {\"g\": null}}", SPEC_INVALID, "params.g",
                  "must be a number");
    CHECK_REFUSED("{" BASE ", \"params\": {\"k1\": true}}", SPEC_INVALID, "params.k1",
                  "must be a number");
}

TEST(spec_nan_bare_token)
{
    CHECK_REFUSED("{" BASE ", \"params\": {\"M\": NaN}}", SPEC_INVALID, "params.M",
                  "params.M must be a finite number, got NaN");
    CHECK_REFUSED("{\"y0\": [0, NaN, 0, 0], \"t_span\": [0, 1]}", SPEC_INVALID, "y0[1]",
                  "finite number, got NaN");
    /* a NaN inside a string value is not a token: the string stays as is */
    CHECK_REFUSED("{" BASE ", \"method\": \"NaNo\"}", SPEC_INVALID, "method", "got \"NaNo\"");
}

TEST(spec_nan_string)
{
    CHECK_REFUSED("{" BASE ", \"params\": {\"M\": \"NaN\"}}", SPEC_INVALID, "params.M",
                  "params.M must be a finite number, got NaN");
}

TEST(spec_infinity)
{
    CHECK_REFUSED("{" BASE ", \"params\": {\"k1\": Infinity}}", SPEC_INVALID, "params.k1",
                  "finite number, got Infinity");
    CHECK_REFUSED("{" BASE ", \"params\": {\"F0\": -Infinity}}", SPEC_INVALID, "params.F0",
                  "finite number, got -Infinity");
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [0, Infinity]}", SPEC_INVALID, "t_span[1]",
                  "got Infinity");
    /* a number too large for a double is not valid JSON for jansson */
    CHECK_REFUSED("{" BASE ", \"params\": {\"M\": 1e999}}", SPEC_MALFORMED, "", "malformed JSON");
}

TEST(spec_negative_mass)
{
    CHECK_REFUSED("{" BASE ", \"params\": {\"M\": -1}}", SPEC_INVALID, "params.M",
                  "params.M must be a finite number greater than 0");
    CHECK_REFUSED("{" BASE ", \"params\": {\"m\": 0}}", SPEC_INVALID, "params.m", "greater than 0");
    CHECK_REFUSED("{" BASE ", \"params\": {\"c_x\": -0.1}}", SPEC_INVALID, "params.c_x",
                  "greater than or equal to 0");
    CHECK_ACCEPTED("{" BASE ", \"params\": {\"F0\": -3}}");
}

TEST(spec_y0_missing)
{
    CHECK_REFUSED("{\"t_span\": [0, 10]}", SPEC_INVALID, "y0", "y0 is required");
}

TEST(spec_y0_missing_component)
{
    CHECK_REFUSED("{\"y0\": {\"x\": 0, \"theta\": 0.1, \"v\": 0}, \"t_span\": [0, 10]}",
                  SPEC_INVALID, "y0.omega", "y0.omega is required");
    CHECK_REFUSED("{\"y0\": {\"x\": 0, \"theta\": 0.1, \"v\": 0, \"omega\": 0, \"w\": 1}, "
                  "\"t_span\": [0, 10]}",
                  SPEC_INVALID, "y0.w", "unknown field y0.w");
    CHECK_REFUSED("{\"y0\": \"rest\", \"t_span\": [0, 10]}", SPEC_INVALID, "y0",
                  "must be an object");
    CHECK_ACCEPTED(
        "{\"y0\": {\"x\": 0, \"theta\": 0.1, \"v\": 0, \"omega\": 0}, \"t_span\": [0, 10]}");
}

TEST(spec_y0_wrong_length)
{
    CHECK_REFUSED("{\"y0\": [0, 0.1, 0], \"t_span\": [0, 10]}", SPEC_INVALID, "y0",
                  "y0 must be an array of 4 numbers");
    CHECK_REFUSED("{\"y0\": [0, 0.1, 0, 0, 0], \"t_span\": [0, 10]}", SPEC_INVALID, "y0",
                  "array of 4 numbers");
    CHECK_REFUSED("{\"y0\": [0, \"a\", 0, 0], \"t_span\": [0, 10]}", SPEC_INVALID, "y0[1]",
                  "y0[1] must be a number");
}

TEST(spec_t_span_reversed)
{
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [10, 0]}", SPEC_INVALID, "t_span",
                  "t_span must be increasing");
}

TEST(spec_t_span_empty)
{
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [1, 1]}", SPEC_INVALID, "t_span",
                  "must be greater than t_span[0]");
}

/* --max-points below the default of 1001: the default is refused too. */
TEST(spec_default_n_points_obeys_the_limit)
{
    const char *body = "{" BASE "}";
    spec_errors err = {0};
    spec_limits lim;
    sim_spec s;
    spec_limits_default(&lim);
    lim.max_points = 500;
    json_t *root = spec_load(body, strlen(body), &err);
    CHECK(root);
    spec_status st = spec_parse_simulation(root, &lim, &s, NULL, &err);
    json_decref(root);
    sim_spec_free(&s);
    CHECK(st == SPEC_INVALID && err.n == 1 && !strcmp(err.e[0].field, "n_points"));
    CHECK(strstr(err.e[0].message, "limit of 500"));
}

TEST(spec_t_span_overflowing_length)
{
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [-1e308, 1e308]}", SPEC_INVALID, "t_span",
                  "finite length");
    CHECK_ACCEPTED("{\"y0\": [0, 0, 0, 0], \"t_span\": [-1e307, 1e307]}");
}

TEST(spec_t_span_wrong_length)
{
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [0, 1, 2]}", SPEC_INVALID, "t_span",
                  "t_span must be an array of 2 numbers");
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0], \"t_span\": [5]}", SPEC_INVALID, "t_span",
                  "array of 2 numbers");
    CHECK_REFUSED("{\"y0\": [0, 0, 0, 0]}", SPEC_INVALID, "t_span", "t_span is required");
}

TEST(spec_n_points_range)
{
    char body[256];
    spec_limits lim;
    spec_limits_default(&lim);
    CHECK(lim.max_points == 100000 && lim.max_steps == 10000000L);
    CHECK_REFUSED("{" BASE ", \"n_points\": 0}", SPEC_INVALID, "n_points",
                  "n_points must be between 1 and 100000, got 0");
    snprintf(body, sizeof body, "{" BASE ", \"n_points\": %zu}", lim.max_points + 1);
    CHECK_REFUSED(body, SPEC_INVALID, "n_points", "must be between 1 and 100000, got 100001");
    snprintf(body, sizeof body, "{" BASE ", \"n_points\": %zu}", lim.max_points);
    CHECK_ACCEPTED(body);
    CHECK_REFUSED("{" BASE ", \"n_points\": 1001.5}", SPEC_INVALID, "n_points",
                  "n_points must be a whole number, got 1001.5");
    CHECK_REFUSED("{" BASE ", \"n_points\": -5}", SPEC_INVALID, "n_points", "between 1 and");
    CHECK_REFUSED("{" BASE ", \"n_points\": \"many\"}", SPEC_INVALID, "n_points",
                  "must be a number");
    /* a limit the caller tightens is the one enforced */
    json_t *root = json_loads("{" BASE ", \"n_points\": 51}", 0, NULL);
    CHECK(root);
    spec_errors err = {0};
    sim_spec s;
    lim.max_points = 50;
    spec_status st = spec_parse_simulation(root, &lim, &s, NULL, &err);
    json_decref(root);
    sim_spec_free(&s);
    CHECK(st == SPEC_INVALID && err.n == 1 && !strcmp(err.e[0].field, "n_points") &&
          strstr(err.e[0].message, "between 1 and 50"));
}

TEST(spec_n_points_real_whole_number)
{
    parsed p;
    parse("{" BASE ", \"n_points\": 1001.0}", &p);
    CHECK(p.status == SPEC_OK);
    CHECK(p.spec.n_points == 1001 && p.spec.t_eval == NULL);
    done(&p);
    parse("{" BASE ", \"n_points\": 7}", &p);
    CHECK(p.status == SPEC_OK && p.spec.n_points == 7);
    done(&p);
}

TEST(spec_integers_where_reals_expected)
{
    parsed a, b;
    parse("{\"y0\": [1, 0, 0, 0], \"t_span\": [0, 10], \"rtol\": 0.001, "
          "\"params\": {\"M\": 2, \"k1\": 3, \"g\": 10}, \"atol\": 0, \"max_step\": 1}",
          &a);
    parse("{\"y0\": [1.0, 0.0, 0.0, 0.0], \"t_span\": [0.0, 10.0], \"rtol\": 1e-3, "
          "\"params\": {\"M\": 2.0, \"k1\": 3.0, \"g\": 10.0}, \"atol\": 0.0, \"max_step\": 1.0}",
          &b);
    int same = a.status == SPEC_OK && b.status == SPEC_OK && a.spec.params.M == 2.0 &&
               b.spec.params.M == 2.0 && a.spec.params.k1 == 3.0 && a.spec.params.g == 10.0 &&
               a.spec.y0[0] == 1.0 && a.spec.t1 == 10.0 && a.spec.max_step == 1.0 &&
               a.spec.atol[3] == 0.0 &&
               memcmp(&a.spec.params, &b.spec.params, sizeof a.spec.params) == 0 &&
               memcmp(a.spec.y0, b.spec.y0, sizeof a.spec.y0) == 0 && a.spec.t0 == b.spec.t0 &&
               a.spec.t1 == b.spec.t1 && a.spec.rtol == b.spec.rtol;
    done(&a);
    done(&b);
    CHECK(same);
}

TEST(spec_n_points_and_t_eval)
{
    CHECK_REFUSED("{" BASE ", \"n_points\": 3, \"t_eval\": [0, 1, 2]}", SPEC_INVALID, "t_eval",
                  "either n_points or t_eval, not both");
}

TEST(spec_t_eval_not_increasing)
{
    CHECK_REFUSED("{" BASE ", \"t_eval\": [0, 2, 1]}", SPEC_INVALID, "t_eval",
                  "strictly increasing, but t_eval[2] (1) <= t_eval[1] (2)");
    CHECK_REFUSED("{" BASE ", \"t_eval\": [0, 1, 1]}", SPEC_INVALID, "t_eval",
                  "strictly increasing");
    CHECK_REFUSED("{" BASE ", \"t_eval\": []}", SPEC_INVALID, "t_eval", "between 1 and");
    CHECK_REFUSED("{" BASE ", \"t_eval\": [0, \"x\"]}", SPEC_INVALID, "t_eval[1]",
                  "must be a number");
}

TEST(spec_t_eval_outside_span)
{
    CHECK_REFUSED("{" BASE ", \"t_eval\": [0, 5, 10.5]}", SPEC_INVALID, "t_eval",
                  "t_eval must lie within t_span [0, 10]");
    CHECK_REFUSED("{" BASE ", \"t_eval\": [-1, 5]}", SPEC_INVALID, "t_eval", "within t_span");
    CHECK_ACCEPTED("{" BASE ", \"t_eval\": [0, 5, 10]}");
}

TEST(spec_unknown_method)
{
    CHECK_REFUSED("{" BASE ", \"method\": \"rk4\"}", SPEC_INVALID, "method",
                  "method must be one of \"dopri5\", \"rkf45\", \"dop853\", \"tsit5\", "
                  "\"vern7\", \"vern8\", \"vern9\", got \"rk4\"");
    CHECK_REFUSED("{" BASE ", \"method\": 5}", SPEC_INVALID, "method", "must be one of");
}

TEST(spec_rtol_out_of_range)
{
    CHECK_REFUSED("{" BASE ", \"rtol\": 1}", SPEC_INVALID, "rtol", "rtol must be in [");
    CHECK_REFUSED("{" BASE ", \"rtol\": 1e-16}", SPEC_INVALID, "rtol", "got 1e-16");
    CHECK_REFUSED("{" BASE ", \"rtol\": -1e-6}", SPEC_INVALID, "rtol", "rtol must be in [");
    CHECK_ACCEPTED("{" BASE ", \"rtol\": 1e-13}");
}

TEST(spec_atol_negative)
{
    CHECK_REFUSED("{" BASE ", \"atol\": -1e-9}", SPEC_INVALID, "atol", "atol must be >= 0");
    CHECK_REFUSED("{" BASE ", \"atol\": [1e-9, 1e-9, -1, 1e-9]}", SPEC_INVALID, "atol[2]",
                  "atol[2] must be >= 0");
    CHECK_REFUSED("{" BASE ", \"atol\": [1e-9, 1e-9]}", SPEC_INVALID, "atol",
                  "atol must be an array of 4 numbers");
}

TEST(spec_atol_array)
{
    parsed p;
    parse("{" BASE ", \"atol\": [1e-9, 2e-9, 3e-9, 4e-9]}", &p);
    CHECK(p.status == SPEC_OK);
    const double want[4] = {1e-9, 2e-9, 3e-9, 4e-9};
    for (int i = 0; i < 4; i++) CHECK(p.spec.atol[i] == want[i]);
    done(&p);
    parse("{" BASE ", \"atol\": 5e-8}", &p);
    CHECK(p.status == SPEC_OK);
    for (int i = 0; i < 4; i++) CHECK(p.spec.atol[i] == 5e-8);
    done(&p);
}

TEST(spec_request_id_too_long)
{
    char body[512], id[SPEC_REQUEST_ID_MAX + 2];
    memset(id, 'a', sizeof id - 1);
    id[sizeof id - 1] = '\0'; /* SPEC_REQUEST_ID_MAX + 1 characters */
    snprintf(body, sizeof body, "{" BASE ", \"request_id\": \"%s\"}", id);
    CHECK_REFUSED(body, SPEC_INVALID, "request_id", "1 to 128 characters");
    CHECK_REFUSED("{" BASE ", \"request_id\": \"\"}", SPEC_INVALID, "request_id", "1 to 128");
    CHECK_REFUSED("{" BASE ", \"request_id\": 42}", SPEC_INVALID, "request_id", "must be a string");
    id[SPEC_REQUEST_ID_MAX] = '\0'; /* exactly the limit */
    snprintf(body, sizeof body, "{" BASE ", \"request_id\": \"%s\"}", id);
    parsed p;
    parse(body, &p);
    CHECK(p.status == SPEC_OK && strcmp(p.request_id, id) == 0);
    done(&p);
}

TEST(spec_several_errors_at_once)
{
    parsed p;
    parse("{\"params\": {\"M\": -1}, \"y0\": [0, 0, 0], \"t_span\": [2, 1], \"method\": \"euler\", "
          "\"rtol\": 2, \"bogus\": 1}",
          &p);
    int ok = p.status == SPEC_INVALID && find_error(&p, "bogus", "unknown field") >= 0 &&
             find_error(&p, "params.M", "greater than 0") >= 0 &&
             find_error(&p, "y0", "array of 4") >= 0 &&
             find_error(&p, "t_span", "increasing") >= 0 &&
             find_error(&p, "method", "euler") >= 0 && find_error(&p, "rtol", "must be in") >= 0 &&
             p.err.n == 6 && !p.err.truncated;
    if (!ok) dump(&p);
    char buf[2048];
    spec_errors_format(&p.err, buf, sizeof buf);
    done(&p);
    CHECK(ok);
    CHECK(strstr(buf, "; ") && strstr(buf, "unknown field bogus"));
}

TEST(spec_errors_truncated)
{
    spec_errors err = {0};
    for (int i = 0; i < SPEC_MAX_ERRORS + 3; i++) spec_errors_add(&err, "f", "error %d", i);
    CHECK(err.n == SPEC_MAX_ERRORS && err.truncated);
    CHECK(strcmp(err.e[SPEC_MAX_ERRORS - 1].message, "error 15") == 0);
    char small[16];
    spec_errors_format(&err, small, sizeof small);
    CHECK(strlen(small) < sizeof small);
}

TEST(spec_full_round_trip)
{
    parsed p;
    parse("{\"params\": {\"M\": 1.5, \"m\": 0.25, \"l\": 0.8, \"k1\": 4, \"k2\": 6, \"g\": 9.8, "
          "\"c_x\": 0.1, \"c_theta\": 0.02, \"F0\": -0.5, \"Omega\": 2.5}, "
          "\"y0\": {\"x\": 0.1, \"theta\": -0.2, \"v\": 0.3, \"omega\": -0.4}, "
          "\"t_span\": [1, 21], \"t_eval\": [1, 2.5, 7, 21], \"method\": \"dop853\", "
          "\"rtol\": 1e-8, \"atol\": [1e-10, 2e-10, 3e-10, 4e-10], \"first_step\": 0.01, "
          "\"max_step\": 0.5, \"max_steps\": 50000, \"request_id\": \"run-42\"}",
          &p);
    if (p.status != SPEC_OK) dump(&p);
    CHECK(p.status == SPEC_OK && p.err.n == 0);
    const sim_spec *s = &p.spec;
    const pendulum_params *q = &s->params;
    int ok = q->M == 1.5 && q->m == 0.25 && q->l == 0.8 && q->k1 == 4.0 && q->k2 == 6.0 &&
             q->g == 9.8 && q->c_x == 0.1 && q->c_theta == 0.02 && q->F0 == -0.5 &&
             q->Omega == 2.5 && s->y0[0] == 0.1 && s->y0[1] == -0.2 && s->y0[2] == 0.3 &&
             s->y0[3] == -0.4 && s->t0 == 1.0 && s->t1 == 21.0 && s->n_points == 4 && s->t_eval &&
             s->t_eval[0] == 1.0 && s->t_eval[1] == 2.5 && s->t_eval[2] == 7.0 &&
             s->t_eval[3] == 21.0 && s->method == ODE_DOP853 && s->rtol == 1e-8 &&
             s->atol[0] == 1e-10 && s->atol[1] == 2e-10 && s->atol[2] == 3e-10 &&
             s->atol[3] == 4e-10 && s->first_step == 0.01 && s->max_step == 0.5 &&
             s->max_steps == 50000 && strcmp(p.request_id, "run-42") == 0;
    done(&p);
    CHECK(ok);
    /* and the defaults of what a minimal spec leaves out */
    parse("{" BASE "}", &p);
    s = &p.spec;
    sim_spec d;
    sim_spec_default(&d);
    ok = p.status == SPEC_OK && memcmp(&s->params, &d.params, sizeof d.params) == 0 &&
         s->n_points == d.n_points && s->t_eval == NULL && s->method == d.method &&
         s->rtol == d.rtol && s->atol[2] == d.atol[2] && s->first_step == 0.0 &&
         s->max_step == 0.0 && s->max_steps == 10000000L /* the limit is the default */ &&
         p.request_id[0] == '\0' && s->y0[0] == 0.1 && s->y0[1] == 0.2 && s->t0 == 0.0 &&
         s->t1 == 10.0;
    done(&p);
    CHECK(ok);
}

TEST(spec_step_options)
{
    CHECK_REFUSED("{" BASE ", \"first_step\": 0}", SPEC_INVALID, "first_step", "greater than 0");
    CHECK_REFUSED("{" BASE ", \"first_step\": 20}", SPEC_INVALID, "first_step",
                  "must not exceed the span length");
    CHECK_REFUSED("{" BASE ", \"max_step\": -1}", SPEC_INVALID, "max_step", "greater than 0");
    CHECK_REFUSED("{" BASE ", \"max_steps\": 0}", SPEC_INVALID, "max_steps", "between 1 and");
    CHECK_REFUSED("{" BASE ", \"max_steps\": 10000001}", SPEC_INVALID, "max_steps",
                  "between 1 and 10000000");
}

/* ---- experiments: references, tags, times ---- */

TEST(spec_model_refs_and_aliases)
{
    spec_errors err = {0};
    char ref[SPEC_REF_MAX + 1], alias[SPEC_NAME_MAX + 1];
    CHECK(spec_parse_model_ref("f", "case5", ref, &err) == SPEC_OK && !strcmp(ref, "case5"));
    CHECK(spec_parse_model_ref("f", "case5@3", ref, &err) == SPEC_OK);
    CHECK(spec_parse_model_ref("f", "case5@production", ref, &err) == SPEC_OK);
    CHECK(spec_parse_model_ref("f", "mdl_0123456789abcdef0123", ref, &err) == SPEC_OK);
    CHECK(err.n == 0);
    CHECK(spec_parse_model_ref("init_from", "a@b@c", ref, &err) == SPEC_INVALID);
    CHECK(spec_parse_model_ref("init_from", "@3", ref, &err) == SPEC_INVALID);
    CHECK(spec_parse_model_ref("init_from", "a b", ref, &err) == SPEC_INVALID);
    CHECK(spec_parse_model_ref("init_from", "mdl_x@1", ref, &err) == SPEC_INVALID);
    CHECK(err.n == 4 && !strcmp(err.e[0].field, "init_from"));
    CHECK(spec_parse_alias("production", alias, &err) == SPEC_OK);
    CHECK(spec_parse_alias("12", alias, &err) == SPEC_INVALID);
}

TEST(spec_times_normalise_to_utc_milliseconds)
{
    spec_errors err = {0};
    char t[SPEC_TIME_MAX];
    CHECK(spec_parse_time("f", "2026-12-16T04:00:00Z", t, &err) == SPEC_OK &&
          !strcmp(t, "2026-12-16T04:00:00.000Z"));
    CHECK(spec_parse_time("f", "2026-12-16T05:30:00.1234+01:30", t, &err) == SPEC_OK &&
          !strcmp(t, "2026-12-16T04:00:00.123Z"));
    CHECK(spec_parse_time("f", "2024-03-01T00:30:00-01:00", t, &err) == SPEC_OK &&
          !strcmp(t, "2024-03-01T01:30:00.000Z"));
    CHECK(spec_parse_time("f", "2024-03-01T00:30:00+01:00", t, &err) == SPEC_OK &&
          !strcmp(t, "2024-02-29T23:30:00.000Z")); /* a leap day */
    CHECK(spec_parse_time("f", "2026-12-16", t, &err) == SPEC_OK &&
          !strcmp(t, "2026-12-16T00:00:00.000Z"));
    CHECK(err.n == 0);
    CHECK(spec_parse_time("created_after", "yesterday", t, &err) == SPEC_INVALID);
    CHECK(spec_parse_time("created_after", "2026-13-01", t, &err) == SPEC_INVALID);
    CHECK(spec_parse_time("created_after", "2026-12-16T04:00:00", t, &err) == SPEC_INVALID);
    CHECK(err.n == 3 && !strcmp(err.e[0].field, "created_after"));
}

TEST(spec_meta_validates_tags_and_notes)
{
    spec_errors err = {0};
    spec_meta m;
    json_t *ok = json_loads("{\"tags\": [\"a\", \"k=v\", \"x/y:z\"], \"notes\": \"hi\"}", 0, NULL);
    CHECK(spec_parse_meta(ok, &m, &err) == SPEC_OK && m.set_notes &&
          !strcmp(m.tags, "[\"a\",\"k=v\",\"x/y:z\"]") && !strcmp(m.notes, "hi"));
    spec_meta_free(&m);
    json_decref(ok);
    json_t *bad = json_loads("{\"tags\": [\"a\", \"a\", \"b c\", 7]}", 0, NULL);
    CHECK(spec_parse_meta(bad, &m, &err) == SPEC_INVALID && err.n == 3 &&
          !strcmp(err.e[0].field, "tags[1]") && !strcmp(err.e[2].field, "tags[3]"));
    spec_meta_free(&m);
    json_decref(bad);
}
