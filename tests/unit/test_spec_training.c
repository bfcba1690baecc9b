/*
** test_spec_training.c: validation of training specs and prediction
** requests (server/spec.c): each class of bad input names its field.
*/
#include <string.h>

#include "spec.h"
#include "unit.h"

static const char *SIM = "{\"y0\":[0.3,1,0,0],\"t_span\":[0,10],\"n_points\":101}";

/* Parse body as a training spec; returns the status, errors in *err. */
static spec_status train_parse(const char *body, int allow_id, spec_training *t, spec_errors *err)
{
    memset(err, 0, sizeof *err);
    json_t *root = spec_load(body, strlen(body), err);
    if (!root) {
        memset(t, 0, sizeof *t);
        return SPEC_MALFORMED;
    }
    spec_status st = spec_parse_training(root, NULL, allow_id, t, err);
    json_decref(root);
    return st;
}

/* Expect SPEC_INVALID with an error on `field` whose message contains `text`. */
static int train_refused(const char *body, int allow_id, const char *field, const char *text)
{
    spec_training t;
    spec_errors err;
    spec_status st = train_parse(body, allow_id, &t, &err);
    spec_training_free(&t);
    if (st != SPEC_INVALID) return 0;
    for (int i = 0; i < err.n; i++)
        if (!strcmp(err.e[i].field, field) && strstr(err.e[i].message, text)) return 1;
    for (int i = 0; i < err.n; i++) printf("    got %s: %s\n", err.e[i].field, err.e[i].message);
    return 0;
}

static char body[2048];

static const char *with_sim(const char *rest)
{
    snprintf(body, sizeof body, "{\"simulation\":%s%s}", SIM, rest);
    return body;
}

TEST(training_preset_and_overrides)
{
    spec_training t;
    spec_errors err;
    CHECK(train_parse(with_sim(",\"preset\":\"paper\",\"network\":{\"width\":64},"
                               "\"training\":{\"lr\":0.002,\"hard_ic\":true,\"seed\":7,"
                               "\"pretrain_epochs\":10.0}"),
                      0, &t, &err) == SPEC_OK);
    pinn_config paper;
    CHECK(pinn_config_preset("paper", &paper) == 0);
    CHECK(t.has_simulation && t.simulation.n_points == 101);
    CHECK(!strcmp(t.preset, "paper"));
    CHECK(t.config.width == 64 && t.config.hidden_layers == paper.hidden_layers);
    CHECK(t.config.lr == 0.002 && t.config.hard_ic == 1 && t.config.seed == 7);
    CHECK(t.config.pretrain_epochs == 10 && t.config.physics_epochs == paper.physics_epochs);
    json_t *echo = spec_training_to_json(&t);
    CHECK(echo &&
          json_integer_value(json_object_get(json_object_get(echo, "network"), "width")) == 64);
    json_decref(echo);
    spec_training_free(&t);
}

TEST(training_default_preset_is_accurate)
{
    spec_training t;
    spec_errors err;
    CHECK(train_parse(with_sim(""), 0, &t, &err) == SPEC_OK);
    CHECK(!strcmp(t.preset, "accurate"));
    spec_training_free(&t);
}

