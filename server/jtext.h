/*
** jtext.h: a jansson document as compact JSON text, reals written short.
**
** Every JSON document the daemon and the command line emit goes through
** here instead of json_dumps: the same compact text jansson writes (keys in
** insertion order, UTF-8 as is, the same escapes), except that each real is
** the shortest text that reads back to the same double (dtoa.h) instead of
** "%.17g". Trajectories are thousands of reals, and printf's %.17g (with a
** localeconv per number inside jansson) was three quarters of the time of a
** simulation request; the text is also what Python and JavaScript print
** (0.1, not 0.10000000000000001).
*/
#ifndef JTEXT_H
#define JTEXT_H

#include <jansson.h>
#include <stddef.h>

/* The text of doc (any json_t; NULL gives NULL), malloc'd and
** NUL-terminated, its length in *len (len may be NULL); NULL when memory
** ran out. A non-finite real (jansson cannot hold one) is not expected;
** nested deeper than JTEXT_MAX_DEPTH is refused (NULL). The caller frees. */
char *jtext_dumps(const json_t *doc, size_t *len);

#define JTEXT_MAX_DEPTH 64

/* The growing text buffer under jtext_dumps, for writers that make their
** text directly (render_prediction_text). Start from {0}; after a failed
** allocation every call is a no-op and jtext_finish returns NULL. */
typedef struct jtext_buf {
    char *p;
    size_t len, cap;
    int failed;
} jtext_buf;

/* Room for n more bytes and a NUL after them at p + len: the caller writes
** there and adds what it wrote to len. NULL when memory ran out. */
char *jtext_reserve(jtext_buf *b, size_t n);
void jtext_put(jtext_buf *b, const char *s, size_t n);
/* The NUL-terminated text (the caller frees it) and its length, or NULL
** (buffer freed) when any step failed. */
char *jtext_finish(jtext_buf *b, size_t *len);

#endif
