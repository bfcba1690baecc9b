/*
** team.h: a fixed team of threads that runs the tasks of one parallel-for.
**
** A training job that trains several windows at once owns a team: the job's
** own thread plus n_helpers threads created once, parked on a condition
** variable between calls, at the job's scheduling priority. team_run hands
** out task indices 0..n-1 from a shared counter, so each task runs exactly
** once and on whichever thread is free; the caller's thread works too and
** team_run returns when every task has finished. Which thread runs a task
** must not change its result: the tasks of pinn_train touch disjoint state.
**
** Tuned for a handful of long tasks per call (one per time window, each
** tens of milliseconds), called thousands of times: one lock round trip per
** task, no allocation per call.
*/
#ifndef TEAM_H
#define TEAM_H

typedef struct team team;

/* Task i of a call (0 <= i < n); arg is team_run's. */
typedef void (*team_task_fn)(void *arg, int i);

/* A team with n_helpers extra threads (0: team_run runs every task in the
** caller's thread). Each helper sets its nice value to nice (ignored when 0
** or not permitted). NULL on failure (no memory or no thread). */
team *team_new(int n_helpers, int nice);

/* Run fn(arg, i) for i in 0..n-1 across the team and the caller; returns
** once all have returned. Not reentrant: one call at a time per team. */
void team_run(team *t, int n, team_task_fn fn, void *arg);

/* Threads in the team, the caller included (1 + n_helpers). */
int team_size(const team *t);

/* Join the helpers and free the team (NULL is fine). */
void team_free(team *t);

#endif
