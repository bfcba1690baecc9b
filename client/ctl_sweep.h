/*
** ctl_sweep.h: the sweep subcommand: many simulations of one base spec
** (POST /v1/sweeps), shown, listed, followed, cancelled, deleted, and one
** run of it as a simulation.
*/
#ifndef CTL_SWEEP_H
#define CTL_SWEEP_H

#include "ctl_cmd.h"

extern const ctl_command ctl_sweep_sweep;

/* GET sweep id and print it as `sweep get` does (--csv: its CSV). */
int ctl_sweep_show(ctl *c, const char *id);

/* Follow sweep id to its end (timeout 0: never) as `sweep wait` does, then
** show it; exit 1 unless it succeeded. */
int ctl_sweep_follow(ctl *c, const char *id, double interval, double timeout);

#endif
