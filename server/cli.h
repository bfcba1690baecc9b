/*
** cli.h: the offline subcommands of `pendulumd` (no daemon, no database).
**
** `simulate` reads a spec from a file or stdin and writes the result to
** stdout. It goes through the same spec parser and renderer as
** POST /v1/simulations, so offline and served results are identical.
** Each function takes the subcommand's argv (argv[0] is the subcommand
** name) and returns the process exit status:
**   0 success, 1 the computation failed (the result says why),
**   2 usage error or invalid input (message on stderr).
*/
#ifndef CLI_H
#define CLI_H

#include <stddef.h>
#include <stdio.h>

int cli_simulate(int argc, char **argv);

/* Read all of f (at most max bytes) into a new NUL-terminated buffer.
** Returns 0, -1 on a read error, -2 when f holds more than max bytes. */
int cli_read_all(FILE *f, size_t max, char **buf, size_t *len);

#endif
