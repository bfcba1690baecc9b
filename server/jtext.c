/*
** jtext.c: the JSON text writer behind jtext.h.
**
** A growing buffer and a recursive walk over the document. Strings are
** escaped as jansson escapes them without JSON_ENSURE_ASCII: the quote,
** the backslash and control characters (\b \f \n \r \t by name, the others
** as \u00XX); everything else, UTF-8 included, is copied. The unit test
** (tests/unit/test_render.c) checks the text parses back, with jansson, to
** a document equal to the original.
*/
#include "jtext.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dtoa.h"

char *jtext_reserve(jtext_buf *b, size_t n)
{
    if (b->failed) return NULL;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 1024;
        while (cap < b->len + n + 1) cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) {
            b->failed = 1;
            return NULL;
        }
        b->p = p;
        b->cap = cap;
    }
    return b->p + b->len;
}

void jtext_put(jtext_buf *b, const char *s, size_t n)
{
    char *at = jtext_reserve(b, n);
    if (!at) return;
    memcpy(at, s, n);
    b->len += n;
}

char *jtext_finish(jtext_buf *b, size_t *len)
{
    if (!jtext_reserve(b, 0)) {
        free(b->p);
        b->p = NULL;
        return NULL;
    }
    b->p[b->len] = '\0';
    if (len) *len = b->len;
    return b->p;
}

static void jtext_string(jtext_buf *b, const char *s, size_t n)
{
    /* at most 6 bytes per input byte (\u00XX), plus the quotes */
    char *at = jtext_reserve(b, 6 * n + 2);
    if (!at) return;
    char *p = at;
    *p++ = '"';
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c == '"' || c == '\\') {
            *p++ = '\\';
            *p++ = (char)c;
        } else if (c < 0x20) {
            static const char named[] = "btn\0fr"; /* \b \t \n _ \f \r for 8..13 */
            *p++ = '\\';
            if (c >= 8 && c <= 13 && named[c - 8]) {
                *p++ = named[c - 8];
            } else {
                static const char hex[] = "0123456789ABCDEF"; /* as jansson */
                *p++ = 'u';
                *p++ = '0';
                *p++ = '0';
                *p++ = hex[c >> 4];
                *p++ = hex[c & 15];
            }
        } else {
            *p++ = (char)c;
        }
    }
    *p++ = '"';
    b->len += (size_t)(p - at);
}

static void jtext_value(jtext_buf *b, const json_t *v, int depth);

static void jtext_object(jtext_buf *b, const json_t *v, int depth)
{
    const char *key;
    json_t *item;
    int first = 1;
    jtext_put(b, "{", 1);
    json_object_foreach((json_t *)v, key, item) {
        if (!first) jtext_put(b, ",", 1);
        first = 0;
        jtext_string(b, key, strlen(key));
        jtext_put(b, ":", 1);
        jtext_value(b, item, depth + 1);
    }
    jtext_put(b, "}", 1);
}

static void jtext_array(jtext_buf *b, const json_t *v, int depth)
{
    size_t n = json_array_size(v);
    jtext_put(b, "[", 1);
    for (size_t i = 0; i < n; i++) {
        if (i) jtext_put(b, ",", 1);
        jtext_value(b, json_array_get(v, i), depth + 1);
    }
    jtext_put(b, "]", 1);
}

static void jtext_value(jtext_buf *b, const json_t *v, int depth)
{
    char num[DTOA_BUF];
    if (depth > JTEXT_MAX_DEPTH) {
        b->failed = 1;
        return;
    }
    switch (json_typeof(v)) {
    case JSON_OBJECT: jtext_object(b, v, depth); break;
    case JSON_ARRAY: jtext_array(b, v, depth); break;
    case JSON_STRING: jtext_string(b, json_string_value(v), json_string_length(v)); break;
    case JSON_INTEGER:
        jtext_put(
            b, num,
            (size_t)snprintf(num, sizeof num, "%" JSON_INTEGER_FORMAT, json_integer_value(v)));
        break;
    case JSON_REAL: jtext_put(b, num, (size_t)dtoa_shortest(json_real_value(v), num)); break;
    case JSON_TRUE: jtext_put(b, "true", 4); break;
    case JSON_FALSE: jtext_put(b, "false", 5); break;
    case JSON_NULL: jtext_put(b, "null", 4); break;
    }
}

char *jtext_dumps(const json_t *doc, size_t *len)
{
    jtext_buf b = {0};
    if (!doc) return NULL;
    jtext_value(&b, doc, 0);
    return jtext_finish(&b, len);
}
