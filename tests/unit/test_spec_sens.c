/*
** test_spec_sens.c: a simulation's sensitivities, from the spec to the
** result. spec.c refuses each bad list naming the field (an unknown name,
** a repeat, a non-array, too many output values for the limit) and keeps
** the client's order; sim_run adds dy/dq on the output grid without
** changing the trajectory by a bit, starts from S(t0) (zero for a
** parameter, the unit vector for a start-state component), follows a
** terminal event's cut, and agrees with sens_solve run by hand; the CSV
** names its columns dx/dk1 ... The numbers themselves are checked against
** SciPy in tests/sensref and through the daemon in tests/http.
*/
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"
#include "spec.h"
#include "unit.h"

#define SBASE "\"y0\": [0.1, 0.5, 0, 0], \"t_span\": [0, 3]"

/* spec_load + spec_parse_simulation with max_points; the status. */
static spec_status sens_parse(const char *body, size_t max_points, sim_spec *s, spec_errors *err)
{
    spec_limits lim;
    spec_limits_default(&lim);
    lim.max_points = max_points;
    memset(err, 0, sizeof *err);
    sim_spec_default(s);
    json_t *root = spec_load(body, strlen(body), err);
    if (!root) return SPEC_MALFORMED;
    spec_status st = spec_parse_simulation(root, &lim, s, NULL, err);
    json_decref(root);
    return st;
}

/* 1 when body is refused (422) with an error on field whose message holds text. */
static int sens_refused(const char *body, size_t max_points, const char *field, const char *text)
{
    sim_spec s;
    spec_errors err;
    int found = 0;
    spec_status st = sens_parse(body, max_points, &s, &err);
    for (int i = 0; i < err.n; i++)
        if (!strcmp(err.e[i].field, field) && strstr(err.e[i].message, text)) found = 1;
    if (!found)
        for (int i = 0; i < err.n; i++)
            printf("      error: \"%s\": %s\n", err.e[i].field, err.e[i].message);
    sim_spec_free(&s);
    return st == SPEC_INVALID && found;
}

TEST(spec_sens_list_is_kept_in_order)
{
    sim_spec s;
    spec_errors err;
    CHECK(sens_parse("{" SBASE ", \"sensitivities\": [\"y0.theta\", \"k1\", \"Omega\", \"y0.x\"]}",
                     100000, &s, &err) == SPEC_OK);
    CHECK(s.n_sens == 4);
    CHECK(s.sens[0] == SENS_Y0 + PENDULUM_THETA && s.sens[1] == 3 && s.sens[2] == 9 &&
          s.sens[3] == SENS_Y0 + PENDULUM_X);
    sim_spec_free(&s);
    CHECK(sens_parse("{" SBASE ", \"sensitivities\": []}", 100000, &s, &err) == SPEC_OK);
    CHECK(s.n_sens == 0);
    sim_spec_free(&s);
}

TEST(spec_sens_refusals_name_the_field)
{
    CHECK(sens_refused("{" SBASE ", \"sensitivities\": [\"k1\", \"speed\"]}", 100000,
                       "sensitivities[1]", "'speed' is not a parameter"));
    CHECK(sens_refused("{" SBASE ", \"sensitivities\": [\"k1\", \"l\", \"k1\"]}", 100000,
                       "sensitivities[2]", "listed twice"));
    CHECK(sens_refused("{" SBASE ", \"sensitivities\": [\"k1\", 3]}", 100000, "sensitivities[1]",
                       "is not a parameter"));
    CHECK(sens_refused("{" SBASE ", \"sensitivities\": \"k1\"}", 100000, "sensitivities",
                       "must be an array"));
    CHECK(sens_refused("{" SBASE ", \"sensitivities\": [\"y0.energy\"]}", 100000,
                       "sensitivities[0]", "start-state component"));
}

TEST(spec_sens_count_against_the_point_limit)
{
    sim_spec s;
    spec_errors err;
    /* 250 times x (1 + 3) = 1000 values: the bound itself passes, one more time does not */
    CHECK(sens_parse("{" SBASE ", \"n_points\": 250, \"sensitivities\": [\"k1\", \"l\", \"m\"]}",
                     1000, &s, &err) == SPEC_OK);
    sim_spec_free(&s);
    CHECK(sens_refused("{" SBASE ", \"n_points\": 251, \"sensitivities\": [\"k1\", \"l\", \"m\"]}",
                       1000, "sensitivities", "more than the limit of 1000"));
    CHECK(sens_refused("{" SBASE ", \"n_points\": 300, \"sensitivities\": [\"k1\"]}", 500,
                       "sensitivities", "300 output times x (1 + 1 sensitivities)"));
}

TEST(spec_sens_round_trip_through_the_rendered_spec)
{
    sim_spec s, back;
    spec_errors err;
    CHECK(sens_parse("{" SBASE ", \"sensitivities\": [\"c_theta\", \"y0.omega\"]}", 100000, &s,
                     &err) == SPEC_OK);
    json_t *doc = render_sim_spec(&s);
    char *text = json_dumps(doc, 0);
    json_decref(doc);
    CHECK(text != NULL);
    spec_status st = sens_parse(text, 100000, &back, &err);
    free(text);
    int same =
        st == SPEC_OK && back.n_sens == 2 && back.sens[0] == s.sens[0] && back.sens[1] == s.sens[1];
    sim_spec_free(&back);
    sim_spec_free(&s);
    CHECK(same);
}

