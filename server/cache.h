/*
** cache.h: trained models loaded in memory, for predictions.
**
** Loading a model (parse the file, allocate the networks) costs far more
** than a small prediction, so loaded models are kept, keyed by model id,
** up to a fixed count (least recently used unpinned entries go first).
** A reader pins an entry with cache_acquire and unpins it with
** cache_release; pinned models are only read (pinn_predict is safe for
** concurrent callers), so any number of requests predict with one model at
** once. cache_evict (model deleted) removes the entry at once; the model
** itself is freed when its last reader lets go. One mutex guards the
** table, never held while predicting.
*/
#ifndef CACHE_H
#define CACHE_H

#include <stddef.h>

#include "pinn.h"

typedef struct cache cache;
typedef struct cache_entry cache_entry;

cache *cache_new(size_t max_entries);
void cache_free(cache *c); /* all entries must be released */

/* The loaded model of this id, pinned, or NULL when not cached. */
cache_entry *cache_acquire(cache *c, const char *id);

/* A counter of cache_evict calls. Read it before loading a model from the
** database and pass it to cache_insert: a delete that evicts while the
** load is in flight must not leave the deleted model cached. */
unsigned long long cache_generation(cache *c);

/* Add a model (the cache takes ownership of m) and return it pinned. When
** another thread added the same id meanwhile, m is freed and that entry is
** returned instead. When an eviction happened since `generation`, the
** entry serves this caller only and is freed at its release. NULL when
** memory ran out (m freed). */
cache_entry *cache_insert(cache *c, const char *id, pinn_model *m, unsigned long long generation);

/* The model of a pinned entry (valid until cache_release). */
const pinn_model *cache_model(const cache_entry *e);

void cache_release(cache *c, cache_entry *e);

/* Forget the id (a deleted model). */
void cache_evict(cache *c, const char *id);

/* Models currently loaded. */
size_t cache_size(cache *c);

#endif
