/*
** cache.c: the loaded-model cache (see cache.h). A small array scanned
** linearly: the number of models a lab predicts with at once is tens, not
** thousands, and the scan is nothing next to a prediction.
*/
#include "cache.h"

#include <pthread.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "store.h"

struct cache_entry {
    char id[STORE_ID_MAX];
    pinn_model *m;
    int refs;
    int listed;              /* still in the table (not evicted) */
    unsigned long long used; /* LRU clock */
};

struct cache {
    pthread_mutex_t mu;
    unsigned long long evictions; /* cache_evict calls: see cache_generation */
    size_t max, n;
    cache_entry **e;
    unsigned long long clock;
};

cache *cache_new(size_t max_entries)
{
    cache *c = calloc(1, sizeof *c);
    if (!c || !(c->e = calloc(max_entries ? max_entries : 1, sizeof(cache_entry *)))) {
        free(c);
        return NULL;
    }
    pthread_mutex_init(&c->mu, NULL);
    c->max = max_entries ? max_entries : 1;
    return c;
}

static void cache_entry_free(cache_entry *e)
{
    pinn_model_free(e->m);
    free(e);
}

void cache_free(cache *c)
{
    if (!c) return;
    for (size_t i = 0; i < c->n; i++) cache_entry_free(c->e[i]);
    pthread_mutex_destroy(&c->mu);
    free(c->e);
    free(c);
}

static long cache_find(const cache *c, const char *id)
{
    for (size_t i = 0; i < c->n; i++)
        if (!strcmp(c->e[i]->id, id)) return (long)i;
    return -1;
}

/* Drop table slot i; the entry is freed now or by its last reader. */
static void cache_unlist(cache *c, size_t i)
{
    cache_entry *e = c->e[i];
    c->e[i] = c->e[--c->n];
    e->listed = 0;
    if (e->refs == 0) cache_entry_free(e);
}

cache_entry *cache_acquire(cache *c, const char *id)
{
    pthread_mutex_lock(&c->mu);
    long i = cache_find(c, id);
    cache_entry *e = i >= 0 ? c->e[i] : NULL;
    if (e) {
        e->refs++;
        e->used = ++c->clock;
    }
    pthread_mutex_unlock(&c->mu);
    return e;
}

unsigned long long cache_generation(cache *c)
{
    pthread_mutex_lock(&c->mu);
    unsigned long long g = c->evictions;
    pthread_mutex_unlock(&c->mu);
    return g;
}

cache_entry *cache_insert(cache *c, const char *id, pinn_model *m, unsigned long long generation)
{
    pthread_mutex_lock(&c->mu);
    if (generation != c->evictions) { /* an evict raced our load: serve it once, keep nothing */
        pthread_mutex_unlock(&c->mu);
        cache_entry *once = calloc(1, sizeof *once);
        if (!once) {
            pinn_model_free(m);
            return NULL;
        }
        snprintf(once->id, sizeof once->id, "%s", id);
        once->m = m;
        once->refs = 1;
        return once;
    }
    long i = cache_find(c, id);
    if (i >= 0) { /* lost a race with another loader: keep theirs */
        cache_entry *e = c->e[i];
        e->refs++;
        e->used = ++c->clock;
        pthread_mutex_unlock(&c->mu);
        pinn_model_free(m);
        return e;
    }
    if (c->n == c->max) { /* evict the least recently used entry */
        size_t lru = 0;
        for (size_t k = 1; k < c->n; k++)
            if (c->e[k]->used < c->e[lru]->used) lru = k;
        cache_unlist(c, lru);
    }
    cache_entry *e = calloc(1, sizeof *e);
    if (!e) {
        pthread_mutex_unlock(&c->mu);
        pinn_model_free(m);
        return NULL;
    }
    snprintf(e->id, sizeof e->id, "%s", id);
    e->m = m;
    e->refs = 1;
    e->listed = 1;
    e->used = ++c->clock;
    c->e[c->n++] = e;
    pthread_mutex_unlock(&c->mu);
    return e;
}

const pinn_model *cache_model(const cache_entry *e) { return e->m; }

void cache_release(cache *c, cache_entry *e)
{
    pthread_mutex_lock(&c->mu);
    int gone = --e->refs == 0 && !e->listed;
    pthread_mutex_unlock(&c->mu);
    if (gone) cache_entry_free(e);
}

void cache_evict(cache *c, const char *id)
{
    pthread_mutex_lock(&c->mu);
    long i = cache_find(c, id);
    if (i >= 0) cache_unlist(c, (size_t)i);
    c->evictions++;
    pthread_mutex_unlock(&c->mu);
}

size_t cache_size(cache *c)
{
    pthread_mutex_lock(&c->mu);
    size_t n = c->n;
    pthread_mutex_unlock(&c->mu);
    return n;
}
