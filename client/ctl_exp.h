/*
** ctl_exp.h: experiments: a model name's versions and aliases (the model
** subcommand), tags and notes on any resource (tag), and several models
** side by side (compare with more than one model, or --against).
*/
#ifndef CTL_EXP_H
#define CTL_EXP_H

#include "ctl_cmd.h"

extern const ctl_command ctl_exp_model, ctl_exp_tag;

/* POST /v1/comparisons of the models a->pos[0..npos) against --against
** (default: the first model's reference), --n-points; a metrics table,
** --csv the server's CSV (--trajectories: the curves), --json the document.
** Returns the exit code. */
int ctl_exp_compare(ctl *c, const ctl_args *a);

#endif
