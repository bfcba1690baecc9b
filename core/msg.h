/*
** msg.h: printf-style formatting of error messages into a caller's buffer,
** for core/ modules, which may not include <stdio.h> (tools/lint.sh keeps
** core/ free of I/O headers).
**
** Supports %s, %d, %u, %ld, %lu, %lld, %llu, %zu, %x with an optional
** zero-padded width (%08x), %g (shown as %.4g would be, in scientific form
** outside [1e-4, 1e6)), and %%. Output is always NUL-terminated and
** truncated to size. Pure computation.
*/
#ifndef MSG_H
#define MSG_H

#include <stdarg.h>
#include <stddef.h>

void msg_vformat(char *buf, size_t size, const char *fmt, va_list ap);
void msg_format(char *buf, size_t size, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

#endif
