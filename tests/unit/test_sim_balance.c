/*
** test_sim_balance.c: the energy balance of damped and forced runs
** (sim_run's energy_balance, balance_max_rel): E(t) - E_0 - W(t) with W the
** work of the damping and forcing integrated along the solution. Where E is
** not conserved the drift is O(1) physics and the residual must sit at the
** solver's error: it falls with rtol and is far below the drift. A
** conservative run keeps the plain drift and no residual. tests/ref checks
** W itself against SciPy.
*/
#include <math.h>
#include <stdio.h>

#include "ode.h"
#include "pendulum.h"
#include "sim.h"
#include "unit.h"

static void balance_spec(sim_spec *s, ode_method m, double rtol)
{
    sim_spec_default(s);
    s->y0[PENDULUM_X] = 0.3;
    s->y0[PENDULUM_THETA] = 1.0;
    s->params.c_x = 0.3;
    s->params.c_theta = 0.05;
    s->params.F0 = 2.0;
    s->params.Omega = 2.5;
    s->t1 = 20.0;
    s->n_points = 201;
    s->method = m;
    s->rtol = rtol;
    for (int c = 0; c < PENDULUM_DIM; c++) s->atol[c] = 1e-3 * rtol;
}

TEST(sim_energy_balance_at_solver_error)
{
    /* damped and forced case 4 over 20 s; measured: drift 3.64 for every
    ** method, residual 1e-6 .. 2e-5 at rtol 1e-6 and 1.6e-11 .. 2.0e-9 at
    ** rtol 1e-10 (dopri5 the largest) */
    static const ode_method methods[] = {ODE_DOPRI5, ODE_DOP853, ODE_TSIT5, ODE_VERN8, ODE_VERN9};
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; i++) {
        double res[2];
        for (int k = 0; k < 2; k++) {
            sim_spec s;
            sim_result r;
            balance_spec(&s, methods[i], k ? 1e-10 : 1e-6);
            CHECK(sim_run(&s, &r) == 0 && r.status == ODE_SUCCESS);
            CHECK(r.energy_balance == 1);
            CHECK(r.max_rel_drift > 0.1);
            res[k] = r.balance_max_rel;
            if (k) {
                printf("    balance %s: drift %.3g, residual %.2e at rtol 1e-6, %.2e at 1e-10\n",
                       ode_method_name(methods[i]), r.max_rel_drift, res[0], res[1]);
                CHECK(res[1] < 1e-8);
                CHECK(res[1] < 1e-2 * res[0]);
            }
            sim_result_free(&r);
        }
    }
}

TEST(sim_energy_conservative_run_has_no_balance)
{
    sim_spec s;
    sim_result r;
    balance_spec(&s, ODE_DOPRI5, 1e-9);
    s.params.c_x = s.params.c_theta = s.params.F0 = 0.0;
    CHECK(sim_energy_conserved(&s.params));
    CHECK(sim_run(&s, &r) == 0 && r.status == ODE_SUCCESS);
    CHECK(r.energy_balance == 0 && isnan(r.balance_max_rel));
    CHECK(r.max_rel_drift < 1e-7);
    sim_result_free(&r);
    s.params.F0 = 1.0; /* forcing alone is enough */
    CHECK(!sim_energy_conserved(&s.params));
}
