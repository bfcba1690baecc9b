/*
** ctl_data.h: the subcommands about measured data and fits:
**
**   pendulumctl dataset upload FILE.csv|FILE.json [--name N] [--sigma x=0.001,theta=0.002]
**   pendulumctl dataset list [--limit N | --all]
**   pendulumctl dataset get ID [--csv]
**   pendulumctl dataset delete ID [--cascade]
**   pendulumctl fit SPEC.json [--wait]    (queue a fit; --wait follows it)
**   pendulumctl fit get ID
**   pendulumctl fit wait ID [--interval S] [--timeout S]
**
** A fit's document (GET /v1/fits/ID, the shape `pendulumd fit` prints
** offline) goes to stdout as JSON; a wait's progress goes to stderr. Exit
** codes as every command: 1 when the fit failed or was cancelled.
*/
#ifndef CTL_DATA_H
#define CTL_DATA_H

#include "ctl_cmd.h"

extern const ctl_command ctl_data_dataset, ctl_data_fit;

/* GET fit id and print its document (JSON, as `fit get`). The exit code. */
int ctl_data_fit_get(ctl *c, const char *id);

/* Follow fit id to its end (timeout 0: never) as `fit wait` does: progress
** lines on stderr, the final document on stdout; exit 1 unless it
** succeeded. */
int ctl_data_fit_follow(ctl *c, const char *id, double interval, double timeout);

#endif
