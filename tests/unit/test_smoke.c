#include "unit.h"
#include "sim.h"
TEST(smoke_sim_runs)
{
    sim_spec s;
    sim_result r;
    sim_spec_default(&s);
    s.y0[1] = 0.5;
    CHECK(sim_run(&s, &r) == 0);
    CHECK(r.status == ODE_SUCCESS);
    CHECK(r.max_rel_drift < 1e-8);
    sim_result_free(&r);
}
