/*
** ctl_sweep.h: the sweep subcommand: many simulations of one base spec
** (POST /v1/sweeps), shown, listed, followed, cancelled, deleted, and one
** run of it as a simulation.
*/
#ifndef CTL_SWEEP_H
#define CTL_SWEEP_H

#include "ctl_cmd.h"

extern const ctl_command ctl_sweep_sweep;

#endif