/* A damped, forced spec of n points over [0, 4] with dop853 at 1e-10. */
static void sens_spec(sim_spec *s, size_t n)
{
    sim_spec_default(s);
    s->params.c_x = 0.2;
    s->params.c_theta = 0.05;
    s->params.F0 = 0.5;
    s->params.Omega = 1.7;
    s->y0[PENDULUM_X] = 0.1;
    s->y0[PENDULUM_THETA] = 0.6;
    s->t1 = 4.0;
    s->n_points = n;
    s->method = ODE_DOP853;
    s->rtol = 1e-10;
}

TEST(sim_sens_leave_the_trajectory_alone_and_match_sens_solve)
{
    sim_spec s;
    sim_result plain, with;
    sens_spec(&s, 41);
    CHECK(sim_run(&s, &plain) == 0);
    s.n_sens = 3;
    s.sens[0] = 3; /* k1 */
    s.sens[1] = SENS_Y0 + PENDULUM_THETA;
    s.sens[2] = 8; /* F0 */
    CHECK(sim_run(&s, &with) == 0);
    int same = plain.n == with.n && !memcmp(plain.y, with.y, 4 * plain.n * sizeof *plain.y) &&
               plain.stats.nfev == with.stats.nfev;
    /* the same numbers as sens_solve called by hand on the grid */
    size_t w = sens_width(3), n = with.n;
    double *z = malloc(w * n * sizeof *z);
    sens_options o = {ODE_DOP853, 1e-10, 1e-12, s.max_steps};
    ode_status st =
        z ? sens_solve(&s.params, 0.0, s.y0, s.sens, 3, with.t, n, z, &o, NULL) : ODE_NO_MEMORY;
    int equal = st == ODE_SUCCESS && with.sens_status == ODE_SUCCESS &&
                !memcmp(z + 4 * n, with.sens_y, 12 * n * sizeof *z);
    /* S(t0): zero for k1 and F0, e_theta for y0.theta */
    int start = with.sens_y[0 * n] == 0.0 && with.sens_y[(4 + PENDULUM_THETA) * n] == 1.0 &&
                with.sens_y[(4 + PENDULUM_X) * n] == 0.0 && with.sens_y[8 * n + n - 1] != 0.0;
    free(z);
    sim_result_free(&plain);
    sim_result_free(&with);
    CHECK(same);
    CHECK(equal);
    CHECK(start);
    CHECK(with.sens_y == NULL && with.n_sens == 0); /* freed */
}

TEST(sim_sens_follow_a_terminal_cut_and_a_grid_at_t0)
{
    sim_spec s;
    sim_result r;
    sens_spec(&s, 401);
    s.n_events = 1;
    s.events[0] =
        (sim_event){.quantity = PENDULUM_THETA, .value = 0.0, .direction = -1, .terminal = 1};
    s.n_sens = 1;
    s.sens[0] = 2; /* l */
    CHECK(sim_run(&s, &r) == 0);
    int cut = r.status == ODE_EVENT && r.n > 1 && r.n < 401 && r.sens_status == ODE_SUCCESS;
    int finite = 1;
    for (size_t i = 0; i < 4 * r.n; i++) finite &= isfinite(r.sens_y[i]);
    sim_result_free(&r);
    CHECK(cut);
    CHECK(finite);
    /* one output time, at t0 itself: the start values, no integration */
    sim_spec_default(&s);
    s.t_eval = malloc(sizeof *s.t_eval);
    CHECK(s.t_eval != NULL);
    s.t_eval[0] = 0.0;
    s.n_points = 1;
    s.n_sens = 2;
    s.sens[0] = SENS_Y0 + PENDULUM_OMEGA;
    s.sens[1] = 0; /* M */
    CHECK(sim_run(&s, &r) == 0);
    int at_t0 = r.n == 1 && r.sens_y[PENDULUM_OMEGA] == 1.0 && r.sens_y[PENDULUM_X] == 0.0 &&
                r.sens_y[4 + PENDULUM_X] == 0.0 && r.sens_stats.nfev == 0;
    sim_result_free(&r);
    sim_spec_free(&s);
    CHECK(at_t0);
}

TEST(render_sens_csv_names_its_columns)
{
    sim_spec s;
    sim_result r;
    char *buf = NULL;
    size_t len = 0;
    sens_spec(&s, 3);
    s.n_sens = 2;
    s.sens[0] = 3;
    s.sens[1] = SENS_Y0 + PENDULUM_V;
    CHECK(sim_run(&s, &r) == 0);
    FILE *f = open_memstream(&buf, &len);
    int bad = !f || render_sim_csv(&r, f);
    if (f && fclose(f)) bad = 1;
    sim_result_free(&r);
    CHECK(!bad && buf);
    const char *head = "t,x,theta,v,omega,energy,dx/dk1,dtheta/dk1,dv/dk1,domega/dk1,"
                       "dx/dy0.v,dtheta/dy0.v,dv/dy0.v,domega/dy0.v\n";
    int ok = !strncmp(buf, head, strlen(head));
    int rows = 0, commas = 0;
    for (const char *p = buf; *p; p++) rows += *p == '\n', commas += *p == ',';
    free(buf);
    CHECK(ok);
    CHECK(rows == 4 && commas == 4 * 13); /* header + 3 rows of 14 cells */
}
