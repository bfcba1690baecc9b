/*
** log.h: structured logging, one `key=value` line per event on stderr.
**
** Every line starts with `ts=... level=... event=...`; the caller supplies
** the rest as printf-formatted `key=value` pairs. Values that may hold
** spaces or quotes (messages, paths) go through log_quote first. Each line
** is written with a single write(2), so lines from concurrent threads never
** interleave. The logger is a plain value owned by the caller (serve.c):
** no global state.
*/
#ifndef LOG_H
#define LOG_H

#include <stddef.h>

typedef enum { LOG_DEBUG = 0, LOG_INFO = 1, LOG_WARN = 2, LOG_ERROR = 3 } log_level;

typedef struct logger {
    log_level min; /* lines below this level are dropped */
    int fd;        /* destination (2 = stderr) */
} logger;

/* "debug", "info", "warn", "error" into *out; returns 0 on a match. */
int log_level_parse(const char *name, log_level *out);
const char *log_level_name(log_level l);

/* Emit `ts=... level=L event=EVENT <fmt...>` when l >= lg->min. fmt may be
** NULL for an event without further fields. */
void log_event(const logger *lg, log_level l, const char *event, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* s as a double-quoted value with \" \\ \n escaped, into buf (truncated to
** size). Returns buf, for use directly as a printf argument. */
const char *log_quote(char *buf, size_t size, const char *s);

#endif
