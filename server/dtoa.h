/*
** dtoa.h: doubles as the shortest decimal text that reads back to them.
**
** The reply writers (render.c) print thousands of numbers per request, and
** "%.17g" through printf cost more than the prediction they carry. This is
** Loitsch's Grisu2 (PLDI 2010, "Printing floating-point numbers quickly
** and accurately with integers"): 64-bit integer arithmetic and a table of
** cached powers of ten, no allocation, no locale, no global state. Its
** output always reads back (strtod) to exactly the same double; it is the
** shortest such text for all but about 0.1% of doubles, where it may carry
** a digit or two more. Python's repr and JavaScript print the same kind of text
** (0.1, not 0.10000000000000001), so notebooks see the numbers they expect.
*/
#ifndef DTOA_H
#define DTOA_H

#define DTOA_BUF 32 /* enough for any double, sign and exponent included */

/* Writes v into buf (at least DTOA_BUF bytes) as a JSON number and returns
** its length; buf is NUL-terminated. v must be finite (the caller decides
** what a NaN or an infinity becomes). Fixed notation when the decimal
** exponent is in [-4, 17), as %g chooses, else d.ddde-N; a value that reads
** as an integer gets ".0", so it stays a real ("1.0", "-0.0", "1e20"). */
int dtoa_shortest(double v, char *buf);

#endif
