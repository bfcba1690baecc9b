/*
** event_driver.c: sim_run with events, for tests/ref/check_scipy.py (the
** daemon's JSON does not carry events yet). Arguments:
**   METHOD RTOL ATOL T1 M m l k1 k2 g c_x c_theta F0 Omega x theta v omega
**   then per event Q:VALUE:DIRECTION:TERMINAL (Q 0..3 a component, 4 the energy)
** Prints one JSON object: status, t_end, stop_event, per event its times.
*/
#include <stdio.h>
#include <stdlib.h>

#include "sim.h"

int main(int argc, char **argv)
{
    sim_spec s;
    sim_result r;
    if (argc < 19) {
        fprintf(stderr, "usage: event_driver METHOD RTOL ATOL T1 PARAMS(10) Y0(4) EVENT...\n");
        return 2;
    }
    sim_spec_default(&s);
    if (ode_method_parse(argv[1], &s.method)) return 2;
    s.rtol = atof(argv[2]);
    for (int i = 0; i < PENDULUM_DIM; i++) s.atol[i] = atof(argv[3]);
    s.t1 = atof(argv[4]);
    s.n_points = 2;
    for (int i = 0; i < 10; i++) *pendulum_param_ref(&s.params, i) = atof(argv[5 + i]);
    for (int i = 0; i < PENDULUM_DIM; i++) s.y0[i] = atof(argv[15 + i]);
    for (int a = 19; a < argc && s.n_events < SIM_MAX_EVENTS; a++) {
        sim_event *e = &s.events[s.n_events++];
        if (sscanf(argv[a], "%d:%lf:%d:%ld", &e->quantity, &e->value, &e->direction,
                   &e->terminal) != 4)
            return 2;
    }
    if (sim_run(&s, &r)) return 1;
    printf("{\"status\": \"%s\", \"t_end\": %.17g, \"stop_event\": %ld, \"nfev\": %ld, \"events\": [",
           ode_status_name(r.status), r.t_end, r.stop_event, r.stats.nfev);
    for (size_t i = 0; i < r.n_events; i++) {
        printf("%s[", i ? ", " : "");
        for (size_t k = 0; k < r.events[i].count; k++)
            printf("%s%.17g", k ? ", " : "", r.events[i].t[k]);
        printf("]");
    }
    printf("]}\n");
    sim_result_free(&r);
    return 0;
}
