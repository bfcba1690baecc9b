/*
** main.c: the `pendulumd` binary: dispatches to a subcommand.
**
**   pendulumd simulate   one RK simulation, spec in, result out (cli.c)
**
** Later subcommands (train, predict, serve) plug in here the same way.
*/
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "serve.h"

static void main_usage(FILE *out)
{
    fputs("usage: pendulumd COMMAND [ARGS]\n"
          "commands:\n"
          "  simulate   run one RK simulation of the dual-spring pendulum (JSON/CSV out)\n"
          "Run 'pendulumd COMMAND --help' for a command's options.\n",
          out);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        main_usage(stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        main_usage(stdout);
        return 0;
    }
    if (!strcmp(argv[1], "simulate")) return cli_simulate(argc - 1, argv + 1);
    if (!strcmp(argv[1], "serve")) return serve_main(argc - 1, argv + 1);
    fprintf(stderr, "pendulumd: unknown command '%s'\n", argv[1]);
    main_usage(stderr);
    return 2;
}