TEST(training_refuses_bad_fields)
{
    CHECK(train_refused(with_sim(",\"preset\":\"fast\""), 0, "preset", "preset must be one of"));
    CHECK(
        train_refused(with_sim(",\"network\":{\"depth\":3}"), 0, "network.depth", "unknown field"));
    CHECK(train_refused(with_sim(",\"training\":{\"lr\":\"big\"}"), 0, "training.lr",
                        "must be a number"));
    CHECK(train_refused(with_sim(",\"training\":{\"lr\":-1}"), 0, "training.lr", "greater than 0"));
    CHECK(train_refused(with_sim(",\"training\":{\"lr\":NaN}"), 0, "training.lr", "got NaN"));
    CHECK(train_refused(with_sim(",\"training\":{\"hard_ic\":1}"), 0, "training.hard_ic",
                        "true or false"));
    CHECK(
        train_refused(with_sim(",\"network\":{\"width\":100000}"), 0, "network.width", "between"));
    CHECK(train_refused(with_sim(",\"network\":{\"width\":2.5}"), 0, "network.width",
                        "whole number"));
    CHECK(train_refused(with_sim(",\"training\":{\"pretrain_epochs\":1e9}"), 0,
                        "training.pretrain_epochs", "between"));
    CHECK(train_refused(with_sim(",\"training\":{\"beta1\":1.5}"), 0, "training.beta1", "[0, 1)"));
    CHECK(train_refused(with_sim(",\"epochs\":5"), 0, "epochs", "unknown field"));
    CHECK(train_refused(with_sim(",\"network\":[1]"), 0, "network", "must be an object"));
    CHECK(train_refused(with_sim(",\"name\":\"run 1\""), 0, "name", "must be 1 to 64 characters"));
    CHECK(train_refused(with_sim(",\"name\":\"mdl_x\""), 0, "name", "must not start with"));
    CHECK(train_refused(with_sim(",\"name\":7"), 0, "name", "must be a string"));
    CHECK(train_refused(with_sim(",\"network\":{\"width\":4096,\"hidden_layers\":15}"), 0,
                        "network.width", "GiB of memory"));
    CHECK(train_refused(with_sim(",\"training\":{\"n_collocation\":1000000},"
                                 "\"network\":{\"width\":1024}"),
                        0, "network.width", "GiB"));
}

TEST(training_simulation_source)
{
    CHECK(train_refused("{\"preset\":\"paper\"}", 0, "simulation", "simulation is required"));
    CHECK(train_refused("{\"simulation_id\":\"abc\"}", 0, "simulation_id",
                        "only accepted by the daemon"));
    snprintf(body, sizeof body, "{\"simulation\":%s,\"simulation_id\":\"abc\"}", SIM);
    CHECK(train_refused(body, 1, "simulation_id", "not both"));
    CHECK(train_refused("{\"simulation\":{\"y0\":[0,1,0,0],\"t_span\":[10,0]}}", 0,
                        "simulation.t_span", "simulation.t_span must be increasing"));
    CHECK(train_refused("{\"simulation\":{\"t_span\":[0,1]}}", 0, "simulation.y0",
                        "simulation.y0 is required"));
    CHECK(train_refused("{\"simulation\":{\"y0\":[0,1,0,0],\"t_span\":[0,1],\"n_points\":1}}", 0,
                        "simulation.n_points", "at least 2"));
    spec_training t;
    spec_errors err;
    CHECK(train_parse("{\"simulation_id\":\"sim_42\",\"name\":\"run-1\"}", 1, &t, &err) == SPEC_OK);
    CHECK(!t.has_simulation && !strcmp(t.simulation_id, "sim_42") && !strcmp(t.name, "run-1"));
    spec_training_free(&t);
}

/* Parse a prediction request. */
static spec_status predict_parse(const char *text, spec_predict *p, spec_errors *err)
{
    spec_limits lim;
    spec_limits_default(&lim);
    lim.max_points = 10;
    memset(err, 0, sizeof *err);
    memset(p, 0, sizeof *p);
    json_t *root = spec_load(text, strlen(text), err);
    if (!root) return SPEC_MALFORMED;
    spec_status st = spec_parse_predict(root, &lim, p, err);
    json_decref(root);
    return st;
}

TEST(predict_requests)
{
    spec_predict p;
    spec_errors err;
    CHECK(predict_parse("{\"t\":[3,1,2]}", &p, &err) == SPEC_OK);
    CHECK(p.n == 3 && p.t[0] == 3 && p.t[2] == 2);
    spec_predict_free(&p);
    CHECK(predict_parse("{\"t_span\":[0,1],\"n_points\":5}", &p, &err) == SPEC_OK);
    CHECK(p.n == 5 && p.t[0] == 0 && p.t[4] == 1 && p.t[2] == 0.5);
    spec_predict_free(&p);
    CHECK(predict_parse("{\"t\":[1,NaN]}", &p, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "t[1]"));
    spec_predict_free(&p);
    CHECK(predict_parse("{\"t\":[1],\"n_points\":3}", &p, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "t"));
    CHECK(predict_parse("{\"t_span\":[0,1]}", &p, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "n_points"));
    CHECK(predict_parse("{\"t_span\":[0,1],\"n_points\":11}", &p, &err) == SPEC_INVALID);
    CHECK(strstr(err.e[0].message, "between 1 and 10"));
    CHECK(predict_parse("{\"t\":[1,2,3,4,5,6,7,8,9,10,11]}", &p, &err) == SPEC_INVALID);
    spec_predict_free(&p);
    CHECK(predict_parse("{\"times\":[1]}", &p, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "times"));
    CHECK(predict_parse("{}", &p, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "t"));
}

