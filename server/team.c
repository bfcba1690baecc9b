/*
** team.c: a fixed team of threads for a parallel-for (see team.h).
**
** One mutex guards the call in progress: its function, argument, task count,
** the next index to hand out and the count still running. A call bumps the
** generation and broadcasts; helpers wake on a new generation, take indices
** until none is left, and the last one to finish signals the caller. Helpers
** that wake late (after every index is taken) simply go back to sleep.
*/
#include "team.h"

#include <assert.h>
#include <pthread.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

struct team {
    pthread_mutex_t mu;
    pthread_cond_t wake, done;
    int n_helpers, started, stop, nice;
    unsigned long generation;
    team_task_fn fn;
    void *arg;
    int n, next, running; /* tasks, next index, tasks not yet finished */
    pthread_t *threads;
};

/* Take tasks of the current call until none is left; called with mu held,
** returns with mu held. */
static void team_drain(team *t)
{
    while (t->next < t->n) {
        int i = t->next++;
        team_task_fn fn = t->fn;
        void *arg = t->arg;
        pthread_mutex_unlock(&t->mu);
        fn(arg, i);
        pthread_mutex_lock(&t->mu);
        assert(t->running > 0);
        if (--t->running == 0) pthread_cond_signal(&t->done);
    }
}

static void *team_helper(void *p)
{
    team *t = p;
    if (t->nice) {
        pid_t tid = (pid_t)syscall(SYS_gettid);
        (void)setpriority(PRIO_PROCESS, (id_t)tid, t->nice); /* best effort, as the worker's */
    }
    pthread_mutex_lock(&t->mu);
    unsigned long seen = t->generation;
    for (;;) {
        while (!t->stop && t->generation == seen) pthread_cond_wait(&t->wake, &t->mu);
        if (t->stop) break;
        seen = t->generation;
        team_drain(t);
    }
    pthread_mutex_unlock(&t->mu);
    return NULL;
}

team *team_new(int n_helpers, int nice)
{
    if (n_helpers < 0) return NULL;
    team *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->n_helpers = n_helpers;
    t->nice = nice;
    t->threads = n_helpers ? calloc((size_t)n_helpers, sizeof *t->threads) : NULL;
    if ((n_helpers && !t->threads) || pthread_mutex_init(&t->mu, NULL) != 0) {
        free(t->threads);
        free(t);
        return NULL;
    }
    if (pthread_cond_init(&t->wake, NULL) != 0 || pthread_cond_init(&t->done, NULL) != 0) {
        pthread_mutex_destroy(&t->mu);
        free(t->threads);
        free(t);
        return NULL;
    }
    for (; t->started < n_helpers; t->started++)
        if (pthread_create(&t->threads[t->started], NULL, team_helper, t) != 0) {
            team_free(t);
            return NULL;
        }
    return t;
}

void team_run(team *t, int n, team_task_fn fn, void *arg)
{
    if (n <= 0) return;
    pthread_mutex_lock(&t->mu);
    assert(t->running == 0 && t->next >= t->n); /* one call at a time */
    t->fn = fn;
    t->arg = arg;
    t->n = n;
    t->next = 0;
    t->running = n;
    if (t->started && n > 1) {
        t->generation++;
        pthread_cond_broadcast(&t->wake);
    }
    team_drain(t);
    while (t->running > 0) pthread_cond_wait(&t->done, &t->mu);
    pthread_mutex_unlock(&t->mu);
}

int team_size(const team *t) { return 1 + t->n_helpers; }

void team_free(team *t)
{
    if (!t) return;
    pthread_mutex_lock(&t->mu);
    t->stop = 1;
    pthread_cond_broadcast(&t->wake);
    pthread_mutex_unlock(&t->mu);
    for (int i = 0; i < t->started; i++) pthread_join(t->threads[i], NULL);
    pthread_cond_destroy(&t->wake);
    pthread_cond_destroy(&t->done);
    pthread_mutex_destroy(&t->mu);
    free(t->threads);
    free(t);
}
