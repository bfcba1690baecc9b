/*
** log.c: key=value event lines on stderr (see log.h).
*/
#include "log.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

static const char *const log_names[] = {"debug", "info", "warn", "error"};

int log_level_parse(const char *name, log_level *out)
{
    for (int i = 0; i < 4; i++) {
        if (!strcmp(name, log_names[i])) {
            *out = (log_level)i;
            return 0;
        }
    }
    return -1;
}

const char *log_level_name(log_level l)
{
    return (l >= LOG_DEBUG && l <= LOG_ERROR) ? log_names[l] : "?";
}

void log_event(const logger *lg, log_level l, const char *event, const char *fmt, ...)
{
    char line[2048];
    struct timeval tv;
    struct tm tm;
    if (l < lg->min) return;
    gettimeofday(&tv, NULL);
    gmtime_r(&tv.tv_sec, &tm);
    int n = snprintf(line, sizeof line, "ts=%04d-%02d-%02dT%02d:%02d:%02d.%03dZ level=%s event=%s",
                     tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                     (int)(tv.tv_usec / 1000), log_level_name(l), event);
    if (n < 0) return;
    if (fmt && (size_t)n < sizeof line - 2) {
        va_list ap;
        line[n++] = ' ';
        va_start(ap, fmt);
        int w = vsnprintf(line + n, sizeof line - (size_t)n - 1, fmt, ap);
        va_end(ap);
        if (w > 0) n += w;
    }
    if ((size_t)n > sizeof line - 2) n = (int)sizeof line - 2; /* truncated line */
    line[n++] = '\n';
    /* One write per line: atomic for lines below PIPE_BUF on pipes. */
    ssize_t rc = write(lg->fd, line, (size_t)n);
    (void)rc; /* nowhere to report a failing stderr */
}

const char *log_quote(char *buf, size_t size, const char *s)
{
    size_t o = 0;
    if (size < 3) {
        if (size) buf[0] = '\0';
        return buf;
    }
    buf[o++] = '"';
    for (; s && *s && o + 3 < size; s++) {
        char c = *s;
        if (c == '"' || c == '\\')
            buf[o++] = '\\', buf[o++] = c;
        else if (c == '\n')
            buf[o++] = '\\', buf[o++] = 'n';
        else if ((unsigned char)c < 0x20)
            buf[o++] = ' ';
        else
            buf[o++] = c;
    }
    buf[o++] = '"';
    buf[o] = '\0';
    return buf;
}
