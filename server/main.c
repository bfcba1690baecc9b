/*
** main.c: the `pendulumd` binary: dispatches to a subcommand.
**
**   pendulumd simulate   one RK simulation, spec in, result out (cli.c)
**   pendulumd train      fit a PINN to a simulation, write a model file (cli.c)
**   pendulumd predict    evaluate a model file (cli.c)
**   pendulumd fit        fit parameters to measured data (cli.c)
**   pendulumd serve      the daemon (serve.c)
**
** main owns the process-wide state: the stop flag that SIGINT/SIGTERM set.
*/
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "serve.h"

/* Set by the signal handler; the one mutable global, owned by main. */
static atomic_int main_stop;

static void main_on_signal(int sig)
{
    (void)sig;
    atomic_store(&main_stop, 1);
}

static void main_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = main_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

static void main_usage(FILE *out)
{
    fputs("usage: pendulumd COMMAND [ARGS]\n"
          "commands:\n"
          "  simulate   run one RK simulation of the dual-spring pendulum (JSON/CSV out)\n"
          "  sweep      run many simulations of one spec with fields varied (columns out)\n"
          "  train      train a PINN on a simulation and write a model file\n"
          "  predict    evaluate a model file at given times\n"
          "  fit        fit model parameters to measured data (least squares)\n"
          "  serve      run the daemon: HTTP/JSON API, SQLite store, training workers\n"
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
    if (!strcmp(argv[1], "sweep")) return cli_sweep(argc - 1, argv + 1);
    if (!strcmp(argv[1], "predict")) return cli_predict(argc - 1, argv + 1);
    if (!strcmp(argv[1], "fit")) return cli_fit(argc - 1, argv + 1);
    if (!strcmp(argv[1], "train")) {
        main_install_signals();
        return cli_train(argc - 1, argv + 1, &main_stop);
    }
    if (!strcmp(argv[1], "serve")) return serve_main(argc - 1, argv + 1);
    fprintf(stderr, "pendulumd: unknown command '%s'\n", argv[1]);
    main_usage(stderr);
    return 2;
}
