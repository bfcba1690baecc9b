/*
** msg.c: the small formatter of msg.h.
*/
#include "msg.h"

#include <math.h>
#include <string.h>

typedef struct {
    char *p;
    size_t size, n; /* capacity incl. NUL, characters written */
} msg_out;

static void msg_putc(msg_out *o, char c)
{
    if (o->n + 1 < o->size) o->p[o->n] = c;
    o->n++;
}

static void msg_puts(msg_out *o, const char *s)
{
    for (; *s; s++) msg_putc(o, *s);
}

/* Unsigned v in base 10 or 16, left-padded with zeros to width. */
static void msg_putu(msg_out *o, unsigned long long v, unsigned base, int width)
{
    char d[24];
    int n = 0;
    do {
        d[n++] = "0123456789abcdef"[v % base];
        v /= base;
    } while (v && n < 24);
    for (; width > n; width--) msg_putc(o, '0');
    while (n) msg_putc(o, d[--n]);
}

static void msg_puti(msg_out *o, long long v)
{
    if (v < 0) {
        msg_putc(o, '-');
        msg_putu(o, 0ull - (unsigned long long)v, 10, 0);
    } else {
        msg_putu(o, (unsigned long long)v, 10, 0);
    }
}

/* Integers below 1e6 as such, anything else as d.ddde+XX (4 digits). */
static void msg_putg(msg_out *o, double v)
{
    if (isnan(v)) {
        msg_puts(o, "nan");
        return;
    }
    if (signbit(v)) {
        msg_putc(o, '-');
        v = -v;
    }
    if (isinf(v)) {
        msg_puts(o, "inf");
        return;
    }
    if (v == floor(v) && v < 1e6) {
        msg_putu(o, (unsigned long long)v, 10, 0);
        return;
    }
    int e = (int)floor(log10(v));
    long long digits = llround(v / pow(10.0, e) * 1000.0);
    if (digits >= 10000) { /* 9.9996 rounds up to 10.00 */
        digits /= 10;
        e++;
    } else if (digits < 1000) { /* log10 rounded up */
        digits = llround(v / pow(10.0, e - 1) * 1000.0) / 10;
        e--;
    }
    msg_putu(o, (unsigned long long)(digits / 1000), 10, 0);
    msg_putc(o, '.');
    msg_putu(o, (unsigned long long)(digits % 1000), 10, 3);
    msg_putc(o, 'e');
    msg_putc(o, e < 0 ? '-' : '+');
    msg_putu(o, (unsigned long long)(e < 0 ? -e : e), 10, 2);
}

void msg_vformat(char *buf, size_t size, const char *fmt, va_list ap)
{
    msg_out o = {buf, size, 0};
    if (!buf || size == 0) return;
    for (const char *f = fmt; *f; f++) {
        if (*f != '%') {
            msg_putc(&o, *f);
            continue;
        }
        f++;
        int width = 0, lng = 0, sz = 0;
        while (*f >= '0' && *f <= '9') width = width * 10 + (*f++ - '0');
        while (*f == 'l') {
            lng++;
            f++;
        }
        if (*f == 'z') {
            sz = 1;
            f++;
        }
        switch (*f) {
        case 's': msg_puts(&o, va_arg(ap, const char *)); break;
        case 'd':
            msg_puti(&o, lng >= 2 ? va_arg(ap, long long)
                         : lng    ? va_arg(ap, long)
                                  : va_arg(ap, int));
            break;
        case 'u':
        case 'x': {
            unsigned long long v = sz         ? va_arg(ap, size_t)
                                   : lng >= 2 ? va_arg(ap, unsigned long long)
                                   : lng      ? va_arg(ap, unsigned long)
                                              : va_arg(ap, unsigned);
            msg_putu(&o, v, *f == 'x' ? 16 : 10, width);
            break;
        }
        case 'g': msg_putg(&o, va_arg(ap, double)); break;
        case '%': msg_putc(&o, '%'); break;
        case '\0': f--; break;
        default: msg_putc(&o, '?'); break;
        }
    }
    o.p[o.n < size ? o.n : size - 1] = '\0';
}

void msg_format(char *buf, size_t size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    msg_vformat(buf, size, fmt, ap);
    va_end(ap);
}
