/*
** ctl_sim.h: the simulate and cases subcommands, and the simulation spec
** that train also builds when it is given --case instead of an id.
*/
#ifndef CTL_SIM_H
#define CTL_SIM_H

#include <jansson.h>

#include "ctl_cmd.h"

/* --case, --theta0, --x0, --t-end, --n-points, --method, --rtol, ... */
extern const ctl_flag ctl_sim_spec_flags[];

/* Were any of ctl_sim_spec_flags given? */
int ctl_sim_flags_given(const ctl_args *a);

/* The base simulation spec: spec file path (NULL: none), or else --case,
** or else the standard setup at rest; the other flags are not applied yet.
** Returns a new reference, or NULL after a usage message. */
json_t *ctl_sim_base(ctl *c, const ctl_args *a, const char *path);

extern const ctl_command ctl_sim_simulate, ctl_sim_cases;

#endif
