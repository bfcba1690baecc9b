/*
** replies.c: large replies shared between requests (see replies.h).
*/
#include "replies.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct replies_slot {
    char *key; /* NULL: free */
    replies_body *body;
    unsigned long used; /* tick of the last find or keep: the smallest goes first */
} replies_slot;

struct replies {
    pthread_mutex_t mu;
    size_t budget, min_len, bytes;
    unsigned long tick, gen;
    replies_slot slot[REPLIES_SLOTS];
};

replies *replies_new(size_t budget, size_t min_len)
{
    replies *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    pthread_mutex_init(&c->mu, NULL);
    c->budget = budget;
    c->min_len = min_len;
    return c;
}

void replies_release(replies_body *b)
{
    if (!b || atomic_fetch_sub(&b->refs, 1) != 1) return;
    free(b->data);
    free(b);
}

/* Empty slot i (mu held). */
static void replies_drop(replies *c, int i)
{
    replies_slot *sl = &c->slot[i];
    if (!sl->key) return;
    c->bytes -= sl->body->len;
    replies_release(sl->body);
    free(sl->key);
    memset(sl, 0, sizeof *sl);
}

void replies_free(replies *c)
{
    if (!c) return;
    for (int i = 0; i < REPLIES_SLOTS; i++) replies_drop(c, i);
    pthread_mutex_destroy(&c->mu);
    free(c);
}

replies_body *replies_find(replies *c, const char *key)
{
    replies_body *b = NULL;
    pthread_mutex_lock(&c->mu);
    for (int i = 0; i < REPLIES_SLOTS && !b; i++) {
        if (!c->slot[i].key || strcmp(c->slot[i].key, key) != 0) continue;
        b = c->slot[i].body;
        atomic_fetch_add(&b->refs, 1);
        c->slot[i].used = ++c->tick;
    }
    pthread_mutex_unlock(&c->mu);
    return b;
}

unsigned long replies_generation(replies *c)
{
    pthread_mutex_lock(&c->mu);
    unsigned long g = c->gen;
    pthread_mutex_unlock(&c->mu);
    return g;
}

/* The slot to fill for len more bytes: a free one, after dropping the
** least recently used until the budget holds them (mu held). */
static int replies_room(replies *c, size_t len)
{
    for (;;) {
        int free_slot = -1, lru = -1;
        for (int i = 0; i < REPLIES_SLOTS; i++) {
            if (!c->slot[i].key)
                free_slot = free_slot < 0 ? i : free_slot;
            else if (lru < 0 || c->slot[i].used < c->slot[lru].used)
                lru = i;
        }
        if (free_slot >= 0 && c->bytes + len <= c->budget) return free_slot;
        if (lru < 0) return -1;
        replies_drop(c, lru);
    }
}

replies_body *replies_keep(replies *c, const char *key, unsigned long gen, http_response *res)
{
    if (res->status != 200 || !res->body || res->len < c->min_len || res->len > c->budget)
        return NULL;
    replies_body *b = calloc(1, sizeof *b);
    char *k = strdup(key);
    if (!b || !k) {
        free(b);
        free(k);
        return NULL;
    }
    pthread_mutex_lock(&c->mu);
    int i = gen == c->gen ? replies_room(c, res->len) : -1;
    if (i < 0) {
        pthread_mutex_unlock(&c->mu);
        free(b);
        free(k);
        return NULL;
    }
    b->head = *res;
    b->head.body = NULL;
    b->data = res->body;
    b->len = res->len;
    res->body = NULL;
    atomic_init(&b->refs, 2); /* the slot's and the caller's */
    c->slot[i] = (replies_slot){.key = k, .body = b, .used = ++c->tick};
    c->bytes += b->len;
    pthread_mutex_unlock(&c->mu);
    return b;
}

void replies_forget(replies *c)
{
    pthread_mutex_lock(&c->mu);
    c->gen++;
    for (int i = 0; i < REPLIES_SLOTS; i++) replies_drop(c, i);
    pthread_mutex_unlock(&c->mu);
}
