/*
** replies.h: large replies shared between requests.
**
** Sixty clients fetching the same 100,000-point simulation made the daemon
** render the same 12 MB document sixty times, on the event loops, and hold
** sixty copies while they were sent: the loops were busy for tens of
** seconds (so /readyz waited, and deadlines closed connections that were
** only waiting for a loop) and the heap grew by hundreds of MB. A route
** whose GET reply depends only on its path, query and Accept header until
** something else is done to that path (a stored simulation: immutable until
** deleted) is flagged HTTP_SHARED: its large replies are kept here, one
** copy, reference counted, and sent to every request that asks the same,
** without running the handler again. Replies that differ by token are not a
** concern: the route's scope is checked before a kept reply is sent.
**
** Bounded: at most REPLIES_SLOTS replies and `budget` bytes are kept (the
** least recently used go first); a reply still being sent keeps its memory
** until the last send ends. A DELETE anywhere forgets every kept reply
** (replies_forget), and a reply computed while that happened is not kept
** (the generation). Thread-safe (one mutex, O(slots) work).
*/
#ifndef REPLIES_H
#define REPLIES_H

#include <stdatomic.h>
#include <stddef.h>

#include "http.h"

#define REPLIES_SLOTS 32

/* A kept reply: what http_queue needs, shared by reference. */
typedef struct replies_body {
    atomic_int refs;
    http_response head; /* status, content type and headers; head.body NULL */
    char *data;         /* the body (owned) */
    size_t len;
} replies_body;

typedef struct replies replies;

/* Keep replies of at least min_len bytes, budget bytes in all. NULL when
** out of memory. */
replies *replies_new(size_t budget, size_t min_len);
/* Free c and drop its references (bodies still being sent live on). */
void replies_free(replies *c);

/* The reply kept under key with a reference for the caller
** (replies_release it), or NULL. */
replies_body *replies_find(replies *c, const char *key);

/* Read before computing a reply; replies_keep keeps it only when no
** replies_forget ran in between. */
unsigned long replies_generation(replies *c);

/* Keep res under key when it is a 200 of at least min_len bytes and gen is
** current: res->body is taken (NULL afterwards) and the shared body is
** returned with a reference for the caller. Else NULL, res untouched. */
replies_body *replies_keep(replies *c, const char *key, unsigned long gen, http_response *res);

/* Drop one reference; the last frees the body. NULL is a no-op. */
void replies_release(replies_body *b);

/* Forget every reply kept (a DELETE may have removed what one shows,
** directly or by a cascade). */
void replies_forget(replies *c);

#endif
