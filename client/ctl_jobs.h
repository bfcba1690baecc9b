/*
** ctl_jobs.h: the job queue and the subcommands that take any kind of id:
**
**   pendulumctl jobs [--limit N | --all]   GET /v1/jobs: running, then queued
**   pendulumctl status ID                  sim_..., fit_..., swp_... or a model
**   pendulumctl wait ID                    a model, fit_... or swp_... to its end
**
** An id is routed by its prefix (sim_ a simulation, fit_ a fit, swp_ a
** sweep); anything else is a model's id or name, as in the Python client.
*/
#ifndef CTL_JOBS_H
#define CTL_JOBS_H

#include "ctl_cmd.h"

extern const ctl_command ctl_jobs_jobs, ctl_jobs_status, ctl_jobs_wait;

#endif