TEST(predict_extrapolate_and_span)
{
    spec_predict p;
    spec_errors err;
    unsigned char flags[4];
    CHECK(predict_parse("{\"t\":[0,1,20],\"extrapolate\":true}", &p, &err) == SPEC_OK);
    CHECK(p.extrapolate == 1 && p.n == 3);
    /* with extrapolate the points are flagged, not refused */
    memset(&err, 0, sizeof err);
    CHECK(spec_check_predict_span(p.t, p.n, p.extrapolate, 0, 10, 0, "t", flags, &err) == SPEC_OK);
    CHECK(flags[0] == 0 && flags[1] == 0 && flags[2] == 1 && err.n == 0);
    /* without it: 422 naming t, the first index outside, its time and the span */
    CHECK(spec_check_predict_span(p.t, p.n, 0, 0, 10, 0, "t", flags, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "t") && strstr(err.e[0].message, "t[2] = 20") &&
          strstr(err.e[0].message, "[0, 10]") && strstr(err.e[0].message, "extrapolate"));
    spec_predict_free(&p);
    /* the ends belong to the span; the partial message says so */
    CHECK(predict_parse("{\"t\":[0,10,-1e-9]}", &p, &err) == SPEC_OK && p.extrapolate == 0);
    memset(&err, 0, sizeof err);
    CHECK(spec_check_predict_span(p.t, 2, 0, 0, 10, 0, "t", NULL, &err) == SPEC_OK);
    CHECK(spec_check_predict_span(p.t, 3, 0, 0, 10, 1, "t", NULL, &err) == SPEC_INVALID);
    CHECK(strstr(err.e[0].message, "t[2]") && strstr(err.e[0].message, "finished"));
    spec_predict_free(&p);
    CHECK(predict_parse("{\"t\":[0],\"extrapolate\":1}", &p, &err) == SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "extrapolate"));
    spec_predict_free(&p);
}

/* Parse an infer body. */
static spec_status oip_parse(const char *text, spec_oip_options *o, spec_errors *err)
{
    spec_limits lim;
    double *t = NULL;
    size_t n = 0;
    char id[SPEC_REQUEST_ID_MAX + 1];
    spec_limits_default(&lim);
    memset(err, 0, sizeof *err);
    json_t *root = spec_load(text, strlen(text), err);
    if (!root) return SPEC_MALFORMED;
    spec_status st = spec_parse_oip_infer(root, &lim, &t, &n, id, o, err);
    json_decref(root);
    free(t);
    return st;
}

TEST(oip_infer_extrapolate_parameter)
{
    spec_oip_options o;
    spec_errors err;
#define INPUTS "\"inputs\":[{\"name\":\"t\",\"shape\":[1],\"datatype\":\"FP64\",\"data\":[0]}]"
    CHECK(oip_parse("{" INPUTS "}", &o, &err) == SPEC_OK);
    CHECK(o.extrapolate == 0 && o.state == 1 && o.extrapolated == 0);
    CHECK(oip_parse("{" INPUTS ",\"parameters\":{\"extrapolate\":true}}", &o, &err) == SPEC_OK);
    CHECK(o.extrapolate == 1 && o.state == 1 && o.extrapolated == 1);
    CHECK(oip_parse("{" INPUTS ",\"parameters\":{\"extrapolate\":true},"
                    "\"outputs\":[{\"name\":\"extrapolated\"}]}",
                    &o, &err) == SPEC_OK);
    CHECK(o.state == 0 && o.extrapolated == 1);
    CHECK(oip_parse("{" INPUTS ",\"parameters\":{\"extrapolate\":\"yes\"}}", &o, &err) ==
          SPEC_INVALID);
    CHECK(!strcmp(err.e[0].field, "parameters.extrapolate"));
    CHECK(oip_parse("{" INPUTS ",\"outputs\":[{\"name\":\"energy\"}]}", &o, &err) == SPEC_INVALID);
#undef INPUTS
}
