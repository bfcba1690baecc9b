/*
** ctl_model.h: the subcommands about models: train, predict, compare,
** cancel, export, import (`wait` is ctl_jobs.h's, for every kind of job).
*/
#ifndef CTL_MODEL_H
#define CTL_MODEL_H

#include "ctl_cmd.h"

extern const ctl_command ctl_model_train, ctl_model_predict, ctl_model_compare, ctl_model_cancel,
    ctl_model_export, ctl_model_import;

/* Follow model id (any reference) to its end as `wait` does (timeout 0:
** never), then print it; the exit code its status means. */
int ctl_model_follow(ctl *c, const char *id, double interval, double timeout);

#endif
